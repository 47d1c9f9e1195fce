"""Command-line options of chute.py and their validation (no YADE needed).

The same names and defaults as the hard-sphere program; under `yade-batch` the table line's
columns (named like the options with '-' -> '_') override the defaults.
"""
from __future__ import annotations

import argparse
import math
import os
import sys
from typing import Mapping, Sequence

PROG = "chute.py"

# verletDist (in d) chosen by measurement on the 972-sphere chute at k = 2e6: see bench_soft.py.
DEFAULT_VERLET_DIST = 0.1


class OptionError(ValueError):
    """A bad option value; reported as one line on stderr."""


EPILOG = """\
run file, beyond docs/data-format.md section 2: root attributes ly (cell height; YADE's cell is
periodic in y, the run stops if a centre passes ly - 2), verlet_dist, checkpoint_every,
threads, e_pair_clipped / e_base_clipped (analytic restitution of Eq. 5 with tensile clipping
for m_eff = 1/2 and 1), velocity_sampling, created_by, stop_reason ('' unless a state check
stopped the run), wall_seconds, export_seconds, n_steps (when complete), n_resumes.
Samples are taken inside a step after the forces and before the integrator: positions x(t),
velocities the leapfrog v(t - dt/2) the forces were computed from, so Eq. 5 holds exactly
between the exported overlap, vn and force; times are YADE's O.time, within dt/2 of nominal.
For pairs, i is YADE's body 1 of the interaction.  While running, the checkpoint
FILE.ckpt.yade.gz (YADE O.save) and a copy of the run file as it was then, FILE.ckpt.h5, sit
next to the run file (--resume puts the copy back if a kill during a write left the run file
unreadable); both are removed on completion.
exit status: 0 done, 2 bad input (one line on stderr, no file written), 3 the run was stopped
by a state check (non-finite velocity, overlap > 0.05, sphere near the cell top; the file stays
readable with complete = false).
"""


class _HelpFormatter(argparse.ArgumentDefaultsHelpFormatter, argparse.RawDescriptionHelpFormatter):
    pass


class _OneLineParser(argparse.ArgumentParser):
    def error(self, message: str) -> None:  # argparse's default prints the usage too
        raise OptionError(message)


def build_parser() -> argparse.ArgumentParser:
    p = _OneLineParser(
        prog=PROG,
        description=(
            "Steady chute flow of smooth inelastic soft spheres on a bumpy periodic incline "
            "(Tripathi & Khakhar 2010, Eq. 5 linear spring-dashpot, no friction), in YADE. "
            "Run as `yade -n -x yade_scripts/chute.py [options] --out FILE` (YADE passes the "
            "words after the script name to it as sys.argv) or under `yade-batch TABLE chute.py`. "
            "Units m = d = g = 1: lengths in d, times in sqrt(d/g), k in mg/d. "
            "Writes one HDF5 run file (docs/data-format.md section 2)."),
        epilog=EPILOG,
        formatter_class=_HelpFormatter)
    a = p.add_argument
    a("--theta", type=float, default=14.5, help="steady inclination, degrees")
    a("--theta-start", type=float, default=30.0, help="spin-up inclination for t < t-start, degrees")
    a("--t-start", type=float, default=10.0, help="end of the spin-up, sqrt(d/g)")
    a("--e", type=float, default=0.9, help="restitution coefficient of a pair collision (sets gamma, Eq. 10)")
    a("--k", type=float, default=2e6, help="normal stiffness, mg/d")
    a("--dt-divisor", type=float, default=70.0, help="dt = t_col / divisor (t_col from Eq. 8)")
    a("--layers", type=int, default=12, help="initial lattice layers of flowing spheres")
    a("--lx", type=int, default=10, help="periodic cell length in x (flow), d")
    a("--lz", type=int, default=10, help="periodic cell length in z (neutral), d")
    a("--seed", type=int, default=1, help="seed of the initial Gaussian velocities (numpy PCG64)")
    a("--t-avg-start", type=float, default=100.0, help="start of the averaging window (snapshots), sqrt(d/g)")
    a("--t-end", type=float, default=600.0, help="end of the run, sqrt(d/g)")
    a("--dt-series", type=float, default=0.5, help="time-series interval over the whole run, sqrt(d/g)")
    a("--dt-snapshot", type=float, default=0.1, help="snapshot interval inside the averaging window, sqrt(d/g)")
    a("--checkpoint-every", type=float, default=10.0, help="simulated time between checkpoints (O.save next to --out), sqrt(d/g)")
    a("--verlet-dist", type=float, default=DEFAULT_VERLET_DIST, help="collider verletDist, d (chosen by measurement)")
    a("--progress-every", type=float, default=5.0, help="wall-clock seconds between progress lines on stderr")
    a("--out", type=str, default=None, help="run file (HDF5) to write")
    a("--overwrite", action="store_true", help="replace an existing --out")
    a("--resume", action="store_true",
      help="continue the killed run in --out from its last checkpoint; physics options are read from the file")
    return p


def _finite(name: str, v: float) -> None:
    if not math.isfinite(v):
        raise OptionError(f"--{name} must be finite, got {v}")


def validate(ns: argparse.Namespace) -> argparse.Namespace:
    """Raise OptionError naming the first bad value; return ns unchanged otherwise."""
    for name in ("theta", "theta_start", "t_start", "e", "k", "dt_divisor", "t_avg_start",
                 "t_end", "dt_series", "dt_snapshot", "checkpoint_every", "verlet_dist",
                 "progress_every"):
        _finite(name.replace("_", "-"), getattr(ns, name))
    if ns.out is None:
        raise OptionError("--out FILE is required")
    if ns.k <= 0:
        raise OptionError(f"--k must be > 0, got {ns.k}")
    if not 0.0 < ns.e <= 1.0:
        raise OptionError(f"--e must be in (0, 1], got {ns.e}")
    for name in ("theta", "theta_start"):
        v = getattr(ns, name)
        if not 0.0 <= v < 90.0:
            raise OptionError(f"--{name.replace('_', '-')} must be in [0, 90) degrees, got {v}")
    if ns.dt_divisor < 5:
        raise OptionError(f"--dt-divisor must be >= 5, got {ns.dt_divisor}")
    if ns.layers < 1:
        raise OptionError(f"--layers must be >= 1, got {ns.layers}")
    if ns.lx < 3 or ns.lz < 3:
        raise OptionError(f"--lx and --lz must be >= 3, got {ns.lx}, {ns.lz}")
    if not 0.0 <= ns.t_start <= ns.t_avg_start < ns.t_end:
        raise OptionError("times out of order: need 0 <= t-start <= t-avg-start < t-end, got "
                          f"{ns.t_start}, {ns.t_avg_start}, {ns.t_end}")
    for name in ("dt_series", "dt_snapshot", "checkpoint_every", "verlet_dist", "progress_every"):
        if getattr(ns, name) <= 0:
            raise OptionError(f"--{name.replace('_', '-')} must be > 0, got {getattr(ns, name)}")
    if ns.resume and ns.overwrite:
        raise OptionError("--resume and --overwrite exclude each other")
    if ns.resume:
        if not os.path.isfile(ns.out):
            raise OptionError(f"--resume: no run file {ns.out}")
    elif os.path.exists(ns.out) and not ns.overwrite:
        raise OptionError(f"{ns.out} exists (use --overwrite to replace it or --resume to continue it)")
    parent = os.path.dirname(os.path.abspath(ns.out))
    if not os.path.isdir(parent):
        raise OptionError(f"cannot write --out {ns.out}: directory {parent} does not exist")
    if not os.access(parent, os.W_OK):
        raise OptionError(f"cannot write --out {ns.out}: directory {parent} is not writable")
    return ns


def table_argv(table: Mapping[str, object]) -> list[str]:
    """Turn a yade-batch table line ({'theta': 12.5, 'k': 2e4, 'out': 'x.h5', ...}) into argv."""
    argv: list[str] = []
    for key, value in table.items():
        if key in ("description",) or key.startswith("!"):
            continue
        opt = "--" + key.replace("_", "-")
        if key in ("overwrite", "resume"):
            if value:
                argv.append(opt)
        else:
            argv += [opt, str(value)]
    return argv


def parse(argv: Sequence[str]) -> argparse.Namespace:
    """Parse and validate; OptionError on any problem."""
    return validate(build_parser().parse_args(list(argv)))


def fail(message: str, code: int = 2) -> None:
    """One clear line on stderr and a non-zero exit."""
    sys.stderr.write(f"{PROG}: error: {message}\n")
    sys.stderr.flush()
    raise SystemExit(code)
