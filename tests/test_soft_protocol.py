"""The soft protocol (soft/chute.py) and docs/data-format.md section 4: spin-up switch, state
groups and --init warm starts, the steady criterion (numbers equal contract.steady.scan on the
file's own series) and --until-steady.  Tiny runs (18 spheres, k = 2e4).

The protocol is the same code under both engines.  The cases whose numbers are the engine's own
(its sampling instant, a trajectory tuned to drop a window) run in YADE; the others in LAMMPS,
which starts in a fraction of YADE's few seconds; bad input goes through the YADE script under
Debian's python (its input is checked before YADE is imported)."""
import math
import subprocess

import h5py
import numpy as np
import pytest

from conftest import CHUTE, REPO, needs_yade, run_shim, run_yade, script_stderr_lines

from contract import physics
from contract import state as cstate
from contract import steady

LAMMPS_CHUTE = REPO / "lammps_scripts" / "chute.py"
try:
    import lammps  # noqa: F401
    HAVE_LAMMPS = True
except ImportError:
    HAVE_LAMMPS = False
needs_lammps = pytest.mark.skipif(not HAVE_LAMMPS, reason="LAMMPS's python module is not installed")


def run_lammps(args, timeout=120):
    """The LAMMPS chute on Debian's python (the same options and protocol as YADE's)."""
    return subprocess.run(["/usr/bin/python3", str(LAMMPS_CHUTE), *args], capture_output=True, text=True,
                          timeout=timeout)

TINY = ["--layers", "2", "--lx", "4", "--lz", "4", "--k", "2e4", "--dt-series", "0.1",
        "--steady-window", "2", "--checkpoint-every", "1"]
N_TINY = 18  # 3 x 3 lattice sites x 2 layers


def attrs(path):
    with h5py.File(path, "r") as f:
        return {k: (v.item() if isinstance(v, np.generic) else v) for k, v in f.attrs.items()}


def series(path):
    with h5py.File(path, "r") as f:
        return {k: f["timeseries"][k][()] for k in f["timeseries"]}


def group(path, name):
    with h5py.File(path, "r") as f:
        return f[name]["pos"][()], f[name]["vel"][()], dict(f[name].attrs)


def assert_scan_agrees(path):
    """The run's steady attributes are what contract.steady.recorded gives on its own /timeseries."""
    a, ts = attrs(path), series(path)
    t_steady, last = steady.recorded(ts["t"], ts["ke_per_particle"], ts["vx_mean"], a)
    assert (math.isnan(t_steady) and math.isnan(a["t_steady"])) or t_steady == a["t_steady"]
    for k, v in last.attrs().items():
        if isinstance(v, str):
            assert a[k] == v, k
        else:
            assert (math.isnan(v) and math.isnan(a[k])) or a[k] == v, (k, a[k], v)
    return a, ts, t_steady, last


def one_error_line(r):
    lines = script_stderr_lines(r.stderr)
    assert r.returncode == 2 and len(lines) == 1 and lines[0].startswith("chute.py: error: "), r.stderr
    return lines[0]


# ---- spin-up and the fixed-window criterion ----

@needs_yade
def test_clock_switch_state_groups_and_scan(tmp_path):
    out = tmp_path / "a.h5"
    r = run_yade(CHUTE, [*TINY, "--spin-up-ke", "0", "--t-start", "2", "--t-avg-start", "3",
                         "--t-end", "6", "--out", str(out)], timeout=120)
    assert r.returncode == 0, r.stderr
    a, ts, t_steady, last = assert_scan_agrees(out)
    assert a["spin_up_ke"] == 0 and a["t_start"] == 2 and not a["until_steady"]
    assert abs(a["t_switch"] - 2.0) <= a["dt"] / 2 + 1e-12      # the clock
    k = int(np.flatnonzero(np.abs(ts["t"] - a["t_switch"]) < 1e-9)[0])  # a row at the switch
    assert a["ke_at_switch"] == ts["ke_per_particle"][k]
    assert last.verdict in steady.VERDICTS and last.t == ts["t"][-1]  # evaluated to the end
    assert a["protocol"].startswith("soft k=20000 seed=1: theta 30 until t=2")
    # state groups: t = 0 lattice + seeded velocities; the end state wrapped, at the last step
    from soft import scene
    p0, v0, g0 = group(out, "initial_state")
    assert np.array_equal(p0, scene.flow_positions(4, 4, 2))
    assert np.array_equal(v0, scene.initial_velocities(N_TINY, 1))
    assert g0["t"] == 0 and g0["model"] == "soft" and g0["n_flow"] == N_TINY and g0["lx"] == 4
    assert g0["theta_deg"] == 30  # the inclination at the time of the state
    p1, v1, g1 = group(out, "final_state")
    assert p1.shape == v1.shape == (N_TINY, 3)
    assert np.all((p1[:, 0] >= 0) & (p1[:, 0] < 4) & (p1[:, 2] >= 0) & (p1[:, 2] < 4))
    assert 0 <= g1["t"] - a["t_end"] <= 1.5 * a["dt"] and g1["protocol"] == a["protocol"]
    assert g1["theta_deg"] == 14.5
    assert a["t_max"] == 6 and a["block_length"] == pytest.approx(3 / 5) and a["n_blocks"] == 5
    with h5py.File(out, "r") as f:  # the last frame, one step before the final state
        pl, vl = f["snapshots/pos"][-1], f["snapshots/vel"][-1]
    assert np.abs(p1[:, 1] - pl[:, 1]).max() < 0.01 and np.abs(v1 - vl).max() < 0.1
    # vx_mean is the mean x velocity: at t = 0 the seeded one half a kick on (YADE holds the seeded
    # velocities as its half-step ones; the rows are at the synchronous instant; no contacts yet)
    half_kick = 0.5 * a["dt"] * scene.gravity(30.0)[0]
    assert ts["vx_mean"][0] == pytest.approx(v0[:, 0].mean() + half_kick, rel=0, abs=1e-14)


@needs_lammps
def test_spin_up_ends_on_kinetic_energy(tmp_path):
    out = tmp_path / "ke.h5"
    r = run_lammps([*TINY, "--spin-up-ke", "2", "--theta-start", "40", "--t-start", "8",
                         "--t-avg-start", "8", "--t-end", "8.3", "--out", str(out)], timeout=120)
    assert r.returncode == 0, r.stderr
    a, ts, _, _ = assert_scan_agrees(out)
    assert a["spin_up_ke"] == 2 and a["t_switch"] < a["t_start"]
    k = int(np.flatnonzero(ts["t"] == a["t_switch"])[0])  # the first row with KE/N >= 2
    assert a["ke_at_switch"] == ts["ke_per_particle"][k] >= 2
    assert np.all(ts["ke_per_particle"][:k] < 2)
    assert "until KE/N >= 2 (t=" in a["protocol"]


# ---- --until-steady ----

@needs_yade
def test_until_steady_opens_the_window_at_the_first_steady_row(tmp_path):
    out = tmp_path / "us.h5"
    r = run_yade(CHUTE, [*TINY, "--spin-up-ke", "0", "--t-start", "1", "--until-steady",
                         "--steady-tol", "0.2", "--steady-z", "1e3", "--block-length", "1", "--n-blocks", "2",
                         "--t-max", "30", "--progress-every", "0.02", "--out", str(out)], timeout=120)
    assert r.returncode == 0, r.stderr
    a, ts, t_steady, _ = assert_scan_agrees(out)
    assert a["complete"] and a["until_steady"] and a["stop_reason"] == ""
    assert math.isfinite(t_steady) and a["t_avg_start"] == t_steady
    assert t_steady - a["t_switch"] >= a["steady_window"] - 1e-9
    assert a["t_end"] == a["t_avg_start"] + 2 * 1.0
    dt = a["dt"]
    assert a["t_end"] - ts["t"][-1] < a["dt_series"] and ts["t"][-1] <= a["t_end"] + dt
    with h5py.File(out, "r") as f:
        st = f["snapshots/t"][()]
    assert st[0] == t_steady                      # the first frame is the steady row itself
    assert len(st) == 21 and np.all(np.abs(st - (t_steady + 0.1 * np.arange(21))) <= dt)
    progress = [l for l in script_stderr_lines(r.stderr) if "steps/s" in l]
    assert progress and any("steady: " in l for l in progress)


@needs_lammps
def test_until_steady_never_steady_ends_at_t_max(tmp_path):
    out = tmp_path / "never.h5"
    r = run_lammps([*TINY, "--spin-up-ke", "0", "--t-start", "1", "--until-steady",
                         "--steady-tol", "0", "--steady-z", "1e6", "--t-max", "4", "--out", str(out)], timeout=120)
    assert r.returncode == 0, r.stderr
    a, ts, t_steady, last = assert_scan_agrees(out)
    assert a["complete"] and math.isnan(t_steady) and last.verdict == "not_steady"
    assert math.isnan(a["t_avg_start"]) and math.isnan(a["t_end"])
    assert abs(ts["t"][-1] - 4) <= a["dt"]
    with h5py.File(out, "r") as f:
        assert f["snapshots/t"].shape[0] == 0 and f["final_state/pos"].shape == (N_TINY, 3)


@needs_lammps
@pytest.mark.parametrize("case", ["runaway", "collapsed"])
def test_until_steady_stops_a_runaway_or_a_collapse(tmp_path, case):
    out = tmp_path / f"{case}.h5"
    extra = (["--theta", "25", "--t-start", "1"] if case == "runaway"
             else ["--theta", "0", "--e", "0.3", "--t-start", "0"])
    r = run_lammps([*TINY, "--spin-up-ke", "0", *extra, "--until-steady", "--t-max", "20",
                         "--out", str(out)], timeout=120)
    assert r.returncode == 3, r.stderr
    lines = script_stderr_lines(r.stderr)
    assert lines[-1].startswith("chute.py: error: steady criterion")
    a, _, _, last = assert_scan_agrees(out)
    assert not a["complete"] and a["stop_reason"] in lines[-1]
    if case == "runaway":
        assert last.verdict == "accelerating" and last.ke.mean > steady.RUNAWAY_FACTOR * a["ke_at_switch"]
    else:
        assert last.verdict == "collapsed"
    assert f"stopped: {last.verdict}" in a["protocol"]


@needs_lammps
def test_a_fixed_window_run_stops_on_a_runaway_too(tmp_path):
    """docs/data-format.md §4.3, as ed_c/edchute: at 25° the tiny layer heats without bound; a
    fixed window [5, 20] must not average it, and the file stays valid."""
    out = tmp_path / "fixed_runaway.h5"
    r = run_lammps([*TINY, "--spin-up-ke", "0", "--theta", "25", "--t-start", "1", "--steady-window", "10",
                         "--t-avg-start", "5", "--t-end", "20", "--out", str(out)], timeout=120)
    assert r.returncode == 3, r.stderr
    lines = script_stderr_lines(r.stderr)
    assert lines[-1].startswith("chute.py: error: steady criterion: runaway")
    a = attrs(out)
    assert not a["complete"] and a["steady_verdict"] == "accelerating"
    with h5py.File(out, "r") as f:
        assert f["timeseries/t"][-1] < 20 and np.all(np.isfinite(f["final_state/vel"][()]))


# ---- --init ----

def synthetic_source(path, model, lx=4, lz=4, seed=7):
    """A state like a hard run's: lattice positions moved a little, wrapped; odd velocities."""
    from soft import scene
    rng = np.random.default_rng(seed)
    pos = scene.flow_positions(lx, lz, 2) + rng.uniform(-0.04, 0.04, (N_TINY, 3)) * [1, 0, 1]
    pos[:, 0] -= 0.6  # some centres cross x = 0: wrapping matters
    st = cstate.State(pos=physics.wrap_xz(pos, lx, lz), vel=rng.standard_normal((N_TINY, 3)) / 3,
                      t=812.25, model=model, theta_deg=14.0, lx=lx, lz=lz,
                      protocol=f"{model} seed=3: theta 30 until KE/N >= 50 (t=36.5); theta 14 until t=812.25")
    with h5py.File(path, "w") as f:
        f.attrs["model"] = model
        cstate.write_state(f, "final_state", st)
    return st


@needs_yade
def test_init_round_trip_hard_then_soft(tmp_path):
    src = synthetic_source(tmp_path / "hard.h5", "hard")
    a_path, b_path = tmp_path / "a.h5", tmp_path / "b.h5"
    common = [*TINY, "--theta", "14", "--t-avg-start", "0.5", "--t-end", "1"]
    r = run_yade(CHUTE, [*common, "--init", str(tmp_path / "hard.h5"), "--out", str(a_path)], timeout=120)
    assert r.returncode == 0, r.stderr
    p0, v0, g0 = group(a_path, "initial_state")
    assert p0.tobytes() == src.pos.tobytes() and v0.tobytes() == src.vel.tobytes()  # bit for bit
    assert g0["t"] == 0 and g0["theta_deg"] == 14
    a = attrs(a_path)
    assert (a["init_file"], a["init_model"], a["init_t"]) == (str(tmp_path / "hard.h5"), "hard", 812.25)
    assert a["init_max_shift"] == 0 and a["t_switch"] == 0 and a["spin_up_ke"] == 0
    assert a["theta_start_deg"] == 14 and a["t_start"] == 0
    ts = series(a_path)
    # the first row: the given state half a kick on (no contacts in it), and the switch's KE is that row's
    from soft import scene
    v_sync = src.vel + 0.5 * a["dt"] * scene.gravity(14.0)[None, :]
    assert a["ke_at_switch"] == ts["ke_per_particle"][0]
    assert ts["ke_per_particle"][0] == pytest.approx(0.5 * np.sum(v_sync ** 2) / N_TINY, rel=1e-12)
    assert a["protocol"].startswith(f"{src.protocol} | soft k=20000 from {tmp_path / 'hard.h5'} "
                                    "(t=812.25): theta 14 until t=1")
    assert_scan_agrees(a_path)
    # chain: a soft run file as the source
    r = run_yade(CHUTE, [*common, "--init", str(a_path), "--out", str(b_path)], timeout=120)
    assert r.returncode == 0, r.stderr
    pa, va, ga = group(a_path, "final_state")
    pb, vb, gb = group(b_path, "initial_state")
    assert pb.tobytes() == pa.tobytes() and vb.tobytes() == va.tobytes()
    b = attrs(b_path)
    assert b["init_model"] == "soft" and b["init_t"] == ga["t"] and gb["protocol"].startswith(ga["protocol"] + " | ")


@pytest.mark.parametrize("case", ["t_start", "theta_start", "lx_mismatch", "no_state"])
def test_init_errors(tmp_path, case):
    synthetic_source(tmp_path / "src.h5", "hard")
    args = [*TINY, "--t-avg-start", "0.5", "--t-end", "1", "--init", str(tmp_path / "src.h5")]
    word = {"t_start": "--t-start", "theta_start": "--theta-start", "lx_mismatch": "lx=4",
            "no_state": "no /final_state"}[case]
    if case == "t_start":
        args += ["--t-start", "0"]
    elif case == "theta_start":
        args += ["--theta-start", "30"]
    elif case == "lx_mismatch":
        args[args.index("--lx") + 1] = "5"
    else:
        with h5py.File(tmp_path / "src.h5", "a") as f:
            f["initial_state"] = f["final_state"]   # a state, but not the final one
            del f["final_state"]
    out = tmp_path / "x.h5"
    # the input checks come before YADE is imported: Debian's python runs them without YADE's start-up
    line = one_error_line(run_shim(CHUTE, [*args, "--out", str(out)], timeout=60))
    assert word in line and "--init" in line
    assert not out.exists()


def test_until_steady_excludes_a_fixed_window(tmp_path):
    out = tmp_path / "x.h5"
    line = one_error_line(run_shim(CHUTE, [*TINY, "--until-steady", "--t-end", "50", "--out", str(out)],
                                   timeout=60))
    assert "--until-steady excludes --t-end" in line and not out.exists()


@needs_yade
def test_until_steady_drops_a_window_that_fails_its_own_check(tmp_path):
    """The same tiny run with the default z: the window [4.4, 6.4] drifts by +8 % while it is
    averaged, so it is dropped (its frames removed) and the search goes on (here: a runaway)."""
    out = tmp_path / "drop.h5"
    r = run_yade(CHUTE, [*TINY, "--spin-up-ke", "0", "--t-start", "1", "--until-steady",
                         "--steady-tol", "0.2", "--block-length", "1", "--n-blocks", "2",
                         "--t-max", "30", "--out", str(out)], timeout=120)
    a = attrs(out)
    assert a["steady_windows_dropped"] >= 1 and math.isfinite(a["t_dropped_window"])
    with h5py.File(out, "r") as f:
        st = f["snapshots/t"][()]
        ts = f["timeseries/t"][()]
        assert f["contacts/frame_offset"].shape[0] == st.size + 1
    # the series (and so the criterion) goes on after the drop: it once stopped at the dropped
    # window's end and the run went blind to --t-max
    assert ts[-1] > a["t_dropped_window"] + 2 + 1, (ts[-1], a["t_dropped_window"])
    assert st.size == 0 or (math.isfinite(a["t_avg_start"]) and st[0] >= a["t_avg_start"] - a["dt"])
    if r.returncode == 3:
        assert a["steady_verdict"] in ("accelerating", "collapsed") and a["stop_reason"]
    else:
        assert r.returncode == 0
    if a["steady_verdict"] == "steady":       # then a later window was opened and passed
        assert a["t_avg_start"] > a["t_dropped_window"] and st.size > 0
    assert_scan_agrees(out)


# ---- the hold (docs/data-format.md §4.4) ----

@needs_lammps
def test_a_state_that_comes_to_rest_in_the_hold_is_metastable(tmp_path):
    """Level chute, e = 0.7: the tiny layer decays to rest; a criterion as loose as tol = z = 1000
    calls the early decay steady, so the window passes and the hold sees the flow stop."""
    out = tmp_path / "meta.h5"
    r = run_lammps([*TINY, "--spin-up-ke", "0", "--t-start", "1", "--theta", "0", "--e", "0.7",
                         "--until-steady", "--steady-tol", "1e3", "--steady-z", "1e3", "--block-length", "1",
                         "--n-blocks", "2", "--hold", "30", "--t-max", "20", "--progress-every", "0.2",
                         "--out", str(out)], timeout=120)
    assert r.returncode == 0, r.stderr
    a, ts = attrs(out), series(out)
    assert a["complete"] and a["stop_reason"] == "" and a["hold_time"] == 30
    assert a["steady_verdict"] == "steady" and a["verdict_held"] == "metastable" and not a["held"]
    assert "came to rest" in a["hold_reason"]
    # the same rules on the file's own series (contract.steady.hold_scan) find the same row
    win, h = steady.hold_scan(ts["t"], ts["ke_per_particle"], ts["vx_mean"], a["dt_series"], a["t_switch"],
                              a["t_avg_start"], a["t_end"], a["hold_time"], a["steady_window"],
                              a["steady_tol"], a["steady_z"])
    assert win.verdict == "steady" and h.failure == "collapsed"
    assert a["lifetime"] == h.t_fail - a["t_end"] and ts["t"][-1] == h.t_fail
    with h5py.File(out, "r") as f:        # no frame after the window
        assert f["snapshots/t"][-1] <= a["t_end"] + a["dt"]
    lines = script_stderr_lines(r.stderr)
    # the hold's start is said once (a progress line during the hold depends on the wall clock:
    # the tiny run may hold for less than --progress-every)
    assert any("steady: holding until t = " in l for l in lines) and lines[-1].startswith("chute.py: metastable")


@needs_lammps
def test_a_held_state_and_the_last_progress_line_agree_with_the_file(tmp_path):
    out = tmp_path / "held.h5"
    r = run_lammps([*TINY, "--spin-up-ke", "0", "--t-start", "1", "--until-steady",
                         "--steady-tol", "0.2", "--steady-z", "1e3", "--block-length", "1", "--n-blocks", "2",
                         "--hold", "2", "--t-max", "30", "--progress-every", "1e-6", "--out", str(out)], timeout=120)
    assert r.returncode == 0, r.stderr
    a, ts, _, last = assert_scan_agrees(out)
    assert a["verdict_held"] == a["steady_verdict"] == "steady" and a["held"] and math.isnan(a["lifetime"])
    assert ts["t"][-1] == pytest.approx(a["t_end"] + 2, abs=a["dt"])
    # (--progress-every 1e-6: a line at every piece of the run, however fast the engine)
    # while averaging, the progress line shows the check of the window so far: the one the file
    # records at the window's end (contract.steady.record)
    avg = [l for l in script_stderr_lines(r.stderr) if "averaging [" in l]
    assert avg and all("steady so far: " in l for l in avg)
    assert f"steady verdict {a['steady_verdict']}" in [l for l in script_stderr_lines(r.stderr) if "done:" in l][0]
