"""The bulk balance angle: where conduction is negligible, shear work balances dissipation
locally, mu (dv/dy)^2 = Gamma, and with tau = mu dv/dy = P tan(theta) (Eqs. 39, 40, 43):

    tan(theta) = sqrt(mu Gamma) / P.

mu ~ T^(1/2), Gamma ~ T^(3/2), P ~ T for every closure here, so the right side depends on nu only:
a deep steady layer has a core of uniform nu fixed by theta alone.
"""

from __future__ import annotations

import math

import numpy as np
from numpy.typing import ArrayLike, NDArray
from scipy.optimize import brentq

from .closures import Closure

Array = NDArray[np.float64]


def bulk_angle_deg(closure: Closure, nu: ArrayLike) -> Array:
    """theta (degrees) at which a uniform layer of solids fraction nu is in local energy balance."""
    nu = np.asarray(nu, dtype=float)
    ratio = np.sqrt(closure.viscosity(nu, 1.0) * closure.dissipation(nu, 1.0)) / closure.pressure(nu, 1.0)
    return np.degrees(np.arctan(ratio))


def bulk_densities(closure: Closure, theta_deg: float, nu_lo: float = 1e-3,
                   nu_hi: float | None = None) -> list[float]:
    """All nu in [nu_lo, nu_hi] with bulk_angle_deg(nu) = theta, increasing (scan + Brent).

    A root where the bulk angle falls with nu is a stable uniform core (denser = cooler = net
    heating); where it rises, local balance is unstable and only conduction can hold the layer.
    """
    hi = nu_hi if nu_hi is not None else closure.nu_max * (1.0 - 1e-6)
    grid = np.linspace(nu_lo, hi, 800)
    f = bulk_angle_deg(closure, grid) - theta_deg
    ks = np.nonzero(np.sign(f[1:]) != np.sign(f[:-1]))[0]
    return [float(brentq(lambda x: float(bulk_angle_deg(closure, x)) - theta_deg, grid[k], grid[k + 1],
                         xtol=1e-14)) for k in ks]


def bulk_density(closure: Closure, theta_deg: float) -> float | None:
    """The densest root of the bulk balance (`bulk_densities`), or None if there is none."""
    roots = bulk_densities(closure, theta_deg)
    return roots[-1] if roots else None
