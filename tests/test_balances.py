"""Integrated balances (continuum/balances.py, Eqs. 39-41) on analytic profiles."""

import math

import numpy as np
import pytest

from continuum.balances import (BalanceInputError, heat_flux_balance, holdup, integral_to_top,
                                pressure_balance, shear_stress_balance)

THETA = 14.5


def _strips(dy, top=10.0):
    return np.arange(0.5 * dy, top, dy)


def test_strip_rule_is_exact_for_piecewise_constant_density():
    rng = np.random.default_rng(4)
    dy = 0.1
    y = _strips(dy, 3.0)
    n = rng.uniform(0.0, 1.2, y.size)
    # brute force: integrate the step function on a fine sub-grid that never straddles a strip edge
    sub = 64
    fine_y = (np.arange(y.size * sub) + 0.5) * dy / sub
    fine_n = np.repeat(n, sub)
    want = np.array([fine_n[fine_y >= yj].sum() * dy / sub for yj in y])
    got = pressure_balance(y, n, THETA) / math.cos(math.radians(THETA))
    assert np.max(np.abs(got - want)) < 1e-12
    assert shear_stress_balance(y, n, THETA) == pytest.approx(-math.tan(math.radians(THETA)) *
                                                              pressure_balance(y, n, THETA))
    assert holdup(y, n) == pytest.approx(dy * n.sum(), rel=1e-14)


def test_strip_rule_on_smooth_profile_is_second_order():
    errs = []
    for dy in (0.2, 0.1, 0.05):
        y = _strips(dy, 30.0)
        # strip means of n = exp(-y): exact averages over [y - dy/2, y + dy/2]
        n = np.exp(-y) * (math.exp(dy / 2) - math.exp(-dy / 2)) / dy
        want = -math.sin(math.radians(THETA)) * np.exp(-y)
        errs.append(np.max(np.abs(shear_stress_balance(y, n, THETA) - want)))
    assert errs[0] / errs[1] == pytest.approx(4.0, rel=0.05)
    assert errs[1] / errs[2] == pytest.approx(4.0, rel=0.05)


def test_pointwise_trapezoid_on_nonuniform_grid_converges():
    errs = []
    for m in (100, 200, 400):
        s = np.linspace(0.0, 1.0, m)
        y = 20.0 * s ** 2                      # non-uniform points
        n = 0.6 * np.exp(-y / 3.0)
        want = 0.6 * 3.0 * (np.exp(-y / 3.0) - math.exp(-20.0 / 3.0)) * math.cos(math.radians(THETA))
        errs.append(np.max(np.abs(pressure_balance(y, n, THETA, kind="pointwise") - want)))
    assert errs[0] / errs[1] == pytest.approx(4.0, rel=0.1)
    assert errs[1] / errs[2] == pytest.approx(4.0, rel=0.1)


@pytest.mark.parametrize("kind", ["pointwise", "strip"])
def test_heat_flux_balance_on_analytic_profiles(kind):
    # tau = -(L - y), vx = y^2/2, Gamma = y(L - y)/2: source -tau vx' - Gamma = y(L - y)/2,
    # q(y) = -int_y^L y'(L - y')/2 dy' = -[L y^2/4 - y^3/6]_y^L
    L = 10.0
    errs = []
    for h in (0.1, 0.05):
        y = _strips(h, L) if kind == "strip" else np.linspace(0.0, L, int(round(L / h)) + 1)
        tau, vx, gam = -(L - y), y ** 2 / 2, y * (L - y) / 2
        want = -((L * L ** 2 / 4 - L ** 3 / 6) - (L * y ** 2 / 4 - y ** 3 / 6))
        errs.append(np.max(np.abs(heat_flux_balance(y, tau, vx, gam, kind=kind) - want)))
    assert errs[1] < errs[0]
    assert errs[0] / errs[1] == pytest.approx(4.0, rel=0.15)


def test_integral_to_top_vanishes_above_the_grid():
    y = _strips(0.5, 5.0)
    f = np.ones_like(y)
    I = integral_to_top(y, f)
    assert I[-1] == pytest.approx(0.25)                 # half of the last strip
    assert I[0] == pytest.approx(5.0 - 0.25)


def test_bad_input_raises():
    with pytest.raises(BalanceInputError):
        pressure_balance([1.0, 0.5, 0.2], [1, 1, 1], THETA)
    with pytest.raises(BalanceInputError):
        pressure_balance([0.1, 0.2, 0.4], [1, 1, 1], THETA)          # strips must be equal
    with pytest.raises(BalanceInputError):
        pressure_balance([0.1, 0.2, 0.3], [1, 1], THETA)
    with pytest.raises(BalanceInputError):
        pressure_balance([0.1, 0.2, 0.3], [1, 1, 1], THETA, kind="cubic")
