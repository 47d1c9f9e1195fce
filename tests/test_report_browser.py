"""The report in a real browser (headless Chromium, installed by tools/setup.sh): every figure
loads, no local link is broken, and the first screen is kept as a screenshot."""
from __future__ import annotations

import matplotlib.image as mpimg
import numpy as np
import pytest

from analysis.report.browser import broken_links, check_report, find_browser


@pytest.fixture(scope="module")
def report(full_report, tmp_path_factory):
    """A copy of the full report (the browser check writes its screenshot into the folder)."""
    import shutil
    out = tmp_path_factory.mktemp("rep") / "report"
    shutil.copytree(full_report[0], out)
    return out


def test_every_local_link_resolves(report):
    assert broken_links(str(report / "index.html")) == []


def test_broken_links_are_found(tmp_path):
    (tmp_path / "index.html").write_text('<img src="gone.png"><a href="#nowhere">x</a><a id="here" href="#here">y</a>')
    assert broken_links(str(tmp_path / "index.html")) == ["gone.png", "#nowhere"]


@pytest.mark.skipif(find_browser() is None, reason="Chromium is not installed (make setup installs it)")
def test_every_figure_loads_in_chromium_and_a_screenshot_is_kept(report):
    c = check_report(str(report))
    assert c.images_total > 5 and c.images_loaded == c.images_total, c
    assert c.broken_links == ()
    img = mpimg.imread(c.screenshot)
    assert img.shape[0] >= 800 and img.shape[1] >= 1200
    assert len(np.unique(img.reshape(-1, img.shape[-1])[:, :3], axis=0)) > 20   # not a blank page


@pytest.mark.skipif(find_browser() is None, reason="Chromium is not installed")
def test_a_missing_figure_is_seen_by_the_browser(report, tmp_path):
    import shutil
    bad = tmp_path / "bad"
    shutil.copytree(report, bad)
    victim = sorted(p for p in bad.glob("*.png") if p.name != "screenshot.png")[0]
    victim.unlink()
    c = check_report(str(bad))
    assert c.images_loaded == c.images_total - 1 and victim.name in c.broken_links
