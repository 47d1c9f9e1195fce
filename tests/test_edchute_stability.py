"""edchute on flows that run away: a fixed-window run that accelerates ends with the
runaway verdict and a valid file, and a fast dilute flow whose spheres fly above the cell grid
grows the grid instead of failing (ed_c/src/sim.c, grow_grid), also across a resume."""
from __future__ import annotations

import math
import signal
import struct
import subprocess
from pathlib import Path

import h5py
import numpy as np
import pytest

from contract.profile_file import read_profile

ROOT = Path(__file__).resolve().parents[1]
EXE = str(ROOT / "ed_c" / "edchute")
SMALL = ["--layers", "4", "--lx", "5", "--lz", "5", "--quiet"]
# 27 spheres, elastic, at 30 deg throughout: KE/N ~ 660 at t = 100 and the grid's unbounded top
# row (y >= 9) fills a column (9 spheres) near t ~ 60-100; no steady check before t_end
FLY = ["--layers", "3", "--lx", "4", "--lz", "4", "--theta", "30", "--e", "1", "--tc", "0",
       "--t-start", "5", "--t-avg-start", "5", "--t-end", "100", "--steady-window", "1000",
       "--checkpoint-every", "5", "--quiet"]
ROWS0 = 10          # ceil(2.5 * 3) + 2, the grid's initial rows in y for FLY
KILL_AT = 80        # the checkpoints from t = 60 on hold the grown grid


@pytest.fixture(scope="module", autouse=True)
def built():
    subprocess.run(["make", "-s", "-C", str(ROOT / "ed_c")], check=True)


def run(args, timeout=120):
    return subprocess.run([EXE] + [str(a) for a in args], capture_output=True, text=True, timeout=timeout)


def finite_file(path) -> None:
    """Every float dataset of the file is free of NaN where the schema has no NaN (the states and
    the time series)."""
    with h5py.File(path, "r") as f:
        for name in ("timeseries/t", "timeseries/ke_per_particle", "timeseries/vx_mean",
                     "final_state/pos", "final_state/vel", "initial_state/pos"):
            assert np.isfinite(f[name][()]).all(), name


def test_fixed_window_runaway_ends_with_the_verdict(tmp_path):
    out = tmp_path / "up.h5"
    r = run(["--out", out, "--theta", "30", "--t-start", "10", "--t-avg-start", "20", "--t-end", "400",
             "--steady-window", "20", "--n-blocks", "2", "--checkpoint-every", "5"] + SMALL)
    lines = r.stderr.strip().splitlines()
    assert r.returncode == 3, r.stderr
    assert len(lines) == 1 and lines[0].startswith("edchute: stopped: runaway"), r.stderr
    assert not Path(str(out) + ".ckpt").exists()           # a resume would only stop there again
    prof = read_profile(out)                               # the contract's reader accepts it
    a = prof.attrs
    assert not bool(a["complete"]) and "runaway" in a["stop_reason"]
    assert a["steady_verdict"] == "accelerating"
    assert a["steady_ke_mean"] > 2 * a["ke_at_switch"]
    assert a["t_reached"] < 400 and a["t_reached"] == prof.timeseries["t"][-1]
    finite_file(out)
    r = run(["--out", out, "--resume"])                    # nothing to resume, said in one line
    assert r.returncode == 0 and "ended early" in r.stderr and len(r.stderr.strip().splitlines()) == 1


def test_the_paper_runaway_at_tc_1e_2_is_stopped(tmp_path):
    """The paper's runaway case, --theta 13.75 --tc 1e-2 (the paper: t_c = 1e-2 accelerates), on a thinner
    layer; it used to end near KE/N ~ 700 with 'cell ... holds more than 8 spheres' (exit 4)."""
    out = tmp_path / "tc.h5"
    r = run(["--out", out, "--theta", "13.75", "--tc", "1e-2", "--t-start", "40", "--t-end", "1500",
             "--t-avg-start", "40", "--steady-window", "100", "--layers", "8", "--quiet"], timeout=60)
    assert r.returncode == 3 and "runaway" in r.stderr, r.stderr
    a = read_profile(out).attrs
    assert a["steady_verdict"] == "accelerating" and a["steady_ke_mean"] > 2 * a["ke_at_switch"]
    finite_file(out)


def ckpt_rows(path: Path, cells_per_row: int) -> int:
    """Rows in y of the cell grid saved in an edchute checkpoint (magic, 3 sizes, Params, N, ncell)."""
    b = path.read_bytes()
    size_params = struct.unpack_from("<I", b, 8)[0]
    _, ncell = struct.unpack_from("<ii", b, 8 + 12 + size_params)
    return ncell // cells_per_row


def test_spheres_above_the_grid_grow_it(tmp_path):
    full = tmp_path / "full.h5"
    r = run(["--out", full] + FLY)
    assert r.returncode == 0, r.stderr
    prof = read_profile(full)
    a = prof.attrs
    assert a["cell_rows"] > ROWS0                          # it grew (it used to exit 4 here)
    assert a["max_overlap"] < 1e-9
    assert prof.timeseries["ke_per_particle"][-1] > 300
    finite_file(full)
    # killed (--kill-at, SIGKILL) after a checkpoint of the grown grid, the resumed run writes the
    # same file
    part = tmp_path / "part.h5"
    r = run(["--out", part, "--kill-at", KILL_AT] + FLY)
    assert r.returncode == -signal.SIGKILL, r.stderr
    assert ckpt_rows(Path(str(part) + ".ckpt"), 16) > ROWS0
    r = run(["--out", part, "--resume", "--quiet"])
    assert r.returncode == 0, r.stderr
    with h5py.File(full, "r") as fa, h5py.File(part, "r") as fb:
        for k in fa.attrs:
            if k != "wall_seconds":
                x = fa.attrs[k]
                assert np.array_equal(x, fb.attrs[k], equal_nan=np.asarray(x).dtype.kind == "f"), k
        for n in ("timeseries/t", "timeseries/ke_per_particle", "final_state/pos", "final_state/vel",
                  "profiles/fine/vx"):
            assert np.array_equal(fa[n][()], fb[n][()], equal_nan=True), n


def test_full_overlap_sweeps_find_none(tmp_path):
    """--check-overlaps-every: sweeps of all pairs and the base, independent of the cells and
    lists the prediction uses; a missed collision would leave an overlap."""
    for name, args in {"chute": ["--layers", "4", "--t-start", "1", "--t-avg-start", "2", "--t-end", "20"],
                       "box": ["--geometry", "box", "--n", "500", "--nu", "0.5", "--e", "1",
                               "--t-avg-start", "1", "--t-end", "10"]}.items():
        out = tmp_path / f"{name}.h5"
        r = run(["--out", out, "--check-overlaps-every", "0.5", "--quiet"] + args)
        assert r.returncode == 0, r.stderr
        with h5py.File(out, "r") as f:
            assert f.attrs["n_overlap_sweeps"] == 2 * int(args[-1])
            assert 0.0 <= f.attrs["max_overlap_sweep"] < 1e-9
