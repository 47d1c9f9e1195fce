"""Soft-sphere bumpy chute in YADE: one run -> one HDF5 run file (docs/data-format.md sec. 2).

    yade -n -x yade_scripts/chute.py [options] --out FILE      (options: --help)
    yade-batch yade_scripts/sweep.table yade_scripts/chute.py  (one run file per table line)

YADE hands the words after the script name to it as sys.argv; under yade-batch the table line
is read with utils.readParamsFromTable and its columns override the command line.
Physics: Eq. 5 with constant k and gamma (Eq. 10), m_eff = 1/2 (pairs) and 1 (base), tensile
force clipped at 0 by YADE; dt = t_col/divisor (Eq. 8); gravity (sin t, -cos t, 0).
"""
import os
import subprocess
import sys
import time

HERE = os.path.dirname(os.path.abspath(sys.argv[0] if sys.argv and sys.argv[0] else __file__))
if HERE not in sys.path:
    sys.path.insert(0, HERE)

import numpy as np  # noqa: E402

import contact_law  # noqa: E402
import health  # noqa: E402
import progress  # noqa: E402
import run_file  # noqa: E402
import run_options  # noqa: E402
import sampling  # noqa: E402
import scene  # noqa: E402
import schedule  # noqa: E402

# run-file attribute <- option name (physics and protocol; read back by --resume)
ATTR_OF_OPTION = {
    "theta": "theta_deg", "theta_start": "theta_start_deg", "t_start": "t_start", "e": "e",
    "k": "k", "dt_divisor": "dt_divisor", "layers": "layers", "lx": "lx", "lz": "lz",
    "seed": "seed", "t_avg_start": "t_avg_start", "t_end": "t_end", "dt_series": "dt_series",
    "dt_snapshot": "dt_snapshot", "checkpoint_every": "checkpoint_every",
    "verlet_dist": "verlet_dist",
}
HEALTH_PERIOD = 0.05  # sqrt(d/g) between overlap / finiteness / height checks
EXIT_BAD_STATE = 3


def git_commit() -> str:
    try:
        r = subprocess.run(["git", "-C", HERE, "rev-parse", "HEAD"], capture_output=True,
                           text=True, timeout=10)
        return r.stdout.strip() if r.returncode == 0 and r.stdout.strip() else "unknown"
    except (OSError, subprocess.SubprocessError):
        return "unknown"


def checkpoint_path(out: str) -> str:
    return out + ".ckpt.yade.gz"


class Chute:
    """Owns the run: the schedule, the sampling hooks called from the PyRunners, checkpoints."""

    def __init__(self, O, ns, out: str):
        self.O, self.ns, self.out = O, ns, out
        self.gamma = contact_law.gamma_from_e(ns.k, ns.e)
        self.t_col = contact_law.t_col(ns.k, self.gamma)
        self.dt = self.t_col / ns.dt_divisor
        self.nb = ns.lx * ns.lz
        self.base_pos = scene.base_positions(ns.lx, ns.lz)
        self.n_flow = scene.flow_positions(ns.lx, ns.lz, ns.layers).shape[0]
        self.ly = scene.cell_height(ns.layers)
        self.cell = np.array([ns.lx, self.ly, ns.lz], dtype=float)
        self.y_max = scene.top_limit(self.ly)
        self.tasks = {
            "gravity": schedule.Task("gravity", ns.t_start, 0.0, ns.t_end),
            "series": schedule.Task("series", 0.0, ns.dt_series, ns.t_end),
            "snapshot": schedule.Task("snapshot", ns.t_avg_start, ns.dt_snapshot, ns.t_end),
            "health": schedule.Task("health", 0.0, HEALTH_PERIOD, ns.t_end),
        }
        self.n_total = schedule.total_iterations(ns.t_end, self.dt)
        self.ckpt_period = max(1, int(round(ns.checkpoint_every / self.dt)))
        self.next = {}
        self.failure = None
        self.export_seconds = 0.0
        self.scheduler = self.newton = None
        self._last_wall, self._last_iter = time.time(), 0

    # ---- construction ----
    def build(self) -> None:
        import yade_scene
        O, ns = self.O, self.ns
        O.reset()
        yade_scene.set_cell(O, ns.lx, self.ly, ns.lz)
        flow_mat, base_mat = yade_scene.materials(O, ns.k, self.gamma)
        yade_scene.add_spheres(O, self.base_pos, base_mat, fixed=True)
        v0 = scene.initial_velocities(self.n_flow, ns.seed)
        yade_scene.add_spheres(O, scene.flow_positions(ns.lx, ns.lz, ns.layers), flow_mat,
                               fixed=False, velocities=v0)
        O.dt = self.dt
        self.install_engines()

    def install_engines(self) -> None:
        import yade_scene
        import __main__
        __main__._bumpychute_chute = self  # PyRunner commands run in __main__
        theta = self.ns.theta if self.O.iter > self.tasks["gravity"].iteration(0, self.dt) \
            else self.ns.theta_start
        eng, self.scheduler, self.newton = yade_scene.engines(
            self.ns.verlet_dist, scene.gravity(theta), "_bumpychute_chute.scheduled()",
            "_bumpychute_chute.progress()", self.ns.progress_every)
        self.O.engines = eng
        it = self.O.iter
        self.next = {name: task.first_at_or_after(it, self.dt) for name, task in self.tasks.items()}

    def attrs(self) -> dict:
        import yade
        ns = self.ns
        a = {ATTR_OF_OPTION[k]: getattr(ns, k) for k in ATTR_OF_OPTION}
        pair = contact_law.binary_collision(ns.k, self.gamma, contact_law.MEFF_PAIR)
        base = contact_law.binary_collision(ns.k, self.gamma, contact_law.MEFF_BASE)
        a.update({
            "engine": f"YADE {yade.config.version}", "gamma": self.gamma, "dt": self.dt,
            "t_col": self.t_col, "n_flow": self.n_flow, "n_base": self.nb, "ly": self.ly,
            "git_commit": git_commit(), "created_by": "bumpychute yade_scripts/chute.py",
            "threads": int(self.O.numThreads),
            "e_pair_clipped": pair.e, "e_base_clipped": base.e,
            "velocity_sampling": "leapfrog v(t - dt/2): the velocities the exported forces were computed from",
            "stop_reason": "", "wall_seconds": 0.0, "export_seconds": 0.0, "n_resumes": 0,
        })
        return a

    # ---- hooks (called by PyRunners) ----
    def _next_iter(self, name: str) -> int:
        task, n = self.tasks[name], self.next[name]
        return task.iteration(n, self.dt) if n < task.count() else -1

    def scheduled(self) -> None:
        t0 = time.perf_counter()
        O, it = self.O, self.O.iter
        due = [name for name in self.tasks if self._next_iter(name) == it]
        for name in due:
            self.next[name] += 1
        if "gravity" in due:
            self.newton.gravity = tuple(float(g) for g in scene.gravity(self.ns.theta))
        if "series" in due or "snapshot" in due:
            self.sample(O.time, "series" in due, "snapshot" in due)
        elif "health" in due and not self.quick_health_ok():
            self.sample(O.time, False, False)  # the full check names the particle
        pending = [n for n in (self._next_iter(name) for name in self.tasks) if n >= 0]
        if pending:
            self.scheduler.iterPeriod = max(1, min(pending) - it)
        else:
            self.scheduler.dead = True
        self.export_seconds += time.perf_counter() - t0

    def sample(self, t: float, series: bool, snapshot: bool) -> None:
        pos, vel = sampling.flow_state(self.O, self.nb, self.n_flow)
        raw = sampling.raw_contacts(self.O)
        c = sampling.contacts(raw, pos, vel, self.base_pos, self.cell)
        if series:
            ke = 0.5 * float(np.sum(vel * vel)) / self.n_flow
            run_file.append_series(self.out, t, ke, len(c["i"]))
        if snapshot:
            run_file.append_frame(self.out, t, scene.wrap_xz(pos, self.ns.lx, self.ns.lz), pos,
                                  vel, c)
        msg = health.check_state(t, vel, pos, self.y_max, c["overlap"], c["i"], c["j"], c["base"])
        if msg is None and not (series or snapshot) and not self.quick_health_ok():
            msg = f"YADE's state check failed (non-finite energy or overlap/height limit) at t = {t:.6g}"
        if msg and self.failure is None:
            self.failure = msg
            self.O.pause()

    def quick_health_ok(self) -> bool:
        """The health check in YADE's C++ (about 0.05 ms instead of 10 ms of Python loops):
        maxOverlapRatio = overlap / (2 r1 r2 / (r1 + r2)) = 2 overlap for unit spheres; a
        non-finite velocity makes the kinetic energy non-finite."""
        from yade import utils
        overlap = 0.5 * utils.maxOverlapRatio()
        _, hi = utils.aabbExtrema(0.0, True)
        ke = utils.kineticEnergy()
        return bool(np.isfinite(ke) and hi[1] <= self.y_max and overlap <= health.MAX_OVERLAP)

    def progress(self) -> None:
        now, it = time.time(), self.O.iter
        rate = (it - self._last_iter) / max(now - self._last_wall, 1e-9)
        self._last_wall, self._last_iter = now, it
        _, vel = sampling.flow_state(self.O, self.nb, self.n_flow)
        ke = 0.5 * float(np.sum(vel * vel)) / self.n_flow
        sys.stderr.write(progress.progress_line(self.O.time, self.ns.t_end, self.dt, rate, ke) + "\n")
        sys.stderr.flush()

    # ---- checkpoint / resume ----
    def checkpoint(self) -> None:
        """O.save at the start of an iteration, with the run-file row counts it corresponds to;
        written under a temporary name and renamed so a kill never leaves half a checkpoint.
        The run file's copy is taken first: if the kill falls between the two, the copy has at
        least the rows the previous checkpoint refers to."""
        run_file.save_copy(self.out)
        c = run_file.counts(self.out)
        for k, v in c.items():
            self.O.tags["bumpychute_" + k] = str(v)
        tmp = self.out + ".ckpt-tmp.yade.gz"
        self.O.save(tmp)
        os.replace(tmp, checkpoint_path(self.out))

    def resume(self) -> None:
        ck = checkpoint_path(self.out)
        if not os.path.isfile(ck):
            run_options.fail(f"--resume: no checkpoint {ck}")
        self.O.load(ck)
        counts = {k: int(self.O.tags["bumpychute_" + k]) for k in ("n_series", "n_frames", "n_contacts")}
        run_file.truncate(self.out, **counts)
        n = int(run_file.read_attrs(self.out).get("n_resumes", 0))
        run_file.set_attrs(self.out, n_resumes=n + 1)
        self.install_engines()

    # ---- main loop ----
    def run(self) -> int:
        O = self.O
        wall0 = time.time()
        self._last_wall, self._last_iter = wall0, O.iter
        prev_wall = float(run_file.read_attrs(self.out).get("wall_seconds", 0.0))
        prev_export = float(run_file.read_attrs(self.out).get("export_seconds", 0.0))
        while O.iter < self.n_total and self.failure is None:
            stop = min(self.n_total, (O.iter // self.ckpt_period + 1) * self.ckpt_period)
            O.run(stop - O.iter, True)
            if self.failure is None and O.iter < self.n_total:
                self.checkpoint()
        wall = prev_wall + time.time() - wall0
        exp = prev_export + self.export_seconds
        if self.failure is not None:
            run_file.set_attrs(self.out, stop_reason=self.failure, wall_seconds=wall,
                               export_seconds=exp, complete=False)
            sys.stderr.write(f"{run_options.PROG}: error: {self.failure}\n")
            return EXIT_BAD_STATE
        run_file.set_attrs(self.out, wall_seconds=wall, export_seconds=exp, n_steps=int(O.iter),
                           complete=True)
        if os.path.exists(checkpoint_path(self.out)):
            os.remove(checkpoint_path(self.out))
        run_file.remove_copy(self.out)
        sys.stderr.write(f"{run_options.PROG}: done: {self.out} ({O.iter} steps, {wall:.1f} s wall, "
                         f"{100 * exp / max(wall, 1e-9):.2f} % in sampling/export)\n")
        return 0


def options_from_file(ns):
    """--resume: physics and protocol come from the run file, not the command line."""
    if run_file.restore_if_unreadable(ns.out):
        sys.stderr.write(f"{run_options.PROG}: {ns.out} was unreadable; restored the copy kept by the last "
                         f"checkpoint ({run_file.copy_path(ns.out)})\n")
    try:
        attrs = run_file.read_attrs(ns.out)
    except OSError as ex:
        run_options.fail(f"--resume: cannot read {ns.out}: {ex}")
    if attrs.get("model") != "soft":
        run_options.fail(f"--resume: {ns.out} is not a soft run file")
    for opt, attr in ATTR_OF_OPTION.items():
        if attr not in attrs:
            run_options.fail(f"--resume: {ns.out} lacks attribute {attr}")
        setattr(ns, opt, type(getattr(ns, opt))(attrs[attr]))
    ns.complete_already = bool(attrs.get("complete", False))
    return ns


def argv_with_table(argv):
    """Under yade-batch (YADE_BATCH set) append the table line's columns to argv."""
    if not os.environ.get("YADE_BATCH"):
        return list(argv)
    from yade import utils
    import yade.params
    defaults = {a.dest: a.default for a in run_options.build_parser()._actions if a.dest != "help"}
    utils.readParamsFromTable(noTableOk=True, **defaults)
    from yade.wrapper import Omega
    given = [p.split("=", 1)[0] for p in Omega().tags["params"].split(",") if p]
    table = {k: getattr(yade.params.table, k) for k in given}
    return list(argv) + run_options.table_argv(table)


def main(argv) -> int:
    from yade.wrapper import Omega
    O = Omega()
    try:
        ns = run_options.parse(argv_with_table(argv))
    except run_options.OptionError as ex:
        run_options.fail(str(ex))
    if ns.resume:
        ns = options_from_file(ns)
        if ns.complete_already:
            sys.stderr.write(f"{run_options.PROG}: {ns.out} is already complete; nothing to resume\n")
            return 0
        ch = Chute(O, ns, ns.out)
        ch.resume()
    else:
        ch = Chute(O, ns, ns.out)
        ch.build()
        try:
            run_file.create(ns.out, ch.attrs(), ch.base_pos, ch.n_flow)
        except OSError as ex:
            if os.path.exists(ns.out):
                os.remove(ns.out)
            run_options.fail(f"cannot write --out {ns.out}: {ex}")
        ch.checkpoint()
    return ch.run()


if __name__ == "__main__":  # YADE exec's the script in its own __main__ namespace
    sys.exit(main(sys.argv[1:]))
