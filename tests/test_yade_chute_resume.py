"""chute.py --resume after a SIGKILL: the same frames (count and times) as an uninterrupted run."""
import os
import signal
import subprocess
import time

import h5py
import numpy as np
import pytest

from conftest import CHUTE, needs_yade, run_yade, script_stderr_lines

pytestmark = needs_yade
ARGS = ["--lx", "5", "--lz", "5", "--layers", "4", "--k", "2e5", "--t-start", "0.5",
        "--t-avg-start", "1.5", "--t-end", "8", "--checkpoint-every", "0.5"]


def n_frames(path):
    try:
        with h5py.File(path, "r", locking=False) as f:
            return f["snapshots/t"].shape[0]
    except (OSError, KeyError):
        return 0  # not created yet, or caught mid-write


def read(path):
    with h5py.File(path, "r") as f:
        return {"complete": bool(f.attrs["complete"]), "resumes": int(f.attrs["n_resumes"]),
                "t": f["snapshots/t"][()], "ts": f["timeseries/t"][()],
                "pos": f["snapshots/pos"][()], "off": f["contacts/frame_offset"][()]}


def test_resume_after_kill_gives_the_same_frames(tmp_path):
    ref_path, cut_path = tmp_path / "ref.h5", tmp_path / "cut.h5"
    r = run_yade(CHUTE, [*ARGS, "--progress-every", "0.5", "--out", str(ref_path)], timeout=180)
    assert r.returncode == 0, r.stderr
    progress = [l for l in script_stderr_lines(r.stderr) if "steps/s" in l]
    assert progress and all("ETA" in l and "KE/N" in l for l in progress)
    ref = read(ref_path)

    p = subprocess.Popen(["yade", "-j1", "-n", "-x", str(CHUTE), *ARGS, "--out", str(cut_path)],
                         stdout=subprocess.DEVNULL, stderr=subprocess.DEVNULL)
    deadline = time.time() + 120
    while n_frames(cut_path) < 10 and time.time() < deadline and p.poll() is None:
        time.sleep(0.05)
    assert p.poll() is None, "the run finished before it could be killed"
    os.kill(p.pid, signal.SIGKILL)
    p.wait()
    killed = read(cut_path)  # readable after the kill
    assert not killed["complete"] and 10 <= len(killed["t"]) < len(ref["t"])
    assert os.path.exists(str(cut_path) + ".ckpt.h5")     # the copy kept by the checkpoint

    r = run_yade(CHUTE, ["--out", str(cut_path), "--resume"], timeout=180)
    assert r.returncode == 0, r.stderr
    res = read(cut_path)
    assert res["complete"] and res["resumes"] == 1
    assert len(res["t"]) == len(ref["t"]) and np.array_equal(res["t"], ref["t"])
    assert np.array_equal(res["ts"], ref["ts"])
    # single-threaded YADE is deterministic, and the checkpoint restores the exact state
    assert np.allclose(res["pos"], ref["pos"], atol=1e-9)
    assert np.array_equal(res["off"], ref["off"])
    assert not os.path.exists(str(cut_path) + ".ckpt.yade.gz")
    assert not os.path.exists(str(cut_path) + ".ckpt.h5")

    # resuming a complete run changes nothing
    r = run_yade(CHUTE, ["--out", str(cut_path), "--resume"], timeout=60)
    assert r.returncode == 0 and "already complete" in " ".join(script_stderr_lines(r.stderr))
    assert np.array_equal(read(cut_path)["t"], ref["t"])
