"""Integrated momentum and energy balances of steady fully developed chute flow (Eqs. 39-41).

Inputs are profiles on a grid y (increasing), rho = n (m = 1), g = 1; nothing above the last
point (tau_xy = P = q_y = 0 at y = infinity is replaced by "nothing beyond the grid").

Two readings of the grid, chosen by `kind`:

* "strip" (default; the particle models' /profiles): y are centres of contiguous strips of equal
  width dy = y[1] - y[0] and each value is the strip mean. The integral from y_j to infinity is
  half of strip j plus all strips above:  I_j = dy (f_j / 2 + sum_{k > j} f_k).
  This is exact for a piecewise-constant f (constant inside each strip); for a smooth f its error
  is O(dy^2) per strip, from the half strip only.
* "pointwise" (the continuum's /profiles/fine): y are sample points of a smooth f, possibly
  non-uniform; the integral is the trapezoid rule from y_j to the last point.

The heat-flux source -tau_xy dvx/dy - Gamma needs dvx/dy; it is taken by `numpy.gradient` (second
order, central inside, one-sided at the ends) on either kind of grid.
"""

from __future__ import annotations

import math

import numpy as np
from numpy.typing import ArrayLike, NDArray

Array = NDArray[np.float64]
KINDS = ("strip", "pointwise")


class BalanceInputError(ValueError):
    """Profiles that cannot be integrated (shape, ordering, spacing)."""


def _grid(y: ArrayLike, kind: str) -> Array:
    y = np.asarray(y, dtype=float)
    if kind not in KINDS:
        raise BalanceInputError(f"kind must be one of {KINDS}, not {kind!r}")
    if y.ndim != 1 or y.size < 2:
        raise BalanceInputError("y must be a 1-D array of at least two points")
    dy = np.diff(y)
    if not np.all(np.isfinite(y)) or np.any(dy <= 0.0):
        raise BalanceInputError("y must be finite and strictly increasing")
    if kind == "strip" and not np.allclose(dy, dy[0], rtol=1e-9, atol=0.0):
        raise BalanceInputError("strip profiles need equally spaced strip centres")
    return y


def _field(f: ArrayLike, y: Array, name: str) -> Array:
    f = np.asarray(f, dtype=float)
    if f.shape != y.shape:
        raise BalanceInputError(f"{name} has shape {f.shape}, y has {y.shape}")
    return f


def integral_to_top(y: ArrayLike, f: ArrayLike, kind: str = "strip") -> Array:
    """I(y_j) = integral of f from y_j to the top of the grid (module docstring for the rules)."""
    y = _grid(y, kind)
    f = _field(f, y, "integrand")
    if kind == "strip":
        dy = y[1] - y[0]
        above = np.concatenate([np.cumsum(f[::-1])[::-1][1:], [0.0]])
        return dy * (0.5 * f + above)
    seg = 0.5 * (f[1:] + f[:-1]) * np.diff(y)
    return np.concatenate([np.cumsum(seg[::-1])[::-1], [0.0]])


def shear_stress_balance(y: ArrayLike, n: ArrayLike, theta_deg: float, kind: str = "strip") -> Array:
    """Eq. 39: tau_xy(y) = -sin(theta) * int_y^inf n dy'  (negative in chute flow)."""
    return -math.sin(math.radians(theta_deg)) * integral_to_top(y, n, kind)


def pressure_balance(y: ArrayLike, n: ArrayLike, theta_deg: float, kind: str = "strip") -> Array:
    """Eq. 40: P(y) = cos(theta) * int_y^inf n dy'."""
    return math.cos(math.radians(theta_deg)) * integral_to_top(y, n, kind)


def heat_flux_balance(y: ArrayLike, tau_xy: ArrayLike, vx: ArrayLike, Gamma: ArrayLike,
                      kind: str = "strip") -> Array:
    """Eq. 41: q_y(y) = -int_y^inf (-tau_xy dvx/dy - Gamma) dy'."""
    yy = _grid(y, kind)
    tau = _field(tau_xy, yy, "tau_xy")
    v = _field(vx, yy, "vx")
    gam = _field(Gamma, yy, "Gamma")
    source = -tau * np.gradient(v, yy) - gam
    return -integral_to_top(yy, source, kind)


def holdup(y: ArrayLike, n: ArrayLike, kind: str = "strip") -> float:
    """N_A = int n dy over the whole grid (strips: dy * sum n; points: trapezoid)."""
    y = _grid(y, kind)
    f = _field(n, y, "n")
    if kind == "strip":
        return float((y[1] - y[0]) * f.sum())
    return float(np.sum(0.5 * (f[1:] + f[:-1]) * np.diff(y)))
