"""Glue for workflow/Snakefile (no physics): read window results, pick files, run a command and
record its outcome as a small status file.

  wf.py centre WINDOW_HARD.json OUT.json
      the hard run at the window centre: the steady seed-1 point nearest the centre of
      [lower[1], upper[0]] (the innermost steady ends of both edge brackets); writes
      {"path": run file, "theta": its theta_deg, "window": [lo, hi]}.
  wf.py get JSON KEY [KEY ...]
      print one value of a JSON object, the keys one level deeper each (for the shell of a rule).
  wf.py soft-run WINDOW_SOFT.json POS
      print the soft run file at POS (lower | centre | upper) of the θ values that
      `analysis window --model soft` ran (its "thetas": the hard window's lower edge, centre and
      upper edge); with --theta, print that run's θ instead.
  wf.py tolerate STATUS.json --profile FILE [--none-if REGEX] [--ok-codes 0,3] -- CMD ...
      run CMD (its output passed through); exit status in --ok-codes: write
      {"status": "ok", "profile": FILE}; otherwise, if --none-if is not given or matches CMD's
      stderr: write {"status": "none", "profile": null, "message": ...} and exit 0 (a step
      without a result, e.g. a closure without a steady solution); else exit with CMD's status.
  wf.py run --ok-codes 0,3 -- CMD ...
      run CMD and exit 0 if its status is one of --ok-codes (edchute's 3 is a valid stopped run).
  wf.py profiles STATUS.json ...
      print the profile files of the statuses that are "ok", one per line, in argument order.
  wf.py soft-engine [auto|yade|lammps]
      print the soft engine a study with that soft_engine runs on (auto: the faster one
      installed, contract.commands.choose_soft_engine); none installed: one line, exit 2. The
      make targets name their output folder with it.
  wf.py steady-list --out LIST --skipped SKIPPED PROFILE.h5 ...
      write the profile files whose steady_verdict is "steady" to LIST, one per line, and the
      others with their verdict to SKIPPED (the calibration's inputs, workflow/calibration.smk).
"""
from __future__ import annotations

import argparse
import json
import math
import os
import re
import subprocess
import sys

POSITIONS = ("lower", "centre", "upper")


def _load(path: str) -> dict:
    with open(path) as f:
        return json.load(f)


def _write(path: str, obj: dict) -> None:
    tmp = path + ".tmp"
    with open(tmp, "w") as f:
        json.dump(obj, f, indent=1)
        f.write("\n")
    os.replace(tmp, path)


def centre(args) -> int:
    r = _load(args.window)
    lo, hi = r["lower"][1], r["upper"][0]
    if not (isinstance(lo, (int, float)) and isinstance(hi, (int, float))
            and math.isfinite(lo) and math.isfinite(hi)):
        print(f"wf: {args.window}: the hard window has no bracketed edges (lower {r['lower']}, "
              f"upper {r['upper']})", file=sys.stderr)
        return 1
    st = [p for p in r["points"] if p["cls"] == "steady" and p["seed"] == 1]
    if not st:
        print(f"wf: {args.window}: no steady seed-1 run", file=sys.stderr)
        return 1
    c = 0.5 * (lo + hi)
    p = min(st, key=lambda p: abs(p["theta"] - c))
    theta = p["theta"]
    try:
        import h5py
        with h5py.File(p["path"], "r", locking=False) as f:
            theta = float(f.attrs["theta_deg"])
    except (OSError, KeyError, ImportError):
        pass
    _write(args.out, {"path": p["path"], "theta": theta, "window": [lo, hi], "source": args.window})
    print(f"wf: window centre {c:g} deg -> {p['path']} (theta {theta:g})", file=sys.stderr)
    return 0


def get(args) -> int:
    v = _load(args.json)
    for key in args.key:
        v = v[key]
    print(v)
    return 0


def soft_run(args) -> int:
    r = _load(args.window)
    thetas = sorted(r["thetas"])
    at = r.get("positions") or {"lower": thetas[0], "centre": thetas[len(thetas) // 2], "upper": thetas[-1]}
    if args.pos not in at:
        print(f"wf: {args.window}: position {args.pos} was not run", file=sys.stderr)
        return 1
    theta = at[args.pos]
    pts = [p for p in r["points"] if abs(p["theta"] - theta) < 1e-6 and p.get("path")]
    if not pts:
        print(f"wf: {args.window}: no run at theta {theta:g}", file=sys.stderr)
        return 1
    print(pts[0]["theta"] if args.theta else pts[0]["path"])
    return 0


def _codes(s: str) -> set[int]:
    return {int(c) for c in s.split(",") if c.strip()}


def _cmd(rest: list[str]) -> list[str]:
    if rest and rest[0] == "--":
        rest = rest[1:]
    if not rest:
        raise SystemExit("wf: no command after --")
    return rest


def tolerate(args, rest) -> int:
    cmd = _cmd(rest)
    r = subprocess.run(cmd, stdout=None, stderr=subprocess.PIPE, text=True)
    sys.stderr.write(r.stderr)
    if r.returncode in _codes(args.ok_codes):
        _write(args.status, {"status": "ok", "profile": args.profile, "returncode": r.returncode})
        return 0
    if args.none_if is None or re.search(args.none_if, r.stderr, re.M):
        msg = r.stderr.strip().splitlines()[-1] if r.stderr.strip() else f"exit {r.returncode}"
        _write(args.status, {"status": "none", "profile": None, "returncode": r.returncode,
                             "message": msg, "command": cmd})
        print(f"wf: no result ({msg}); recorded in {args.status}", file=sys.stderr)
        return 0
    return r.returncode or 1


def run(args, rest) -> int:
    r = subprocess.run(_cmd(rest))
    return 0 if r.returncode in _codes(args.ok_codes) else (r.returncode or 1)


def profiles(args) -> int:
    for s in args.status:
        d = _load(s)
        if d.get("status") == "ok" and d.get("profile"):
            print(d["profile"])
    return 0


def steady_list(args) -> int:
    import h5py  # only this subcommand reads HDF5

    keep, skip = [], []
    for path in args.files:
        with h5py.File(path, "r") as f:
            v = f.attrs.get("steady_verdict", b"missing")
        v = v.decode() if isinstance(v, bytes) else str(v)
        (keep if v == "steady" else skip).append((path, v))
    with open(args.out, "w") as f:
        f.writelines(f"{p}\n" for p, _ in keep)
    with open(args.skipped, "w") as f:
        f.writelines(f"{p}\t{v}\n" for p, v in skip)
    print(f"wf: {len(keep)} steady profile files in {args.out}, {len(skip)} skipped ({args.skipped})",
          file=sys.stderr)
    return 0


def soft_engine(args) -> int:
    from contract import commands  # only this subcommand needs the project's packages

    try:
        print(commands.installed_soft_engine(args.requested))
    except ValueError as ex:
        print(f"wf: {ex}", file=sys.stderr)
        return 2
    return 0


def main(argv=None) -> int:
    ap = argparse.ArgumentParser(prog="wf.py", description=__doc__,
                                 formatter_class=argparse.RawDescriptionHelpFormatter)
    sub = ap.add_subparsers(dest="cmd", required=True)
    p = sub.add_parser("centre"); p.add_argument("window"); p.add_argument("out")
    p = sub.add_parser("get"); p.add_argument("json"); p.add_argument("key", nargs="+")
    p = sub.add_parser("soft-run"); p.add_argument("window"); p.add_argument("pos", choices=POSITIONS)
    p.add_argument("--theta", action="store_true", help="print the run's θ instead of its path")
    p = sub.add_parser("tolerate"); p.add_argument("status"); p.add_argument("--profile", required=True)
    p.add_argument("--none-if"); p.add_argument("--ok-codes", default="0")
    p = sub.add_parser("run"); p.add_argument("--ok-codes", default="0")
    p = sub.add_parser("profiles"); p.add_argument("status", nargs="*")
    p = sub.add_parser("soft-engine"); p.add_argument("requested", nargs="?", default="auto")
    p = sub.add_parser("steady-list"); p.add_argument("files", nargs="*")
    p.add_argument("--out", required=True); p.add_argument("--skipped", required=True)
    args, rest = ap.parse_known_args(argv)
    if args.cmd in ("tolerate", "run"):
        return {"tolerate": tolerate, "run": run}[args.cmd](args, rest)
    if rest:
        ap.error(f"unrecognized arguments: {' '.join(rest)}")
    return {"centre": centre, "get": get, "soft-run": soft_run, "profiles": profiles,
            "soft-engine": soft_engine, "steady-list": steady_list}[args.cmd](args)


if __name__ == "__main__":
    sys.exit(main())
