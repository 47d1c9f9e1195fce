"""The report builds from small fixture files and contains every listed figure (analysis/report.py)."""

import re
import sys
from pathlib import Path

import pytest

from analysis.report import FIGURE_IDS, build_report

sys.path.insert(0, str(Path(__file__).resolve().parent / "data"))
from make_fixtures import make_fixtures  # noqa: E402

PNG = b"\x89PNG\r\n\x1a\n"


@pytest.fixture(scope="module")
def fixtures(tmp_path_factory):
    return make_fixtures(tmp_path_factory.mktemp("fixtures"))


def sections(html: str) -> dict[str, str]:
    parts = re.findall(r'<section id="([^"]+)">(.*?)</section>', html, flags=re.S)
    return dict(parts)


def test_full_report_has_every_figure(fixtures, tmp_path):
    out = tmp_path / "rep"
    ids = build_report([str(p) for p in fixtures], str(out), (0.2, 1.0))
    assert set(ids) == set(FIGURE_IDS)
    html = (out / "index.html").read_text(encoding="utf-8")
    secs = sections(html)
    secs.pop("runs")
    assert set(secs) == set(FIGURE_IDS)
    for fig_id, body in secs.items():
        assert "No input" not in body, fig_id
        imgs = re.findall(r'<img src="([^"]+)"', body)
        assert imgs, fig_id
        for name in imgs:
            assert (out / name).read_bytes()[:8] == PNG
    # every comparison states numbers and the error-bar verdict
    for fig_id in ("fig06_vx", "fig10_11_balances", "fig12_15_closures", "fig17_Dyy", "continuum_vs_particles"):
        assert "max |rel. dev.|" in secs[fig_id] and "within combined error bars" in secs[fig_id]
    assert re.search(r"p = -?\d\.\d+ ± \d", secs["fig05_contacts_vs_k"])
    assert re.search(r"(steady|stopping|accelerating)", secs["fig04_ke"])
    # provenance: every input file and its code version are named
    for p in fixtures:
        assert p.name in html
    assert "fixture" in html


def test_missing_inputs_are_noted(fixtures, tmp_path):
    out = tmp_path / "rep1"
    build_report([str(fixtures[1])], str(out), (0.2, 1.0))
    secs = sections((out / "index.html").read_text(encoding="utf-8"))
    assert "No input" in secs["fig05_contacts_vs_k"] and "two or more stiffnesses" in secs["fig05_contacts_vs_k"]
    assert "No input" in secs["continuum_vs_particles"]
    assert "<img" in secs["fig06_vx"]


def test_report_replaces_old_directory_only_when_done(fixtures, tmp_path):
    out = tmp_path / "rep2"
    out.mkdir()
    (out / "stale.png").write_bytes(b"old")
    build_report([str(fixtures[2])], str(out), (0.2, 1.0))
    assert not (out / "stale.png").exists() and (out / "index.html").exists()
    assert [p.name for p in tmp_path.iterdir() if p.name.startswith(".")] == []


def test_inputs_sharing_a_label_are_told_apart():
    from analysis.report import distinct_labels
    from analysis.schema import Profile

    def hard(theta, path):
        return Profile(path=path, attrs={"model": "hard", "theta_deg": theta}, groups={})
    ps = distinct_labels([hard(14.0, "/r/a.h5"), hard(14.5, "/r/b.h5"), hard(14.5, "/r/c.h5"),
                          Profile(path="/r/s.h5", attrs={"model": "soft", "k": 2e5}, groups={})])
    labels = [p.label for p in ps]
    assert len(set(labels)) == 4
    assert labels[0] == "hard θ=14°" and labels[1] == "hard θ=14.5° (b.h5)"
    assert labels[3] == "soft k=2e+05"


def _stopped_copy(src: Path, dst: Path, reason: str = "inelastic collapse at t=3 (test)") -> Path:
    """A hard run stopped before its averaging window: /timeseries but no /profiles."""
    import shutil

    import h5py

    shutil.copy(src, dst)
    with h5py.File(dst, "r+") as f:
        del f["profiles"]
        f.attrs["complete"] = 0
        f.attrs["stop_reason"] = reason
    return dst


def test_run_stopped_before_averaging_appears_in_fig04_only(fixtures, tmp_path):
    import h5py

    from analysis.errors import AnalysisError
    from analysis.schema import read_profile

    hard = next(p for p in fixtures if h5py.File(p, "r").attrs["model"] == "hard")
    stopped = _stopped_copy(hard, tmp_path / "stopped.h5")
    prof = read_profile(stopped)
    assert prof.groups == {} and "ke_per_particle" in prof.timeseries
    out = tmp_path / "rep3"
    build_report([str(hard), str(stopped)], str(out), (0.2, 1.0))
    html = (out / "index.html").read_text(encoding="utf-8")
    secs = sections(html)
    assert "stopped.h5" in secs["fig04_ke"] and "inelastic collapse at t=3 (test)" in secs["fig04_ke"]
    assert "stopped.h5" not in secs["fig06_vx"]
    assert "1 run(s) stopped before their averaging window" in html
    # without a stop reason, a file with no /profiles is still refused, as is one with nothing
    with h5py.File(stopped, "r+") as f:
        f.attrs["stop_reason"] = ""
    with pytest.raises(AnalysisError, match="no /profiles group"):
        read_profile(stopped)
    with h5py.File(stopped, "r+") as f:
        f.attrs["stop_reason"] = "signal"
        del f["timeseries"]
    with pytest.raises(AnalysisError, match="neither /profiles nor /timeseries"):
        read_profile(stopped)
