"""Shared pytest fixtures: running YADE scripts, and one short real soft chute run.

`soft_run_file` (session scope) is the run file of a small, fast chute (64 flowing spheres,
k = 2e5); the analysis tests use it too.  Tests that need YADE are skipped only if the `yade`
executable is missing.
"""
from __future__ import annotations

import os
import shutil
import subprocess
from pathlib import Path
from typing import Sequence

import pytest

REPO = Path(__file__).resolve().parents[1]
YADE_SCRIPTS = REPO / "yade_scripts"  # the YADE commands (shims of soft/yade/)
CHUTE = YADE_SCRIPTS / "chute.py"

# the short chute: small and fast (about 2 s), with pair and base contacts in the window
SHORT_RUN_ARGS = ("--lx", "5", "--lz", "5", "--layers", "4", "--k", "2e5", "--t-start", "0.5",
                  "--t-avg-start", "1.5", "--t-end", "4", "--dt-snapshot", "0.1",
                  "--checkpoint-every", "1")

# lines YADE itself writes on stderr before running a script
YADE_BANNER = ("TCP python prompt", "Running script", "XMLRPC info provider", "Welcome to Yade",
               "Using python version")


def cores_share() -> int:
    """The cores one test may use: all of them alone, its share under pytest-xdist."""
    workers = int(os.environ.get("PYTEST_XDIST_WORKER_COUNT", "1") or 1)
    return max(1, (os.cpu_count() or 1) // max(1, workers))


def yade_missing() -> bool:
    return shutil.which("yade") is None


needs_yade = pytest.mark.skipif(yade_missing(), reason="YADE (`yade`) is not installed")


def run_yade(script: Path, args: Sequence[str], timeout: float = 300,
             threads: int = 1) -> subprocess.CompletedProcess:
    """`yade -j<threads> -n -x script args...` in a clean environment; text output."""
    env = dict(os.environ)
    env.pop("YADE_BATCH", None)
    env.pop("DISPLAY", None)
    return subprocess.run(["yade", f"-j{threads}", "-n", "-x", str(script), *args],
                          capture_output=True, text=True, timeout=timeout, env=env)


def run_shim(script: Path, args: Sequence[str], timeout: float = 60) -> subprocess.CompletedProcess:
    """`/usr/bin/python3 script args...`: a YADE script's bad-input path without YADE's start-up
    (soft/yade/chute.py checks its input before it imports YADE); text output."""
    env = dict(os.environ)
    env.pop("YADE_BATCH", None)
    return subprocess.run(["/usr/bin/python3", str(script), *args], capture_output=True, text=True,
                          timeout=timeout, env=env)


def script_stderr_lines(stderr: str) -> list[str]:
    """stderr without YADE's own start-up lines."""
    return [l for l in stderr.splitlines() if l.strip() and not l.startswith(YADE_BANNER)]


@pytest.fixture(scope="session")
def soft_run_file(tmp_path_factory) -> Path:
    """Path of a finished short soft chute run file (docs/data-format.md section 2)."""
    if yade_missing():
        pytest.skip("YADE (`yade`) is not installed")
    out = tmp_path_factory.mktemp("soft_run") / "soft_run.h5"
    r = run_yade(CHUTE, [*SHORT_RUN_ARGS, "--out", str(out)])
    if r.returncode != 0:
        raise RuntimeError(f"short soft chute failed (rc {r.returncode}):\n{r.stderr}")
    return out


# -- the report's fixture files and the reports built from them (read-only: a test that changes a
# report copies it first) -------------------------------------------------------------------------
REPORT_FIXTURES = {"report_inputs", "full_report", "one_input_report"}


@pytest.fixture(scope="session")
def report_inputs(tmp_path_factory) -> list[Path]:
    """The four small profile files of tests/data/make_fixtures.py (hard, soft 2e5 and 2e6,
    continuum), made once per test process."""
    import sys
    sys.path.insert(0, str(REPO / "tests" / "data"))
    from make_fixtures import make_fixtures
    return make_fixtures(tmp_path_factory.mktemp("report_inputs"))


@pytest.fixture(scope="session")
def full_report(report_inputs, tmp_path_factory) -> tuple[Path, list[str]]:
    """The report of all four inputs, MSD fit window (0.2, 1.0): (its folder, its section ids)."""
    from analysis.report.build import build_report
    out = tmp_path_factory.mktemp("full_report") / "rep"
    return out, build_report([str(p) for p in report_inputs], str(out), (0.2, 1.0))


@pytest.fixture(scope="session")
def one_input_report(report_inputs, tmp_path_factory) -> Path:
    """The report of the soft 2e5 input alone (the sections without their data): its folder."""
    from analysis.report.build import build_report
    out = tmp_path_factory.mktemp("one_input_report") / "rep"
    build_report([str(report_inputs[1])], str(out), (0.2, 1.0))
    return out


# -- running in parallel (pytest-xdist, `make test`) ----------------------------------------------
# A module whose tests share a module- or session-scoped fixture of its own (one tiny study, one
# YADE reference run, one edchute run) runs on one worker, so that the fixture is made once; and
# the longest of them start first, so that no worker is left with a long tail at the end.
SLOW_FIRST = ("test_workflow.py", "test_yade_chute_resume.py", "test_edchute_protocol.py",
              "test_edchute_stability.py", "test_soft_protocol.py", "test_accuracy_tc.py")


def _shares_a_module_fixture(item) -> bool:
    defs = getattr(getattr(item, "_fixtureinfo", None), "name2fixturedefs", {}) or {}
    mod = getattr(item, "module", None)
    for fixturedefs in defs.values():
        for fd in fixturedefs:
            if fd.scope in ("module", "session") and getattr(fd.func, "__module__", None) == getattr(mod, "__name__", ""):
                return True
    return False


@pytest.hookimpl(tryfirst=True)   # before xdist's own hook, which reads the groups
def pytest_collection_modifyitems(config, items):
    from long_tests import LONG_TESTS
    # the modules that read the report fixtures run on one worker, which makes them once
    reporting = {it.path.name for it in items if set(getattr(it, "fixturenames", ())) & REPORT_FIXTURES}
    for item in items:
        if f"{item.path.name}::{getattr(item, 'originalname', item.name)}" in LONG_TESTS:
            item.add_marker(pytest.mark.long)
        if item.path.name in reporting:
            item.add_marker(pytest.mark.xdist_group("report"))
        elif _shares_a_module_fixture(item) or item.path.name == "test_yade_chute_resume.py":
            item.add_marker(pytest.mark.xdist_group(item.path.name))
    rank = {name: i for i, name in enumerate(SLOW_FIRST)}
    items.sort(key=lambda it: rank.get(it.path.name, len(rank)))   # stable: the rest keep their order
