"""The LAMMPS chute on two MPI ranks (lammps_scripts/chute.py --ranks 2): its run file passes the
contract checks of one rank (the analysis reads it, every contact obeys Eq. 5), the contacts of
a state are the ones one rank finds in it, its first frames are the one-rank run's to round-off,
a kill and --continue give the frames of an uninterrupted run (on the same ranks bit for bit; on
one rank the frames before the checkpoint), a two-rank run's bulk profiles belong to the
ensemble of one-rank runs (a long test), and the YADE chute refuses --ranks in one line."""
import json
import os
import re
import shutil
import signal
import subprocess
import sys
import time
from pathlib import Path

import h5py
import numpy as np
import pytest

from contract import bulk, commands, physics, run_file
from soft import options
from test_lammps_chute import n_frames  # the frames a (live) run file holds

REPO = Path(__file__).resolve().parents[1]
CHUTE = REPO / "lammps_scripts" / "chute.py"
PYTHON = "/usr/bin/python3" if os.path.exists("/usr/bin/python3") else sys.executable
try:
    import lammps  # noqa: F401
    import mpi4py  # noqa: F401
    HAVE_MPI_LAMMPS = shutil.which("mpirun") is not None
except ImportError:
    HAVE_MPI_LAMMPS = False
needs_mpi = pytest.mark.skipif(not HAVE_MPI_LAMMPS, reason="LAMMPS, mpi4py or mpirun is not installed")

# a dense packing (the lattice settled at 5 degrees) that starts to flow at 20 degrees: many
# contacts per sphere, so two ranks sum some forces in another order than one
SCENE = ["--lx", "8", "--lz", "8", "--layers", "6", "--k", "2e5"]
SETTLE = [*SCENE, "--theta", "5", "--spin-up-ke", "0", "--t-start", "1", "--t-avg-start", "9", "--t-end", "10"]
FLOW = [*SCENE, "--theta", "20", "--t-avg-start", "0", "--t-end", "1", "--dt-snapshot", "0.05"]
# the kill-and-continue run of tests/test_lammps_chute.py (divisor 70: long enough to be killed)
KILL = ["--lx", "5", "--lz", "5", "--layers", "4", "--k", "2e5", "--dt-divisor", "70",
        "--t-start", "0.5", "--t-avg-start", "1.5", "--t-end", "5", "--checkpoint-every", "0.5"]
# the two runs part from round-off on, as chaotic trajectories do (docs/validation/engines.md,
# "The chute on several ranks", measured on this packing): over the first 0.25 time units they
# are still the same trajectory to well within these
ROUND_OFF_T, ROUND_OFF_POS, ROUND_OFF_VEL = 0.25, 1e-10, 1e-8


def run_chute(args, timeout=240, env=None):
    return subprocess.run([PYTHON, str(CHUTE), *map(str, args)], capture_output=True, text=True,
                          timeout=timeout, env=env)


def read(path):
    with h5py.File(path, "r", locking=False) as f:
        return {"attrs": dict(f.attrs), "t": f["snapshots/t"][()], "ts": f["timeseries/t"][()],
                "ke": f["timeseries/ke_per_particle"][()], "n_c": f["timeseries/n_contacts"][()],
                "pos": f["snapshots/pos_unwrapped"][()], "vel": f["snapshots/vel"][()],
                "off": f["contacts/frame_offset"][()],
                "c": {k: f["contacts"][k][()] for k in run_file.CONTACT_FIELDS}}


def frame_contacts(d, f):
    """Frame f's contacts in one order, each pair as (lower flowing index, higher): the rank that
    lists a pair and its order are the decomposition's, the contact is not."""
    lo, hi = d["off"][f], d["off"][f + 1]
    c = {k: v[lo:hi].copy() for k, v in d["c"].items()}
    swap = ~c["base"] & (c["i"] > c["j"])
    c["i"][swap], c["j"][swap] = c["j"][swap], c["i"][swap].copy()
    for k in ("branch", "force"):
        c[k][swap] *= -1
    key = np.lexsort((c["j"], c["base"], c["i"]))
    return {k: v[key] for k, v in c.items()}


@pytest.fixture(scope="module")
def flows(tmp_path_factory):
    """The flowing packing from one state on one rank and on two: (one, two) run files."""
    if not HAVE_MPI_LAMMPS:
        pytest.skip("LAMMPS, mpi4py or mpirun is not installed")
    d = tmp_path_factory.mktemp("lammps_ranks")
    init = d / "packing.h5"
    r = run_chute([*SETTLE, "--out", init])
    assert r.returncode == 0, r.stderr
    out = []
    for ranks in (1, 2):
        path = d / f"flow_{ranks}.h5"
        r = run_chute([*FLOW, "--init", init, "--ranks", ranks, "--out", path])
        assert r.returncode == 0, r.stderr
        assert len([ln for ln in r.stderr.splitlines() if "done:" in ln]) == 1, r.stderr  # rank 0 speaks
        out.append(path)
    return tuple(out)


@needs_mpi
def test_two_ranks_write_a_run_file_the_analysis_reads(flows, tmp_path):
    from analysis import schema
    run = schema.read_run(flows[1])
    a = run.attrs
    assert a["complete"] and a["ranks"] == 2 and a["threads"] == 1 and a["engine"].startswith("LAMMPS ")
    assert read(flows[0])["attrs"]["ranks"] == 1
    assert len(run.t) == 21 and np.allclose(run.t, 0.05 * np.arange(21), atol=a["dt"])
    assert not any(os.path.exists(str(flows[1]) + s) for s in (".ckpt.h5", ".ckpt.lammps.npz"))
    prof = tmp_path / "prof.h5"
    r = subprocess.run([str(REPO / ".venv" / "bin" / "python"), "-m", "analysis", "profiles",
                        str(flows[1]), "-o", str(prof)], capture_output=True, text=True, timeout=120, cwd=REPO)
    assert r.returncode == 0 and prof.exists(), r.stderr


@needs_mpi
def test_every_contact_of_two_ranks_satisfies_eq5(flows):
    run = run_file.read_run(flows[1])
    a, c = run.attrs, run.contacts
    br, F, ov, vn, meff, base = (c[k] for k in ("branch", "force", "overlap", "vn", "meff", "base"))
    assert len(ov) > 1000 and base.any() and (~base).any()
    assert np.all(ov > 0) and np.allclose(ov, 1 - np.linalg.norm(br, axis=1), rtol=0, atol=1e-12)
    assert np.abs(F - physics.eq5_force(br, vn, meff, a["k"], a["gamma"])).max() <= 1e-9 * a["k"] * ov.max()
    assert np.all(meff[base] == 1.0) and np.all(meff[~base] == 0.5)
    assert np.all(c["i"] < a["n_flow"]) and np.all(c["j"][base] < a["n_base"]) and np.all(c["i"][~base] != c["j"][~base])
    # each touching pair once in a frame, though a pair across two ranks is known to both
    d = read(flows[1])
    for f in range(len(run.t)):
        fc = frame_contacts(d, f)
        keys = np.stack([fc["i"], fc["j"], fc["base"]], axis=1)
        assert len(np.unique(keys, axis=0)) == len(keys), f


@needs_mpi
def test_the_contacts_of_a_state_are_the_ones_one_rank_finds(flows):
    one, two = read(flows[0]), read(flows[1])
    # t = 0 is the --init state on both: the same spheres, so the same contacts, to the bit
    assert np.array_equal(one["pos"][0], two["pos"][0]) and one["t"][0] == two["t"][0] == 0.0
    assert one["n_c"][0] == two["n_c"][0] == one["off"][1] == two["off"][1] > 100
    a, b = frame_contacts(one, 0), frame_contacts(two, 0)
    for k in ("i", "j", "base", "branch", "force", "overlap", "vn", "meff"):
        assert np.array_equal(a[k], b[k]), k


@needs_mpi
def test_the_first_frames_of_two_ranks_are_one_ranks_to_round_off(flows):
    one, two = read(flows[0]), read(flows[1])
    early = one["t"] <= ROUND_OFF_T + 1e-9
    assert early.sum() >= 5 and np.array_equal(one["t"], two["t"])
    assert np.abs(one["pos"][early] - two["pos"][early]).max() <= ROUND_OFF_POS
    assert np.abs(one["vel"][early] - two["vel"][early]).max() <= ROUND_OFF_VEL
    k, gamma = float(one["attrs"]["k"]), float(one["attrs"]["gamma"])
    for f in np.flatnonzero(early):  # the same contacts while the trajectories are the same
        a, b = frame_contacts(one, f), frame_contacts(two, f)
        assert np.array_equal(a["i"], b["i"]) and np.array_equal(a["j"], b["j"]), f
        # Eq. 5 of positions and velocities that agree to ROUND_OFF_POS and ROUND_OFF_VEL
        assert np.abs(a["force"] - b["force"]).max() <= 2 * (k * ROUND_OFF_POS + gamma * ROUND_OFF_VEL), f


CKPT = (".ckpt.h5", ".ckpt.lammps.npz")


@needs_mpi
def test_kill_and_continue_on_two_ranks(tmp_path):
    ref = tmp_path / "ref.h5"
    r = run_chute([*KILL, "--ranks", 2, "--out", ref])
    assert r.returncode == 0, r.stderr
    cut = tmp_path / "cut.h5"
    p = subprocess.Popen([PYTHON, str(CHUTE), *KILL, "--ranks", "2", "--out", str(cut)],
                         stdout=subprocess.DEVNULL, stderr=subprocess.DEVNULL)
    deadline = time.time() + 120
    while n_frames(cut) < 10 and time.time() < deadline and p.poll() is None:
        time.sleep(0.05)
    assert p.poll() is None, "the run finished before it could be killed"
    os.kill(p.pid, signal.SIGKILL)  # the process is mpirun (the script replaced itself): its ranks end too
    p.wait()
    with np.load(str(cut) + ".ckpt.lammps.npz") as z:  # rank 0 wrote the atoms of both ranks
        assert sorted(np.unique(z["rank"])) == [0, 1] and sorted(z["id"]) == list(range(1, len(z["id"]) + 1))
        kept = int(json.loads(str(z["tags"]))["n_frames"])  # the frames before that checkpoint
    other = tmp_path / "other.h5"  # the same checkpoint, continued on one rank
    for s in ("", *CKPT):
        shutil.copyfile(str(cut) + s, str(other) + s)
    want = read(ref)
    r = run_chute([*KILL, "--ranks", 2, "--out", cut, "--continue"])
    assert r.returncode == 0 and "resuming from its checkpoint" in r.stderr, r.stderr
    got = read(cut)
    assert got["attrs"]["complete"] and int(got["attrs"]["n_resumes"]) == 1 and got["attrs"]["ranks"] == 2
    # the same ranks hold the same atoms in the same order after the resume: the same run
    for key in ("t", "ts", "ke", "pos", "vel", "off"):
        assert np.array_equal(got[key], want[key]), key
    for key in run_file.CONTACT_FIELDS:
        assert np.array_equal(got["c"][key], want["c"][key]), key
    assert not any(os.path.exists(str(cut) + s) for s in CKPT)
    r = run_chute([*KILL, "--out", other, "--continue"])  # one rank
    assert r.returncode == 0 and "resuming from its checkpoint" in r.stderr, r.stderr
    got = read(other)
    assert got["attrs"]["complete"] and got["attrs"]["ranks"] == 1
    assert np.array_equal(got["t"], want["t"])
    assert np.array_equal(got["pos"][:kept], want["pos"][:kept]) and np.array_equal(got["off"][:kept + 1], want["off"][:kept + 1])


def one_error_line(r):
    lines = [ln for ln in r.stderr.splitlines() if ln.strip()]
    assert len(lines) == 1, r.stderr
    return lines[0]


@pytest.mark.parametrize("bad, code, says", [
    (["--ranks", "0"], 2, "--ranks must be >= 1"),
    (["--ranks", "two"], 2, "--ranks: invalid int value"),
])
def test_bad_ranks_are_one_line(tmp_path, bad, code, says):
    out = tmp_path / "x.h5"
    r = run_chute(["--lx", "5", "--lz", "5", "--layers", "4", *bad, "--out", out], timeout=60)
    assert r.returncode == code and says in one_error_line(r)
    assert list(tmp_path.iterdir()) == []


@needs_mpi
@pytest.mark.parametrize("launcher", [{"OMPI_COMM_WORLD_SIZE": "2"}, {"SLURM_STEP_NUM_TASKS": "4"}])
def test_ranks_under_an_mpi_launcher_is_refused(tmp_path, launcher):
    """The script starts mpirun itself; under a launcher of several processes it would start N
    ranks as many times."""
    out = tmp_path / "x.h5"
    r = run_chute(["--lx", "5", "--lz", "5", "--layers", "4", "--ranks", "2", "--out", out], timeout=60,
                  env=dict(os.environ, **launcher))
    assert r.returncode == 1 and "already runs under an MPI launcher" in one_error_line(r)
    assert list(tmp_path.iterdir()) == []


@needs_mpi
def test_ranks_in_a_one_task_job_step(tmp_path):
    """A workflow's `srun -n1` step (SLURM_STEP_NUM_TASKS=1) is no launcher of ranks: the chute
    starts its own."""
    out = tmp_path / "x.h5"
    r = run_chute(["--lx", "5", "--lz", "5", "--layers", "4", "--t-start", "0.2", "--t-avg-start", "0.5",
                   "--t-end", "1", "--ranks", "2", "--out", out], env=dict(os.environ, SLURM_STEP_NUM_TASKS="1"))
    assert r.returncode == 0, r.stderr
    assert read(out)["attrs"]["ranks"] == 2


def test_yade_refuses_ranks_in_one_line(tmp_path):
    from conftest import CHUTE as YADE_CHUTE, run_shim
    out = tmp_path / "x.h5"
    r = run_shim(YADE_CHUTE, ["--lx", "5", "--lz", "5", "--layers", "4", "--ranks", "2", "--out", str(out)])
    assert r.returncode == 2
    line = one_error_line(r)
    assert line == f"chute.py: error: {options.YADE_RANKS}"
    assert list(tmp_path.iterdir()) == []
    # a yade-batch table column of that name too
    with pytest.raises(options.OptionError, match="YADE chute runs in one process"):
        options.parse(options.table_argv({"ranks": 1, "out": str(out)}))


def test_the_chute_starts_its_ranks_under_quiet_unbound_mpirun():
    cmd = commands.lammps_chute(["--k", 1], 4, mpirun_flags=commands.chute_mpirun_flags(as_root=False))
    assert cmd[0] == "mpirun" and cmd[cmd.index("-np") + 1] == "4" and cmd[-3:-1] == [str(CHUTE), "--k"]
    assert "-q" in cmd and cmd[cmd.index("--bind-to") + 1] == "none" and "--allow-run-as-root" not in cmd
    assert cmd[cmd.index("--stdin") + 1] == "none"   # mpirun must not read the caller's stdin
    assert "--allow-run-as-root" in commands.chute_mpirun_flags(as_root=True)
    # the default command line is unchanged: one rank, no mpirun
    assert commands.lammps_chute(["--k", 1]) == [commands.LAMMPS_PYTHON, str(CHUTE), "--k", "1"]


def _planned_soft_steps(tmp_path, *layers: str) -> list[tuple[str, str, str]]:
    """(run args of the step's chutes, threads, resources) of every soft window and thick-layer
    step a dry run of the core study with the thick layers (on LAMMPS, YADE beside it) plans."""
    r = subprocess.run([sys.executable, "-c", "import snakemake"], capture_output=True)
    if r.returncode != 0:
        pytest.skip("snakemake is not installed (make setup)")
    cfg = REPO / "workflow" / "config"
    cmd = [sys.executable, "-m", "snakemake", "-s", str(REPO / "workflow" / "Snakefile"), "--configfile",
           str(cfg / "default.yaml"), str(cfg / "core.yaml"), str(cfg / "cross.yaml"), str(cfg / "thick.yaml"), *layers,
           "--config", "soft_engine=lammps", f"out={tmp_path / 'study'}", "-n", "-p", "--cores", "4"]
    r = subprocess.run(cmd, capture_output=True, text=True, timeout=180, cwd=REPO)
    assert r.returncode == 0, r.stdout[-2000:] + r.stderr[-2000:]
    steps = []
    for block in re.split(r"\n(?=\[[A-Z][a-z]{2} [A-Z][a-z]{2} )", r.stdout + r.stderr):
        if re.search(r"^rule (soft_window|thick_seed|thick_run):", block, re.M):
            shell = re.search(r"^Shell command: (.*)$", block, re.M).group(1)
            threads = re.search(r"^\s*threads: (\d+)", block, re.M)  # (not shown for 1)
            steps.append((shell, threads.group(1) if threads else "1",
                          re.search(r"^\s*resources: (.*)$", block, re.M).group(1)))
    assert steps
    return steps


def test_the_study_asks_lammps_steps_for_their_ranks(tmp_path):
    """soft.ranks: 2 gives every LAMMPS soft run --ranks 2 and its step a SLURM task per rank;
    the YADE cross-check stays one process; without it the plan is one rank as before."""
    layer = tmp_path / "ranks.yaml"
    layer.write_text("soft:\n  ranks: 2\n")
    for shell, threads, res in _planned_soft_steps(tmp_path, str(layer)):
        runs = 2 if "--jobs 2" in shell else 1
        # an MPI job to SLURM's executor: the command runs in the job, not in an `srun -n1` step
        assert "mpi=mpirun" in res
        if "--engine yade" in shell:
            assert "--ranks" not in shell and "tasks=1," in res and int(threads) == runs
        else:
            assert "--ranks 2" in shell and f"tasks={2 * runs}, cpus_per_task=1" in res and int(threads) == 2 * runs
    for shell, threads, res in _planned_soft_steps(tmp_path):
        assert "--ranks" not in shell and "tasks=1," in res and "mpi=" not in res


def test_help_names_ranks():
    r = run_chute(["--help"], timeout=60)
    assert r.returncode == 0 and "--ranks N" in r.stdout and "mpirun -np N" in r.stdout


# ---------------------------------------------------------------- long: the profiles
# the tiny scene of workflow/config/tiny.yaml in its energetic flow at 12.75 degrees (spin-up at 30
# degrees until KE/N = 50, then the window from t = 50 on): its slow fluctuations outlast a
# window's blocks, so the spread of independent runs (seeds), not block errors, is the yardstick
STAT = ["--lx", "5", "--lz", "5", "--layers", "4", "--k", "2e5", "--theta", "12.75", "--t-start", "50",
        "--t-avg-start", "50", "--t-end", "130", "--checkpoint-every", "100"]
ONE_RANK_SEEDS, TWO_RANK_SEED = tuple(range(1, 9)), 9
T_995_7DOF = 3.499  # Student's t, two-sided 99 %, 7 degrees of freedom (8 seeds)


@needs_mpi
def test_one_and_two_ranks_give_the_same_profiles(tmp_path):
    """A run on two ranks belongs to the ensemble of one-rank runs of other seeds: its bulk means
    of nu, v_x, T and P (profiles of analysis profiles, over the bulk strips) and its window's
    KE/N are within Student's t (99 %) of the one-rank runs' mean and spread."""
    from analysis import schema
    from analysis.estimators.profiles import profiles_from_run

    def bulk_means(ranks, seed):
        path = tmp_path / f"run_{ranks}_{seed}.h5"
        r = run_chute([*STAT, "--seed", seed, "--ranks", ranks, "--out", path], timeout=900)
        assert r.returncode == 0, r.stderr
        prof = profiles_from_run(schema.read_run(path))
        c = prof.groups["coarse"].data
        lo, hi = bulk.bulk_range(prof.attrs["surface_height"])
        sel = (c["y"] >= lo) & (c["y"] <= hi)
        assert sel.sum() >= 4
        d = read(path)
        return {**{q: float(np.mean(c[q][sel])) for q in ("nu", "vx", "T", "P")},
                "ke": float(d["ke"][d["ts"] >= 50].mean())}

    ones = [bulk_means(1, s) for s in ONE_RANK_SEEDS]
    two = bulk_means(2, TWO_RANK_SEED)
    m = len(ones)
    for q in two:
        x = np.array([o[q] for o in ones])
        t = (two[q] - x.mean()) / (x.std(ddof=1) * np.sqrt(1 + 1 / m))
        assert abs(t) <= T_995_7DOF, (q, two[q], x)


@needs_mpi
def test_a_parent_that_is_an_mpi_singleton_starts_the_ranks(tmp_path):
    """A python that called MPI_Init (here mpi4py; a LAMMPS instance does the same) leaves
    OpenMPI's variables to its children: the chute's mpirun must not run under them."""
    out = tmp_path / "s.h5"
    code = ("from mpi4py import MPI\nimport subprocess, sys\n"
            f"r = subprocess.run([{PYTHON!r}, {str(CHUTE)!r}, '--lx', '5', '--lz', '5', '--layers', '4', "
            "'--t-start', '0.5', '--t-avg-start', '1', '--t-end', '2', '--ranks', '2', "
            f"'--out', {str(out)!r}], capture_output=True, text=True)\n"
            "sys.stderr.write(r.stderr)\nsys.exit(r.returncode)\n")
    r = subprocess.run([PYTHON, "-c", code], capture_output=True, text=True, timeout=240)
    assert r.returncode == 0, r.stderr
    assert read(out)["attrs"]["ranks"] == 2


def test_mpirun_gets_no_mpi_variables_of_its_parent():
    from soft.lammps import ranks
    env = ranks.launch_environment({"PATH": "/usr/bin", "OMPI_MCA_ess": "singleton", "PMIX_RANK": "0",
                                    "OPAL_PREFIX": "/usr", "HOME": "/root"})
    assert env == {"PATH": "/usr/bin", "HOME": "/root"}
