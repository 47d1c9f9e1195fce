"""The one-line verdicts of the report (analysis/report/verdict.py) and the page's order: every
section opens with its figure, then its verdict (analysis/report/section.py)."""

import shutil
from html.parser import HTMLParser
from pathlib import Path

import h5py
import numpy as np
import pytest

from contract.bulk import deviation
from analysis.report.build import build_report
from analysis.report.verdict import agreement, summary


H = 12.0                                   # surface height: bulk is 2 ≤ y ≤ 10
Y = np.linspace(0.05, 11.95, 120)


def noisy(rng, truth, sigma):
    return truth + sigma * rng.standard_normal(truth.shape)


# ------------------------------------------------------------------------- agreement


def test_profiles_that_differ_only_by_their_noise_agree():
    """χ² ≤ n + 2√(2n) holds for about 98 % of pairs drawn from one profile (χ²_n is nearly normal
    for n ~ 80), so at least 90 of 100 draws agree."""
    rng = np.random.default_rng(1)
    truth, sig = 1.0 + 0.1 * Y, np.full(Y.shape, 0.05)
    n_ok = sum(agreement(Y, noisy(rng, truth, sig), noisy(rng, truth, sig), H, sig, sig).agrees
               for _ in range(100))
    assert n_ok >= 90


def test_a_ten_percent_shift_is_resolved():
    rng = np.random.default_rng(2)
    truth, sig = 1.0 + 0.1 * Y, np.full(Y.shape, 0.01)
    b = noisy(rng, truth, sig)
    a = 1.1 * noisy(rng, truth, sig)
    r = agreement(Y, a, b, H, sig, sig)
    assert not r.agrees and r.has_errors
    # the stated deviation is the bulk RMS of the tables (contract.bulk.deviation)
    assert r.rms_rel == pytest.approx(deviation(Y, a, b, H, sig, sig).rms_rel, rel=1e-12)
    # a 10 % shift of a profile rising to its bulk maximum S is 10 % at the top, less below
    assert 0.05 < r.rms_rel < 0.1
    assert r.phrase() == f"differs by {100 * r.rms_rel:.2g} % (resolved)"


def test_without_error_bars_nothing_is_resolved_and_outside_the_bulk_nothing_is_compared():
    a, b = 1.1 * np.ones_like(Y), np.ones_like(Y)
    r = agreement(Y, a, b, H)
    assert not r.agrees and r.phrase() == "differs by 10 % (no error bars)"
    assert agreement(Y, b, b, 3.0).phrase() == "no bulk points"          # bulk 2 ≤ y ≤ 1: empty


def test_summary_names_the_agreeing_quantities_together():
    rng = np.random.default_rng(3)
    sig = np.full(Y.shape, 0.02)
    same = agreement(Y, noisy(rng, np.ones_like(Y), sig), noisy(rng, np.ones_like(Y), sig), H, sig, sig)
    off = agreement(Y, 1.031 * np.ones_like(Y), np.ones_like(Y), H, 1e-3 * sig, 1e-3 * sig)
    assert same.agrees and not off.agrees
    text = summary("soft k=2e5", "hard", [("v_x", same), ("T", same), ("P", off)])
    assert text == "soft k=2e5 agrees with hard within 2σ in v_x, T; differs in P by 3.1 % (resolved)"
    assert summary("c", "hard", [("P", off)]) == "c differs from hard in P by 3.1 % (resolved)"


# ------------------------------------------------------------------------- the page's order


class Layout(HTMLParser):
    """Per heading (h2, or h3 inside the accuracy section): the tag and class of the first two
    elements after it at the heading's level, and whether the first holds an image."""

    def __init__(self) -> None:
        super().__init__()
        self.heads: list[dict] = []
        self.depth = 0
        self.level = None       # depth of the heading's parent
        self.in_head = False

    def handle_starttag(self, tag, attrs):
        a = dict(attrs)
        if tag in ("h2", "h3"):
            self.heads.append({"tag": tag, "title": "", "after": []})
            self.level, self.in_head = self.depth, True
        elif self.heads and self.level == self.depth and len(self.heads[-1]["after"]) < 2:
            self.heads[-1]["after"].append((tag, a.get("class", "")))
        elif tag == "img" and self.heads and len(self.heads[-1]["after"]) == 1 and self.depth > self.level:
            self.heads[-1].setdefault("img", a.get("src"))
        if tag not in ("img", "br", "meta", "input"):
            self.depth += 1

    def handle_endtag(self, tag):
        if tag not in ("img", "br", "meta", "input"):
            self.depth -= 1
        if tag in ("h2", "h3"):
            self.in_head = False
        if self.level is not None and self.depth < self.level:
            self.level = None

    def handle_data(self, data):
        if self.in_head:
            self.heads[-1]["title"] += data


def layout(html: str) -> list[dict]:
    p = Layout()
    p.feed(html)
    return p.heads


@pytest.fixture(scope="module")
def fixtures(report_inputs):
    return report_inputs


def test_every_section_opens_with_its_figure_then_its_verdict(fixtures, tmp_path):
    maps = tmp_path / "maps"
    maps.mkdir()
    from test_accuracy_report import a_map

    a_map(maps, "m1", "m1.png")
    out = tmp_path / "rep"
    build_report([str(p) for p in fixtures], str(out), (0.2, 1.0), accuracy=[str(maps)])
    heads = layout((out / "index.html").read_text(encoding="utf-8"))
    titles = [h["title"] for h in heads]
    # the head: the steadiness table has no figure (Fig. 4 is its figure) but opens with its verdict
    steady = heads[titles.index("Steadiness of every input")]
    assert steady["after"][0] == ("p", "verdict")
    figs = [h for h in heads if h["title"].startswith(("Fig", "Continuum solution", "Title m1"))]
    assert len(figs) == 16
    for h in figs:
        assert h["after"] == [("figure", ""), ("p", "verdict")], h["title"]
        assert h.get("img") and (out / h["img"]).is_file(), h["title"]


def test_a_section_without_data_says_so_in_its_verdict_line(one_input_report):
    html = (one_input_report / "index.html").read_text(encoding="utf-8")
    heads = {h["title"]: h for h in layout(html)}
    for title in ("Fig. 5 — contacts per unit volume against stiffness",
                  "Continuum solution against the particle profiles"):
        assert heads[title]["after"][0] == ("p", "verdict nodata"), title
    assert heads["Fig. 6 — v_x profiles (hard vs soft)"]["after"][0] == ("figure", "")


def vx_verdict(paths, out: Path) -> str:
    from analysis.report.sections.profiles import section_profiles
    from analysis.schema import read_profile

    out.mkdir()
    secs = section_profiles([read_profile(str(p)) for p in paths], [], str(out))
    return next(s for s in secs if s.fig_id == "fig06_vx").verdict_line


def test_the_verdict_follows_the_data(fixtures, tmp_path):
    """The soft k=2e6 fixture agrees with hard in v_x; the same file with v_x 10 % higher differs."""
    hard, soft = fixtures[0], fixtures[2]
    before = vx_verdict([hard, soft], tmp_path / "a")
    assert "soft k=2e+06 agrees within 2σ" in before
    shifted = tmp_path / "soft_shifted.h5"
    shutil.copy(soft, shifted)
    with h5py.File(shifted, "r+") as f:
        f["profiles/fine/vx"][...] = 1.1 * f["profiles/fine/vx"][()]
    after = vx_verdict([hard, shifted], tmp_path / "b")
    assert "soft k=2e+06 differs by" in after and "(resolved)" in after
