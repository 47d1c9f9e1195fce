"""chute.py --resume after a SIGKILL: the same frames (count and times) as an uninterrupted run.
The kills are the chute's own --kill-at (SIGKILL at a series row): the same instant on any machine."""
import os
import shutil
import signal

import h5py
import numpy as np
import pytest

from conftest import CHUTE, needs_yade, run_shim, run_yade, script_stderr_lines

pytestmark = needs_yade
ARGS = ["--lx", "5", "--lz", "5", "--layers", "4", "--k", "2e5", "--t-start", "0.5",
        "--t-avg-start", "1.5", "--t-end", "8", "--checkpoint-every", "0.5"]
KILL = ["--kill-at", "4.2"]   # between the checkpoints at 4 and 4.5, 25 frames in


def read(path):
    with h5py.File(path, "r") as f:
        return {"complete": bool(f.attrs["complete"]), "resumes": int(f.attrs["n_resumes"]),
                "wall": float(f.attrs["wall_seconds"]),
                "t": f["snapshots/t"][()], "ts": f["timeseries/t"][()],
                "pos": f["snapshots/pos"][()], "off": f["contacts/frame_offset"][()]}


@pytest.fixture(scope="module")
def reference(tmp_path_factory):
    """One uninterrupted run with ARGS (and progress lines, which change no data): the reference
    of the resumed runs and the --init source of the warm starts below. (path, its stderr)."""
    path = tmp_path_factory.mktemp("reference") / "ref.h5"
    r = run_yade(CHUTE, [*ARGS, "--progress-every", "0.05", "--out", str(path)], timeout=180)
    assert r.returncode == 0, r.stderr
    return path, r.stderr


def test_progress_lines_give_eta_and_ke(reference):
    progress = [l for l in script_stderr_lines(reference[1]) if "steps/s" in l]
    assert progress and all("ETA" in l and "KE/N" in l for l in progress)


@pytest.mark.parametrize("run_file_deleted", [False, True])
def test_resume_after_kill_gives_the_same_frames(tmp_path, reference, run_file_deleted):
    """run_file_deleted: as snakemake does to a failed or incomplete job's outputs; the checkpoint
    and the run file's copy it kept are enough to resume."""
    cut_path = tmp_path / "cut.h5"
    ref = read(reference[0])

    r = run_yade(CHUTE, [*ARGS, *KILL, "--out", str(cut_path)], timeout=180)
    assert r.returncode == -signal.SIGKILL, r.stderr
    killed = read(cut_path)  # readable after the kill
    assert not killed["complete"] and 10 <= len(killed["t"]) < len(ref["t"])
    assert killed["wall"] > 0   # each checkpoint records the wall time so far
    assert os.path.exists(str(cut_path) + ".ckpt.h5")     # the copy kept by the checkpoint
    if run_file_deleted:
        os.remove(cut_path)

    r = run_yade(CHUTE, ["--out", str(cut_path), "--resume"], timeout=180)
    assert r.returncode == 0, r.stderr
    res = read(cut_path)
    assert res["complete"] and res["resumes"] == 1
    assert res["wall"] > killed["wall"]   # the session before the kill still counts
    assert len(res["t"]) == len(ref["t"]) and np.array_equal(res["t"], ref["t"])
    assert np.array_equal(res["ts"], ref["ts"])
    # single-threaded YADE is deterministic, and the checkpoint restores the exact state
    assert np.allclose(res["pos"], ref["pos"], atol=1e-9)
    assert np.array_equal(res["off"], ref["off"])
    assert not os.path.exists(str(cut_path) + ".ckpt.yade.gz")
    assert not os.path.exists(str(cut_path) + ".ckpt.h5")

    if run_file_deleted:
        return
    # resuming a complete run changes nothing
    r = run_yade(CHUTE, ["--out", str(cut_path), "--resume"], timeout=60)
    assert r.returncode == 0 and "already complete" in " ".join(script_stderr_lines(r.stderr))
    assert np.array_equal(read(cut_path)["t"], ref["t"])


# --until-steady: the spin-up switch, the criterion's rows and the window it opens must survive
# a kill; one kill before the window opens (after the first checks at t = 2.5) and one after.
# Divisor 70: at the default 15 a few velocity components of the frames after a resume came out
# one ulp off the uninterrupted run's (positions, contacts and forces the same to the bit); at 70
# the whole file is the same, and this test asks for that
US_ARGS = ["--lx", "5", "--lz", "5", "--layers", "4", "--k", "2e5", "--dt-divisor", "70", "--spin-up-ke", "0",
           "--t-start", "0.5", "--until-steady", "--dt-series", "0.1", "--steady-window", "2",
           "--steady-tol", "0.1", "--steady-z", "1e3", "--block-length", "1", "--n-blocks", "2", "--t-max", "20",
           "--checkpoint-every", "0.5"]
SAME_ATTRS = ("t_switch", "ke_at_switch", "t_steady", "t_avg_start", "t_end", "steady_verdict",
              "steady_t_check", "steady_ke_mean", "steady_ke_drift", "steady_ke_drift_err",
              "steady_vx_mean", "steady_vx_drift", "steady_vx_drift_err", "protocol", "n_steps",
              "complete", "stop_reason")


def everything(path):
    out = {}
    with h5py.File(path, "r") as f:
        f.visititems(lambda name, o: out.__setitem__(name, o[()]) if isinstance(o, h5py.Dataset) else None)
        return out, dict(f.attrs)


def root_attrs(path):
    with h5py.File(path, "r") as f:
        return dict(f.attrs)


def killed(args, timeout=180):
    """The chute run with `args` (ending in --kill-at): it must have died of its SIGKILL."""
    r = run_yade(CHUTE, args, timeout=timeout)
    assert r.returncode == -signal.SIGKILL, r.stderr


def test_until_steady_resume_after_kills_gives_the_same_file(tmp_path):
    ref_path, cut_path = tmp_path / "ref.h5", tmp_path / "cut.h5"
    r = run_yade(CHUTE, [*US_ARGS, "--out", str(ref_path)], timeout=180)
    assert r.returncode == 0, r.stderr
    ref, ref_a = everything(ref_path)
    t1, t2 = 3.0, ref_a["t_avg_start"] + 0.75     # after the first checks at 2.5; in the window
    assert t1 + 0.5 < ref_a["t_avg_start"] < ref_a["t_end"] - 1, "no checkpoint between the kills and the window"

    killed([*US_ARGS, "--out", str(cut_path), "--kill-at", str(t1)])
    a = root_attrs(cut_path)
    assert not a["complete"] and np.isnan(a["t_avg_start"])   # killed before the window opened
    killed(["--out", str(cut_path), "--resume", "--kill-at", str(t2)])
    a = root_attrs(cut_path)
    assert not a["complete"] and a["t_avg_start"] == ref_a["t_avg_start"]  # ... and after
    r = run_yade(CHUTE, ["--out", str(cut_path), "--resume"], timeout=180)
    assert r.returncode == 0, r.stderr

    res, res_a = everything(cut_path)
    assert res_a["n_resumes"] == 2
    for k in SAME_ATTRS:
        assert res_a[k] == ref_a[k] or (k in ("t_steady",) and np.isnan(ref_a[k])), k
    assert sorted(res) == sorted(ref)
    for name in ref:  # single-threaded YADE is deterministic and the checkpoint exact ...
        if name.startswith("contacts/") and name != "contacts/frame_offset":
            continue  # ... but a loaded collider lists a frame's contacts in another order
        assert np.array_equal(res[name], ref[name]), name
    off = ref["contacts/frame_offset"]
    for f in range(len(off) - 1):  # the same contacts in each frame
        s = slice(off[f], off[f + 1])
        ordered = [np.lexsort((d["contacts/base"][s], d["contacts/j"][s], d["contacts/i"][s]))
                   for d in (res, ref)]
        for name in ("i", "j", "base", "branch", "force", "overlap", "vn", "meff"):
            a_, b_ = (d["contacts/" + name][s][o] for d, o in zip((res, ref), ordered))
            assert np.array_equal(a_, b_), (f, name)


def test_continue_resumes_the_same_run_and_restarts_a_changed_one(tmp_path):
    """--continue (for workflow steps): a killed run with the same options goes on from its
    checkpoint; one whose options changed is started again; a finished one is left alone."""
    ref_path, cut_path = tmp_path / "ref.h5", tmp_path / "cut.h5"
    r = run_yade(CHUTE, [*ARGS, "--continue", "--out", str(ref_path)], timeout=180)   # nothing there yet
    assert r.returncode == 0, r.stderr
    assert "no run to continue" in " ".join(script_stderr_lines(r.stderr))
    ref = read(ref_path)
    before = os.stat(ref_path).st_mtime_ns
    r = run_yade(CHUTE, [*ARGS, "--continue", "--out", str(ref_path)], timeout=60)
    assert r.returncode == 0 and "nothing to do" in " ".join(script_stderr_lines(r.stderr))
    assert os.stat(ref_path).st_mtime_ns == before

    killed([*ARGS, "--continue", "--out", str(cut_path), *KILL])
    r = run_yade(CHUTE, [*ARGS, "--continue", "--out", str(cut_path)], timeout=180)
    assert r.returncode == 0, r.stderr
    assert "resuming from its checkpoint" in " ".join(script_stderr_lines(r.stderr))
    res = read(cut_path)
    assert res["complete"] and res["resumes"] == 1 and np.array_equal(res["t"], ref["t"])

    changed = [*ARGS[:ARGS.index("--k")], "--k", "3e5", *ARGS[ARGS.index("--k") + 2:]]
    os.remove(cut_path)
    killed([*ARGS, "--continue", "--out", str(cut_path), *KILL])
    r = run_yade(CHUTE, [*changed, "--continue", "--out", str(cut_path)], timeout=180)
    assert r.returncode == 0, r.stderr
    line = " ".join(script_stderr_lines(r.stderr))
    assert "options changed" in line and "--k 200000.0 -> 300000.0" in line
    with h5py.File(cut_path, "r") as f:
        assert f.attrs["k"] == 3e5 and int(f.attrs["n_resumes"]) == 0 and bool(f.attrs["complete"])
    assert not os.path.exists(str(cut_path) + ".ckpt.yade.gz")


def test_continue_excludes_resume_and_overwrite(tmp_path):
    """Checked with the options, before YADE is imported (under YADE: test_yade_chute_bad_input)."""
    for other in ("--resume", "--overwrite"):
        r = run_shim(CHUTE, [*ARGS, "--continue", other, "--out", str(tmp_path / "x.h5")], timeout=60)
        assert r.returncode == 2 and "--continue excludes" in " ".join(script_stderr_lines(r.stderr))


def test_continue_restarts_when_the_init_file_was_remade(tmp_path, reference):
    """The same --init name with another state (a workflow reran the step that makes it)."""
    src, out = tmp_path / "src.h5", tmp_path / "run.h5"
    warm = ARGS[:ARGS.index("--t-start")] + ARGS[ARGS.index("--t-start") + 2:]   # --init has no spin-up
    shutil.copyfile(reference[0], src)                     # remade below: a copy of its own
    killed([*warm, "--init", str(src), "--continue", "--out", str(out), *KILL])
    with h5py.File(src, "a") as f:    # the source remade: another final state
        f["final_state/vel"][0, 0] += 0.01
    r = run_yade(CHUTE, [*warm, "--init", str(src), "--continue", "--out", str(out)], timeout=180)
    assert r.returncode == 0, r.stderr
    assert "has another state" in " ".join(script_stderr_lines(r.stderr))
    with h5py.File(out, "r") as f:
        assert int(f.attrs["n_resumes"]) == 0 and bool(f.attrs["complete"])


def test_wall_clock_checkpoints_resume_to_the_same_frames(tmp_path, reference):
    """--checkpoint-wall: checkpoints between the simulated-time ones (here none fall inside
    the run) and a resume from one of them gives the uninterrupted run's frames (a checkpoint
    changes no state: the reference has its own, every 0.5)."""
    # a wall interval far below one time unit's wall time: every time unit is then due, on any machine
    args = [*ARGS[:ARGS.index("--checkpoint-every")], "--checkpoint-every", "100", "--checkpoint-wall", "0.001"]
    cut_path = tmp_path / "cut.h5"
    ref = read(reference[0])
    killed([*args, "--out", str(cut_path), *KILL])
    assert os.path.exists(str(cut_path) + ".ckpt.yade.gz")
    with h5py.File(str(cut_path) + ".ckpt.h5", "r") as f:   # a checkpoint taken after the start
        assert f["timeseries/t"].shape[0] > 1
    r = run_yade(CHUTE, ["--out", str(cut_path), "--resume"], timeout=180)
    assert r.returncode == 0, r.stderr
    res = read(cut_path)
    assert res["resumes"] == 1 and np.array_equal(res["t"], ref["t"])
    assert np.allclose(res["pos"], ref["pos"], atol=1e-9)


def test_continue_takes_the_same_init_file_however_spelled(tmp_path, reference):
    src, out, link = reference[0], tmp_path / "run.h5", tmp_path / "link.h5"
    warm = ARGS[:ARGS.index("--t-start")] + ARGS[ARGS.index("--t-start") + 2:]
    link.symlink_to(src)
    killed([*warm, "--init", str(link), "--continue", "--out", str(out), *KILL])
    r = run_yade(CHUTE, [*warm, "--init", str(src), "--continue", "--out", str(out)], timeout=180)
    assert r.returncode == 0, r.stderr
    assert "resuming from its checkpoint" in " ".join(script_stderr_lines(r.stderr))
