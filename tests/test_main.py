"""Command line (analysis/__main__.py): outputs and bad input."""

import os
import subprocess
import sys

import h5py
import pytest

from analysis.synthetic_run import synthetic_chute_run

ROOT = os.path.dirname(os.path.dirname(os.path.abspath(__file__)))


def cli(*args):
    return subprocess.run([sys.executable, "-m", "analysis", *map(str, args)], cwd=ROOT,
                          capture_output=True, text=True, timeout=300)


@pytest.fixture(scope="module")
def run_file(tmp_path_factory):
    path = tmp_path_factory.mktemp("cli") / "run.h5"
    synthetic_chute_run(path, n_frames=10, n=40)
    return path


def test_help_explains_units():
    for sub in ("profiles", "report"):
        r = cli(sub, "--help")
        assert r.returncode == 0 and "m = d = g = 1" in r.stdout and "√(d/g)" in r.stdout


def test_profiles_then_report(run_file, tmp_path):
    prof = tmp_path / "p.h5"
    r = cli("profiles", run_file, "-o", prof, "--n-blocks", 5)
    assert r.returncode == 0, r.stderr
    with h5py.File(prof) as f:
        assert f.attrs["model"] == "soft" and "profiles/fine/sigma_c_err" in f
    r = cli("report", prof, "-o", tmp_path / "rep")
    assert r.returncode == 0, r.stderr
    assert (tmp_path / "rep" / "index.html").is_file()


@pytest.mark.parametrize("case", ["missing", "schema", "not_run", "unwritable", "not_profile"])
def test_bad_input_one_line_nonzero_no_output(case, run_file, tmp_path):
    out = tmp_path / "out.h5"
    if case == "missing":
        r = cli("profiles", tmp_path / "nope.h5", "-o", out)
    elif case == "schema":
        bad = tmp_path / "bad.h5"
        with h5py.File(bad, "w") as f:
            f.attrs["schema_version"] = 7
        r = cli("profiles", bad, "-o", out)
    elif case == "not_run":
        txt = tmp_path / "x.h5"
        txt.write_text("hello")
        r = cli("profiles", txt, "-o", out)
    elif case == "unwritable":
        out = tmp_path / "no_such_dir" / "out.h5"
        r = cli("profiles", run_file, "-o", out)
    else:
        out = tmp_path / "rep"
        r = cli("report", run_file, "-o", out)
    assert r.returncode != 0
    lines = r.stderr.strip().splitlines()
    assert len(lines) == 1 and lines[0].startswith("analysis: error:"), r.stderr
    assert not out.exists()
    assert [f for f in os.listdir(tmp_path) if f.startswith(".")] == []
