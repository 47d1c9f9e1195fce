"""The LAMMPS chute (lammps_scripts/chute.py) on a tiny scene: its run file is a §2 run file the
analysis reads, every exported contact obeys Eq. 5, a SIGKILL and --continue give the frames of
an uninterrupted run, and bad input or a missing LAMMPS give one line and no file."""
import os
import signal
import subprocess
import sys
import time
from pathlib import Path

import h5py
import numpy as np
import pytest

from contract import physics, run_file

REPO = Path(__file__).resolve().parents[1]
CHUTE = REPO / "lammps_scripts" / "chute.py"
PYTHON = "/usr/bin/python3" if os.path.exists("/usr/bin/python3") else sys.executable
try:
    import lammps  # noqa: F401
    HAVE_LAMMPS = True
except ImportError:
    HAVE_LAMMPS = False
needs_lammps = pytest.mark.skipif(not HAVE_LAMMPS, reason="LAMMPS's python module is not installed")

# divisor 70: long enough to be killed in the middle (as the YADE resume test)
ARGS = ["--lx", "5", "--lz", "5", "--layers", "4", "--k", "2e5", "--dt-divisor", "70",
        "--t-start", "0.5", "--t-avg-start", "1.5", "--t-end", "8", "--checkpoint-every", "0.5"]


def run_chute(args, timeout=120, env=None):
    return subprocess.run([PYTHON, str(CHUTE), *args], capture_output=True, text=True,
                          timeout=timeout, env=env)


@pytest.fixture(scope="module")
def reference(tmp_path_factory):
    """One uninterrupted tiny run: the run file of the contract tests and the reference of the
    kill-and-continue test."""
    if not HAVE_LAMMPS:
        pytest.skip("LAMMPS's python module is not installed")
    path = tmp_path_factory.mktemp("lammps_ref") / "ref.h5"
    r = run_chute([*ARGS, "--out", str(path)])
    assert r.returncode == 0, r.stderr
    return path


def read(path):
    with h5py.File(path, "r", locking=False) as f:
        return {"attrs": dict(f.attrs), "t": f["snapshots/t"][()], "ts": f["timeseries/t"][()],
                "ke": f["timeseries/ke_per_particle"][()], "pos": f["snapshots/pos"][()],
                "vel": f["snapshots/vel"][()], "off": f["contacts/frame_offset"][()],
                "force": f["contacts/force"][()]}


@needs_lammps
def test_run_file_is_read_by_the_analysis(reference, tmp_path):
    from analysis import schema
    run = schema.read_run(reference)
    a = run.attrs
    assert a["engine"].startswith("LAMMPS ") and a["complete"]
    assert a["gamma"] == pytest.approx(physics.gamma_from_e(a["k"], a["e"]), rel=1e-12)
    assert a["dt"] == pytest.approx(physics.t_col(a["k"], a["gamma"]) / 70, rel=1e-12)
    assert len(run.t) == 66 and np.allclose(run.t, 1.5 + 0.1 * np.arange(66), atol=a["dt"])
    assert not any(os.path.exists(str(reference) + s) for s in (".ckpt.h5", ".ckpt.lammps.npz"))
    prof = tmp_path / "prof.h5"
    r = subprocess.run([str(REPO / ".venv" / "bin" / "python"), "-m", "analysis", "profiles",
                        str(reference), "-o", str(prof)], capture_output=True, text=True,
                       timeout=120, cwd=REPO)
    assert r.returncode == 0, r.stderr
    assert prof.exists()


@needs_lammps
def test_every_contact_satisfies_eq5(reference):
    run = run_file.read_run(reference)
    a, c = run.attrs, run.contacts
    br, F, ov, vn, meff, base = (c[k] for k in ("branch", "force", "overlap", "vn", "meff", "base"))
    assert len(ov) > 20 and base.any() and (~base).any(), "the run should have both contact kinds"
    dist = np.linalg.norm(br, axis=1)
    assert np.all(ov > 0) and np.allclose(ov, 1 - dist, rtol=0, atol=1e-12)
    expected = physics.eq5_force(br, vn, meff, a["k"], a["gamma"])
    assert np.abs(F - expected).max() <= 1e-9 * a["k"] * ov.max()
    assert np.all(meff[base] == 1.0) and np.all(meff[~base] == 0.5)
    # i is a flowing sphere, j a base index (base) or another flowing sphere
    assert np.all(c["i"] < a["n_flow"]) and np.all(c["j"][base] < a["n_base"])
    assert np.all(c["i"][~base] != c["j"][~base])


@needs_lammps
def test_series_rows_match_the_frames(reference):
    d = read(reference)
    k = int(np.flatnonzero(np.isclose(d["ts"], d["t"][5], atol=1e-6))[0])
    v = d["vel"][5]
    assert d["ke"][k] == pytest.approx(0.5 * np.sum(v ** 2) / len(v), rel=1e-12)


def n_frames(path):
    try:
        with h5py.File(path, "r", locking=False) as f:
            return f["snapshots/t"].shape[0]
    except (OSError, KeyError):
        return 0


@needs_lammps
def test_kill_and_continue_gives_the_same_frames(reference, tmp_path):
    ref = read(reference)
    cut = tmp_path / "cut.h5"
    p = subprocess.Popen([PYTHON, str(CHUTE), *ARGS, "--out", str(cut)],
                         stdout=subprocess.DEVNULL, stderr=subprocess.DEVNULL)
    deadline = time.time() + 60
    while n_frames(cut) < 10 and time.time() < deadline and p.poll() is None:
        time.sleep(0.05)
    assert p.poll() is None, "the run finished before it could be killed"
    os.kill(p.pid, signal.SIGKILL)
    p.wait()
    # a kill may land inside a write (frames are written ten at a time) and damage the live file:
    # the resume never trusts it and starts from the checkpoint's copy (contract/run_file.py)
    try:
        killed = read(cut)
    except OSError:
        killed = None
    if killed is not None:
        assert not killed["attrs"]["complete"] and 10 <= len(killed["t"]) < len(ref["t"])
    assert os.path.exists(str(cut) + ".ckpt.lammps.npz")
    r = run_chute([*ARGS, "--out", str(cut), "--continue"])
    assert r.returncode == 0, r.stderr
    assert "resuming from its checkpoint" in r.stderr
    res = read(cut)
    assert res["attrs"]["complete"] and int(res["attrs"]["n_resumes"]) == 1
    # one process, no atom sorting, the checkpoint restores the atoms bit for bit: the same run
    for key in ("t", "ts", "ke", "pos", "vel", "off", "force"):
        assert np.array_equal(res[key], ref[key]), key
    assert not os.path.exists(str(cut) + ".ckpt.lammps.npz")
    r = run_chute([*ARGS, "--out", str(cut), "--continue"])
    assert r.returncode == 0 and "finished" in r.stderr


@needs_lammps
def test_kill_at_dies_at_that_row_and_the_resume_goes_on(reference, tmp_path):
    """--kill-at T (docs/data-format.md §4.5): SIGKILL at the first series row at or after T,
    that row unwritten; the file holds what the checkpoint before T left, and --resume without
    the option ends with the uninterrupted run's data."""
    ref = read(reference)
    cut = tmp_path / "cut.h5"
    r = run_chute([*ARGS, "--out", str(cut), "--kill-at", "4.2"])
    assert r.returncode == -signal.SIGKILL, r.stderr
    killed = read(cut)
    assert not killed["attrs"]["complete"]
    dt = float(killed["attrs"]["dt"])     # series times are within dt/2 of their nominal times
    assert 4.0 - dt < killed["ts"][-1] < 4.2 - 0.5 * dt      # up to the checkpoint at 4, not past 4.2
    r = run_chute(["--out", str(cut), "--resume"])
    assert r.returncode == 0, r.stderr
    res = read(cut)
    assert res["attrs"]["complete"] and int(res["attrs"]["n_resumes"]) == 1
    for key in ("t", "ts", "ke", "pos", "vel", "off", "force"):
        assert np.array_equal(res[key], ref[key]), key


def one_error_line(r):
    lines = [l for l in r.stderr.splitlines() if l.strip()]
    assert len(lines) == 1, r.stderr
    return lines[0]


@pytest.mark.parametrize("bad, says", [
    (["--k", "-1"], "--k must be > 0"),
    (["--dt-divisor", "2"], "--dt-divisor must be >= 5"),
    (["--until-steady", "--t-end", "9"], "--until-steady excludes --t-end"),
    (["--init", "/nonexistent.h5"], "--init: no file"),
])
def test_bad_input_is_one_line_and_exit_2(tmp_path, bad, says):
    out = tmp_path / "x.h5"
    r = run_chute(["--lx", "5", "--lz", "5", "--layers", "4", *bad, "--out", str(out)], timeout=60)
    assert r.returncode == 2 and says in one_error_line(r)
    assert list(tmp_path.iterdir()) == []


@needs_lammps
def test_resume_of_a_yade_run_file_is_refused(tmp_path):
    out = tmp_path / "yade.h5"
    run_file.create(str(out), {"engine": "YADE 2023.02a"}, physics.base_positions(5, 5), 16)
    r = run_chute(["--out", str(out), "--resume"], timeout=60)
    assert r.returncode == 2 and "written by YADE 2023.02a" in one_error_line(r)


def test_missing_lammps_is_one_line_with_the_install_hint(tmp_path):
    fake = tmp_path / "fake"
    fake.mkdir()
    (fake / "lammps.py").write_text("raise ImportError('No module named lammps')\n")
    env = dict(os.environ, PYTHONPATH=str(fake))
    out = tmp_path / "run" / "x.h5"
    out.parent.mkdir()
    r = run_chute(["--lx", "5", "--lz", "5", "--layers", "4", "--out", str(out)], timeout=60, env=env)
    assert r.returncode == 1
    assert "apt-get install python3-lammps liblammps-dev" in one_error_line(r)
    assert list(out.parent.iterdir()) == []


def test_help_names_lammps_and_units():
    r = run_chute(["--help"], timeout=60)
    assert r.returncode == 0
    assert "LAMMPS" in r.stdout and "sqrt(d/g)" in r.stdout and "neighbor skin" in r.stdout
