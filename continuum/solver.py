"""Steady fully developed chute flow from kinetic theory (Eqs. 36-38 with a closure), solved with FiPy.

Formulation. With the pressure P as coordinate (Eq. 37: dP/dy = -n cos(theta)) the layer occupies
the fixed interval 0 < P <= P_b = N_A cos(theta) whatever its height, mass is conserved by
construction, and Eqs. 36-37 integrate to tau_xy = -P tan(theta) (Eq. 39/40 ratio). With Eq. 43
the shear work is -tau_xy dvx/dy = (P tan(theta))^2 / mu. The one remaining equation is the energy
balance, Eq. 38, written per unit volume with d/dy = -n cos(theta) d/dP:

    n cos(theta) dq_y/dP + (P tan(theta))^2 / mu - Gamma = 0,
    q_y = -kappa dT/dy - mu_q dn/dy = n cos(theta) (kappa dT/dP + mu_q dn/dP),       (Eq. 45)

with nu(P, T) from the equation of state (Eq. 42), unknown u = ln T (keeps T > 0).

Discretisation: cell-centred finite volumes on a FiPy Grid1D in P (faces from `pressure_grid`),
face values arithmetic means, face gradients FiPy's `faceGrad`, the flux divergence FiPy's
`divergence`. Free surface (P = P_top -> 0): q_y = 0. Wall (P = P_b): the wall value u_b is an
extra unknown, the wall flux uses the second-order one-sided derivative through (P_b, P_{N-1},
P_{N-2}) so the scheme is second order up to the wall; the last equation is the base condition
(u_b = ln T_b, q_y = q_b, or the Johnson-Jackson wall law).

Damped Newton (`newton.newton`) on the residual with a banded finite-difference Jacobian
(`newton.banded_step`, BANDS sub- and super-diagonals). Picard sweeps are not used:
`picard_study.picard_drift` measures whether a Picard iteration started from the Newton solution
stays there; one that lags the whole net source can have the Newton solution as an unstable fixed
point (deviations grow sweep by sweep, to a hotter or a colder layer), while one that lags only the
shear heating and treats the dissipation implicitly contracts back to it.

Branches: `branch_label` calls a solution "dense" when its densest point has nu >= 0.3, else
"dilute"; `chute_branches` reaches the other branch (pseudo-arclength in theta) where one exists.

Output heights: y = 1 + int_P^{P_b} dP'/(n cos(theta)), i.e. the continuum's wall is the plane
y = 1 of the tops of the base spheres (centres at y = 0.5), in the particle models' coordinates;
vx = V_slip + int_P^{P_b} P' tan(theta)/(mu n cos(theta)) dP'.
"""

from __future__ import annotations

import math
from dataclasses import dataclass, field
from typing import Callable

import numpy as np
from numpy.typing import NDArray

from contract.bulk import surface_height

from .bulk_balance import bulk_density
from .closures import Closure
from .eos import density_from_pressure
from .newton import Step, banded_step, newton
from .pressure_grid import PressureGrid, make_grid
from .serial_fipy import CellVariable, FaceVariable, Grid1D
from .wall_bc import BumpyBase, JohnsonJackson1987, MeasuredBase

Array = NDArray[np.float64]
WALL_Y = 1.0                 # the base sphere tops: y of the continuum's wall
DENSE_BRANCH_NU = 0.3        # a solution whose densest point exceeds this is called "dense"
BANDS = 2                    # sub- and super-diagonals of dF/du (the wall row's one-sided
                             # derivative reaches two cells in)


class NoSteadySolution(RuntimeError):
    """Newton did not converge to a physical steady state; carries the last residual."""

    def __init__(self, message: str, residual: float) -> None:
        super().__init__(message)
        self.residual = residual


@dataclass(frozen=True)
class ChuteProblem:
    theta_deg: float
    holdup: float                               # N_A, particles per unit base area
    closure: Closure
    base: MeasuredBase | JohnsonJackson1987 | BumpyBase
    n_cells: int = 400
    p_top_ratio: float = 1e-10                  # truncation of the atmosphere, P_top / P_b
    scale_ratio: float = 0.1                    # grid mapping, P_s / P_b

    def __post_init__(self) -> None:
        if not (0.0 < self.theta_deg < 90.0):
            raise ValueError(f"theta = {self.theta_deg} deg must lie in (0, 90)")
        if not (self.holdup > 0.0 and math.isfinite(self.holdup)):
            raise ValueError(f"hold-up {self.holdup} must be positive")

    @property
    def p_base(self) -> float:
        return self.holdup * math.cos(math.radians(self.theta_deg))


@dataclass
class ChuteSolution:
    """Profiles ordered by increasing y; index 0 is the wall (y = 1), then the cell centres."""

    y: Array
    P: Array
    T: Array
    nu: Array
    n: Array
    vx: Array
    tau_xy: Array
    q_y: Array
    Gamma: Array
    mu: Array
    kappa: Array
    residual: float
    iterations: int
    branch: str
    surface_height: float
    slip: float
    T_base: float
    q_base: float
    meta: dict = field(default_factory=dict)


def _wall_derivative(xb: float, x1: float, x2: float, fb: Array, f1: Array, f2: Array) -> Array:
    """d f/dx at xb of the quadratic through (xb, fb), (x1, f1), (x2, f2)."""
    return (fb * (1.0 / (xb - x1) + 1.0 / (xb - x2))
            + f1 * (xb - x2) / ((x1 - xb) * (x1 - x2))
            + f2 * (xb - x1) / ((x2 - xb) * (x2 - x1)))


class ChuteDiscretisation:
    """The residual of the discrete energy balance and the wall condition, unknowns [ln T_i, ln T_b]."""

    def __init__(self, problem: ChuteProblem, extra_source: Callable[[Array], Array] | None = None,
                 top_flux: float = 0.0) -> None:
        self.pb = problem
        self.grid: PressureGrid = make_grid(problem.p_base, problem.n_cells, problem.p_top_ratio,
                                            problem.scale_ratio)
        # FiPy's gradients and divergence see only the spacings; the mesh starts at 0 and P is
        # offset by the first face here (a translated copy of the mesh cost as much as the mesh)
        self.mesh = Grid1D(dx=np.diff(self.grid.faces))
        self.P = self.grid.faces[0] + np.asarray(self.mesh.cellCenters)[0]
        self.cos = math.cos(math.radians(problem.theta_deg))
        self.tan = math.tan(math.radians(problem.theta_deg))
        self.shear_b = problem.p_base * self.tan
        self.extra = extra_source(self.P) if extra_source is not None else np.zeros_like(self.P)
        self.top_flux = top_flux
        self._T = CellVariable(mesh=self.mesh, value=1.0)
        self._n = CellVariable(mesh=self.mesh, value=1.0)
        self._c = CellVariable(mesh=self.mesh, value=1.0)
        self._m = CellVariable(mesh=self.mesh, value=0.0)
        self._flux = FaceVariable(mesh=self.mesh, rank=1, value=0.0)

    @property
    def size(self) -> int:
        return self.P.size + 1

    def cell_fields(self, u: Array) -> dict[str, Array]:
        cl, P = self.pb.closure, self.P
        T = np.exp(u[:-1])
        nu = density_from_pressure(cl, P, T)
        Tb = float(np.exp(u[-1]))
        nub = float(density_from_pressure(cl, self.pb.p_base, Tb))
        mu = cl.viscosity(nu, T)
        return {
            "T": T, "nu": nu, "n": 6.0 * nu / math.pi, "mu": mu,
            "kappa": cl.conductivity(nu, T), "mu_q": cl.density_gradient_coefficient(nu, T),
            "Gamma": dissipation(cl, nu, T, P * self.tan / mu), "Tb": Tb, "nub": nub, "nb": 6.0 * nub / math.pi,
            "kappab": float(cl.conductivity(nub, Tb)),
            "mu_qb": float(cl.density_gradient_coefficient(nub, Tb)), "Gb": float(cl.G(nub)),
        }

    def face_fluxes(self, f: dict[str, Array]) -> Array:
        """q_y on the N+1 faces (index 0 = free surface, N = wall)."""
        self._T.setValue(f["T"])
        self._n.setValue(f["n"])
        self._c.setValue(f["kappa"])
        n_f = np.asarray(self._n.arithmeticFaceValue)
        flux = self.cos * n_f * (np.asarray(self._c.arithmeticFaceValue) * np.asarray(self._T.faceGrad)[0])
        # the density-gradient flux only where a closure has one (GD99): for the others mu_q = 0
        # and the term would add exact zeros at the cost of two more FiPy evaluations
        if np.any(f["mu_q"]):
            self._m.setValue(f["mu_q"])
            flux = flux + self.cos * n_f * (np.asarray(self._m.arithmeticFaceValue)
                                            * np.asarray(self._n.faceGrad)[0])
        g, P = self.grid, self.P
        dT = _wall_derivative(g.faces[-1], P[-1], P[-2], f["Tb"], f["T"][-1], f["T"][-2])
        dn = _wall_derivative(g.faces[-1], P[-1], P[-2], f["nb"], f["n"][-1], f["n"][-2])
        flux[-1] = self.cos * f["nb"] * (f["kappab"] * dT + f["mu_qb"] * dn)
        flux[0] = self.top_flux
        return flux

    def heating(self, f: dict[str, Array]) -> Array:
        """-tau_xy dvx/dy = (P tan(theta))^2 / mu."""
        return (self.P * self.tan) ** 2 / f["mu"]

    def residual(self, u: Array) -> Array:
        return self.residual_from_fields(u, self.cell_fields(u))

    def residual_from_fields(self, u: Array, f: dict[str, Array]) -> Array:
        """The energy balance in every cell and the base condition's row, from the cell fields
        (one assembly: the numpy discretisation differs only in `divergence` and `wall_target`)."""
        flux = self.face_fluxes(f)
        div = self.divergence(flux)
        r = np.empty(self.size)
        r[:-1] = f["n"] * self.cos * div + self.heating(f) - f["Gamma"] + self.extra
        base = self.pb.base
        if isinstance(base, MeasuredBase) and base.kind == "temperature":
            r[-1] = (u[-1] - math.log(base.T)) * self.scale_hint
        else:
            r[-1] = (flux[-1] - self.wall_target(f["Gb"], f["Tb"])) / self.flux_scale
        return r

    def divergence(self, flux: Array) -> Array:
        """FiPy's divergence of the face fluxes."""
        self._flux.setValue(flux[None, :])
        return np.asarray(self._flux.divergence)

    def wall_target(self, G_b: float, T_b: float) -> float:
        """The base condition's energy flux at the wall state (G_b, T_b)."""
        return self.pb.base.wall_flux(G_b, T_b, self.shear_b, p_base=self.pb.p_base)

    def newton_step(self) -> Step:
        """The Newton direction: banded finite-difference Jacobian, banded LU solve."""
        return banded_step(self.residual, BANDS, BANDS)

    # scales that make the wall row comparable to the cell rows (set by the solver)
    scale_hint: float = 1.0
    flux_scale: float = 1.0


def dissipation(closure: Closure, nu: Array, T: Array, shear_rate: Array) -> Array:
    """Gamma of the closure; a closure whose dissipation depends on the local shear rate (the
    extended kinetic theory's correlation length) gets dv_x/dy = P tan(theta)/mu (Eq. 43)."""
    if getattr(closure, "uses_shear_rate", False):
        return closure.dissipation(nu, T, shear_rate=shear_rate)
    return closure.dissipation(nu, T)


def _integrate_from_wall(w: Array, g: Array) -> Array:
    """Cumulative trapezoid of g over w, starting at index 0 (the wall)."""
    return np.concatenate([[0.0], np.cumsum(0.5 * (g[1:] + g[:-1]) * np.abs(np.diff(w)))])


def initial_guess(problem: ChuteProblem, P: Array, branch: str) -> tuple[Array, float]:
    """ln T at cells and at the wall. dense: the uniform-core guess nu = nu_bulk(theta) (or 0.45
    when the bulk balance has no root), T = P/p(nu) plus a warm surface; dilute: a hot layer."""
    cl = problem.closure
    if branch == "dense":
        nu_core = bulk_density(cl, problem.theta_deg) or 0.45
        p_hat = float(cl.pressure(nu_core, 1.0))
        T = P / p_hat + 0.02 * problem.p_base / p_hat
    elif branch == "dilute":
        p_hat = float(cl.pressure(0.05, 1.0))
        T = np.full_like(P, problem.p_base / p_hat)
    else:
        raise ValueError(f"branch must be 'dense' or 'dilute', not {branch!r}")
    base = problem.base
    if isinstance(base, MeasuredBase) and base.kind == "temperature":
        Tb = base.T
    else:
        Tb = float(T[-1])
    return np.log(T), math.log(Tb)


def solve_chute(problem: ChuteProblem, branch: str = "dense",
                initial: tuple[Array, Array] | None = None, tol: float = 1e-10,
                max_iter: int = 80, extra_source: Callable[[Array], Array] | None = None,
                top_flux: float = 0.0,
                discretisation: type[ChuteDiscretisation] | None = None) -> ChuteSolution:
    """Solve the steady chute; `initial` = (P, T) of an earlier solution for continuation.
    `discretisation`: the class of the discrete equations, default the FiPy reference
    (`fast_residual.FastDiscretisation` is the same equations in numpy).

    Raises NoSteadySolution when Newton fails or the result is not a physical steady layer.
    """
    disc = (discretisation or ChuteDiscretisation)(problem, extra_source, top_flux)
    if initial is not None:
        u0 = state_from_profile(problem, *initial, P_cells=disc.P)
    else:
        lnT, lnTb = initial_guess(problem, disc.P, branch)
        u0 = np.concatenate([lnT, [lnTb]])
    try:
        scale = set_scales(disc, u0)
    except ValueError as exc:
        raise NoSteadySolution(f"initial guess outside the closure's domain ({exc})", np.inf) from None
    res = newton(disc.residual, disc.newton_step(), u0, scale=scale,
                 tol=tol, max_iter=max_iter)
    if not res.converged:
        raise NoSteadySolution(f"no steady solution found ({res.message}; final scaled residual "
                               f"{res.residual:.3e})", res.residual)
    return assemble_solution(disc, res.u, res.residual, res.iterations)


def state_from_profile(problem: ChuteProblem, P: Array, T: Array,
                       P_cells: Array | None = None, p_base_of_profile: float | None = None) -> Array:
    """The unknowns [ln T_i, ln T_b] on `problem`'s grid from a profile T(P), interpolated in ln T
    against ln P. With `p_base_of_profile` (the base pressure of an earlier solution at another
    theta or hold-up) the profile is first rescaled to problem's base pressure, i.e. it is carried
    over as a function of P/P_b."""
    P0, T0 = np.asarray(P, dtype=float), np.asarray(T, dtype=float)
    if p_base_of_profile is not None:
        P0 = P0 * (problem.p_base / p_base_of_profile)
    if P_cells is None:
        P_cells = ChuteDiscretisation(problem).P
    order = np.argsort(P0)
    lnT = np.interp(np.log(P_cells), np.log(P0[order]), np.log(T0[order]))
    lnTb = float(np.interp(math.log(problem.p_base), np.log(P0[order]), np.log(T0[order])))
    base = problem.base
    if isinstance(base, MeasuredBase) and base.kind == "temperature":
        lnTb = math.log(base.T)
    return np.concatenate([lnT, [lnTb]])


def set_scales(disc: ChuteDiscretisation, u: Array) -> float:
    """Set the wall row's scales of `disc` and return the residual scale max(shear work +
    dissipation) at state u (raises ValueError when u is outside the closure's domain)."""
    f0 = disc.cell_fields(u)
    scale = float(np.max(disc.heating(f0) + f0["Gamma"]))
    disc.scale_hint = scale
    disc.flux_scale = max(abs(disc.pb.p_base * disc.tan * 1.0), 1e-12)
    return scale


def make_discretisation(problem: ChuteProblem, u: Array) -> tuple[ChuteDiscretisation, float]:
    """The discretisation of `problem` with its scales set at state u, and the residual scale."""
    disc = ChuteDiscretisation(problem)
    return disc, set_scales(disc, u)


def branch_label(nu: Array) -> str:
    """The branch criterion: "dense" when max nu >= DENSE_BRANCH_NU (0.3), else "dilute"."""
    return "dense" if float(np.max(nu)) >= DENSE_BRANCH_NU else "dilute"


def assemble_solution(disc: ChuteDiscretisation, u: Array, residual: float, iterations: int) -> ChuteSolution:
    pb = disc.pb
    f = disc.cell_fields(u)
    flux = disc.face_fluxes(f)
    cl = pb.closure
    # wall point first, then cells from the base (largest P) upwards
    P = np.concatenate([[pb.p_base], disc.P[::-1]])
    T = np.concatenate([[f["Tb"]], f["T"][::-1]])
    nu = np.concatenate([[f["nub"]], f["nu"][::-1]])
    n = 6.0 * nu / math.pi
    mu = cl.viscosity(nu, T)
    kappa = cl.conductivity(nu, T)
    Gamma = dissipation(cl, nu, T, P * disc.tan / mu)
    q_cells = 0.5 * (flux[1:] + flux[:-1])
    q_y = np.concatenate([[flux[-1]], q_cells[::-1]])
    w = disc.grid.w(P)
    jac = disc.grid.dP_dw(P)
    y = WALL_Y + _integrate_from_wall(w, jac / (n * disc.cos))
    base = pb.base
    slip = base.slip_velocity(f["Gb"], f["Tb"], disc.shear_b, p_base=pb.p_base)
    vx = slip + _integrate_from_wall(w, jac * P * disc.tan / (mu * n * disc.cos))
    if not (np.all(np.isfinite(y)) and np.all(np.isfinite(vx)) and np.all(np.isfinite(T))):
        raise NoSteadySolution("solution has non-finite values", residual)
    branch = branch_label(nu)
    return ChuteSolution(
        y=y, P=P, T=T, nu=nu, n=n, vx=vx, tau_xy=-P * disc.tan, q_y=q_y, Gamma=Gamma, mu=mu,
        kappa=kappa, residual=residual, iterations=iterations, branch=branch,
        surface_height=surface_height(y, nu), slip=float(slip), T_base=float(f["Tb"]),
        q_base=float(flux[-1]),
        meta={"n_cells": pb.n_cells, "p_top_ratio": pb.p_top_ratio, "closure": cl.name,
              "base_bc": base.name},
    )
