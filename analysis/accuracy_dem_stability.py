"""The DEM stability stress test of issue 10: lower the dt divisor (dt = t_col/divisor, Eq. 8)
until the soft chute becomes unstable, for each k. Each case is a short chute run warm-started
from one steady state; it either runs to its end (then: KE/N growth and the largest overlap it
exported) or is stopped by the run's own health checks (yade_scripts/health.py), which must
leave a valid file with a stop reason and no NaN. The binary-collision map gives the e error of
the same divisors."""
from __future__ import annotations

import json
import math
import os
import subprocess
from typing import Sequence

import numpy as np

from contract.profile_file import open_file, read_attrs

from .accuracy_maps import CHUTE, ROOT, pct, write_map
from .names import k_name

UNSTABLE_KE = 2.0     # KE/N growing by this factor over the short run counts as unbounded growth


def run_path(runs: str, k: float, div: float) -> str:
    return os.path.join(runs, f"dem_stability_k{k_name(k)}_div{div:g}.h5")


def one(runs: str, init: str, theta: float, k: float, div: float, t_end: float,
        extra: Sequence[str] = ()) -> dict:
    """Run one case once (the outcome is kept in a .json beside the run file)."""
    out = run_path(runs, k, div)
    side = out + ".json"
    if os.path.exists(side):
        with open(side) as f:
            return json.load(f)
    for stale in (out, out + ".ckpt.h5", out + ".ckpt.yade.gz"):
        if os.path.exists(stale):
            os.remove(stale)
    cmd = ["yade", "-n", "-x", str(CHUTE), "--theta", repr(theta), "--k", repr(k), "--dt-divisor", repr(div),
           "--init", init, "--t-avg-start", repr(t_end / 2), "--t-end", repr(t_end), "--n-blocks", "2", "--allow-unstable-dt", *extra, "--out", out]
    r = subprocess.run(cmd, capture_output=True, text=True, cwd=str(ROOT))
    errs = [ln for ln in r.stderr.splitlines() if ln.strip() and not ln.startswith(("t = ", "Welcome", "Using", "TCP", "XMLRPC", "Running"))]
    res = {"k": k, "divisor": div, "exit": r.returncode, "message": errs[-1] if errs else ""}
    res.update(inspect(out))
    with open(side, "w") as f:
        json.dump(res, f)
    return res


def inspect(path: str) -> dict:
    """What the run left: a readable file?, its stop reason, NaN anywhere in its state, KE growth,
    largest exported overlap."""
    if not os.path.exists(path):
        return {"file": "none"}
    try:
        with open_file(path) as f:
            a = read_attrs(f)
            ts = f["timeseries"]
            ke = ts["ke_per_particle"][()] if "ke_per_particle" in ts else np.zeros(0)
            t_last = float(ts["t"][-1]) if "t" in ts and ts["t"].shape[0] else math.nan
            nan_state = any(not np.all(np.isfinite(f[g][d][()])) for g in ("final_state",) if g in f for d in f[g])
            ov = f["contacts/overlap"][()] if "contacts/overlap" in f else np.zeros(0)
    except (OSError, KeyError) as exc:
        return {"file": f"unreadable ({exc})"}
    return {"file": "valid", "stop_reason": str(a.get("stop_reason", "")), "complete": bool(a.get("complete")),
            "t_reached": t_last,
            "ke_first": float(ke[0]) if ke.size else math.nan, "ke_last": float(ke[-1]) if ke.size else math.nan,
            "ke_nan": bool(ke.size and not np.all(np.isfinite(ke))), "state_nan": bool(nan_state),
            "max_overlap": float(ov.max()) if ov.size else math.nan, "e_pair": float(a.get("e_pair_clipped", math.nan))}


def fate(c: dict) -> str:
    if c.get("file") != "valid":
        return f"no valid file ({c.get('file')})"
    if c["stop_reason"]:
        return "stopped by health check"
    g = c["ke_last"] / c["ke_first"] if c["ke_first"] > 0 else math.nan
    if not math.isfinite(g) or g > UNSTABLE_KE:
        return "KE grows without bound"
    return "stable"


def build(runs: str, init: str, theta: float, ks: Sequence[float], divisors: Sequence[float],
          t_end: float, extra: Sequence[str] = ()) -> list[dict]:
    os.makedirs(runs, exist_ok=True)
    return [one(runs, init, theta, k, d, t_end, extra) for k in ks for d in sorted(divisors, reverse=True)]


def make_map(cases: list[dict], out_dir: str, command_line: str, theta: float, t_end: float) -> str:
    cols = ["k [mg/d]", "divisor", "fate", "exit", "file", "NaN in file", "t reached", "KE/N last / first",
            "max overlap [d]", "stop reason / message"]
    rows, findings = [], []
    for c in cases:
        f = fate(c)
        valid = c.get("file") == "valid"
        rows.append([k_name(c["k"]), f"{c['divisor']:g}", f, c["exit"], c.get("file"),
                     (c["ke_nan"] or c["state_nan"]) if valid else None,
                     pct(c["t_reached"], 2) if valid else None,
                     pct(c["ke_last"] / c["ke_first"], 3) if valid and c["ke_first"] > 0 else None,
                     pct(c["max_overlap"], 4) if valid else None,
                     (c.get("stop_reason") or c["message"])[:160]])
    for k in sorted({c["k"] for c in cases}):
        sub = sorted((c for c in cases if c["k"] == k), key=lambda c: -c["divisor"])
        stable = [c["divisor"] for c in sub if fate(c) == "stable"]
        bad = [c for c in sub if fate(c) != "stable"]
        lim = min(stable) if stable else None
        findings.append(f"k = {k_name(k)}: stable down to divisor {lim:g}" if lim else f"k = {k_name(k)}: no stable divisor")
        for c in bad:
            f = fate(c)
            clean = c.get("file") == "valid" and not (c["ke_nan"] or c["state_nan"])
            how = ("stopped by its health check at t = " f"{c['t_reached']:.3g}" if f == "stopped by health check" else
                   f"NOT stopped: KE/N ×{c['ke_last'] / c['ke_first']:.3g} by t = {c['t_reached']:.3g}"
                   if f == "KE grows without bound" else f)
            findings.append(f"k = {k_name(k)}, divisor {c['divisor']:g}: {how}; "
                            + ("valid file, no NaN" if clean else "file NOT clean"))
    return write_map(out_dir, {
        "map": "dem_stability", "title": f"Soft spheres: the DEM time-step stability limit at θ = {theta:g}°",
        "command": command_line,
        "reference": f"runs of {t_end:g} √(d/g) from one steady state; stable = ran to the end with KE/N "
                     f"growing by less than ×{UNSTABLE_KE:g}",
        "error_definition": "fate of each run; the e error of the same divisors is in the binary-collision map",
        "columns": cols, "rows": rows, "figure": None, "choice": "", "findings": findings})
