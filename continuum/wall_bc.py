"""Conditions at the base of the continuum layer (the wall at y = 1, the tops of the base spheres).

Sign conventions of docs/data-format.md: q_y > 0 is an upward flux (from the wall into the flow);
tau_xy < 0 and, with P as coordinate, tau_xy = -P tan(theta) at every height, so the wall shear
stress magnitude is P_base tan(theta) whatever the closure.

* `MeasuredBase`: slip velocity and either the wall temperature (Dirichlet) or the wall heat flux
  (Neumann), e.g. taken from a particle simulation.
* `JohnsonJackson1987`: predictive bumpy wall (Johnson & Jackson, J. Fluid Mech. 176, 67 (1987)),
  used here as an APPROXIMATION to a base of fixed spheres of diameter d in a square lattice
  (Richman 1988's bumpy-wall results were not reconstructed). With rho_p = 6/pi (m = d = 1),
  rho_p nu g0 = (6/pi) G:
      wall shear stress   |tau| = (sqrt(3) phi' / nu_w) G sqrt(T) V_slip
      flux into the flow  q_y   = |tau| V_slip - (3 sqrt(3)/(2 nu_w)) G (1 - e_w^2) T^(3/2)
  phi' (specularity; 0 = smooth wall, 1 = fully diffuse) and e_w (particle-wall restitution) are
  free parameters; defaults phi' = 0.3 (with phi' = 0.6 and e_w = 0.9 no steady state exists at
  theta = 14.5-17 deg, N_A = 9.72), e_w = e of the flow (base spheres of the same material),
  nu_w = 0.65 (JJ87's maximum packing).
"""

from __future__ import annotations

import math
from dataclasses import dataclass

import numpy as np


class BaseConditionError(ValueError):
    """An impossible base condition."""


@dataclass(frozen=True)
class MeasuredBase:
    slip: float
    T: float | None = None
    q: float | None = None
    name: str = "measured"

    def __post_init__(self) -> None:
        if not math.isfinite(self.slip):
            raise BaseConditionError("base slip velocity must be finite")
        if (self.T is None) == (self.q is None):
            raise BaseConditionError("measured base needs exactly one of base T or base heat flux")
        if self.T is not None and not (self.T > 0.0 and math.isfinite(self.T)):
            raise BaseConditionError(f"base temperature {self.T} must be positive")
        if self.q is not None and not math.isfinite(self.q):
            raise BaseConditionError("base heat flux must be finite")

    @property
    def kind(self) -> str:
        return "temperature" if self.T is not None else "flux"

    def slip_velocity(self, G_b: float, T_b: float, shear_b: float) -> float:
        return self.slip

    def wall_flux(self, G_b: float, T_b: float, shear_b: float) -> float:
        assert self.q is not None
        return self.q


@dataclass(frozen=True)
class JohnsonJackson1987:
    specularity: float = 0.3
    e_wall: float = 0.9
    nu_wall: float = 0.65
    name: str = "johnson-jackson"

    def __post_init__(self) -> None:
        if not (0.0 < self.specularity <= 1.0):
            raise BaseConditionError("specularity phi' must lie in (0, 1]")
        if not (0.0 < self.e_wall <= 1.0):
            raise BaseConditionError("wall restitution e_w must lie in (0, 1]")
        if not (0.0 < self.nu_wall < 1.0):
            raise BaseConditionError("nu_wall must lie in (0, 1)")

    @property
    def kind(self) -> str:
        return "robin"

    def slip_velocity(self, G_b: float, T_b: float, shear_b: float) -> float:
        """V_slip from |tau_wall| = shear_b (= P_base tan(theta))."""
        return shear_b * self.nu_wall / (math.sqrt(3.0) * self.specularity * G_b * np.sqrt(T_b))

    def wall_flux(self, G_b: float, T_b: float, shear_b: float) -> float:
        """q_y at the wall: slip work minus collisional loss at the wall."""
        v = self.slip_velocity(G_b, T_b, shear_b)
        loss = 1.5 * math.sqrt(3.0) / self.nu_wall * G_b * (1.0 - self.e_wall ** 2) * T_b ** 1.5
        return shear_b * v - loss
