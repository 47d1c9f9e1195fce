"""`python -m analysis window`: bracket a model's steady window in θ (analysis/studies/window/search.py)."""
from __future__ import annotations

import argparse
import hashlib
import math
import os
import shlex
import sys

from contract import commands
from contract.provenance import k_name

from analysis.errors import AnalysisError
from analysis.estimators.theory import CLOSURES
from analysis.studies.window.search import Point, Search, grid, read_result, write_result
from analysis.studies.window.runs import HardRunner, SoftRunner, continuum_exists, engine_tag


def window_figure(results: list[dict], png: str) -> None:
    """analysis.studies.window.figure.window_figure, imported only when a figure is drawn: this
    parser is built for every `python -m analysis` command, and matplotlib.pyplot is the slowest
    import of them all."""
    from analysis.studies.window.figure import window_figure as draw
    draw(results, png)


DEFAULT_HOLDUP = 9.72   # the paper's scene: 972 spheres on a 10 x 10 base
SOFT_POSITIONS = ("lower", "centre", "upper")


def add_parser(sub) -> None:
    w = sub.add_parser("window", help="bracket the steady window in θ (scan + bisection)",
                       description="Find the range of inclinations θ (degrees) where a model flows "
                       "steadily, from the energetic start (docs/data-format.md §4). hard: scan "
                       "--theta-range every --step, then bisect both edges to ±--tol for each of "
                       "--seeds seeds (edchute --until-steady; each run is classed below / steady / "
                       "above / open from the held verdict its file records, docs §4.4: a metastable run, steady over its "
                       "window and then collapsed or run away in its --hold, is not steady). soft: the --engine chute at k = --k, "
                       "warm-started from the hard runs of --hard, at the hard window's lower edge, "
                       "centre and upper edge. continuum: where `continuum solve` with the predictive "
                       "Johnson–Jackson wall finds a steady solution, every --step. Writes "
                       "OUT/window_<model>.json and OUT/window_<model>.png; finished runs are reused.")
    w.add_argument("--model", choices=("hard", "soft", "continuum"), required=True)
    w.add_argument("--theta-range", type=float, nargs=2, metavar=("A", "B"), help="degrees, 0 < A < B < 90")
    w.add_argument("--step", type=float, default=0.5, help="scan step in degrees (default 0.5)")
    w.add_argument("--tol", type=float, default=0.1, help="half-width of a bisected edge in degrees (default 0.1)")
    w.add_argument("--seeds", type=int, default=2, help="seeds 1 … N of the initial velocities (default 2)")
    w.add_argument("--jobs", type=int, default=2, help="runs at once (default 2, one per core)")
    w.add_argument("--k", type=float, help="soft: stiffness k in mg/d")
    w.add_argument("--engine", choices=commands.SOFT_ENGINES, default="yade",
                   help="soft: the chute's engine, YADE (yade_scripts/chute.py) or LAMMPS "
                        "(lammps_scripts/chute.py); the same options and run file (default yade). "
                        "A LAMMPS result is OUT/window_soft_lammps_k<K>.json")
    w.add_argument("--hard", metavar="JSON", help="soft: the hard search's window_hard.json")
    w.add_argument("--holdup", type=float, default=DEFAULT_HOLDUP, help="continuum: particles per unit base area (default 9.72)")
    w.add_argument("--closures", nargs="+", default=["jr85", "jenkins2007", "gd99"], help="continuum closures")
    w.add_argument("--positions", nargs="+", choices=SOFT_POSITIONS, default=list(SOFT_POSITIONS),
                   help="soft: which of the hard window's lower edge, centre and upper edge to run "
                        "(default all three; the paper's per-k comparisons need only the centre)")
    w.add_argument("--run-args", default="", help="extra options for every run, e.g. '--block-length 50'")
    w.add_argument("-o", "--output", required=True, help="output directory")


def _check(args) -> None:
    if args.model in ("hard", "continuum"):
        if args.theta_range is None:
            raise AnalysisError(f"--model {args.model} needs --theta-range A B")
        a, b = args.theta_range
        if not (0 < a < b < 90) or not all(map(math.isfinite, (a, b))):
            raise AnalysisError(f"--theta-range {a} {b}: need 0 < A < B < 90 degrees")
    if not (args.step > 0 and math.isfinite(args.step)):
        raise AnalysisError(f"--step must be > 0, got {args.step}")
    if not (args.tol > 0 and math.isfinite(args.tol)):
        raise AnalysisError(f"--tol must be > 0, got {args.tol}")
    if args.seeds < 1 or args.jobs < 1:
        raise AnalysisError("--seeds and --jobs must be at least 1")
    if args.model == "soft":
        if args.k is None or not (args.k > 0 and math.isfinite(args.k)):
            raise AnalysisError(f"--model soft needs --k K > 0 (finite), got {args.k}")
        if args.hard is None or not os.path.isfile(args.hard):
            raise AnalysisError("--model soft needs --hard window_hard.json from a hard search"
                                + (f" (no file {args.hard})" if args.hard is not None else ""))
    if args.model == "continuum":
        if not (args.holdup > 0 and math.isfinite(args.holdup)):
            raise AnalysisError(f"--holdup must be > 0 (finite), got {args.holdup}")
        unknown = [c for c in args.closures if c not in CLOSURES]
        if unknown:
            raise AnalysisError(f"--closures: unknown {', '.join(unknown)} (known: {', '.join(CLOSURES)})")
    try:
        shlex.split(args.run_args)
    except ValueError as exc:
        raise AnalysisError(f"--run-args {args.run_args!r}: {exc}") from None
    parent = os.path.dirname(os.path.abspath(args.output))
    if not os.path.isdir(parent):
        raise AnalysisError(f"{args.output}: parent {parent} " + ("is not a directory" if os.path.exists(parent)
                                                                   else "directory does not exist"))
    if os.path.exists(args.output) and not os.path.isdir(args.output):
        raise AnalysisError(f"{args.output}: exists and is not a directory")


def soft_plan(path: str) -> tuple[dict[str, float], dict[float, str]]:
    """The soft search's angles by position (lower edge, centre, upper edge of the hard window) and the
    steady seed-1 hard run at each angle, from a window_hard.json; AnalysisError if the file is
    not such a result."""
    try:
        hard = read_result(path)
    except OSError as exc:
        raise AnalysisError(f"{path}: cannot read ({exc.strerror or exc})") from None
    except ValueError as exc:  # not JSON, or not UTF-8
        raise AnalysisError(f"{path}: not a window result (not JSON: {exc})") from None
    try:
        lo, hi = float(hard["lower"][1]), float(hard["upper"][0])  # the innermost steady ends
        files = {float(p["theta"]): str(p["path"]) for p in hard["points"]
                 if p["cls"] == "steady" and p["seed"] == 1}
    except (KeyError, IndexError, TypeError, ValueError) as exc:
        raise AnalysisError(f"{path}: not a window result of `--model hard` ({type(exc).__name__}: "
                            f"{exc})") from None
    if not (math.isfinite(lo) and math.isfinite(hi)):
        raise AnalysisError(f"{path}: the hard window has no bracketed edges")
    if not files:
        raise AnalysisError(f"{path}: no steady hard run to warm-start from")
    return {"lower": round(lo, 4), "centre": round(0.5 * (lo + hi), 4), "upper": round(hi, 4)}, files


def _say(msg: str) -> None:
    print(f"window: {msg}", file=sys.stderr, flush=True)


def runs_dir(output: str, run_args: str) -> str:
    """Where the run files go: finished ones are reused, so runs made with other --run-args live
    in their own folder (runs/ without extra options, runs-<hash of the options>/ otherwise)."""
    if not run_args.strip():
        return os.path.join(output, "runs")
    h = hashlib.sha1(" ".join(shlex.split(run_args)).encode()).hexdigest()[:10]
    return os.path.join(output, f"runs-{h}")


def run(args) -> int:
    _check(args)
    extra = shlex.split(args.run_args)
    if args.model == "soft":  # every input is read before OUT is made
        at, files = soft_plan(args.hard)
        positions = {pos: at[pos] for pos in SOFT_POSITIONS if pos in args.positions}
        thetas = sorted(set(positions.values()))
    os.makedirs(args.output, exist_ok=True)
    js = os.path.join(args.output, f"window_{args.model}.json")
    seeds = list(range(1, args.seeds + 1))
    if args.model == "hard":
        s = Search(HardRunner(runs_dir(args.output, args.run_args), extra), args.jobs, _say)
        thetas = grid(*args.theta_range, args.step)
        _say(f"scan of {len(thetas)} angles x {len(seeds)} seeds")
        s.scan(thetas, seeds, args.jobs)
        _say(f"bisecting both edges to ±{args.tol:g} deg")
        edges = s.edges(seeds, args.tol, args.jobs)
        res = write_result(js, "hard", "hard (ED)", list(s.points.values()), edges,
                           {"tol": args.tol, "run_args": args.run_args})
    elif args.model == "soft":
        runner = SoftRunner(runs_dir(args.output, args.run_args), args.k, files, extra, args.engine)
        s = Search(runner, args.jobs, _say)
        s.scan(thetas, seeds[:1], args.jobs)
        js = js.replace(".json", f"{engine_tag(args.engine)}_k{k_name(args.k)}.json")
        res = write_result(js, "soft", f"soft k={args.k:g}" + ("" if args.engine == "yade" else f" ({args.engine})"),
                           list(s.points.values()), [], {"k": args.k, "engine": args.engine, "thetas": thetas,
                                                         "positions": positions, "run_args": args.run_args})
    else:
        pts = []
        for cl in args.closures:
            for th in grid(*args.theta_range, args.step):
                out = os.path.join(args.output, "runs", f"continuum_{cl}_theta{th:g}.h5")
                os.makedirs(os.path.dirname(out), exist_ok=True)
                branch = continuum_exists(th, args.holdup, cl, os.path.abspath(out))
                ok = branch is not None
                pts.append(Point(theta=th, seed=0, verdict=f"solution ({branch})" if ok else "no_solution",
                                 cls="steady" if ok else "open", path=out if ok else "", t_reached=math.nan))
                _say(f"{cl} theta={th:g}: {f'{branch} solution' if ok else 'no steady solution'}")
        res = write_result(js, "continuum", "continuum (Johnson–Jackson wall)", pts, [],
                           {"holdup": args.holdup, "closures": args.closures})
    png = js.replace(".json", ".png")
    window_figure([res], png)
    for name in ("lower", "upper"):
        lo, hi = res.get(name, (math.nan, math.nan))
        if math.isfinite(lo):
            _say(f"{name} edge in [{lo:g}, {hi:g}] deg")
    print(f"{js}: {len(res['points'])} runs; figure {png}")
    return 0
