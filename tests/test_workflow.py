"""The study as a Snakemake workflow (workflow/Snakefile).

(a) a dry run of the default (paper) config plans every step; (b) the tiny config (64 spheres)
runs end to end with the local executor into a tmp directory and writes the report, (c) in
one study that is killed (SIGKILL to snakemake's process group) after its first job finished
and started again: it finishes without redoing finished jobs; (d) the SLURM profile parses (dry run with
snakemake-executor-plugin-slurm, in a venv of its own: the plugin needs numpy >= 2, which the
project's Debian-numpy .venv must not get)."""
from __future__ import annotations

import os
import re
import shutil
import signal
import subprocess
import sys
import time
from pathlib import Path

import pytest

from conftest import cores_share
from contract import commands

ROOT = Path(__file__).resolve().parents[1]
SNAKEFILE = ROOT / "workflow" / "Snakefile"
CONFIG = ROOT / "workflow" / "config"
SLURM_PROFILE = ROOT / "workflow" / "profiles" / "slurm"
SNAKEMAKE_VERSION = "9.27.1"          # as tools/setup.sh
SLURM_PLUGIN_VERSION = "2.8.0"


def _snakemake_cmd() -> list[str]:
    r = subprocess.run([sys.executable, "-c", "import snakemake"], capture_output=True)
    if r.returncode != 0:       # not set up yet: install it as tools/setup.sh does
        inst = subprocess.run([sys.executable, "-m", "pip", "install", "-q", f"snakemake=={SNAKEMAKE_VERSION}"],
                              capture_output=True, text=True)
        if inst.returncode != 0:
            pytest.skip(f"snakemake cannot be installed: {inst.stderr.strip()[-500:]}")
    return [sys.executable, "-m", "snakemake"]


@pytest.fixture(scope="module")
def smk() -> list[str]:
    return _snakemake_cmd()


@pytest.fixture(scope="module")
def dry(smk, tmp_path_factory):
    """dry(config, *extra, hide=()): a dry run (`-n --cores 2 --printshellcmds`) of `config` with
    `extra` arguments, LAMMPS and/or YADE hidden (_hidden); the tests that ask the same plan share
    one run, made once in a folder of its own."""
    made: dict = {}

    def run(config: str, *extra: str, hide: tuple[str, ...] = ()) -> subprocess.CompletedProcess:
        key = (config, extra, hide)
        if key not in made:
            where = tmp_path_factory.mktemp("dry")
            env = _hidden(where, lammps="lammps" in hide, yade="yade" in hide) if hide else None
            made[key] = _run(smk + _base(config, where) + ["-n", "--cores", "2", "--printshellcmds", *extra],
                             timeout=120, env=env)
        return made[key]
    return run


# the config files each make target gives (the Makefile): the whole study layers the thick layers on
CONFIG_FILES = {"default": ["default", "thick"], "cross": ["core", "cross"]}


def _base(config: str, workdir: Path) -> list[str]:
    files = [str(CONFIG / f"{c}.yaml") for c in CONFIG_FILES.get(config, [config])]
    return ["-s", str(SNAKEFILE), "--configfile", *files, "--directory", str(workdir)]


def _job_stats(text: str) -> dict[str, int]:
    """The 'Job stats' table of a snakemake log: {rule: count}."""
    stats, on = {}, False
    for line in text.splitlines():
        if line.startswith("Job stats"):
            on, stats = True, {}
            continue
        if on:
            m = re.match(r"^(\w+)\s+(\d+)$", line.strip())
            if m:
                stats[m.group(1)] = int(m.group(2))
            elif stats and not line.strip():
                on = False
    return stats


def _run(cmd, **kw) -> subprocess.CompletedProcess:
    return subprocess.run(cmd, cwd=ROOT, capture_output=True, text=True, **kw)


def _jobs(text: str) -> list[tuple[str, dict[str, str], dict[str, str]]]:
    """The jobs a dry run lists: (rule, wildcards, resources) each."""
    def pairs(m):
        return dict(kv.split("=", 1) for kv in m.group(1).split(", ")) if m else {}
    jobs = []
    for block in re.split(r"\n(?=\[[A-Z][a-z]{2} [A-Z][a-z]{2} )", text):
        m = re.search(r"^(?:local)?rule (\w+):", block, re.M)
        if m:
            jobs.append((m.group(1), pairs(re.search(r"^\s*wildcards: (.*)$", block, re.M)),
                         pairs(re.search(r"^\s*resources: (.*)$", block, re.M))))
    return jobs


def _runtime(jobs, rule: str, **wildcards) -> int:
    """resources.runtime of the one planned job of `rule` with these wildcards."""
    found = [int(res["runtime"]) for r, wc, res in jobs if r == rule and all(wc.get(k) == v for k, v in wildcards.items())]
    assert len(found) == 1, (rule, wildcards, found)
    return found[0]


def _engine_line(text: str) -> str:
    lines = [ln for ln in text.splitlines() if ln.startswith("soft engine: ")]
    assert len(lines) == 1, lines
    return lines[0]


# -- (a) ---------------------------------------------------------------------------------------

def test_dry_run_default_plans_every_step(dry):
    r = dry("default")
    assert r.returncode == 0, r.stdout + r.stderr
    stats = _job_stats(r.stdout + r.stderr)
    # soft_engine: auto, the engine it says; its files carry its tag, its folder its name
    engine = re.match(r"soft engine: (\w+) ", _engine_line(r.stdout + r.stderr)).group(1)
    t = "_" if engine == "yade" else f"_{engine}_"
    # 4 k values x (window + centre profile) + the edge profiles of 2e5, 3 closures, 3 soft
    # time-step maps (each divisor's run a job of its own: 3 x 6) and their summary, 2 thick layers x (seed, run, profile); the rest once (hard_soft_centre: the
    # hard run at the soft runs' θ, for the report and the stiffness map)
    # the error budget: soft_budget from the averaging map and the study engine's binary map (the
    # one binary map, which the time-step summary reads too)
    n_binary = 1
    assert stats == {"hard_window": 1, "continuum_window": 1, "soft_window": 4, "centre": 1,
                     "soft_profile": 6, "continuum_solve": 3, "dense_run": 1, "report": 1,
                     "acc_tc": 1, "acc_averaging": 1, "acc_binary": n_binary, "acc_soft_dt": 3,
                     "acc_soft_dt_run": 18, "acc_soft_dt_summary": 1, "acc_dem_stability": 1, "acc_stiffness": 1, "acc_continuum": 1,
                     "thick_seed": 2, "thick_run": 2, "thick_profile": 2, "hard_soft_centre": 1, "soft_budget": 1,
                     "all": 1, "total": 54 + n_binary}, stats
    out = r.stdout + r.stderr
    assert f"out/study-{engine}/window/window_soft{t}k2e5.json" in out and f"window_soft{t}k2e6.json" in out
    assert f"soft{t}k2e7_centre.json" in out and f"soft{t}k2e7_upper.json" not in out
    assert f"soft{t}k2e5_upper.json" in out
    assert "--theta-range 12 15" in out or "rule hard_window" in out


@pytest.mark.parametrize("config,n_soft,n_profiles", [("quick", 1, 3), ("tiny", 1, 3), ("core", 4, 6), ("cross", 7, 9)])
def test_dry_run_other_configs(dry, config, n_soft, n_profiles):
    r = dry(config)
    assert r.returncode == 0, r.stdout + r.stderr
    stats = _job_stats(r.stdout + r.stderr)
    assert stats.get("soft_window") == n_soft and stats.get("report") == 1, stats
    assert stats.get("hard_soft_centre") == 1, stats
    assert stats.get("soft_profile") == n_profiles, stats


def test_dry_run_on_lammps_with_yade_beside_it(dry):
    """soft_engine lammps: every soft step runs the LAMMPS chute into "_lammps" files; with
    cross_engine, YADE runs at the centre of the k it names and the report gets both."""
    r = dry("cross", "--config", "soft_engine=lammps")
    out = r.stdout + r.stderr
    assert r.returncode == 0, out
    stats = _job_stats(out)
    assert stats.get("soft_window") == 7 and stats.get("soft_profile") == 9 and stats.get("acc_engines_binary") == 2, stats
    assert "window_soft_lammps_k2e7.json" in out and "soft_lammps_k2e5_upper.json" in out
    assert "window_soft_k2e6.json" in out and "window_soft_k2e7.json" in out and "window_soft_k2e4.json" not in out
    assert "--engine lammps --k 2e7" in out and "--engine yade --k 2e5" in out
    assert "accuracy engines --soft" in out and "soft_k2e6_centre" in out
    r = dry("core", "--config", "soft_engine=liggghts")
    assert r.returncode != 0 and "soft_engine must be one of auto, yade, lammps" in r.stdout + r.stderr


# -- (b) and (c) --------------------------------------------------------------------------------
# One tiny study serves both: killed (SIGKILL to snakemake's process group) once its hard window
# has finished, then started again; it must finish without redoing what was done, and its
# outputs and Snakemake's records are then checked as those of a whole study.

def _outputs(out: Path) -> dict[str, float]:
    return {str(p.relative_to(out)): p.stat().st_mtime_ns for p in out.rglob("*")
            if p.is_file() and "runs" not in p.parts and "logs" not in p.parts}


@pytest.fixture(scope="module")
def tiny_study(smk, tmp_path_factory):
    """The tiny study killed after its hard window and resumed: (workdir, first log, second log,
    outputs before the resume, outputs after, seconds from the first start to the end)."""
    tmp_path = tmp_path_factory.mktemp("tiny_study")
    t0 = time.time()
    out = tmp_path / "study"
    logf = tmp_path / "first.log"
    # on YADE, named: the file names below are YADE's, and auto would take LAMMPS where it is installed
    cmd = smk + _base("tiny", tmp_path) + ["--cores", str(cores_share()), "--config", "out=study", "soft_engine=yade"]
    with open(logf, "w") as lf:
        p = subprocess.Popen(cmd, cwd=ROOT, stdout=lf, stderr=subprocess.STDOUT, start_new_session=True)
    try:
        deadline = time.time() + 300
        while time.time() < deadline and p.poll() is None:
            # the hard window finished (other first steps, e.g. thick_seed, may finish before it)
            if re.search(r"Finished jobid: \d+ \(Rule: hard_window\)", logf.read_text()):
                break
            time.sleep(0.2)
        assert p.poll() is None, "the workflow ended before it could be killed:\n" + logf.read_text()[-3000:]
        time.sleep(3)                           # the next steps (YADE runs) are under way
        done = re.findall(r"Finished jobid: \d+ \(Rule: (\w+)\)", logf.read_text())
        assert "hard_window" in done, logf.read_text()[-3000:]
        os.killpg(p.pid, signal.SIGKILL)
        p.wait(timeout=30)
    finally:
        if p.poll() is None:
            os.killpg(p.pid, signal.SIGKILL)
            p.wait()
    for _ in range(50):                          # the whole group (edchute, YADE) is gone
        if subprocess.run(["pgrep", "-g", str(p.pid)], capture_output=True).returncode != 0:
            break
        time.sleep(0.1)
    assert not (out / "report" / "index.html").exists()
    before = _outputs(out)
    first_log = logf.read_text()

    r = _run(smk + _base("tiny", tmp_path) + ["--unlock"], timeout=120)
    assert r.returncode == 0, r.stderr
    r = _run(cmd + ["--rerun-incomplete"], timeout=600)
    log = r.stdout + r.stderr
    assert r.returncode == 0, log[-5000:]
    return tmp_path, first_log, log, before, _outputs(out), time.time() - t0


def test_tiny_killed_and_resumed(tiny_study):
    tmp_path, _, log, before, after, _ = tiny_study
    out = tmp_path / "study"
    finished = {"window/window_hard.json", "window/window_hard.png"}
    assert finished <= set(before), before
    assert (out / "report" / "index.html").is_file()
    for f in finished:
        assert after[f] == before[f], f"{f} was redone"
    assert "rule hard_window" not in log, "the finished hard window was redone"
    stats = _job_stats(log)
    assert "hard_window" not in stats and stats.get("report") == 1, stats


def test_tiny_end_to_end(tiny_study):
    tmp_path, first_log, log, _, _, elapsed = tiny_study
    out = tmp_path / "study"
    html = (out / "report" / "index.html").read_text()
    for section in ("Steady window in θ", "Two basins", "Steadiness of every input",
                    "Accuracy and stability maps", "thick layers (Sec. VI)"):
        assert section in html, section
    for f in ("window/window_hard.json", "window/window_continuum.json", "window/window_soft_k5e4.json",
              "centre.json", "hard_dense.h5", "continuum/continuum_jr85.json",
              "profiles/soft_k5e4_centre.json", "accuracy/tc.json", "accuracy/stiffness.json",
              "hard_soft_centre.h5", "thick/thick_layers6.json", "report/map_tc.png"):
        assert (out / f).is_file(), f
    import json
    st = json.loads((out / "profiles" / "soft_k5e4_upper.json").read_text())
    assert st["status"] in ("ok", "none")
    if st["status"] == "ok":
        assert Path(tmp_path, st["profile"]).is_file()
    assert "steps (100%) done" in log
    # Snakemake's own records give the study's measured time: one job per step of the whole plan
    # (the first start planned every step; each finished once, before the kill or after it)
    sys.path.insert(0, str(ROOT / "workflow" / "scripts"))
    import study_times
    jobs = study_times.jobs_under(study_times.read_records(str(tmp_path / ".snakemake" / "metadata")),
                                  "study", str(tmp_path))
    planned = _job_stats(first_log)   # "all" is the target rule: no output, no record
    assert {j.rule for j in jobs} == {r for r, n in planned.items() if r not in ("total", "all") and n}, (jobs, planned)
    s = study_times.summary(jobs)
    assert s["jobs"] == planned["total"] - planned.get("all", 0), (s, planned)
    assert 0 < s["busy"] <= s["span"] <= elapsed + 5, s
    print(f"tiny study, killed and resumed: {elapsed:.0f} s (busy {s['busy']:.0f} s by Snakemake's records)")


# -- (d) ---------------------------------------------------------------------------------------

def _slurm_venv() -> Path:
    """A venv with snakemake and the SLURM executor plugin (kept between test runs)."""
    d = Path(os.environ.get("BUMPYCHUTE_SLURM_VENV",
                            Path(os.environ.get("XDG_CACHE_HOME", Path.home() / ".cache"))
                            / "bumpychute" / "snakemake-slurm-venv"))
    py = d / "bin" / "python"
    probe = [str(py), "-c", "import snakemake, snakemake_executor_plugin_slurm"]
    if py.exists() and subprocess.run(probe, capture_output=True).returncode == 0:
        return d
    shutil.rmtree(d, ignore_errors=True)
    d.parent.mkdir(parents=True, exist_ok=True)
    subprocess.run(["/usr/bin/python3", "-m", "venv", str(d)], check=True)
    inst = subprocess.run([str(py), "-m", "pip", "install", "-q", f"snakemake=={SNAKEMAKE_VERSION}",
                           f"snakemake-executor-plugin-slurm=={SLURM_PLUGIN_VERSION}"],
                          capture_output=True, text=True, timeout=600)
    if inst.returncode != 0:
        msg = inst.stderr.strip()[-800:]
        shutil.rmtree(d, ignore_errors=True)
        if re.search(r"(?i)network|connection|resolve|timed out|No matching distribution", msg):
            pytest.skip(f"snakemake-executor-plugin-slurm cannot be installed (no network?): {msg}")
        raise AssertionError(f"installing snakemake-executor-plugin-slurm failed:\n{msg}")
    return d


def test_slurm_profile_parses(tmp_path):
    venv = _slurm_venv()
    # YADE's estimates, named (auto takes LAMMPS where it is installed: test_runtime_estimates_per_engine)
    r = _run([str(venv / "bin" / "python"), "-m", "snakemake"] + _base("default", tmp_path)
             + ["--profile", str(SLURM_PROFILE), "-n", "--config", "soft_engine=yade"], timeout=300)
    log = r.stdout + r.stderr
    assert r.returncode == 0, log[-5000:]
    assert _job_stats(log).get("total") == 55, log[-3000:]
    # the per-k soft runtime estimates and the profile's per-rule resources are applied
    # k = 2e6, centre only: 1 round x 500 tau / 21 tau/min x 1.5 (soft_minutes in the Snakefile)
    # = 36 min; k = 2e5 with its edges: 2 rounds x 500 / 40 x 1.5 = 38 min
    assert re.search(r"wildcards: tag=_, k=2e6\n(?:.*\n){0,2}\s*resources:.*runtime=36\b", log), log[-3000:]
    assert re.search(r"wildcards: tag=_, k=2e5\n(?:.*\n){0,2}\s*resources:.*runtime=38\b", log), log[-3000:]
    assert re.search(r"rule report:(?:.|\n)*?mem_mb=8000", log), log[-3000:]
    # a time-step map's run: the map's estimate shared by divisor, 800 min x 140 / 290 + 5 = 391
    assert re.search(r"wildcards: k=2e7, div=140\n(?:.*\n){0,3}\s*resources:.*runtime=391\b", log), log[-3000:]


def test_a_cross_engine_step_at_the_centre_takes_one_core(dry):
    """The other engine runs one position: its window step must not hold both cores."""
    r = dry("cross", "--config", "soft_engine=lammps")
    out = r.stdout + r.stderr
    assert r.returncode == 0, out
    m = re.search(r"--engine yade --k 2e5 .*?--jobs (\d+) --positions (\w+(?: \w+)*)", out)
    assert m and m.group(1) == "1" and m.group(2) == "centre", out[-3000:]
    m = re.search(r"--engine lammps --k 2e5 .*?--jobs (\d+) --positions (\w+(?: \w+)*)", out)
    assert m and m.group(1) == "2" and m.group(2) == "lower centre upper", out[-3000:]


# -- (e) the soft engine: auto, its line, its estimates, its folder --------------------------------


@pytest.mark.parametrize("lammps,yade,chosen", [(True, True, "lammps"), (True, False, "lammps"),
                                                (False, True, "yade")])
def test_engine_auto_is_the_faster_one_installed(lammps, yade, chosen):
    assert commands.choose_soft_engine("auto", lammps=lammps, yade=yade) == chosen
    # a named engine is taken as named, installed or not
    for named in commands.SOFT_ENGINES:
        assert commands.choose_soft_engine(named, lammps=lammps, yade=yade) == named


def test_engine_auto_with_neither_installed_names_both():
    with pytest.raises(ValueError) as ex:
        commands.choose_soft_engine("auto", lammps=False, yade=False)
    msg = str(ex.value)
    assert "LAMMPS" in msg and "YADE" in msg and commands.LAMMPS_INSTALL in msg and commands.YADE_INSTALL in msg
    with pytest.raises(ValueError, match="auto, yade, lammps"):
        commands.choose_soft_engine("liggghts", lammps=True, yade=True)


def test_engine_line_says_which_and_why():
    assert (commands.soft_engine_line("auto", "lammps")
            == "soft engine: lammps (the faster one installed; soft_engine: yade to choose YADE)")
    assert commands.soft_engine_line("auto", "yade").startswith("soft engine: yade (the one installed; LAMMPS")
    assert commands.soft_engine_line("yade", "yade").startswith("soft engine: yade (soft_engine: yade;")


def test_engine_probes_look_where_they_are_told(tmp_path):
    assert not commands.yade_installed(path=str(tmp_path))
    fake = tmp_path / "yade"
    fake.write_text("#!/bin/sh\n")
    fake.chmod(0o755)
    assert commands.yade_installed(path=str(tmp_path))
    assert not commands.lammps_installed(python=str(tmp_path / "no-python"))
    assert commands.lammps_installed(python=sys.executable) == (
        subprocess.run([sys.executable, "-c", "from lammps import lammps"], capture_output=True).returncode == 0)


def _hidden(tmp_path: Path, lammps: bool = False, yade: bool = False) -> dict[str, str]:
    """The environment of a dry run on a machine without LAMMPS (a `lammps` module that fails to
    import, first on Debian python's path) and/or without YADE (a PATH without it)."""
    env = dict(os.environ)
    if lammps:
        shadow = tmp_path / "shadow" / "lammps"
        shadow.mkdir(parents=True)
        (shadow / "__init__.py").write_text('raise ImportError("LAMMPS hidden by the test")\n')
        env["PYTHONPATH"] = os.pathsep.join([str(shadow.parent), str(ROOT)] + [p for p in [env.get("PYTHONPATH")] if p])
    if yade:
        b = tmp_path / "bin"
        b.mkdir()
        for tool in ("bash", "sh"):
            (b / tool).symlink_to(shutil.which(tool))
        env["PATH"] = str(b)
    return env


def _installed(engine: str):
    if not commands.soft_engine_installed(engine):
        pytest.skip(f"{engine} is not installed")


@pytest.mark.parametrize("config,folder", [("quick", "study-quick"), ("core", "study-core")])
def test_dry_run_engine_auto_takes_lammps_and_says_so(dry, config, folder):
    _installed("lammps")
    _installed("yade")   # core's cross-check runs YADE beside it
    r = dry(config)
    out = r.stdout + r.stderr
    assert r.returncode == 0, out
    assert _engine_line(out) == "soft engine: lammps (the faster one installed; soft_engine: yade to choose YADE)"
    assert f"out/{folder}-lammps/window/window_soft_lammps_k2e5.json" in out and f"out/{folder}/" not in out


def test_dry_run_engine_auto_without_lammps_takes_yade(dry):
    _installed("yade")
    r = dry("quick", hide=("lammps",))
    out = r.stdout + r.stderr
    assert r.returncode == 0, out
    assert _engine_line(out).startswith("soft engine: yade (the one installed; LAMMPS")
    assert "out/study-quick-yade/window/window_soft_k2e5.json" in out and "_lammps" not in out
    # the core study's cross-check (cross.yaml) would need LAMMPS: refused before anything runs
    r = dry("cross", hide=("lammps",))
    assert r.returncode != 0 and "cross_engine runs lammps beside yade, and lammps is not installed" in r.stdout + r.stderr


def test_dry_run_engine_auto_without_yade_takes_lammps(dry):
    _installed("lammps")
    r = dry("quick", hide=("yade",))
    out = r.stdout + r.stderr
    assert r.returncode == 0, out
    assert _engine_line(out).startswith("soft engine: lammps (the faster one installed")
    assert "out/study-quick-lammps/window/window_soft_lammps_k2e5.json" in out


def test_dry_run_engine_auto_with_neither_stops_naming_both(dry):
    r = dry("quick", hide=("lammps", "yade"))
    out = r.stdout + r.stderr
    assert r.returncode != 0 and "neither LAMMPS" in out and "nor YADE" in out, out[-2000:]
    assert not [ln for ln in out.splitlines() if ln.startswith("soft engine: ")]


@pytest.mark.parametrize("engine", commands.SOFT_ENGINES)
def test_dry_run_engine_named_names_its_folder(dry, engine):
    """A named engine needs no probe and names the folder too."""
    r = dry("quick", "--config", f"soft_engine={engine}")
    out = r.stdout + r.stderr
    assert r.returncode == 0, out
    assert _engine_line(out).startswith(f"soft engine: {engine} (soft_engine: {engine};")
    assert f"out/study-quick-{engine}/window/window_hard.json" in out


def test_an_out_without_the_engine_is_kept(dry):
    """`out` without {soft_engine} is taken as given (it does not depend on which engine)."""
    r = dry("quick", "--config", "soft_engine=yade", "out=mine")
    out = r.stdout + r.stderr
    assert r.returncode == 0 and "mine/window/window_hard.json" in out and "study-quick" not in out, out[-2000:]


def test_runtime_estimates_per_engine(dry):
    """Each soft step's runtime is its own engine's: soft.tau_per_min[engine] (default.yaml)."""
    runs = {}
    for engine in commands.SOFT_ENGINES:
        r = dry("default", "--config", f"soft_engine={engine}")
        assert r.returncode == 0, r.stdout + r.stderr
        runs[engine] = _jobs(r.stdout + r.stderr)
    y, lam = runs["yade"], runs["lammps"]
    # k = 2e6, centre only: 1 round x 500 tau / rate x 1.5; k = 2e5 with its edges: 2 rounds
    assert _runtime(y, "soft_window", tag="_", k="2e6") == 36            # 500 / 21 x 1.5 = 35.7
    assert _runtime(y, "soft_window", tag="_", k="2e5") == 38            # 2 x 500 / 40 x 1.5 = 37.5
    assert _runtime(lam, "soft_window", tag="_lammps_", k="2e6") == 7    # 500 / 112 x 1.5 = 6.7
    assert _runtime(lam, "soft_window", tag="_lammps_", k="2e5") == 9    # 2 x 500 / 185 x 1.5 = 8.1
    assert _runtime(lam, "soft_window", tag="_lammps_", k="2e7") == 14   # 500 / 57 x 1.5 = 13.2
    # the thick layers (the study's engine): seed_tau 1200 at k = 2e5, 18 layers: rate x 12 / 18
    assert _runtime(y, "thick_seed", layers="18") == 68                 # 1200 / 26.7 x 1.5 = 67.5
    assert _runtime(lam, "thick_seed", layers="18") == 15               # 1200 / 123.3 x 1.5 = 14.6
    # the soft time-step map runs the study's engine: YADE's estimate (soft_dt_runtime_min) at the
    # engine's speed, shared out by divisor: 800 min x 8.4 / 57 x 140 / 290 + 5 = 61 on LAMMPS
    for k, div, y_min, l_min in (("2e7", "140", 391, 61), ("2e5", "10", 8, 5)):
        assert _runtime(y, "acc_soft_dt_run", k=k, div=div) == y_min
        assert _runtime(lam, "acc_soft_dt_run", k=k, div=div) == l_min


def test_runtime_of_the_cross_engine_step_is_its_engine(dry):
    """core.yaml + cross.yaml on LAMMPS with YADE beside it at 2e5: the YADE step gets YADE's estimate."""
    r = dry("cross", "--config", "soft_engine=lammps")
    assert r.returncode == 0, r.stdout + r.stderr
    jobs = _jobs(r.stdout + r.stderr)
    assert _runtime(jobs, "soft_window", tag="_", k="2e5") == 16           # 1 x 400 / 40 x 1.5 = 15
    assert _runtime(jobs, "soft_window", tag="_lammps_", k="2e5") == 7     # 2 x 400 / 185 x 1.5 = 6.5


def test_engine_rates_in_the_old_form_are_refused(dry):
    r = dry("quick", "--config", "soft_engine=yade", 'soft={"k": ["2e5"], "tau_per_min": {"2e5": 40}}')
    assert r.returncode != 0 and "soft.tau_per_min is per engine" in r.stdout + r.stderr


def test_engine_of_the_make_targets_folder(tmp_path):
    """`wf.py soft-engine` (the Makefile's folder name) is the Snakefile's choice."""
    wf = [sys.executable, str(ROOT / "workflow" / "scripts" / "wf.py"), "soft-engine"]
    env = dict(os.environ, PYTHONPATH=str(ROOT))
    r = subprocess.run(wf + ["yade"], capture_output=True, text=True, env=env)
    assert r.returncode == 0 and r.stdout.strip() == "yade"
    r = subprocess.run(wf, capture_output=True, text=True, env=env)
    assert r.returncode == 0 and r.stdout.strip() == commands.installed_soft_engine("auto")
    r = subprocess.run(wf, capture_output=True, text=True, env=_hidden(tmp_path, lammps=True, yade=True))
    assert r.returncode == 2 and "neither LAMMPS" in r.stderr


# -- (f) the error budget: each k's divisor and window planned from the maps ------------------------


def test_core_plans_its_soft_runs_from_the_maps(dry):
    """core.yaml states an error target: every soft window step waits for the plan and takes its
    k's planned options; the plan waits for the averaging map and the study engine's binary map,
    whose k include every soft k; the core has no cross-check unless cross.yaml is given."""
    r = dry("core", "--config", "soft_engine=lammps")
    out = r.stdout + r.stderr
    assert r.returncode == 0, out
    stats = _job_stats(out)
    assert stats.get("soft_budget") == 1 and stats.get("acc_binary") == 1 and stats.get("soft_window") == 4, stats
    assert "acc_engines" not in stats, stats
    assert "accuracy binary --engine lammps --k 2e4 2e5 2e6 2e7" in out
    assert re.search(r"analysis budget --averaging \S+/accuracy/averaging.json --binary \S+/accuracy/binary_lammps.json"
                     r" --k 2e4 2e5 2e6 2e7 --target 2 ", out), out[-3000:]
    for k in ("2e4", "2e5", "2e6", "2e7"):
        assert f"soft_plan.json per_k {k} run_args" in out, k


def test_an_error_target_with_fixed_counts_is_refused(dry):
    r = dry("core", "--config", "soft_engine=lammps",
            'soft={"k": ["2e5"], "error_target": 2, "run_args": "--block-length 40"}')
    assert r.returncode != 0 and "soft.run_args sets --block-length, which soft.error_target plans" in r.stdout + r.stderr


def test_wf_get_reads_a_value_keys_deep(tmp_path):
    """The soft window step reads its k's planned options with `wf.py get PLAN per_k K run_args`."""
    f = tmp_path / "plan.json"
    f.write_text('{"per_k": {"2e5": {"run_args": "--dt-divisor 10 --block-length 40"}}, "target_pct": 2}')
    wf = [sys.executable, str(ROOT / "workflow" / "scripts" / "wf.py"), "get", str(f)]
    r = subprocess.run(wf + ["per_k", "2e5", "run_args"], capture_output=True, text=True)
    assert r.returncode == 0 and r.stdout.strip() == "--dt-divisor 10 --block-length 40", r.stderr
    r = subprocess.run(wf + ["target_pct"], capture_output=True, text=True)
    assert r.stdout.strip() == "2"
    r = subprocess.run(wf + ["per_k", "2e7", "run_args"], capture_output=True, text=True)
    assert r.returncode != 0
