"""yade_scripts/sweep.table and chute.py under yade-batch (readParamsFromTable)."""
import shutil
import subprocess

import h5py
import pytest

from conftest import CHUTE, YADE_SCRIPTS


def table_rows(path):
    rows = [l.split("#")[0].split() for l in open(path)]
    rows = [r for r in rows if r]
    head = rows[0]
    return [dict(zip(head, r)) for r in rows[1:]]


def test_sweep_table_is_the_papers_sweep():
    rows = table_rows(YADE_SCRIPTS / "sweep.table")
    thetas = sorted(float(r["theta"]) for r in rows if float(r["k"]) == 2e6)
    assert thetas == [12.0 + 0.5 * i for i in range(7)]
    ks = sorted(float(r["k"]) for r in rows if float(r["theta"]) == 14.5)
    assert ks == [2e4, 2e5, 2e6, 2e7]
    outs = [r["out"] for r in rows]
    assert len(set(outs)) == len(outs) == 10


@pytest.mark.skipif(shutil.which("yade-batch") is None, reason="yade-batch is not installed")
def test_yade_batch_writes_one_file_per_line(tmp_path):
    table = tmp_path / "tiny.table"
    table.write_text(
        "description theta k   lx lz layers t_start t_avg_start t_end out\n"
        "a           13.0  2e5 4  4  2      0.2     0.5         1.0   'ta.h5'\n"
        "b           15.5  2e4 4  4  2      0.2     0.5         1.0   'tb.h5'\n")
    r = subprocess.run(["yade-batch", "-j1", "--log", str(tmp_path / "@.log"), str(table), str(CHUTE)],
                       cwd=tmp_path, capture_output=True, text=True, timeout=180)
    assert r.returncode == 0, r.stdout + r.stderr
    for name, theta, k in (("ta.h5", 13.0, 2e5), ("tb.h5", 15.5, 2e4)):
        with h5py.File(tmp_path / name, "r") as f:
            assert bool(f.attrs["complete"])
            assert (f.attrs["theta_deg"], f.attrs["k"], f.attrs["lx"], f.attrs["layers"]) == (theta, k, 4, 2)
            assert f["snapshots/t"].shape[0] == 6
