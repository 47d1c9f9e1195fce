"""The cheap part of map 1 and of the DEM stability limit (issue 10): one binary collision in
YADE (yade_scripts/binary_collision.py: the chute's materials and engines, no gravity) for each
k and dt divisor, pair and base contact. The errors are against the exact solution of the
linear spring–dashpot collision (Eqs. 5, 8, 10, with YADE's tensile clipping:
yade_scripts/contact_law.binary_collision). Deterministic: no statistical error."""
from __future__ import annotations

import json
import math
import os
import subprocess
from typing import Sequence

from .accuracy_maps import ROOT, pct, write_map
from .names import k_name
from .errors import AnalysisError

SCRIPT = ROOT / "yade_scripts" / "binary_collision.py"
BOUNDS = (1.0, 5.0)   # % of e: a default divisor's bound and the stability limit's (issue 10)


def one(kind: str, k: float, div: float) -> dict:
    cmd = ["yade", "-n", "-x", str(SCRIPT), "--kind", kind, "--k", repr(k), "--dt-divisor", repr(div)]
    r = subprocess.run(cmd, capture_output=True, text=True, cwd=str(ROOT))
    line = next((ln for ln in r.stdout.splitlines() if ln.startswith("BUMPYCHUTE_JSON ")), None)
    if r.returncode != 0 or line is None:
        return {"kind": kind, "k": k, "dt_divisor": div, "failed": (r.stderr.strip().splitlines() or ["?"])[-1]}
    return json.loads(line.split(" ", 1)[1])


def rel(a: float, b: float) -> float:
    return 100.0 * (a - b) / b if b else math.nan


def measure(ks: Sequence[float], divisors: Sequence[float], cache: str | None = None) -> list[dict]:
    """Every (k, contact, divisor) case; the ones already in `cache` (a JSON list) are not rerun."""
    done = {}
    if cache and os.path.exists(cache):
        with open(cache) as f:
            done = {(c["k"], c["kind"], c["dt_divisor"]): c for c in json.load(f) if "failed" not in c}
    out = []
    for k in ks:
        for kind in ("pair", "base"):
            for div in divisors:
                c = done.get((float(k), kind, float(div))) or one(kind, k, div)
                if "failed" not in c:
                    c["e_err"] = rel(c["e_measured"], c["e_analytic"])
                    c["t_err"] = rel(c["t_overlap_measured"], c["t_overlap_analytic"])
                out.append(c)
    if all("failed" in c for c in out):
        raise AnalysisError(f"every binary collision failed: {out[0]['failed']}")
    if cache:
        os.makedirs(os.path.dirname(os.path.abspath(cache)), exist_ok=True)
        with open(cache + ".tmp", "w") as f:
            json.dump(out, f)
        os.replace(cache + ".tmp", cache)
    return out


def smallest_ok(cases: list[dict], bound: float) -> float | None:
    """The smallest divisor from which on (all larger ones too) |e error| < bound."""
    ok = None
    for c in sorted(cases, key=lambda c: -c["dt_divisor"]):
        if "failed" in c or not abs(c["e_err"]) < bound:
            break
        ok = c["dt_divisor"]
    return ok


def make_map(cases: list[dict], out_dir: str, command_line: str) -> str:
    cols = ["k [mg/d]", "contact", "divisor", "dt [√(d/g)]", "e measured", "e exact", "e error [%]",
            "t_col error [%]"]
    rows = []
    for c in cases:
        if "failed" in c:
            rows.append([k_name(c["k"]), c["kind"], f"{c['dt_divisor']:g}", None, None, None, c["failed"], None])
            continue
        rows.append([k_name(c["k"]), c["kind"], f"{c['dt_divisor']:g}", float(f"{c['dt']:.3g}"),
                     round(c["e_measured"], 5), round(c["e_analytic"], 5), pct(c["e_err"], 3), pct(c["t_err"], 3)])
    findings, limits = [], {}
    for k in sorted({c["k"] for c in cases}):
        for kind in ("pair", "base"):
            sub = [c for c in cases if c["k"] == k and c["kind"] == kind]
            lim = {b: smallest_ok(sub, b) for b in BOUNDS}
            limits[(k, kind)] = lim
            findings.append(f"k = {k_name(k)}, {kind}: |e error| < 1 % from divisor {lim[1.0]:g} on, < 5 % from "
                            f"{lim[5.0]:g} on" if lim[1.0] and lim[5.0] else f"k = {k_name(k)}, {kind}: limits {lim}")
    worst1 = max((v[1.0] or math.inf) for v in limits.values())
    worst5 = max((v[5.0] or math.inf) for v in limits.values())
    ok70 = all(abs(c["e_err"]) < BOUNDS[0] for c in cases if "failed" not in c and c["dt_divisor"] == 70)
    good = [c for c in cases if "failed" not in c and c["dt_divisor"] >= 10]
    if good:
        # the contact time's error is systematic, about −c/divisor; e's depends on where the
        # contact falls between steps, so it scatters around zero instead of falling smoothly
        cfit = float(sum(-c["t_err"] * c["dt_divisor"] for c in good) / len(good))
        findings.append(f"t_col error ≈ −{cfit:.2g} % / divisor at every k (divisors ≥ 10); the e error is not "
                        "monotone in the divisor: it depends on where the contact falls between time steps")
    choice = (f"divisor ≥ {worst1:g} keeps |e error| under 1 % at every k measured, for pair and base contacts "
              f"(under 5 %: ≥ {worst5:g})" + ("; the default 70 is within it" if ok70 else
                                                "; the default 70 is NOT within it"))
    fig = figure(cases, out_dir)
    return write_map(out_dir, {
        "map": "binary", "title": "Soft spheres: one binary collision against the time-step divisor",
        "command": command_line,
        "reference": "the exact linear spring–dashpot collision (Eqs. 5, 8, 10; YADE's tensile clipping included)",
        "error_definition": "relative error of the restitution e and of the overlap duration t_col, in %",
        "columns": cols, "rows": rows, "figure": fig, "choice": choice, "findings": findings})


def figure(cases: list[dict], out_dir: str) -> str:
    import matplotlib
    matplotlib.use("Agg")
    import matplotlib.pyplot as plt
    fig, (a1, a2) = plt.subplots(1, 2, figsize=(11, 4))
    ok = [c for c in cases if "failed" not in c]
    for k in sorted({c["k"] for c in ok}):
        for kind, ls in (("pair", "-"), ("base", "--")):
            sub = sorted((c for c in ok if c["k"] == k and c["kind"] == kind), key=lambda c: c["dt_divisor"])
            d = [c["dt_divisor"] for c in sub]
            a1.plot(d, [max(abs(c["e_err"]), 1e-6) for c in sub], "o" + ls, ms=4, label=f"k={k:g} {kind}")
            a2.plot(d, [max(abs(c["t_err"]), 1e-6) for c in sub], "o" + ls, ms=4, label=f"k={k:g} {kind}")
    for ax, what in ((a1, "|e error|"), (a2, "|t_col error|")):
        for b in BOUNDS:
            ax.axhline(b, color="k", ls=":", lw=0.7)
        ax.axvline(70, color="0.5", lw=0.7)
        ax.set_xscale("log"); ax.set_yscale("log")
        ax.set_xlabel("dt divisor (dt = t_col / divisor; grey: default 70)"); ax.set_ylabel(f"{what}  [%]")
        ax.legend(fontsize=6)
    fig.tight_layout()
    name = "binary.png"
    fig.savefig(os.path.join(out_dir, name), dpi=110)
    plt.close(fig)
    return name
