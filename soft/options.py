"""Command-line options of chute.py and their validation (no YADE needed): the one definition
shared by the YADE chute (yade_scripts/chute.py) and the LAMMPS chute (lammps_scripts/chute.py).

The same names and defaults as the hard-sphere program; under `yade-batch` the table line's
columns (named like the options with '-' -> '_') override the defaults.  Only the texts that
name the engine (how to run it, its checkpoint, what --verlet-dist sets, the sampling notes of
the epilog) differ between the engines: ENGINES.
"""
from __future__ import annotations

import argparse
import math
import os
import re
import sys
from dataclasses import dataclass
from typing import Mapping, Sequence

from contract import physics, run_file, steady

PROG = "chute.py"

# verletDist (in d) chosen by measurement on the 972-sphere chute at k = 2e6: see benchmarks/bench_yade.py.
DEFAULT_VERLET_DIST = 0.1
# defaults of the options whose explicit use is checked (docs/data-format.md section 4):
# their argparse default is None, resolved in validate()
DEFAULT_THETA_START = 30.0
DEFAULT_SPIN_UP_KE = 50.0
DEFAULT_T_START = 100.0
DEFAULT_T_AVG_START = 100.0
DEFAULT_T_END = 600.0
DEFAULT_T_MAX = 3000.0
DEFAULT_BLOCK_LENGTH = steady.DEFAULT_BLOCK_LENGTH
FLAG_OPTIONS = ("overwrite", "resume", "continue_run", "until_steady")
# beyond this the lattice alone takes gigabytes and a run never ends (the paper's chute: 972)
MAX_FLOWING_SPHERES = 10**6


class OptionError(ValueError):
    """A bad option value; reported as one line on stderr."""


EPILOG = """\
run file, beyond docs/data-format.md section 2: root attributes ly (cell height; YADE's cell is
periodic in y, the run stops if a centre passes ly - 2), verlet_dist, checkpoint_every,
threads, e_pair_clipped / e_base_clipped (analytic restitution of Eq. 5 with tensile clipping
for m_eff = 1/2 and 1), velocity_sampling, created_by, stop_reason ('' unless a state check
stopped the run), wall_seconds, export_seconds (over every resume), n_steps (when complete),
n_resumes, init_digest (SHA-256 of the --init state, for --continue).
Samples are the state at one instant t of a step (docs/data-format.md section 2): positions x(t),
synchronous velocities v(t) = v(t - dt/2) + (dt/2)(F(t) + g) from YADE's leapfrog ones, and the
Eq. 5 forces for them, so Eq. 5 holds exactly between the exported overlap, vn and force; times
are YADE's O.time, within dt/2 of nominal.
For pairs, i is YADE's body 1 of the interaction.  While running, the checkpoint
FILE.ckpt.yade.gz (YADE O.save) and a copy of the run file as it was then, FILE.ckpt.h5, sit
next to the run file (--resume puts the copy back if a kill during a write left the run file
unreadable); both are removed on completion.
protocol (docs/data-format.md section 4, the same options and attributes as ed_c/edchute):
gravity is tilted to --theta-start until the first time-series row with KE/N >= --spin-up-ke
or until --t-start, whichever comes first (root attributes spin_up_ke, t_switch, NaN until the
switch, and ke_at_switch).  /initial_state and /final_state (pos with x, z wrapped; vel is
YADE's leapfrog state.vel; theta_deg the inclination at that time) are written at t = 0 and at every checkpoint and at the end; root
attribute protocol is a one-line history.  --init FILE starts from /final_state of FILE at
--theta with no spin-up (t_switch = 0, spin_up_ke = 0, t_start = 0, theta_start_deg = theta;
attributes init_file, init_model, init_t, init_protocol, init_max_shift = 0).  The steady
criterion (contract/steady.py) is evaluated at every row once t - t_switch >= --steady-window:
attributes t_steady, steady_verdict, steady_t_check, steady_{ke,vx}_{mean,drift,drift_err},
steady_window, steady_tol, steady_z, until_steady, t_max, block_length (a fixed window
records t_max = t_end and block_length = (t_end - t_avg_start) / n_blocks), n_blocks.  With
--until-steady the window opens at the first steady row (t_avg_start; t_end = t_avg_start +
n_blocks * block_length, even if that is past --t-max, which only bounds the search); before
that t_avg_start and t_end are NaN; if it never holds the run ends complete at --t-max with no
snapshots; before the window opens it stops early (exit 3) when the verdict is collapsed, or
accelerating with the window's KE mean above ke_at_switch (a runaway); a fixed-window run stops
on a runaway too, at any check (as ed_c/edchute).  --hold T (section 4.4): after a steady
window the run goes on for T; a frozen flow or a runaway then ends it complete as metastable
(attributes hold_time, held, verdict_held, lifetime = failure time - t_end, hold_reason).  KE/N in m g d, times in sqrt(d/g).
exit status: 0 done (a metastable state too), 2 bad input (one line on stderr, no file written), 3 the run was stopped
by a state check (non-finite velocity, overlap > 0.05, sphere near the cell top) or, with
--until-steady, by the steady criterion (collapsed or runaway), or by a runaway in a fixed window; the file stays readable with
complete = false and stop_reason set.
"""


LAMMPS_EPILOG = """\
run file, beyond docs/data-format.md section 2: root attributes engine ("LAMMPS <version>"), ly
(cell height; the LAMMPS box is periodic in y too, as YADE's cell, and the run stops if a centre
passes ly - 2), verlet_dist (the neighbor skin), checkpoint_every, threads (1: no OpenMP), ranks
(MPI ranks, --ranks; a resumed run records its last session's), e_pair_clipped / e_base_clipped
(analytic restitution of Eq. 5 with tensile clipping for m_eff = 1/2 and 1), velocity_sampling,
created_by, stop_reason, wall_seconds, export_seconds, n_steps (when complete), n_resumes,
init_digest.
Contacts: pair_style gran/hooke with kn = k, gamma_n = gamma (LAMMPS's damping force is
m_eff gamma_n v_n, m_eff = m_i m_j / (m_i + m_j), and m_j of the frozen base: Eq. 5 with m_eff =
1/2 and 1), kt = gamma_t = xmu = 0 (smooth), limit_damping (no tensile force, as YADE's law).
Samples are taken between LAMMPS runs, at the end of a velocity-Verlet step: positions x(t) and
velocities v(t); the exported contact forces are LAMMPS's own (compute pair/local, through the pair
style's single()) evaluated from that x(t) and v(t), so Eq. 5 holds between the exported overlap,
vn and force; times are step * dt, within dt/2 of nominal.  For pairs, i is the lower of the two
atoms in LAMMPS's neighbor list order (on several ranks, of the rank that lists the pair; a frame's
contacts are then in rank order).  While running, the checkpoint FILE.ckpt.lammps.npz (the atoms'
positions, image flags, velocities and forces in LAMMPS's order, gathered rank after rank, the step
and the protocol state) and a copy of the run file as it was then, FILE.ckpt.h5, sit next to the
run file; both are removed on completion.
protocol: as the YADE chute (docs/data-format.md section 4, the same options and attributes as
ed_c/edchute): spin-up at --theta-start until KE/N >= --spin-up-ke or --t-start, --init warm
starts, the steady criterion (contract/steady.py) and --until-steady, health and energy-balance
checks.  KE/N in m g d, times in sqrt(d/g).
exit status: 0 done, 1 LAMMPS (python3-lammps) missing, or with --ranks mpirun (openmpi-bin) or
mpi4py (python3-mpi4py), 2 bad input (one line on stderr, no file written), 3 the run was stopped
by a state check or by the steady criterion (the file stays readable with complete = false and
stop_reason set).
"""


@dataclass(frozen=True)
class EngineText:
    """What the --help of one engine's chute.py says about that engine."""
    description: str
    checkpoint: str
    verlet: str
    epilog: str


_INTRO = ("Steady chute flow of smooth inelastic soft spheres on a bumpy periodic incline "
          "(Tripathi & Khakhar 2010, Eq. 5 linear spring-dashpot, no friction), in {engine}. ")
_UNITS = ("Units m = d = g = 1: lengths in d, times in sqrt(d/g), k in mg/d. "
          "Writes one HDF5 run file (docs/data-format.md section 2).")


def _engine(engine: str, how_to_run: str, checkpoint: str, verlet: str, epilog: str) -> EngineText:
    """One engine's texts; its description is the shared intro, how to run it, and the units."""
    return EngineText(_INTRO.format(engine=engine) + how_to_run + " " + _UNITS, checkpoint, verlet, epilog)


ENGINES = {
    "yade": _engine("YADE", "Run as `yade -n -x yade_scripts/chute.py [options] --out FILE` (YADE passes the "
                    "words after the script name to it as sys.argv) or under `yade-batch TABLE chute.py`.",
                    "O.save next to --out", "collider verletDist, d (chosen by measurement)", EPILOG),
    "lammps": _engine("LAMMPS (the second soft engine, beside YADE)",
                      "Run as `/usr/bin/python3 lammps_scripts/chute.py [options] --out FILE` (LAMMPS's python "
                      "module, Debian packages python3-lammps and liblammps-dev).",
                      "a state dump FILE.ckpt.lammps.npz next to --out",
                      "neighbor skin, d (LAMMPS `neighbor SKIN bin`)", LAMMPS_EPILOG),
}

class _HelpFormatter(argparse.ArgumentDefaultsHelpFormatter, argparse.RawDescriptionHelpFormatter):
    def _get_help_string(self, action):  # options defaulting to None state their default themselves
        return action.help if action.default is None else super()._get_help_string(action)


# argparse takes only -5 and -.5 style words for negative numbers; without this `--t-start -1e-3`
# or `--theta -inf` would be "expected one argument" instead of a message about the value
_NEGATIVE_NUMBER = re.compile(r"^-(\d+\.?\d*|\.\d+)([eE][-+]?\d+)?$|^-(inf|infinity|nan)$", re.I)


class _OneLineParser(argparse.ArgumentParser):
    def __init__(self, *args, **kwargs) -> None:
        super().__init__(*args, **kwargs)
        self._negative_number_matcher = _NEGATIVE_NUMBER

    def error(self, message: str) -> None:  # argparse's default prints the usage too
        raise OptionError(message)


def add_k(p: argparse.ArgumentParser, default: float = physics.DEFAULT_K) -> None:
    """--k, the normal stiffness (mg/d); a tool that wants another default says why by its name."""
    p.add_argument("--k", type=float, default=default, help="normal stiffness, mg/d (default: %(default)g)")


def add_dt_divisor(p: argparse.ArgumentParser, default: float = physics.DEFAULT_DT_DIVISOR,
                   why: str = "") -> None:
    """--dt-divisor: dt = t_col / divisor (contract.physics.time_step); `why` ends the help."""
    p.add_argument("--dt-divisor", type=float, default=default,
                   help="dt = t_col / divisor (t_col from Eq. 8)" + (f"; {why}" if why else "") + " (default: %(default)g)")


def add_window(p: argparse.ArgumentParser) -> None:
    """The steady criterion's window and the averaging window's blocks (docs/data-format.md 4.3):
    --steady-window, --block-length, --n-blocks, as the chute takes them."""
    p.add_argument("--steady-window", type=float, default=steady.DEFAULT_WINDOW,
                   help="window W of the steady criterion (docs/data-format.md 4.3), sqrt(d/g); needs at "
                        "least 20 time-series rows")
    p.add_argument("--block-length", type=float, default=None,
                   help="--until-steady only: length of one averaging block, sqrt(d/g) (default: "
                        f"{DEFAULT_BLOCK_LENGTH:g}; a fixed window records (t_end - t_avg_start) / n_blocks)")
    p.add_argument("--n-blocks", type=int, default=steady.DEFAULT_N_BLOCKS,
                   help="blocks of the averaging window (>= 2); with --until-steady t_end = t_avg_start + "
                        "n_blocks * block_length; recorded as n_blocks")


def build_parser(engine: str = "yade") -> argparse.ArgumentParser:
    """The options of chute.py; `engine` ("yade" or "lammps", ENGINES) only picks the texts."""
    text = ENGINES[engine]
    p = _OneLineParser(
        prog=PROG,
        description=text.description,
        epilog=text.epilog,
        formatter_class=_HelpFormatter)
    a = p.add_argument
    a("--theta", type=float, default=14.5, help="steady inclination, degrees")
    a("--theta-start", type=float, default=None,
      help=f"spin-up inclination, degrees (default: {DEFAULT_THETA_START:g})")
    a("--spin-up-ke", type=float, default=None, metavar="KE",
      help="the spin-up ends at the first time-series row with KE/N >= KE (KE per particle, "
           f"m g d = 1); 0: the clock (--t-start) only (default: {DEFAULT_SPIN_UP_KE:g})")
    a("--t-start", type=float, default=None,
      help=f"the spin-up ends at this time at the latest, sqrt(d/g) (default: {DEFAULT_T_START:g})")
    a("--e", type=float, default=0.9, help="restitution coefficient of a pair collision (sets gamma, Eq. 10)")
    add_k(p)
    add_dt_divisor(p, why=f">= {physics.MIN_DT_DIVISOR:g} (below, one binary collision's e is off by more than "
                   f"5 %%). The paper uses {physics.PAPER_DT_DIVISOR:g}; the default is the accuracy maps' choice "
                   "(docs/decisions.md, docs/validation/accuracy.md)")
    a("--allow-unstable-dt", action="store_true", help="stress tests only: accept a --dt-divisor in "
      "(0, 5), where the integration of a contact becomes inaccurate and then unstable (python -m "
      "analysis accuracy dem-stability); the run's health checks still stop it")
    a("--layers", type=int, default=12,
      help=f"initial lattice layers of flowing spheres (lx * lz * layers <= {MAX_FLOWING_SPHERES:.0e})")
    a("--lx", type=int, default=10, help="periodic cell length in x (flow), d")
    a("--lz", type=int, default=10, help="periodic cell length in z (neutral), d")
    a("--seed", type=int, default=1, help="seed of the initial Gaussian velocities (numpy PCG64), >= 0")
    a("--init", type=str, default=None, metavar="FILE",
      help="start from /final_state of FILE (a hard or soft run file or a soft profile file with "
           "the same lx, lz and number of flowing spheres): t = 0 at --theta, no spin-up "
           "(excludes --spin-up-ke, --t-start, --theta-start and --resume)")
    a("--t-avg-start", type=float, default=None,
      help=f"start of the averaging window (snapshots), sqrt(d/g) (default: {DEFAULT_T_AVG_START:g})")
    a("--t-end", type=float, default=None, help=f"end of the run, sqrt(d/g) (default: {DEFAULT_T_END:g})")
    a("--until-steady", action="store_true",
      help="open the averaging window at the first time-series row where the steady criterion "
           "holds and run --n-blocks blocks of --block-length from there (excludes --t-avg-start "
           "and --t-end); stop at --t-max if it never holds")
    add_window(p)
    a("--steady-tol", type=float, default=steady.DEFAULT_TOL,
      help="steady criterion: largest drift across half a window, relative to the window mean")
    a("--steady-z", type=float, default=steady.DEFAULT_Z,
      help="steady criterion: largest drift in units of its block standard error")
    a("--hold", type=float, default=steady.HOLD_DEFAULT_SOFT,
      help="after a steady averaging window, run on for this long, sqrt(d/g), and record whether "
           "the state held (docs/data-format.md 4.4): a frozen flow or a runaway (accelerating "
           "above twice the window's KE/N) in that time makes it metastable, with its lifetime "
           "from the window's end; the averages stay the window's. 0: no hold (the soft default, "
           "docs/decisions.md; the hard default is longer)")
    a("--t-max", type=float, default=None,
      help="--until-steady only: end of the run if the criterion never holds, sqrt(d/g) "
           f"(default: {DEFAULT_T_MAX:g}; a fixed window records t_max = t_end)")
    a("--dt-series", type=float, default=0.5, help="time-series interval over the whole run, sqrt(d/g)")
    a("--dt-snapshot", type=float, default=0.1, help="snapshot interval inside the averaging window, sqrt(d/g)")
    a("--checkpoint-every", type=float, default=10.0, help=f"simulated time between checkpoints ({text.checkpoint}), sqrt(d/g)")
    a("--checkpoint-wall", type=float, default=300.0, help="also checkpoint after this many wall seconds (checked "
      "every time unit, or tenth of --checkpoint-every if shorter), so a slow run loses little to a kill [300]")
    a("--verlet-dist", type=float, default=DEFAULT_VERLET_DIST, help=text.verlet)
    a("--progress-every", type=float, default=5.0, help="wall-clock seconds between progress lines on stderr")
    a("--kill-at", type=float, default=None, metavar="T",
      help="for testing --resume and --continue: the process kills itself (SIGKILL, as a crash or a batch "
           "system would) at the first time-series row at or after simulated time T, sqrt(d/g), before that "
           "row is written (docs/data-format.md section 2); not a run-file attribute, so a resumed run goes on")
    if engine == "lammps":
        a("--ranks", type=int, default=1, metavar="N",
          help="MPI ranks of LAMMPS: N > 1 starts this script again under `mpirun -np N` (OpenMPI, with "
               "python3-mpi4py); LAMMPS splits the cell in x and z over the ranks, every rank runs the "
               "protocol on the state and contacts gathered from all, rank 0 writes the run file, its "
               "checkpoints and the stderr lines (root attribute ranks). Not a physics option: --resume "
               "and --continue take any N. Run the script itself, not under mpirun")
    else:  # the YADE chute is one process: --ranks (a table column too) gets its own refusal
        a("--ranks", type=int, default=None, help=argparse.SUPPRESS)
    a("--out", type=str, default=None, help="run file (HDF5) to write")
    a("--overwrite", action="store_true", help="replace an existing --out")
    a("--resume", action="store_true",
      help="continue the killed run in --out from its last checkpoint; physics options are read from the file")
    a("--continue", "--continue-run", dest="continue_run", action="store_true",
      help="start the run as given, unless --out holds a run with the same physics and protocol options: "
           "then continue it from its checkpoint, or leave it if complete (a changed option starts it again, "
           "replacing --out; one stderr line says which). For workflow steps whose options may change")
    return p


def _finite(name: str, v: float) -> None:
    if not math.isfinite(v):
        raise OptionError(f"--{name} must be finite, got {v}")


def _resolve_protocol(ns: argparse.Namespace) -> None:
    """Section 4: --init excludes the spin-up options, --until-steady the fixed window; fill in
    the defaults of the options left out (their argparse default is None)."""
    if ns.init is not None and not ns.init.strip():
        raise OptionError("--init needs a file name, got ''")
    if ns.init is not None and ns.resume:
        raise OptionError("--resume excludes --init (the run file records how its run started)")
    ns.init = ns.init or ""
    if ns.init:
        given = [o for o in ("spin_up_ke", "t_start", "theta_start") if getattr(ns, o) is not None]
        if given:
            raise OptionError(f"--init excludes {', '.join('--' + o.replace('_', '-') for o in given)} "
                              "(a warm start has no spin-up: it starts at --theta)")
        ns.spin_up_ke, ns.t_start, ns.theta_start = 0.0, 0.0, ns.theta
    else:
        for name, default in (("spin_up_ke", DEFAULT_SPIN_UP_KE), ("t_start", DEFAULT_T_START),
                              ("theta_start", DEFAULT_THETA_START)):
            if getattr(ns, name) is None:
                setattr(ns, name, default)
    if ns.until_steady:
        given = [o for o in ("t_avg_start", "t_end") if getattr(ns, o) is not None]
        if given:
            raise OptionError(f"--until-steady excludes {', '.join('--' + o.replace('_', '-') for o in given)} "
                              "(the steady criterion opens the averaging window)")
        ns.t_avg_start = ns.t_end = math.nan
        if ns.t_max is None:
            ns.t_max = DEFAULT_T_MAX
        if ns.block_length is None:
            ns.block_length = DEFAULT_BLOCK_LENGTH
    else:
        given = [o for o in ("t_max", "block_length") if getattr(ns, o) is not None]
        if given:
            raise OptionError(f"{' and '.join('--' + o.replace('_', '-') for o in given)} belong to "
                              "--until-steady (a fixed window ends at --t-end)")
        if ns.t_avg_start is None:
            ns.t_avg_start = DEFAULT_T_AVG_START
        if ns.t_end is None:
            ns.t_end = DEFAULT_T_END


def validate(ns: argparse.Namespace) -> argparse.Namespace:
    """Raise OptionError naming the first bad value; return ns with the section-4 defaults
    resolved (t_avg_start and t_end are NaN with --until-steady)."""
    _resolve_protocol(ns)
    names = ["theta", "theta_start", "spin_up_ke", "t_start", "e", "k", "dt_divisor", "dt_series",
             "dt_snapshot", "checkpoint_every", "checkpoint_wall", "verlet_dist", "progress_every", "steady_window",
             "steady_tol", "steady_z", "hold"]
    names += ["t_max", "block_length"] if ns.until_steady else ["t_avg_start", "t_end"]
    for name in names:
        _finite(name.replace("_", "-"), getattr(ns, name))
    if ns.kill_at is not None:
        _finite("kill-at", ns.kill_at)
        if not ns.kill_at >= 0:
            raise OptionError(f"--kill-at must be >= 0, got {ns.kill_at}")
    if ns.out is None:
        raise OptionError("--out FILE is required")
    if not ns.out.strip():
        raise OptionError("--out needs a file name, got ''")
    if ns.k <= 0:
        raise OptionError(f"--k must be > 0, got {ns.k}")
    if not 0.0 < ns.e <= 1.0:
        raise OptionError(f"--e must be in (0, 1], got {ns.e}")
    for name in ("theta", "theta_start"):
        v = getattr(ns, name)
        if not 0.0 <= v < 90.0:
            raise OptionError(f"--{name.replace('_', '-')} must be in [0, 90) degrees, got {v}")
    if not ns.dt_divisor > 0 or (ns.dt_divisor < physics.MIN_DT_DIVISOR and not ns.allow_unstable_dt):
        raise OptionError(f"--dt-divisor must be >= {physics.MIN_DT_DIVISOR:g} (or > 0 with --allow-unstable-dt), "
                          f"got {ns.dt_divisor}")
    if ns.layers < 1:
        raise OptionError(f"--layers must be >= 1, got {ns.layers}")
    if ns.lx < 3 or ns.lz < 3:
        raise OptionError(f"--lx and --lz must be >= 3, got {ns.lx}, {ns.lz}")
    if ns.lx * ns.lz * ns.layers > MAX_FLOWING_SPHERES:
        raise OptionError(f"--lx {ns.lx} x --lz {ns.lz} x --layers {ns.layers} is more than "
                          f"{MAX_FLOWING_SPHERES:.0e} flowing spheres")
    if ns.seed < 0:
        raise OptionError(f"--seed must be >= 0 (numpy PCG64), got {ns.seed}")
    if ns.spin_up_ke < 0:
        raise OptionError(f"--spin-up-ke must be >= 0, got {ns.spin_up_ke}")
    if ns.until_steady:
        if not 0.0 <= ns.t_start < ns.t_max:
            raise OptionError("times out of order: need 0 <= t-start < t-max, got "
                              f"{ns.t_start}, {ns.t_max}")
    elif not 0.0 <= ns.t_start <= ns.t_avg_start < ns.t_end:
        raise OptionError("times out of order: need 0 <= t-start <= t-avg-start < t-end, got "
                          f"{ns.t_start}, {ns.t_avg_start}, {ns.t_end}")
    if ns.n_blocks < 2:
        raise OptionError(f"--n-blocks must be >= 2, got {ns.n_blocks}")
    if not ns.until_steady:  # what the fixed window amounts to (as ed_c/edchute records it)
        ns.t_max, ns.block_length = ns.t_end, (ns.t_end - ns.t_avg_start) / ns.n_blocks
    for name in ("dt_series", "dt_snapshot", "checkpoint_every", "checkpoint_wall", "verlet_dist", "progress_every",
                 "steady_window", "t_max", "block_length"):
        if getattr(ns, name) <= 0:
            raise OptionError(f"--{name.replace('_', '-')} must be > 0, got {getattr(ns, name)}")
    for name in ("steady_tol", "steady_z", "hold"):
        if getattr(ns, name) < 0:
            raise OptionError(f"--{name.replace('_', '-')} must be >= 0, got {getattr(ns, name)}")
    if ns.until_steady and steady.rows_per_sub(ns.steady_window, ns.dt_series) == 0:
        raise OptionError(f"--until-steady: --steady-window {ns.steady_window} holds fewer than 20 "
                          f"rows of --dt-series {ns.dt_series}, too few for the steady criterion")
    if ns.resume and ns.overwrite:
        raise OptionError("--resume and --overwrite exclude each other")
    if ns.continue_run and (ns.resume or ns.overwrite):
        raise OptionError("--continue excludes --resume and --overwrite (it chooses between them)")
    if os.path.isdir(ns.out):
        raise OptionError(f"--out {ns.out} is a directory, not a run file")
    if ns.resume:
        # a workflow engine may delete the run file of a killed job (snakemake removes the outputs
        # of a failed job, and an incomplete job's before rerunning it); the checkpoint and the
        # run file's copy it kept (run_file.copy_path) survive, and the resume restores the copy
        if not os.path.isfile(ns.out) and not (os.path.isfile(run_file.copy_path(ns.out))
                                               and os.path.isfile(run_file.checkpoint_path(ns.out))):
            raise OptionError(f"--resume: no run file {ns.out}")
    elif os.path.exists(ns.out) and not (ns.overwrite or ns.continue_run):
        raise OptionError(f"{ns.out} exists (use --overwrite to replace it or --resume to continue it)")
    if ns.init and os.path.isdir(ns.init):
        raise OptionError(f"--init {ns.init} is a directory, not a run or profile file")
    if ns.init and not ns.resume and not os.path.isfile(ns.init):
        raise OptionError(f"--init: no file {ns.init}")
    parent = os.path.dirname(os.path.abspath(ns.out))
    if os.path.exists(parent) and not os.path.isdir(parent):
        raise OptionError(f"cannot write --out {ns.out}: {parent} is a file, not a directory")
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
        if key in FLAG_OPTIONS:
            if value:
                argv.append(opt)
        elif value is None:  # an option left at its (resolved-later) default
            continue
        else:
            argv += [opt, str(value)]
    return argv


YADE_RANKS = ("--ranks: the YADE chute runs in one process (one thread, `yade -j1`); MPI ranks are the "
              "LAMMPS chute's (lammps_scripts/chute.py --ranks N)")


def check_ranks(ns: argparse.Namespace, engine: str) -> None:
    """--ranks: N >= 1 for LAMMPS; refused by the YADE chute, whatever N (OptionError)."""
    if engine != "lammps":
        if ns.ranks is not None:
            raise OptionError(YADE_RANKS)
        return
    if ns.ranks < 1:
        raise OptionError(f"--ranks must be >= 1, got {ns.ranks}")


def parse(argv: Sequence[str], engine: str = "yade") -> argparse.Namespace:
    """Parse and validate; OptionError on any problem (`engine`: whose --help and options,
    build_parser; --ranks is the LAMMPS chute's)."""
    ns = build_parser(engine).parse_args(list(argv))
    check_ranks(ns, engine)
    return validate(ns)


def fail(message: str, code: int = 2) -> None:
    """One clear line on stderr and a non-zero exit."""
    message = " ".join(str(message).split())  # an embedded library message may hold newlines
    sys.stderr.write(f"{PROG}: error: {message}\n")
    sys.stderr.flush()
    raise SystemExit(code)
