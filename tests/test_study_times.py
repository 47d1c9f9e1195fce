"""workflow/scripts/study_times.py: a study's measured time from Snakemake's metadata records,
on synthetic records whose answer is known by hand."""
from __future__ import annotations

import base64
import json
import os
import subprocess
import sys
from pathlib import Path

import pytest

ROOT = Path(__file__).resolve().parents[1]
sys.path.insert(0, str(ROOT / "workflow" / "scripts"))
import study_times as st  # noqa: E402


def _record(meta: Path, work: Path, path: str, rule: str, start: float, end: float,
            job_hash: int, write: bool = True, mtime: float | None = None) -> None:
    """One Snakemake-style metadata record (file name: base64 of the path, '/' as '@')."""
    name = base64.b64encode(path.encode()).decode().replace("/", "@")
    (meta / name).write_text(json.dumps({"rule": rule, "starttime": start, "endtime": end,
                                         "job_hash": job_hash, "incomplete": False}))
    if write:
        f = work / path
        f.parent.mkdir(parents=True, exist_ok=True)
        f.write_text("x")
        os.utime(f, (end if mtime is None else mtime,) * 2)


@pytest.fixture
def study(tmp_path):
    meta = tmp_path / ".snakemake" / "metadata"
    meta.mkdir(parents=True)
    t = 1.8e9
    # job A: two outputs, starts 0.3 s apart (Snakemake stamps each), [0, 100]
    _record(meta, tmp_path, "out/s/a.json", "hard_window", t, t + 100, 1)
    _record(meta, tmp_path, "out/s/a.png", "hard_window", t + 0.3, t + 99, 1)
    # jobs B and C: same rule, same start second, different wildcards (hash): [50, 150], [50, 60]
    _record(meta, tmp_path, "out/s/p_lower.json", "soft_profile", t + 50, t + 150, 2)
    _record(meta, tmp_path, "out/s/p_upper.json", "soft_profile", t + 50, t + 60, 3)
    # job D after a gap (a second invocation): [1000, 1030]
    _record(meta, tmp_path, "out/s/report/index.html", "report", t + 1000, t + 1030, 4)
    # running again now: the file is newer than its record -> left out
    _record(meta, tmp_path, "out/s/thick.h5", "thick_run", t + 10, t + 20, 5, mtime=t + 5000)
    # its output is gone -> left out
    _record(meta, tmp_path, "out/s/gone.json", "centre", t, t + 1, 6, write=False)
    # another study's output -> left out
    _record(meta, tmp_path, "out/other/x.json", "report", t, t + 9999, 7)
    (meta / "not-base64!").write_text("{}")
    return tmp_path


def test_jobs_grouped_by_rule_hash_and_start(study):
    jobs = st.jobs_under(st.read_records(str(study / ".snakemake" / "metadata")), "out/s", str(study))
    got = sorted((j.rule, round(j.seconds, 1), len(j.outputs)) for j in jobs)
    assert got == [("hard_window", 100.0, 2), ("report", 30.0, 1), ("soft_profile", 10.0, 1),
                   ("soft_profile", 100.0, 1)]


def test_busy_is_the_union_of_intervals(study):
    s = st.summary(st.jobs_under(st.read_records(str(study / ".snakemake" / "metadata")), "out/s",
                                 str(study)))
    # [0, 150] and [1000, 1030]: busy 180, sum 100 + 100 + 10 + 30, span 1030
    assert s["busy"] == pytest.approx(180.0)
    assert s["job_sum"] == pytest.approx(240.0)
    assert s["span"] == pytest.approx(1030.0)
    assert s["rules"]["soft_profile"] == {"jobs": 2, "seconds": pytest.approx(110.0),
                                          "longest": pytest.approx(100.0)}
    assert list(s["rules"]) == ["soft_profile", "hard_window", "report"]   # dearest first


def test_busy_seconds_brute_force():
    """The union length against a 0.1-s raster, on random intervals."""
    import random
    rng = random.Random(7)
    for _ in range(30):
        jobs = [st.Job("r", a, a + rng.randint(1, 30), ()) for a in
                (rng.randint(0, 100) for _ in range(rng.randint(1, 8)))]
        raster = sum(1 for i in range(0, 1400) if any(j.start <= i / 10 < j.end for j in jobs)) / 10
        assert st.busy_seconds(jobs) == pytest.approx(raster, abs=0.11)


def test_cli_table_json_and_refusals(study, tmp_path):
    script = str(ROOT / "workflow" / "scripts" / "study_times.py")
    r = subprocess.run([sys.executable, script, "out/s", "--directory", str(study), "--json",
                        str(tmp_path / "t.json")], capture_output=True, text=True)
    assert r.returncode == 0, r.stderr
    assert "4 jobs; busy 0:03:00" in r.stdout and "soft_profile" in r.stdout
    d = json.loads((tmp_path / "t.json").read_text())
    assert d["busy"] == pytest.approx(180.0) and len(d["job_list"]) == 4
    for bad, msg in ((["out/none", "--directory", str(study)], "no finished job"),
                     (["out/s", "--directory", str(tmp_path / "nowhere")], "no Snakemake records")):
        r = subprocess.run([sys.executable, script, *bad], capture_output=True, text=True)
        assert r.returncode == 2 and msg in r.stderr and len(r.stderr.strip().splitlines()) == 1, r.stderr


def test_outputs_the_workflow_no_longer_plans_are_left_out(study, tmp_path):
    """--outputs: a `snakemake --summary` table; job D's report is not in it (a rule that no
    longer writes that file), so only jobs A-C count: busy [0, 150]."""
    script = str(ROOT / "workflow" / "scripts" / "study_times.py")
    table = tmp_path / "summary.tsv"
    table.write_text("output_file\tdate\trule\tlog-file(s)\tstatus\tplan\n"
                     + "".join(f"{p}\tWed Dec 16 08:51:02 2026\tr\t\tok\tno update\n"
                               for p in ("out/s/a.json", "out/s/a.png", "out/s/./p_lower.json", "out/s/p_upper.json")))
    r = subprocess.run([sys.executable, script, "out/s", "--directory", str(study), "--outputs", str(table)],
                       capture_output=True, text=True)
    assert r.returncode == 0, r.stderr
    assert "3 jobs; busy 0:02:30" in r.stdout and "report" not in r.stdout.split("busy")[1]
    r = subprocess.run([sys.executable, script, "out/s", "--directory", str(study), "--outputs",
                        str(tmp_path / "none.tsv")], capture_output=True, text=True)
    assert r.returncode == 2 and "--outputs" in r.stderr
