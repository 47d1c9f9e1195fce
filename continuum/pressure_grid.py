"""The solver's grid: cells in the pressure coordinate P, 0 < P_top <= P <= P_base = N_A cos(theta).

With P as the coordinate (Eq. 37: dP/dy = -n cos(theta)) the unknown free-surface height becomes
the fixed interval [P_top, P_base]. Faces are uniform in w = ln P + P/P_s: geometric in P near the
free surface, where n ~ P/T and the layer is an isothermal atmosphere (so uniform in y there), and
uniform in P, i.e. nearly uniform in y, in the dense part. P_top > 0 truncates the atmosphere; the
solver checks that the answer does not depend on it.
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np
from numpy.typing import NDArray
from scipy.special import lambertw

Array = NDArray[np.float64]


@dataclass(frozen=True)
class PressureGrid:
    faces: Array      # (N+1,) increasing P, faces[0] = P_top, faces[-1] = P_base
    centres: Array    # (N,) cell centres (midpoints in P)
    p_scale: float    # P_s of the mapping

    @property
    def n_cells(self) -> int:
        return self.centres.size

    def dP_dw(self, P: Array) -> Array:
        """Jacobian of the mapping, dP/dw = P P_s/(P + P_s)."""
        return P * self.p_scale / (P + self.p_scale)

    def w(self, P: Array) -> Array:
        return np.log(P) + P / self.p_scale


def make_grid(p_base: float, n_cells: int, p_top_ratio: float = 1e-9,
              scale_ratio: float = 0.1) -> PressureGrid:
    """Grid of n_cells cells on [p_top_ratio * p_base, p_base], uniform in w = ln P + P/P_s,
    P_s = scale_ratio * p_base (so about 1/scale_ratio of w's range lies in the dense part)."""
    if not (p_base > 0.0 and np.isfinite(p_base)):
        raise ValueError(f"base pressure {p_base} must be positive")
    if n_cells < 4:
        raise ValueError("need at least 4 cells")
    if not (0.0 < p_top_ratio < 1.0 and scale_ratio > 0.0):
        raise ValueError("p_top_ratio must lie in (0, 1) and scale_ratio be positive")
    p_s = scale_ratio * p_base
    w = np.linspace(np.log(p_top_ratio * p_base) + p_top_ratio / scale_ratio,
                    np.log(p_base) + 1.0 / scale_ratio, n_cells + 1)
    # invert w = ln P + P/P_s:  (P/P_s) exp(P/P_s) = exp(w)/P_s
    x = np.real(lambertw(np.exp(w - np.log(p_s))))
    faces = p_s * x
    faces[0], faces[-1] = p_top_ratio * p_base, p_base
    return PressureGrid(faces=faces, centres=0.5 * (faces[1:] + faces[:-1]), p_scale=p_s)
