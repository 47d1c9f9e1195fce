"""Stopping / steady / accelerating classification (analysis/timeseries.py)."""

import numpy as np

from analysis.timeseries import classify, judged_window


def series(kind):
    rng = np.random.default_rng(2)
    t = np.linspace(0.0, 100.0, 1001)
    noise = rng.normal(0.0, 0.02, t.size)
    if kind == "steady":
        return t, 1.0 + noise
    if kind == "accelerating":
        return t, 0.5 + 0.002 * t**2 + noise
    return t, 2.0 * np.exp(-t / 10.0) + 1e-5  # stopping


def test_three_classes():
    for kind in ("steady", "accelerating", "stopping"):
        t, ke = series(kind)
        c = classify(t, ke, 50.0, 100.0)
        assert c.verdict == kind, c.sentence()


def test_small_drift_within_tolerance_is_steady_and_larger_is_not():
    t = np.linspace(0.0, 10.0, 201)
    assert classify(t, 1.0 + 0.005 * t, 0.0, 10.0).verdict == "steady"  # R ≈ 0.05
    assert classify(t, 1.0 + 0.02 * t, 0.0, 10.0).verdict == "accelerating"  # R ≈ 0.18


def test_judged_window_prefers_averaging_window():
    t = np.linspace(0.0, 100.0, 101)
    assert judged_window(t, 10.0, 40.0, 100.0) == (40.0, 100.0)
    assert judged_window(t, 10.0, 40.0, 200.0) == (55.0, 100.0)
