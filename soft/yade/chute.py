"""Soft-sphere bumpy chute in YADE: one run -> one HDF5 run file (docs/data-format.md sec. 2).

    yade -n -x yade_scripts/chute.py [options] --out FILE      (options: --help)
    yade-batch yade_scripts/sweep.table yade_scripts/chute.py  (one run file per table line)

YADE hands the words after the script name to it as sys.argv; under yade-batch the table line
is read with utils.readParamsFromTable and its columns override the command line.
Physics: Eq. 5 with constant k and gamma (Eq. 10), m_eff = 1/2 (pairs) and 1 (base), tensile
force clipped at 0 by YADE; dt = t_col/divisor (Eq. 8); gravity (sin t, -cos t, 0).
Protocol (docs/data-format.md section 4, shared with ed_c/edchute): spin-up at --theta-start
until KE/N >= --spin-up-ke or --t-start; /initial_state, /final_state and --init warm starts
(contract.state); the steady criterion at every series row (contract.steady) and
--until-steady, which opens the averaging window when it holds.  What both soft engines share
(the protocol, the samples, the checks, --init / --resume / --continue) is soft/chute.py's and
soft/start.py's; this file builds, steps and samples YADE's scene and writes its checkpoints.
"""
import os
import sys
import time

import numpy as np

from contract import run_file
from soft import chute as soft_chute
from soft import health, instant, options, scene, start
from soft.chute import DYNAMIC
from soft.start import ATTR_OF_OPTION  # noqa: F401  (chute.ATTR_OF_OPTION: the tests)
from soft.yade import sampling

TAG = "bumpychute_"  # prefix of the protocol state in O.tags
HEALTH_PERIOD = soft_chute.HEALTH_PERIOD  # rebound by benchmarks/skip_variant_soft.py

checkpoint_path = run_file.checkpoint_path


class Chute(soft_chute.SoftChute):
    """The run in YADE's Omega: the scene, the engines and their PyRunners (the scheduler calls
    `scheduled`, the progress runner `progress`), the samples read out of the scene, O.save
    checkpoints with the protocol state in O.tags."""

    SCRIPT = "yade_scripts/chute.py"
    VELOCITY_SAMPLING = (instant.SYNCHRONOUS + ": x(t) and v(t) = v(t - dt/2) + (dt/2)(F(t) + g) from YADE's "
                         "leapfrog velocities; the exported forces are Eq. 5 for these x(t), v(t)")
    checkpoint_path = staticmethod(checkpoint_path)

    def __init__(self, O, ns, out: str, init_state=None):
        self.O = O
        super().__init__(ns, out, init_state)
        self.cell = np.array([ns.lx, self.ly, ns.lz], dtype=float)
        self.scheduler = self.newton = None

    # ---- the engine ----
    @property
    def it(self) -> int:
        return self.O.iter

    @property
    def time(self) -> float:
        return self.O.time

    @property
    def health_period(self) -> float:
        return HEALTH_PERIOD

    def flow_state(self):
        return sampling.flow_state(self.O, self.nb, self.n_flow)

    def flow_velocities(self):
        """At the synchronous instant, as the samples (the KE at the gravity switch is a row's)."""
        return self.sample_state()[1]

    def sample_state(self):
        """At the synchronous instant (soft/instant.py): the scheduler runs after the forces of
        step n, computed from the leapfrog velocities v(t - dt/2), and before the integrator."""
        pos, v_half = sampling.flow_state(self.O, self.nb, self.n_flow)
        raw = sampling.raw_contacts(self.O)
        c_half = sampling.contacts(raw, pos, v_half, self.base_pos, self.cell)
        g = np.array([float(x) for x in self.newton.gravity])
        vel, c = instant.to_synchronous(v_half, c_half, g, self.dt, self.ns.k, self.gamma)
        return pos, vel, c

    def set_gravity(self, theta: float) -> None:
        self.newton.gravity = tuple(float(g) for g in scene.gravity(theta))

    def engine_name(self) -> str:
        import yade
        return f"YADE {yade.config.version}"

    def engine_attrs(self) -> dict:
        return {"threads": int(self.O.numThreads)}

    def rearm(self) -> None:
        self.scheduler.dead, self.scheduler.iterPeriod = False, 1   # re-armed by its next call

    # ---- construction ----
    def build(self) -> None:
        from soft.yade import scene as yade_scene
        O, ns = self.O, self.ns
        O.reset()
        yade_scene.set_cell(O, ns.lx, self.ly, ns.lz)
        flow_mat, base_mat = yade_scene.materials(O, ns.k, self.gamma)
        yade_scene.add_spheres(O, self.base_pos, base_mat, fixed=True)
        pos0, v0 = self.initial_flow()
        yade_scene.add_spheres(O, pos0, flow_mat, fixed=False, velocities=v0)
        O.dt = self.dt
        self.built()
        self.install_engines()

    def install_engines(self) -> None:
        from soft.yade import scene as yade_scene
        import __main__
        __main__._bumpychute_chute = self  # PyRunner commands run in __main__
        theta = self.ns.theta if self.switched else self.ns.theta_start
        eng, self.scheduler, self.newton = yade_scene.engines(
            self.ns.verlet_dist, scene.gravity(theta), "_bumpychute_chute.scheduled()",
            "_bumpychute_chute.progress()", self.ns.progress_every)
        self.O.engines = eng

    # ---- hooks (called by PyRunners) ----
    def scheduled(self) -> None:
        t0 = time.perf_counter()
        it = self.O.iter
        self.take_due(it)
        pending = self.pending()
        if pending:
            self.scheduler.iterPeriod = max(1, min(pending) - it)
        else:
            self.scheduler.dead = True
        self.export_seconds += time.perf_counter() - t0

    def health_problem(self, t, pos, vel, c, sampled):
        msg = super().health_problem(t, pos, vel, c, sampled)
        if msg is None and not sampled and not self.quick_health_ok():
            msg = f"YADE's state check failed (non-finite energy or overlap/height limit) at t = {t:.6g}"
        return msg

    def quick_health_ok(self) -> bool:
        """The health check in YADE's C++ (far cheaper than the full check's Python loops):
        maxOverlapRatio = overlap / (2 r1 r2 / (r1 + r2)) = 2 overlap for unit spheres; a
        non-finite velocity makes the kinetic energy non-finite."""
        from yade import utils
        overlap = 0.5 * utils.maxOverlapRatio()
        _, hi = utils.aabbExtrema(0.0, True)
        ke = utils.kineticEnergy()
        return bool(np.isfinite(ke) and hi[1] <= self.y_max and overlap <= health.MAX_OVERLAP)

    # ---- checkpoint / resume ----
    def checkpoint(self) -> None:
        """O.save at the start of an iteration, with the run-file row counts and the protocol
        state it corresponds to (checkpoint_tags) in O.tags; written under a temporary name and
        renamed so a kill never leaves half a checkpoint."""
        for k, v in self.checkpoint_tags().items():
            self.O.tags[TAG + k] = repr(v) if isinstance(v, float) else str(v)
        tmp = self.out + ".ckpt-tmp.yade.gz"
        self.O.save(tmp)
        os.replace(tmp, checkpoint_path(self.out))

    def resume(self) -> None:
        ck = self.checkpoint_to_resume()
        self.O.load(ck)
        counts = {k: int(self.O.tags[TAG + k]) for k in ("n_series", "n_frames", "n_contacts")}
        run_file.truncate(self.out, **counts)
        try:
            self.restore_protocol({k: self.O.tags[TAG + k] for k in (*DYNAMIC, "switch_by")})
        except KeyError:
            options.fail(f"--resume: {ck} was written by an older chute.py (no protocol state)")
        self.resumed()
        self.install_engines()

    # ---- main loop ----
    def run_to_end(self) -> None:
        O = self.O
        last_ck = time.time()
        piece = max(1, min(self.ckpt_period // 10, int(round(1.0 / self.dt))))
        while O.iter < self.n_total and self.failure is None:
            boundary = min(self.n_total, (O.iter // self.ckpt_period + 1) * self.ckpt_period)
            # O.step(), not O.run(n, True): the latter's wait polls its thread at a fixed interval,
            # which idled small scenes most of the time; stepping from here is the same sequence of
            # engine calls (the same file to the bit) and no slower on the paper's scene. It reads
            # failure and n_total before every step, so halt() and end_moved() need do nothing here
            target = min(boundary, O.iter + piece)
            while O.iter < target and O.iter < self.n_total and self.failure is None:
                O.step()
            # --checkpoint-wall, checked every time unit (or tenth of --checkpoint-every): a slow run (k = 2e7 at
            # divisor 140: ~0.6 time units per minute) loses minutes to a kill, not a quarter hour
            due = O.iter % self.ckpt_period == 0 or time.time() - last_ck >= self.ns.checkpoint_wall
            if self.failure is None and O.iter < self.n_total and due:
                self.checkpoint()
                last_ck = time.time()


def prepare(argv):
    """Everything that can reject the input, before YADE builds anything or a file is written:
    the options (options.parse), --resume's run file and checkpoint, --init's state.  Bad
    input exits 2 with one line on stderr (options.fail).  Returns (ns, init_state or None)."""
    try:
        ns = options.parse(argv)
    except options.OptionError as ex:
        options.fail(str(ex))
    return start.settle(ns, checkpoint_path)


def argv_with_table(argv):
    """Under yade-batch (YADE_BATCH set) append the table line's columns to argv."""
    if not os.environ.get("YADE_BATCH"):
        return list(argv)
    from yade import utils
    import yade.params
    defaults = {a.dest: a.default for a in options.build_parser()._actions if a.dest != "help"}
    utils.readParamsFromTable(noTableOk=True, **defaults)
    from yade.wrapper import Omega
    given = [p.split("=", 1)[0] for p in Omega().tags["params"].split(",") if p]
    table = {k: getattr(yade.params.table, k) for k in given}
    return list(argv) + options.table_argv(table)


def main(argv) -> int:
    """Bad input is rejected before YADE is imported (it is the same line under any python);
    a good one needs YADE's python: `yade -n -x yade_scripts/chute.py ...`."""
    ns, init_state = prepare(argv_with_table(argv))
    try:
        from yade.wrapper import Omega
    except ImportError:
        options.fail("this script runs in YADE: yade -n -x yade_scripts/chute.py [options] (YADE: apt-get install yade)")
    O = Omega()
    return soft_chute.run_main(ns, init_state, lambda s: Chute(O, ns, ns.out, s))


if __name__ == "__main__":  # YADE exec's the script in its own __main__ namespace
    sys.exit(main(sys.argv[1:]))
