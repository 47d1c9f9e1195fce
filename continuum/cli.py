"""`python -m continuum solve`: the steady kinetic-theory chute, written as a profile file."""

from __future__ import annotations

import argparse
import math
import sys
from pathlib import Path

from .closures import CLOSURES, NU_RANDOM_CLOSE, ClosureDomainError, get_closure
from .profile_io import ProfileFileError, read_particle_base, solution_attrs, write_solution
from .solver import NoSteadySolution, ChuteProblem, solve_chute
from .wall_bc import BaseConditionError, JohnsonJackson1987, MeasuredBase

UNITS = ("Units: m = d = g = 1 (lengths in particle diameters d, velocities in sqrt(g d), "
         "temperatures in g d (per unit mass), heat flux in m g^(3/2) d^(-3/2)). y is normal to the "
         "base; the continuum wall is the plane y = 1 of the base sphere tops (centres at y = 0.5), "
         "so output heights are in the particle models' coordinates.")


def build_parser() -> argparse.ArgumentParser:
    ap = argparse.ArgumentParser(prog="python -m continuum", description="Kinetic-theory continuum "
                                 "checker for steady chute flow (Tripathi & Khakhar 2010, Sec. IV). " + UNITS)
    sub = ap.add_subparsers(dest="command", required=True)
    s = sub.add_parser("solve", help="solve the steady fully developed chute", description=(
        "Solve Eqs. 36-38 with a kinetic-theory closure by Newton's method (FiPy finite volumes in "
        "the pressure coordinate) and write a profile file (docs/data-format.md §3, model = "
        "continuum, /profiles/fine kind = pointwise). Exits non-zero, writing nothing, when no "
        "converged steady solution is found. " + UNITS))
    s.add_argument("--theta", type=float, help="inclination theta in degrees")
    s.add_argument("--e", type=float, help="particle restitution coefficient, in (0, 1]")
    s.add_argument("--holdup", type=float, help="hold-up N_A: particles per unit base area (d^-2)")
    s.add_argument("--closure", choices=sorted(CLOSURES), default="jr85",
                   help="constitutive relations: jr85 (Eqs. 42-47), jenkins2007 (dense extension), "
                        "gd99 (Garzo-Dufty 1999); default jr85")
    s.add_argument("--base-bc", choices=("measured", "johnson-jackson"), default="measured",
                   help="base condition: measured (slip and T or heat flux given) or the predictive "
                        "Johnson-Jackson (1987) bumpy-wall law, an approximation for a base of "
                        "touching spheres; default measured")
    s.add_argument("--base-slip", type=float, help="measured: slip velocity at the wall, sqrt(g d)")
    s.add_argument("--base-T", type=float, help="measured: granular temperature at the wall, g d")
    s.add_argument("--base-q", type=float, help="measured: heat flux q_y at the wall (positive = "
                   "upward, into the flow), m g^(3/2) d^(-3/2); instead of --base-T")
    s.add_argument("--use-base-q", action="store_true", help="with --from-profile: impose the "
                   "profile's heat flux instead of its temperature")
    s.add_argument("--from-profile", metavar="PROF.h5", help="take theta, e and hold-up from the "
                   "root attributes of a hard/soft profile file and the base slip, T (or q_y with "
                   "--use-base-q) from its first coarse strip above the base tops, [1, 2) "
                   "(centre y = 1.5); explicit options override the file")
    s.add_argument("--specularity", type=float, default=0.3,
                   help="johnson-jackson: specularity phi' in (0, 1], default 0.3 (a free parameter)")
    s.add_argument("--e-wall", type=float, help="johnson-jackson: particle-wall restitution, "
                   "default = --e")
    s.add_argument("--cells", type=int, default=400, help="finite-volume cells, default 400")
    s.add_argument("--branch", choices=("dense", "dilute"), default="dense",
                   help="initial guess: dense (uniform core at the bulk balance density) or dilute "
                        "(hot layer); the branch found is reported in the output")
    s.add_argument("--initial", metavar="SOL.h5", help="continuation: start from an earlier "
                   "continuum solution (its T(P)) instead of --branch's guess")
    s.add_argument("--tol", type=float, default=1e-10, help="Newton tolerance on the scaled "
                   "residual max|energy imbalance| / max(shear work + dissipation); default 1e-10")
    s.add_argument("-o", "--output", required=True, help="output profile file (.h5)")
    s.add_argument("--plot", metavar="OUT.png", help="also write a PNG of the profiles")
    return ap


def _fail(msg: str) -> int:
    print(f"continuum: error: {msg}", file=sys.stderr)
    return 2


def _read_initial(path: str) -> tuple:
    import h5py
    with h5py.File(path, "r") as f:
        g = f["profiles/fine"]
        return g["P"][()], g["T"][()]


def run_solve(args: argparse.Namespace) -> int:
    theta, e, holdup = args.theta, args.e, args.holdup
    slip, T_b, q_b = args.base_slip, args.base_T, args.base_q
    if args.from_profile:
        pbase = read_particle_base(args.from_profile)
        theta = pbase.theta_deg if theta is None else theta
        e = pbase.e if e is None else e
        holdup = pbase.holdup if holdup is None else holdup
        slip = pbase.slip if slip is None else slip
        if args.use_base_q:
            q_b = pbase.q_y if q_b is None else q_b
        elif q_b is None and T_b is None:
            T_b = pbase.T
    for name, v in (("--theta", theta), ("--e", e), ("--holdup", holdup)):
        if v is None:
            return _fail(f"{name} is required (or --from-profile)")
        if not math.isfinite(v):
            return _fail(f"{name} must be finite")
    if args.base_bc == "measured":
        if slip is None:
            return _fail("--base-bc measured needs --base-slip (or --from-profile)")
        if (T_b is None) == (q_b is None):
            return _fail("--base-bc measured needs exactly one of --base-T and --base-q")
        base = MeasuredBase(slip, T=T_b, q=q_b)
    else:
        base = JohnsonJackson1987(args.specularity, e if args.e_wall is None else args.e_wall)
    if args.cells < 8:
        return _fail("--cells must be at least 8")
    closure = get_closure(args.closure, e)
    out = Path(args.output)
    if not out.parent.is_dir() if str(out.parent) else False:
        return _fail(f"output directory {out.parent} does not exist")
    problem = ChuteProblem(theta, holdup, closure, base, n_cells=args.cells)
    initial = _read_initial(args.initial) if args.initial else None
    try:
        sol = solve_chute(problem, branch=args.branch, initial=initial, tol=args.tol)
    except NoSteadySolution as exc:
        return _fail(f"theta = {theta} deg, hold-up {holdup}, {args.closure}: {exc}")
    if sol.nu.max() > NU_RANDOM_CLOSE:
        print(f"continuum: warning: max nu = {sol.nu.max():.4f} exceeds random close packing "
              f"({NU_RANDOM_CLOSE}); the closure is used beyond its physical range", file=sys.stderr)
    write_solution(out, sol, solution_attrs(sol, theta, e, holdup))
    if args.plot:
        from .plot import plot_solution
        plot_solution(sol, args.plot, f"{args.closure}, theta = {theta} deg, e = {e}, N_A = {holdup}")
    print(f"{out}: {sol.branch} branch, residual {sol.residual:.2e} after {sol.iterations} Newton "
          f"steps, surface height {sol.surface_height:.3f}, max nu {sol.nu.max():.4f}, "
          f"slip {sol.slip:.4f}, T_base {sol.T_base:.4f}, q_base {sol.q_base:.4f}")
    return 0


def main(argv: list[str] | None = None) -> int:
    args = build_parser().parse_args(argv)
    try:
        if args.command == "solve":
            return run_solve(args)
    except (ClosureDomainError, BaseConditionError, ProfileFileError, ValueError, OSError, KeyError) as exc:
        return _fail(str(exc))
    return _fail(f"unknown command {args.command}")
