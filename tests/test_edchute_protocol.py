"""edchute's protocol (docs/data-format.md §4): the spin-up on energy, the state groups and
--init warm starts, the steady criterion recorded in the file, --until-steady, and resume."""
from __future__ import annotations

import math
import signal
import subprocess
import time
from pathlib import Path

import h5py
import numpy as np
import pytest

from contract import physics
from contract import state as cstate
from contract import steady

ROOT = Path(__file__).resolve().parents[1]
EXE = str(ROOT / "ed_c" / "edchute")
SMALL = ["--layers", "4", "--lx", "5", "--lz", "5", "--quiet"]
# a thin layer that reaches a steady state within ~100 time units (seed 1); no hold (§4.4), which
# its own tests below add
UNTIL = SMALL + ["--theta", "13", "--until-steady", "--steady-window", "40", "--block-length", "10",
                 "--n-blocks", "2", "--t-max", "600", "--checkpoint-every", "5", "--hold", "0"]


@pytest.fixture(scope="module", autouse=True)
def built():
    subprocess.run(["make", "-s", "-C", str(ROOT / "ed_c")], check=True)


def run(args, timeout=120):
    return subprocess.run([EXE] + [str(a) for a in args], capture_output=True, text=True, timeout=timeout)


def attrs(path) -> dict:
    with h5py.File(path, "r") as f:
        return {k: (v.decode() if isinstance(v, bytes) else v) for k, v in f.attrs.items()}


@pytest.fixture(scope="module")
def until_run(tmp_path_factory):
    out = tmp_path_factory.mktemp("until") / "u.h5"
    r = run(["--out", out] + UNTIL)
    assert r.returncode == 0, r.stderr
    return out


def test_spin_up_ends_on_energy(until_run):
    a = attrs(until_run)
    assert a["spin_up_ke"] == 50 and a["t_start"] == 100
    assert a["t_switch"] < a["t_start"] and a["ke_at_switch"] >= a["spin_up_ke"]
    with h5py.File(until_run, "r") as f:
        t, ke = f["timeseries/t"][()], f["timeseries/ke_per_particle"][()]
    before = t < a["t_switch"] - 1e-9
    assert np.all(ke[before] < a["spin_up_ke"])          # it switched at the first row above
    assert ke[np.argmin(np.abs(t - a["t_switch"]))] == a["ke_at_switch"]


def test_dense_start_switches_on_the_clock(tmp_path):
    out = tmp_path / "d.h5"
    r = run(["--out", out, "--spin-up-ke", "0", "--t-start", "3", "--t-avg-start", "4", "--t-end", "6",
             "--n-blocks", "2", "--steady-window", "10"] + SMALL)
    assert r.returncode == 0, r.stderr
    a = attrs(out)
    assert a["t_switch"] == 3 and a["ke_at_switch"] < 10 and a["steady_verdict"] == "not_steady"


def test_until_steady_window_opens_at_the_verdict(until_run):
    a = attrs(until_run)
    assert bool(a["complete"]) and a["stop_reason"] == ""
    assert a["t_avg_start"] >= a["t_steady"] >= a["t_switch"] + a["steady_window"] - 1e-9
    if a["steady_windows_dropped"] == 0:
        assert a["t_avg_start"] == a["t_steady"]
    else:                                             # a window failed its own check and was dropped
        assert a["t_dropped_window"] < a["t_avg_start"]
    assert a["t_end"] == pytest.approx(a["t_avg_start"] + a["n_blocks"] * a["block_length"])
    assert a["t_reached"] == a["t_end"]
    with h5py.File(until_run, "r") as f:
        t = f["timeseries/t"][()]
        ke, vx = f["timeseries/ke_per_particle"][()], f["timeseries/vx_mean"][()]
        assert f["profiles/fine"].attrs["n_blocks_done"] == 2
        assert f["diffusion/t"][0] == pytest.approx(a["t_avg_start"])      # no frame of a dropped window
        assert f["diffusion/t"].shape[0] == f["diffusion/y"].shape[0] == round(20 / a["dt_sample"])
    # the criterion, recomputed from the file's own series by the Python implementation
    t_steady, fin = steady.recorded(t, ke, vx, a)
    assert t_steady == a["t_steady"] and fin.verdict == a["steady_verdict"] == "steady"
    assert fin.ke.drift == a["steady_ke_drift"] and fin.vx.err == a["steady_vx_drift_err"]
    assert fin.t == a["steady_t_check"]
    n = int(np.flatnonzero(t == a["t_avg_start"])[0]) + 1                  # the row that opened it
    sw = t >= a["t_switch"] - 1e-9
    c = steady.check(t[:n][sw[:n]], ke[:n][sw[:n]], vx[:n][sw[:n]], a["dt_series"], a["steady_window"],
                     a["steady_tol"], a["steady_z"])
    assert c.verdict == "steady"


def test_a_window_that_fails_its_check_is_dropped(tmp_path):
    """12.5 deg (seed 1): the flow hovers at KE/N ~ 10 for hundreds of time units, passes a check,
    drifts inside its window, and collapses near t = 800 (measured; docs 4.3)."""
    out = tmp_path / "drop.h5"
    r = run(["--out", out, "--theta", "12.5", "--until-steady", "--block-length", "40", "--hold", "0", "--quiet"],
            timeout=300)
    a = attrs(out)
    assert a["steady_windows_dropped"] >= 1 and math.isfinite(a["t_dropped_window"])
    assert r.returncode == 3 and a["steady_verdict"] == "collapsed"
    with h5py.File(out, "r") as f:                # only the last window's frames and blocks are left
        d = f["diffusion/t"][()]
        assert d.size == 0 or d[0] == pytest.approx(a["t_avg_start"])
        assert a["t_avg_start"] > a["t_dropped_window"]
        if "profiles" in f:
            assert f["profiles/fine"].attrs["n_blocks_done"] < a["n_blocks"]


def test_fixed_window_records_the_verdict_too(tmp_path):
    out = tmp_path / "f.h5"
    r = run(["--out", out, "--theta", "13", "--t-start", "60", "--t-avg-start", "60", "--t-end", "110",
             "--n-blocks", "2", "--steady-window", "40"] + SMALL)
    assert r.returncode == 0, r.stderr
    a = attrs(out)
    with h5py.File(out, "r") as f:
        t, ke, vx = (f["timeseries"][k][()] for k in ("t", "ke_per_particle", "vx_mean"))
    t_steady, _ = steady.scan(t, ke, vx, 0.5, a["t_switch"], 40.0)
    assert (math.isnan(t_steady) and math.isnan(a["t_steady"])) or t_steady == a["t_steady"]
    assert steady.window_check(t, ke, vx, 0.5, 60.0, 110.0).verdict == a["steady_verdict"]


def test_runaway_and_collapse_end_with_a_verdict(tmp_path):
    fast = SMALL + ["--until-steady", "--steady-window", "20", "--block-length", "10", "--n-blocks", "2",
                    "--t-max", "600"]
    r = run(["--out", tmp_path / "up.h5", "--theta", "30"] + fast)
    assert r.returncode == 3 and "runaway" in r.stderr
    a = attrs(tmp_path / "up.h5")
    assert a["steady_verdict"] == "accelerating" and a["steady_ke_mean"] > 2 * a["ke_at_switch"]
    assert not bool(a["complete"]) and math.isnan(a["t_avg_start"])
    r = run(["--out", tmp_path / "down.h5", "--theta", "5"] + fast)
    assert r.returncode == 3
    assert attrs(tmp_path / "down.h5")["steady_verdict"] == "collapsed"


def test_init_round_trip_hard_to_hard_is_bit_for_bit(until_run, tmp_path):
    out = tmp_path / "w.h5"
    r = run(["--out", out, "--init", until_run, "--theta", "13.5", "--t-avg-start", "1", "--t-end", "3",
             "--n-blocks", "2", "--steady-window", "10"] + SMALL)
    assert r.returncode == 0, r.stderr
    src = cstate.read_state(str(until_run))
    new = cstate.read_state(str(out), "initial_state")
    assert np.array_equal(src.pos, new.pos) and np.array_equal(src.vel, new.vel)
    a = attrs(out)
    assert a["init_file"] == str(until_run) and a["init_model"] == "hard" and a["init_max_shift"] == 0
    assert a["t_switch"] == 0 and a["spin_up_ke"] == 0 and a["init_t"] == src.t
    assert a["protocol"].startswith(src.protocol + " | hard: from ")
    with h5py.File(out, "r") as f:
        assert f["timeseries/t"][0] == 0
        ke0 = f["timeseries/ke_per_particle"][0]
    assert ke0 == pytest.approx(0.5 * np.sum(src.vel**2) / len(src.vel), rel=1e-12)


def test_init_from_an_overlapping_soft_state_pushes_spheres_apart(until_run, tmp_path):
    src = cstate.read_state(str(until_run))
    nx = 4                                    # the scene's lattice (side 1.1) of 5 x 5 x 4 ...
    pos = np.array([[0.55 + 1.1 * i, 1.6 + 1.1 * j, 0.55 + 1.1 * l]
                    for j in range(4) for i in range(nx) for l in range(nx)])
    idx = lambda i, j, l: (j * nx + i) * nx + l
    pos[idx(0, 0, 0), 1] = 0.5 + 0.9985 / 0.9975 * 0.996   # ... with soft-like overlaps of ~1e-3 d:
    pos[idx(1, 1, 0), 0] -= 0.103                              # into a base sphere, a pair,
    pos[idx(2, 2, 1), 2] -= 0.102                              # and a chain of three
    pos[idx(2, 2, 2), 2] -= 0.204
    soft = tmp_path / "soft.h5"
    with h5py.File(soft, "w") as f:
        cstate.write_state(f, "final_state", cstate.State(physics.wrap_xz(pos, 5, 5), src.vel, 7.0, "soft",
                                                           13.0, 5, 5, "soft k=2e5: test"))
    out = tmp_path / "h.h5"
    r = run(["--out", out, "--init", soft, "--t-avg-start", "1", "--t-end", "3", "--n-blocks", "2",
             "--steady-window", "10"] + SMALL)
    assert r.returncode == 0, r.stderr
    a = attrs(out)
    new = cstate.read_state(str(out), "initial_state")
    assert a["init_model"] == "soft" and 0 < a["init_max_shift"] < 0.01
    d = new.pos[:, None, :] - new.pos[None, :, :]
    d[..., 0] -= 5 * np.round(d[..., 0] / 5)
    d[..., 2] -= 5 * np.round(d[..., 2] / 5)
    r2 = np.einsum("ijk,ijk->ij", d, d) + np.eye(len(pos)) * 9
    assert r2.min() >= (1 - 1e-9) ** 2
    shift = new.pos - physics.wrap_xz(pos, 5, 5)
    shift[:, [0, 2]] -= 5 * np.round(shift[:, [0, 2]] / 5)
    assert np.abs(shift).max() <= a["init_max_shift"] + 1e-12
    assert np.array_equal(new.vel, src.vel)


@pytest.mark.parametrize("args,msg", [
    (["--init", "X", "--t-start", "5"], "no spin-up"),
    (["--until-steady", "--t-end", "50"], "--until-steady"),
    (["--t-max", "50"], "--until-steady"),
    (["--init", "/nonexistent.h5"], "cannot be read"),
    (["--spin-up-ke", "-1"], "--spin-up-ke"),
    (["--steady-window", "5"], "fewer than 20 rows"),
])
def test_bad_protocol_options(tmp_path, args, msg):
    r = run(["--out", tmp_path / "x.h5"] + args + SMALL)
    assert r.returncode == 2 and msg in r.stderr and len(r.stderr.strip().splitlines()) == 1, r.stderr
    assert not (tmp_path / "x.h5").exists()


def test_init_that_does_not_fit_is_refused(until_run, tmp_path):
    r = run(["--out", tmp_path / "x.h5", "--init", until_run, "--layers", "4", "--lx", "6", "--lz", "5",
             "--quiet"])
    assert r.returncode == 2 and "lx=5" in r.stderr


def test_until_steady_resume_after_kill_gives_the_same_file(tmp_path):
    """Killed (--kill-at: SIGKILL at a series row, as a crash would) after the switch and the first
    checks but before the window opens, resumed, killed again inside the window, resumed to the end
    of the hold: the uninterrupted run's file."""
    from test_edchute import _same_files
    args = UNTIL[:-1] + ["20"]      # a hold too (switch ~35, window ~95-115, hold to ~135, seed 1)
    full, part = tmp_path / "full.h5", tmp_path / "part.h5"
    assert run(["--out", full] + args).returncode == 0
    ref = attrs(full)
    t1, t2 = 0.5 * (ref["t_switch"] + ref["t_avg_start"]), 0.5 * (ref["t_avg_start"] + ref["t_end"])
    assert ref["t_switch"] + 5 < t1 < ref["t_avg_start"] - 5, ref    # checkpoints every 5 between
    r = run(["--out", part, "--kill-at", t1] + args)
    assert r.returncode == -signal.SIGKILL, r.stderr
    a = attrs(part)
    assert not a["complete"] and math.isnan(a["t_avg_start"])    # killed before the window opened
    r = run(["--out", part, "--resume", "--quiet", "--kill-at", t2])
    assert r.returncode == -signal.SIGKILL, r.stderr
    assert not attrs(part)["complete"]
    r = run(["--out", part, "--resume", "--quiet"])
    assert r.returncode == 0, r.stderr
    _same_files(full, part)


# ---- the hold (§4.4) ----

def _datasets(path) -> dict:
    out = {}
    with h5py.File(path, "r") as f:
        f.visititems(lambda name, d: out.__setitem__(name, d[()]) if isinstance(d, h5py.Dataset) else None)
    return out


def test_a_hold_changes_no_average_and_hold_0_is_the_window_alone(until_run, tmp_path):
    held = tmp_path / "held.h5"
    r = run(["--out", held] + UNTIL[:-1] + ["100"])
    assert r.returncode == 0, r.stderr
    a0, a = attrs(until_run), attrs(held)
    assert a0["hold_time"] == 0 and a0["held"] == 1 and a0["verdict_held"] == "steady"
    assert a0["t_reached"] == a0["t_end"] and math.isnan(a0["lifetime"])
    assert a["hold_time"] == 100 and a["held"] == 1 and a["verdict_held"] == "steady" and a["hold_reason"] == ""
    assert a["t_reached"] == pytest.approx(a["t_end"] + 100) and bool(a["complete"])
    for k in ("t_avg_start", "t_end", "steady_verdict", "steady_ke_drift", "steady_vx_drift_err", "t_steady"):
        assert a[k] == a0[k], k
    d0, d = _datasets(until_run), _datasets(held)
    for name, v in d0.items():       # the window's averages and frames are those of hold 0
        if name.startswith(("profiles/", "diffusion/", "initial_state/")):
            assert np.array_equal(v, d[name], equal_nan=True), name
        elif name.startswith("timeseries/"):    # the hold's rows follow the window's
            assert np.array_equal(v, d[name][:v.shape[0]], equal_nan=True), name
            assert d[name].shape[0] == v.shape[0] + round(100 / a["dt_series"])


def test_a_state_that_collapses_in_the_hold_is_metastable(tmp_path):
    """At 11 deg the tiny layer comes to rest (inelastic collapse) near t = 290; a criterion as
    loose as tol = z = 1000 calls its early decay steady, so the window passes and the hold sees
    the collapse."""
    out = tmp_path / "meta.h5"
    r = run(["--out", out, "--theta", "11", "--lx", "5", "--lz", "5", "--layers", "6", "--until-steady",
             "--block-length", "20", "--n-blocks", "2", "--steady-window", "40", "--t-max", "400",
             "--steady-tol", "1000", "--steady-z", "1000", "--hold", "400", "--quiet"])
    assert r.returncode == 0, r.stderr
    a = attrs(out)
    assert bool(a["complete"]) and a["stop_reason"] == ""
    assert a["steady_verdict"] == "steady" and a["verdict_held"] == "metastable" and a["held"] == 0
    assert "inelastic collapse" in a["hold_reason"]
    assert 0 < a["lifetime"] < 400 and a["lifetime"] == pytest.approx(a["t_reached"] - a["t_end"])
    with h5py.File(out, "r") as f:
        assert f["profiles/fine"].attrs["n_blocks_done"] == 2
        assert f["diffusion/t"][-1] <= a["t_end"] + 1e-9


def test_the_hold_defaults_to_until_steady_runs_only(tmp_path):
    r = run(["--out", tmp_path / "u.h5", "--until-steady", "--spin-up-ke", "0", "--t-start", "5", "--t-max", "20"]
            + SMALL)
    assert r.returncode == 0, r.stderr
    assert attrs(tmp_path / "u.h5")["hold_time"] == steady.HOLD_DEFAULT_HARD
    r = run(["--out", tmp_path / "f.h5", "--t-avg-start", "5", "--t-end", "10", "--t-start", "5"] + SMALL)
    assert r.returncode == 0, r.stderr
    assert attrs(tmp_path / "f.h5")["hold_time"] == 0
    assert run(["--out", tmp_path / "x.h5", "--hold", "-1"] + SMALL).returncode == 2
