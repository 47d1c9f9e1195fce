"""The equation of state inverted: the solids fraction nu at given pressure P and temperature T.

Every closure's P is proportional to T (Eq. 42 and analogues) and increasing in nu, so
nu(P, T) is the root of P(nu, 1) = P/T on [0, nu_max), found by vectorised bisection to
machine precision (smooth enough in P and T for the finite-difference Jacobian of the solver).
"""

from __future__ import annotations

import numpy as np
from numpy.typing import ArrayLike, NDArray

from .closures import Closure

Array = NDArray[np.float64]


def density_from_pressure(closure: Closure, P: ArrayLike, T: ArrayLike) -> Array:
    """nu with closure.pressure(nu, T) = P (P >= 0, T > 0), elementwise; ValueError if that needs
    nu >= nu_max (the state is denser than the closure allows)."""
    P = np.asarray(P, dtype=float)
    T = np.asarray(T, dtype=float)
    if np.any(~np.isfinite(P)) or np.any(P < 0.0):
        raise ValueError("pressure must be finite and non-negative")
    if np.any(~np.isfinite(T)) or np.any(T <= 0.0):
        raise ValueError("temperature must be finite and positive")
    target = np.broadcast_to(P / T, np.broadcast(P, T).shape)
    lo = np.zeros(target.shape)
    hi = np.full(target.shape, closure.nu_max * (1.0 - 1e-15))
    if np.any(target >= closure.pressure(hi, 1.0)):
        raise ValueError(f"P/T = {float(np.max(target)):.4g} needs nu >= nu_max = {closure.nu_max:.4f} "
                         f"of closure {closure.name}")
    for _ in range(60):
        mid = 0.5 * (lo + hi)
        above = closure.pressure(mid, 1.0) > target
        hi = np.where(above, mid, hi)
        lo = np.where(above, lo, mid)
    # one secant step on the final bracket removes the last bisection bits' jitter
    plo, phi_ = closure.pressure(lo, 1.0), closure.pressure(hi, 1.0)
    span = phi_ - plo
    with np.errstate(invalid="ignore", divide="ignore"):
        frac = np.where(span > 0.0, (target - plo) / span, 0.5)
    return lo + np.clip(frac, 0.0, 1.0) * (hi - lo)
