"""The soft chute's run apart from its engine (docs/data-format.md sections 2 and 4): the one
definition behind the YADE chute (yade_scripts/chute.py) and the LAMMPS chute
(lammps_scripts/chute.py).

SoftChute owns a run: its root attributes, the schedule of the sampling tasks, the samples
(series rows, snapshot frames, health checks), the spin-up switch and the steady criterion
(contract.steady) with --until-steady's window, the energy balance, the progress line, what a
checkpoint carries and what a resume restores, and the end of the run.  An engine's subclass
builds the scene, steps it and reads it back, and writes its own checkpoint format; the methods
it must provide are listed under "the engine" below.  run_main is both scripts' main after the
options.
"""
from __future__ import annotations

import math
import os
import signal
import sys
import time
from typing import Callable, Mapping

import numpy as np
from contract import physics, provenance, run_file, steady
from contract import state as cstate

from soft import contact_law
from soft import energy_balance
from soft import health
from soft import progress
from soft import options
from soft import protocol
from soft import scene
from soft import schedule
from soft.start import ATTR_OF_OPTION, one_line, state_digest

# the run's evolving protocol state (section 4), carried by every checkpoint
DYNAMIC = ("t_switch", "ke_at_switch", "t_steady", "t_avg_start", "t_end", "n_dropped", "t_dropped",
           "hold_phase", "lifetime")
# the hold (section 4.4): hold_phase 0 not begun, 1 holding, 2 held (or nothing to hold: no --hold),
# 3 failed (metastable)
HOLDING, HELD, FAILED = 1.0, 2.0, 3.0
NAN = math.nan
HEALTH_PERIOD = 0.05  # sqrt(d/g) between overlap / finiteness / height checks
EXIT_BAD_STATE = 3


class SoftChute:
    """Owns the run: the schedule, the samples, the spin-up switch and the steady criterion
    (section 4), the checks, checkpoints' protocol state.  Subclasses: one per engine."""

    SCRIPT = ""             # the engine's chute script (created_by)
    VELOCITY_SAMPLING = ""  # when in a step its velocities are sampled (velocity_sampling)
    # the run file as the protocol reads and writes it (contract.run_file's functions): an engine
    # that runs the protocol in several processes gives each a stand-in, so that one process writes
    # and every process reads what that one read (soft/lammps/ranks.py)
    files = run_file

    def __init__(self, ns, out: str, init_state=None):
        self.ns, self.out = ns, out
        self.init_state = init_state  # contract.state.State of --init (a new run only)
        self.gamma = physics.gamma_from_e(ns.k, ns.e)
        self.t_col = physics.t_col(ns.k, self.gamma)
        self.dt = physics.time_step(ns.k, self.gamma, ns.dt_divisor)
        self.nb = ns.lx * ns.lz
        self.base_pos = physics.base_positions(ns.lx, ns.lz)
        self.n_flow = scene.flow_positions(ns.lx, ns.lz, ns.layers).shape[0]
        self.ly = scene.cell_height(ns.layers)
        self.y_max = scene.top_limit(self.ly)
        # protocol state (carried by checkpoints): the switch, the first steady row, the window
        self.t_switch = self.ke_at_switch = self.t_steady = NAN
        self.switch_by = ""  # "ke", "clock" or "init"
        self.t_avg_start, self.t_end = float(ns.t_avg_start), float(ns.t_end)
        self.n_dropped, self.t_dropped = 0.0, NAN  # windows that failed their own check
        self.hold_phase, self.lifetime, self.hold_reason = 0.0, NAN, ""
        self.window_record = None  # the window's own check, once it has ended (the hold's reference)
        self.source_protocol = ""
        self.init_t = init_state.t if init_state is not None else NAN
        self.steady_rows = ([], [], [])  # t, ke, vx of the series rows since t_switch
        self.energy_rows = ([], [], [])  # t, E, gravity power of the series rows since t_switch (or the resume)
        self.last_check = None
        self.stop_verdict = ""
        self.tasks, self.next = {}, {}
        self.n_total = 0
        self.ckpt_period = max(1, int(round(ns.checkpoint_every / self.dt)))
        self.failure = None
        self.export_seconds = 0.0
        self.appender = self.files.Appender(out)  # series rows and frames not yet in the file
        self._last_wall, self._last_iter = time.time(), 0

    # ---- the engine (a subclass provides these) ----
    @property
    def it(self) -> int:
        """The current iteration."""
        raise NotImplementedError

    @property
    def time(self) -> float:
        """The current time."""
        raise NotImplementedError

    def flow_state(self) -> tuple[np.ndarray, np.ndarray]:
        """(pos, vel) of the flowing spheres, (n_flow, 3) each."""
        raise NotImplementedError

    def flow_velocities(self) -> np.ndarray:
        return self.flow_state()[1]

    def sample_state(self) -> tuple[np.ndarray, np.ndarray, dict]:
        """(pos, vel, contacts) for a sample: the contacts as run_file.append_frame takes them."""
        raise NotImplementedError

    def set_gravity(self, theta: float) -> None:
        raise NotImplementedError

    def quick_health_ok(self) -> bool:
        """The cheap health check between full samples."""
        raise NotImplementedError

    def engine_name(self) -> str:
        raise NotImplementedError

    def engine_attrs(self) -> dict:
        """The engine's root attributes beside the shared ones (threads, ...)."""
        raise NotImplementedError

    def halt(self) -> None:
        """A check has failed: the engine's current run is to stop (after this step)."""

    def end_moved(self) -> None:
        """--until-steady has opened the window: n_total is now nearer."""

    def rearm(self) -> None:
        """The tasks were rebuilt after the engine's run ended (a dropped window)."""

    def build(self) -> None:
        """A new scene at t = 0 (initial_flow), then built()."""
        raise NotImplementedError

    def checkpoint(self) -> None:
        """checkpoint_tags, then the engine's state with them, under checkpoint_path."""
        raise NotImplementedError

    def resume(self) -> None:
        """The state and tags of checkpoint_to_resume(): the run file cut to its rows,
        restore_protocol, then resumed()."""
        raise NotImplementedError

    def run_to_end(self) -> None:
        """Step until n_total or a failure, sampling and checkpointing on the way."""
        raise NotImplementedError

    def done_note(self) -> str:
        """Engine timings for the last line ('' or e.g. '1.0 s in LAMMPS runs, ')."""
        return ""

    def say(self, text: str) -> None:
        """A line (or lines) for stderr: progress, the window's verdicts, the last line (an engine
        on several processes lets one of them say it)."""
        sys.stderr.write(text)
        sys.stderr.flush()

    def remove_checkpoint(self) -> None:
        """The run is complete: its checkpoint goes (an engine on several processes lets the one
        that writes remove it)."""
        if os.path.exists(self.checkpoint_path(self.out)):
            os.remove(self.checkpoint_path(self.out))

    @staticmethod
    def checkpoint_path(path: str) -> str:
        raise NotImplementedError

    # ---- schedule ----
    @property
    def switched(self) -> bool:
        return math.isfinite(self.t_switch)

    @property
    def t_stop(self) -> float:
        """The planned end: t_end (t_end + --hold once the hold has begun), or --t-max while
        --until-steady has not opened the window."""
        if self.hold_phase >= HOLDING:
            return self.t_end + self.ns.hold
        return self.t_end if math.isfinite(self.t_end) else self.ns.t_max

    @property
    def health_period(self) -> float:
        return HEALTH_PERIOD

    def make_tasks(self) -> None:
        """(Re)build the tasks from the protocol state; indices of tasks that already exist are
        kept (their t0 and period never change), new ones start at the current iteration."""
        ns, t_stop = self.ns, self.t_stop
        tasks = {}
        if not self.switched:
            tasks["gravity"] = schedule.Task("gravity", ns.t_start, 0.0, t_stop)
        tasks["series"] = schedule.Task("series", 0.0, ns.dt_series, t_stop)
        if math.isfinite(self.t_avg_start):
            tasks["snapshot"] = schedule.Task("snapshot", self.t_avg_start, ns.dt_snapshot, self.t_end)
        tasks["health"] = schedule.Task("health", 0.0, self.health_period, t_stop)
        it = self.it
        # a kept task never points before the current iteration: _take fires on equality, so a
        # sample left behind (the series row at the end of a dropped window, which the old plan
        # ended on) would otherwise stop that task for the rest of the run
        self.next = {name: max(self.next[name], task.first_at_or_after(it, self.dt))
                     if name in self.next and name in self.tasks
                     else task.first_at_or_after(it, self.dt) for name, task in tasks.items()}
        self.tasks = tasks
        self.n_total = schedule.total_iterations(t_stop, self.dt)

    def _next_iter(self, name: str) -> int:
        task, n = self.tasks[name], self.next[name]
        return task.iteration(n, self.dt) if n < task.count() else -1

    def _take(self, name: str, it: int) -> bool:
        if name in self.tasks and self._next_iter(name) == it:
            self.next[name] += 1
            return True
        return False

    def pending(self) -> list[int]:
        """The next iteration of every task that has one left."""
        return [n for n in (self._next_iter(name) for name in self.tasks) if n >= 0]

    def next_due(self) -> int:
        """The next iteration with a task (n_total if none)."""
        pending = self.pending()
        return min(pending) if pending else self.n_total

    # ---- construction ----
    def initial_flow(self) -> tuple[np.ndarray, np.ndarray]:
        """Positions and velocities of the flowing spheres at t = 0: --init's, or the lattice
        with seeded Gaussian velocities."""
        if self.init_state is not None:
            return self.init_state.pos, self.init_state.vel
        ns = self.ns
        return (scene.flow_positions(ns.lx, ns.lz, ns.layers),
                scene.initial_velocities(self.n_flow, ns.seed))

    def built(self) -> None:
        """The engine holds the scene at t = 0: a warm start has no spin-up; the tasks."""
        if self.init_state is not None:
            # ke_at_switch: the KE of the first series row, the state at t = 0 as it is sampled (at
            # the synchronous instant: YADE holds the given velocities as its half-step ones)
            self.t_switch, self.ke_at_switch, self.switch_by = 0.0, NAN, "init"
            self.source_protocol = self.init_state.protocol
        self.make_tasks()

    def attrs(self) -> dict:
        ns = self.ns
        a = {ATTR_OF_OPTION[k]: getattr(ns, k) for k in ATTR_OF_OPTION}
        pair = contact_law.binary_collision(ns.k, self.gamma, physics.MEFF_PAIR)
        base = contact_law.binary_collision(ns.k, self.gamma, physics.MEFF_BASE)
        s = self.init_state
        a.update({
            "engine": self.engine_name(), "gamma": self.gamma, "dt": self.dt,
            "t_col": self.t_col, "n_flow": self.n_flow, "n_base": self.nb, "ly": self.ly,
            "git_commit": provenance.git_commit(), "created_by": f"bumpychute {self.SCRIPT}",
            **self.engine_attrs(),
            "e_pair_clipped": pair.e, "e_base_clipped": base.e,
            "velocity_sampling": self.VELOCITY_SAMPLING,
            "stop_reason": "", "wall_seconds": 0.0, "export_seconds": 0.0, "n_resumes": 0,
            "init_model": s.model if s else "", "init_t": self.init_t,
            "init_protocol": s.protocol if s else "", "init_max_shift": 0.0,
            "init_digest": state_digest(s) if s else "",
        })
        a.update(self.dynamic_attrs())
        return a

    # ---- protocol state ----
    @staticmethod
    def ke(vel: np.ndarray) -> float:
        return 0.5 * float(np.sum(vel * vel)) / vel.shape[0]

    def check_now(self):
        """The last check, or what contract.steady.scan reports before the first one."""
        if self.last_check is not None:
            return self.last_check
        tt = self.steady_rows[0]
        nan = steady.Drift(NAN, NAN, NAN)
        return steady.Check("not_steady", tt[-1] if tt else NAN, nan, nan)

    def protocol(self, t_now: float) -> str:
        ns = self.ns
        return protocol.protocol_text(
            k=ns.k, seed=ns.seed, theta=ns.theta, theta_start=ns.theta_start,
            spin_up_ke=ns.spin_up_ke, t_start=ns.t_start, warm=self.switch_by == "init",
            init_file=ns.init, init_t=self.init_t,
            t_switch=self.t_switch, switch_by=self.switch_by, t_now=t_now,
            t_steady=self.t_steady, stopped=self.stop_verdict, source=self.source_protocol)

    def dynamic_attrs(self) -> dict:
        a = {"t_switch": self.t_switch, "ke_at_switch": self.ke_at_switch,
             "steady_windows_dropped": int(self.n_dropped), "t_dropped_window": self.t_dropped,
             "t_steady": self.t_steady, "t_avg_start": self.t_avg_start, "t_end": self.t_end,
             "protocol": self.protocol(self.time)}
        c = self.window_record if self.window_record is not None else self.check_now()
        a.update(c.attrs())
        a.update(self.hold_attrs(c.verdict))
        return a

    def hold_attrs(self, verdict: str) -> dict:
        """Section 4.4: held, verdict_held, lifetime, hold_reason (hold_time is the option's)."""
        held = self.hold_phase == HELD and verdict == "steady"
        if verdict != "steady" or held or self.hold_phase == FAILED:
            vh = steady.held_verdict(verdict, held)
        else:
            vh = "holding"  # the window is averaged or held right now (an incomplete file)
        return {"held": held, "verdict_held": vh, "lifetime": self.lifetime, "hold_reason": self.hold_reason}

    def state(self) -> cstate.State:
        pos, vel = self.flow_state()
        return cstate.State(pos=physics.wrap_xz(pos, self.ns.lx, self.ns.lz), vel=vel,
                            t=float(self.time), model="soft",  # the inclination now
                            theta_deg=self.ns.theta if self.switched else self.ns.theta_start,
                            lx=self.ns.lx, lz=self.ns.lz, protocol=self.protocol(self.time))

    def flush(self, **extra) -> None:
        """The rows and frames held, /final_state and the protocol attributes as of now (a
        checkpoint or the end)."""
        self.appender.write()
        self.files.write_state(self.out, "final_state", self.state())
        self.files.set_attrs(self.out, **self.dynamic_attrs(), **extra)

    def switch(self, t: float, ke: float | None, by: str) -> None:
        """End of the spin-up: gravity to --theta from this step on.  ke None: the KE now, after the
        switch, as this iteration's sample reads it (YADE's half kick takes the new gravity)."""
        self.set_gravity(self.ns.theta)
        if ke is None:
            ke = self.ke(self.flow_velocities())
        self.t_switch, self.ke_at_switch, self.switch_by = float(t), float(ke), by
        self.energy_rows = ([], [], [])  # gravity has changed: the balance starts again
        self.make_tasks()  # drops the clock
        self.files.set_attrs(self.out, t_switch=self.t_switch, ke_at_switch=self.ke_at_switch)

    def open_window(self, t: float) -> None:
        """--until-steady: the averaging window starts at this row."""
        ns = self.ns
        self.t_avg_start = float(t)
        self.t_end = self.t_avg_start + ns.n_blocks * ns.block_length
        self.make_tasks()
        self.end_moved()
        self.files.set_attrs(self.out, t_avg_start=self.t_avg_start, t_end=self.t_end)

    def steady_row(self, t: float, ke: float, vx: float) -> None:
        """One series row after t_switch: the criterion of section 4.3 (contract.steady) once
        t - t_switch >= W, with the same row selection and tolerance as contract.steady.scan."""
        ns = self.ns
        tt, kk, vv = self.steady_rows
        tt.append(float(t))
        kk.append(float(ke))
        vv.append(float(vx))
        if tt[-1] - self.t_switch < ns.steady_window - 1e-9:
            return
        c = steady.check(tt, kk, vv, ns.dt_series, ns.steady_window, ns.steady_tol, ns.steady_z)
        self.last_check = c
        if self.hold_phase == HOLDING:
            self.hold_row(c)
            return
        if c.verdict == "steady" and not math.isfinite(self.t_steady):
            self.t_steady = c.t
            self.files.set_attrs(self.out, t_steady=self.t_steady)
        if c.verdict == "steady" and ns.until_steady and not math.isfinite(self.t_avg_start):
            self.open_window(c.t)  # the first steady row, or the next one after a dropped window
        if self.failure is not None or (ns.until_steady and math.isfinite(self.t_avg_start)):
            return  # --until-steady ends early only while it is still looking (as ed_c/edchute)
        if ns.until_steady and c.verdict == "collapsed":
            self.stop("collapsed", f"steady criterion: the flow has come to rest (verdict collapsed, "
                      f"KE/N {c.ke.mean + c.ke.drift / 2:.4g} < {steady.KE_FLOOR}) at t = {c.t:.6g}")
        # a runaway stops fixed-window runs too (docs/data-format.md §4.3, as ed_c/edchute): left
        # alone the flow keeps heating, and no window of it is a steady state
        elif steady.runaway(c, self.ke_at_switch):
            self.stop("accelerating", f"steady criterion: runaway (verdict accelerating, window KE/N "
                      f"mean {c.ke.mean:.4g} > {steady.RUNAWAY_FACTOR:g} x ke_at_switch "
                      f"{self.ke_at_switch:.4g}) at t = {c.t:.6g}")

    def hold_row(self, c) -> None:
        """A check in the hold (section 4.4): a frozen flow or a runaway against the window's KE
        mean (contract.steady.hold_failure) ends the run, complete, as a metastable state."""
        f = steady.hold_failure(c, self.window_record.ke.mean)
        if not f or self.failure is not None:
            return
        why = ("the flow came to rest (verdict collapsed)" if f == "collapsed" else
               f"runaway (verdict accelerating, window KE/N mean {c.ke.mean:.4g} > "
               f"{steady.RUNAWAY_FACTOR:g} x the averaging window's {self.window_record.ke.mean:.4g})")
        self.hold_phase, self.lifetime = FAILED, c.t - self.t_end
        self.hold_reason = f"steady criterion in the hold: {why} at t = {c.t:.6g}"
        self.n_total = self.it  # the engine's loop ends here (this is no failure of the run)
        self.halt()

    def start_hold(self) -> bool:
        """At the end of a steady averaging window: follow the state for --hold more (section
        4.4).  Returns True if the hold begins (the engine's run goes on to the new end)."""
        ns = self.ns
        if self.hold_phase != 0 or not (self.switched and math.isfinite(self.t_avg_start)):
            return False
        self.window_record = steady.window_check(*self.steady_rows, ns.dt_series, self.t_avg_start,
                                                 self.t_end, ns.steady_tol, ns.steady_z)
        if self.window_record.verdict != "steady" or ns.hold <= 0:
            return False
        self.hold_phase = HOLDING
        self.say(f"{options.PROG}: window [{self.t_avg_start:.6g}, {self.t_end:.6g}] steady: "
                 f"holding until t = {self.t_stop:.6g}\n")
        self.make_tasks()
        self.rearm()
        return True

    def energy_row(self, t: float, pos: np.ndarray, vel: np.ndarray, overlap: np.ndarray) -> None:
        """soft/energy_balance.py: stop a run whose integration creates energy."""
        tt, ee, pp = self.energy_rows
        tt.append(float(t))
        ee.append(energy_balance.mechanical_energy(vel, pos, overlap, self.ns.k, self.ns.theta))
        pp.append(energy_balance.gravity_power(vel, self.ns.theta))
        self.fail(energy_balance.check(tt, ee, pp, self.n_flow))

    def fail(self, msg) -> None:
        """The first failed check ends the run (None or '': nothing failed)."""
        if msg and self.failure is None:
            self.failure = msg
            self.halt()

    def stop(self, verdict: str, message: str) -> None:
        self.stop_verdict = verdict
        self.failure = message
        self.halt()

    # ---- the samples at one iteration ----
    def take_due(self, it: int) -> None:
        """The tasks due at iteration `it`: the clock's switch, a series row, a snapshot frame,
        a health check."""
        if self._take("gravity", it):
            self.switch(self.time, None, "clock")
        series = self._take("series", it)
        health_due = self._take("health", it)
        snapshot = self._take("snapshot", it)
        if series or snapshot:
            self.sample(self.time, series, snapshot)
        elif health_due and not self.quick_health_ok():
            self.sample(self.time, False, False)  # the full check names the particle

    def sample(self, t: float, series: bool, snapshot: bool) -> None:
        pos, vel, c = self.sample_state()
        if series:
            ke = self.ke(vel)
            vx = float(np.sum(vel[:, 0])) / self.n_flow
            self.appender.series(t, ke, len(c["i"]), vx)
            if self.switch_by == "init" and math.isnan(self.ke_at_switch):
                self.ke_at_switch = ke
                self.files.set_attrs(self.out, ke_at_switch=ke)
            if not self.switched and self.ns.spin_up_ke > 0 and ke >= self.ns.spin_up_ke:
                self.switch(t, ke, "ke")
            if self.switched:
                self.steady_row(t, ke, vx)
                self.energy_row(t, pos, vel, c["overlap"])
                # the window may have opened at this very row: its first frame is now
                snapshot = snapshot or self._take("snapshot", self.it)
            if self.ns.kill_at is not None and t >= self.ns.kill_at - 0.5 * self.dt:
                # --kill-at: a crash at a reproducible instant, the rows since the last write unwritten
                os.kill(os.getpid(), signal.SIGKILL)
        if snapshot:
            self.appender.frame(t, physics.wrap_xz(pos, self.ns.lx, self.ns.lz), pos, vel, c)
        self.fail(self.health_problem(t, pos, vel, c, series or snapshot))

    def health_problem(self, t: float, pos: np.ndarray, vel: np.ndarray, c: dict, sampled: bool):
        """None, or why the state is broken (health.check_state); `sampled`: the sample wrote a
        series row or a frame (else it is a health check alone)."""
        return health.check_state(t, vel, pos, self.y_max, c["overlap"], c["i"], c["j"], c["base"])

    def progress(self) -> None:
        now, it = time.time(), self.it
        rate = (it - self._last_iter) / max(now - self._last_wall, 1e-9)
        self._last_wall, self._last_iter = now, it
        vel = self.flow_velocities()
        ns = self.ns
        shown, head, so_far = self.last_check, "", False
        if self.hold_phase == HOLDING:
            head = f"window steady, holding since t = {self.t_end:.6g}: now "
        elif math.isfinite(self.t_avg_start) and self.time >= self.t_avg_start and self.last_check is not None:
            # the check the file will record, on the window so far (contract.steady.record): at the
            # window's end it is the final verdict, so the last line and the file agree
            shown = steady.record(*self.steady_rows, ns.dt_series, self.t_avg_start, self.t_end,
                                  self.last_check, ns.steady_tol, ns.steady_z)
            head, so_far = f"averaging [{self.t_avg_start:.6g}, {self.t_end:.6g}], ", True
        status = head + protocol.status_text(self.switched, shown, self.t_switch + ns.steady_window, so_far)
        self.say(progress.progress_line(self.time, self.t_stop, self.dt, rate, self.ke(vel), status) + "\n")

    # ---- checkpoint / resume ----
    def wall_so_far(self) -> dict:
        """wall_seconds and export_seconds up to now, over every resume: written with each
        checkpoint, so that a run killed and resumed still counts its earlier sessions (up to its
        last checkpoint; the redone stretch after it is counted again, as it was paid twice)."""
        if not hasattr(self, "_wall0"):
            return {}
        return {"wall_seconds": self._prev_wall + time.time() - self._wall0,
                "export_seconds": self._prev_export + self.export_seconds}

    def checkpoint_tags(self) -> dict:
        """The first half of a checkpoint, at the start of an iteration (before its samples):
        /final_state and the attributes flushed, then the run file's copy taken (if a kill falls
        between this and the engine's checkpoint, the copy has at least the rows the previous
        checkpoint refers to).  Returns what the engine's checkpoint must carry: the run file's
        row counts (ints), the protocol state (DYNAMIC, floats) and switch_by."""
        self.flush(**self.wall_so_far())
        self.files.save_copy(self.out)
        tags = dict(self.files.counts(self.out))
        tags.update({k: float(getattr(self, k)) for k in DYNAMIC})
        tags["switch_by"] = self.switch_by
        return tags

    def checkpoint_to_resume(self) -> str:
        """The checkpoint a resume starts from (exit 2 if there is none)."""
        ck = self.checkpoint_path(self.out)
        if not os.path.isfile(ck):
            options.fail(f"--resume: no checkpoint {ck}")
        return ck

    def restore_protocol(self, tags: Mapping) -> None:
        """The protocol state of checkpoint_tags (KeyError if one is missing)."""
        for k in DYNAMIC:
            setattr(self, k, float(tags[k]))
        self.switch_by = str(tags["switch_by"])
        self.hold_reason = ""     # a hold that failed ended its run: a resumed one has not failed

    def resumed(self) -> None:
        """The second half of a resume, once the engine holds the checkpoint's state and the
        run file is cut to its rows: what the run file says about the start, the criterion's
        rows since the switch, n_resumes, the tasks."""
        a = self.files.read_attrs(self.out)
        self.source_protocol = str(a.get("init_protocol", ""))
        self.init_t = float(a.get("init_t", NAN))
        if self.switched:  # the criterion's rows since the switch, as they are in the file
            ts = self.files.read_series(self.out)
            keep = ts["t"] >= self.t_switch - 1e-9
            self.steady_rows = tuple([float(x) for x in ts[name][keep]]
                                     for name in ("t", "ke_per_particle", "vx_mean"))
            tt = self.steady_rows[0]
            if tt and tt[-1] - self.t_switch >= self.ns.steady_window - 1e-9:
                ns = self.ns
                self.last_check = steady.check(*self.steady_rows, ns.dt_series, ns.steady_window,
                                               ns.steady_tol, ns.steady_z)
            if self.hold_phase >= HOLDING:  # the window has ended: its check is the hold's reference
                ns = self.ns
                self.window_record = steady.window_check(*self.steady_rows, ns.dt_series, self.t_avg_start,
                                                         self.t_end, ns.steady_tol, ns.steady_z)
        self.files.set_attrs(self.out, n_resumes=int(a.get("n_resumes", 0)) + 1,
                             **self.dynamic_attrs())
        self.make_tasks()

    def drop_failed_window(self) -> bool:
        """--until-steady, at the end of the averaging window: if the window fails its own check
        (section 4.3; e.g. a slow transient passed one check) and --t-max leaves time, drop its
        frames and keep looking.  Returns True if it dropped the window."""
        ns = self.ns
        if not (ns.until_steady and math.isfinite(self.t_avg_start) and self.t_end < ns.t_max):
            return False
        wc = steady.window_check(*self.steady_rows, ns.dt_series, self.t_avg_start, self.t_end,
                                 ns.steady_tol, ns.steady_z)
        if wc.verdict == "steady":
            return False
        self.say(f"{options.PROG}: the window [{self.t_avg_start:.6g}, {self.t_end:.6g}] failed "
                 f"its check ({wc.verdict}, KE drift {100 * wc.ke.drift / wc.ke.mean:+.1f} %): "
                         "dropped, still looking\n")
        self.appender.write()
        n_series = self.files.counts(self.out)["n_series"]
        self.files.truncate(self.out, n_series=n_series, n_frames=0, n_contacts=0)
        self.n_dropped += 1
        self.t_dropped = self.t_avg_start
        self.t_avg_start = self.t_end = NAN
        self.make_tasks()
        self.rearm()
        self.files.set_attrs(self.out, **self.dynamic_attrs())
        return True

    # ---- main loop ----
    def run(self) -> int:
        self._wall0 = wall0 = time.time()
        self._last_wall, self._last_iter = wall0, self.it
        a = self.files.read_attrs(self.out)
        self._prev_wall = prev_wall = float(a.get("wall_seconds", 0.0))
        self._prev_export = prev_export = float(a.get("export_seconds", 0.0))
        while True:
            self.run_to_end()
            if self.failure is not None or self.hold_phase == FAILED:
                break
            if not (self.drop_failed_window() or self.start_hold()):
                break
        wall = prev_wall + time.time() - wall0
        exp = prev_export + self.export_seconds
        if self.failure is not None:
            self.flush(stop_reason=self.failure, wall_seconds=wall, export_seconds=exp,
                       complete=False)
            self.say(f"{options.PROG}: error: {self.failure}\n")
            return EXIT_BAD_STATE
        if math.isfinite(self.t_avg_start) and math.isfinite(self.t_end) and self.switched:
            ns = self.ns  # the final check (section 4.3): the averaging window itself
            self.last_check = steady.window_check(*self.steady_rows, ns.dt_series, self.t_avg_start,
                                                  self.t_end, ns.steady_tol, ns.steady_z)
            self.window_record = self.last_check
            if self.hold_phase != FAILED:   # the hold ran its length, or there was none
                self.hold_phase = HELD
        self.flush(wall_seconds=wall, export_seconds=exp, n_steps=int(self.it), complete=True)
        self.remove_checkpoint()
        self.files.remove_copy(self.out)
        self.say(f"{options.PROG}: done: {self.out} ({self.it} steps, {wall:.1f} s wall, "
                 f"{self.done_note()}"
                 f"{100 * exp / max(wall, 1e-9):.2f} % in sampling/export; steady "
                 f"verdict {self.check_now().verdict}, t_steady = {self.t_steady:.6g})\n")
        ha = self.hold_attrs(self.check_now().verdict)
        if self.hold_phase == FAILED:
            self.say(f"{options.PROG}: metastable: steady over [{self.t_avg_start:.6g}, {self.t_end:.6g}], "
                     f"then failed {self.lifetime:.6g} after the window (--hold {self.ns.hold:g}): "
                     f"{self.hold_reason}\n")
        elif ha["held"] and self.ns.hold > 0:
            self.say(f"{options.PROG}: held: steady over [{self.t_avg_start:.6g}, {self.t_end:.6g}] and "
                     f"still at t = {self.time:.6g} (--hold {self.ns.hold:g})\n")
        return 0


def run_main(ns, init_state, new_chute: Callable[..., SoftChute]) -> int:
    """After the options and start.settle: a resume, or a new run file and its first
    checkpoint; then the run.  new_chute(init_state or None): the engine's SoftChute."""
    if ns.resume:
        if ns.complete_already:
            sys.stderr.write(f"{options.PROG}: {ns.out} is already complete; nothing to resume\n"
                             if not ns.continue_run else f"{options.PROG}: {ns.out} is finished; nothing to do\n")
            return 0
        ch = new_chute(None)
        ch.resume()
    else:
        ch = new_chute(init_state)
        ch.build()
        try:
            ch.files.create(ns.out, ch.attrs(), ch.base_pos, ch.n_flow)
            ch.files.write_state(ns.out, "initial_state", ch.state())
        except OSError as ex:
            if os.path.isfile(ns.out):
                os.remove(ns.out)
            options.fail(f"cannot write --out {ns.out}: {one_line(ex)}")
        ch.checkpoint()
    return ch.run()
