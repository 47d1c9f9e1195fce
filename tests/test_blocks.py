"""Time blocks and standard errors (analysis/blocks.py)."""

import numpy as np
import pytest

from analysis.blocks import block_means, block_of_time, mean_and_error


def test_block_of_time_equal_durations():
    t = np.linspace(0.0, 10.0, 101)
    b = block_of_time(t, 2.0, 10.0, 4)
    assert np.all(b[t < 2.0] == -1)
    for k in range(4):
        sel = b == k
        assert t[sel].min() >= 2.0 + 2.0 * k - 1e-12 and t[sel].max() <= 2.0 + 2.0 * (k + 1) + 1e-12
    assert b[-1] == 3


def test_standard_error_formula_on_fixed_data():
    x = np.array([1.0, 2.0, 4.0, 7.0, 11.0])
    mean, err = mean_and_error(x[:, None])
    assert mean[0] == pytest.approx(x.mean())
    assert err[0] == pytest.approx(np.std(x, ddof=1) / np.sqrt(5))


def test_block_error_on_known_variance_data():
    """Blocks of iid frames with variance s²: the block error estimates s/√(frames·blocks)."""
    rng = np.random.default_rng(11)
    s, n_blocks, per_block, trials = 2.0, 5, 40, 4000
    frames = rng.normal(3.0, s, size=(n_blocks * per_block, trials))
    block = np.repeat(np.arange(n_blocks), per_block)
    means = block_means(frames, block, n_blocks)
    m, err = mean_and_error(means)
    true_se = s / np.sqrt(n_blocks * per_block)
    # E[err²] = true_se² exactly; its mean over 4000 trials has relative std √(2/4)/√4000 ≈ 1.1 %
    assert np.mean(err**2) == pytest.approx(true_se**2, rel=0.05)
    # the mean is within its error about 68 % of the time (t distribution with 4 dof: 63 %)
    frac = np.mean(np.abs(m - 3.0) <= err)
    assert 0.58 < frac < 0.68


def test_undefined_blocks_are_left_out():
    vals = np.array([[1.0, np.nan], [3.0, np.nan], [5.0, 2.0]])
    mean, err = mean_and_error(vals)
    assert mean[0] == pytest.approx(3.0) and mean[1] == pytest.approx(2.0)
    assert np.isnan(err[1])


def test_tolerance_admits_frames_one_step_outside():
    t = np.array([1.99997, 2.5, 10.00001, 10.2])
    assert list(block_of_time(t, 2.0, 10.0, 2)) == [-1, 0, -1, -1]
    assert list(block_of_time(t, 2.0, 10.0, 2, tol=1e-4)) == [0, 0, 1, -1]
