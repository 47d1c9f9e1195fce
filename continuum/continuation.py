"""Continuation of steady chute solutions in the inclination theta, and the other branch.

The steady problem of `solver` (Eq. 38 in the pressure coordinate, Eqs. 36-37 integrated exactly,
closure Eqs. 42-47) has more than one solution for the same theta and hold-up: a dense branch and a
hot dilute one (issue 4). This module reaches them from a converged solution:

* `continue_natural`: natural-parameter continuation, stepping theta (or the hold-up) from a
  converged solution to a target, each Newton solve started from the previous profile T(P/P_b);
  the step is halved when Newton fails, so it stops honestly at a fold.
* `trace_arclength`: pseudo-arclength continuation in theta (Keller), which follows the solution
  curve through folds. The unknowns are x = (ln T_i, ln T_b, theta); the extra equation is
  t . W (x - x_pred) = 0 with t the unit tangent and W = diag(1/N, ..., 1/N, 1), and the bordered
  Jacobian [[dF/du, dF/dtheta], [t^T W]] is solved densely (it stays regular at the fold itself,
  where dF/du is singular).
* `other_branch`: trace the curve from a solution at theta_0 until it crosses theta_0 again, then
  polish there with the solver's Newton; raises `NoSteadySolution` when the curve within the search
  window never comes back to theta_0 (then no other branch is connected to this one).
* `picard_drift`: the issue's trap, measured: Picard sweeps (lagged coefficients, linear solve for
  T) started from a converged Newton solution -- does the iteration stay or drift?

The grid is fixed in P/P_b (`pressure_grid` scales with P_b = N_A cos(theta)), so a state u is a
profile ln T(P/P_b) and carries over between parameter values unchanged.

Branch label (`solver.branch_label`): "dense" when the densest point of the profile has
nu >= 0.3 (`solver.DENSE_BRANCH_NU`), else "dilute".

What continuation shows (jr85, e = 0.9; measured with 100-200 cells):

* Johnson-Jackson base (phi' = 0.3), N_A = 9.72: ONE solution curve, single-valued in theta from
  theta = 14.09 deg (max nu reaches the closure's limit 0.74) to theta -> 19.67 deg (T_base -> oo:
  no steady state above). Dense and dilute are two ends of that curve joined by a steep but
  continuous transition at theta ~ 15.55-15.66 deg (max nu 0.43 -> 0.27); there is no fold, so
  at every theta there is one steady state (multi-start Newton from 20 guesses per theta at
  14.5, 15, ..., 17 deg finds no second one). `other_branch` then says so.
* Adiabatic base (q_y = 0), N_A = 20: a fold at theta = 15.71 deg; for 15.71 < theta < 17.10 deg
  a dense and a hot dilute solution coexist (two roots of the bulk balance, `bulk_balance`).
"""

from __future__ import annotations

import dataclasses
import math
from dataclasses import dataclass, field

import numpy as np
from fipy import CellVariable
from numpy.typing import NDArray
from scipy.linalg import lu_factor, lu_solve

from .newton import banded_jacobian
from .solver import (ChuteDiscretisation, ChuteProblem, ChuteSolution, NoSteadySolution,
                     assemble_solution, make_discretisation, solve_chute, state_from_profile)

Array = NDArray[np.float64]
TRIAL_ITER = 20                 # Newton iterations allowed to a trial solve (converged ones take < 12)
BANDS = 2                       # the discretisation's Jacobian has 2 sub- and 2 super-diagonals


@dataclass(frozen=True)
class CurvePoint:
    """One converged point of the solution curve theta -> profile."""
    theta_deg: float
    u: Array                    # [ln T_i (cells, increasing P), ln T_b]
    nu_max: float
    surface_height: float
    T_base: float
    residual: float


@dataclass
class Curve:
    points: list[CurvePoint] = field(default_factory=list)
    folds: list[float] = field(default_factory=list)    # theta where d theta/ds changed sign
    stop_reason: str = ""

    @property
    def theta(self) -> Array:
        return np.array([p.theta_deg for p in self.points])

    @property
    def nu_max(self) -> Array:
        return np.array([p.nu_max for p in self.points])


def _with_theta(problem: ChuteProblem, theta_deg: float) -> ChuteProblem:
    return dataclasses.replace(problem, theta_deg=float(theta_deg))


def _with_holdup(problem: ChuteProblem, holdup: float) -> ChuteProblem:
    return dataclasses.replace(problem, holdup=float(holdup))


def _disc_at(problem: ChuteProblem, theta: float, scale: float) -> ChuteDiscretisation:
    """The discretisation at theta with the wall-row scales of `solver.set_scales` (the Dirichlet
    row's scale fixed at `scale`, so the residual is a smooth function of theta)."""
    disc = ChuteDiscretisation(_with_theta(problem, theta))
    disc.scale_hint = scale
    disc.flux_scale = max(abs(disc.pb.p_base * disc.tan), 1e-12)
    return disc


def _scaled_residual(disc: ChuteDiscretisation, u: Array, scale: float) -> Array:
    """F / scale, with the energy rows and the wall row of comparable size."""
    return disc.residual(u) / scale


def _point(problem: ChuteProblem, theta: float, u: Array, residual: float,
           scale: float) -> CurvePoint:
    sol = assemble_solution(_disc_at(problem, theta, scale), u, residual, 0)
    return CurvePoint(theta, u.copy(), float(np.max(sol.nu)), sol.surface_height, sol.T_base,
                      residual)


# ---------------------------------------------------------------- natural-parameter continuation
def continue_natural(problem: ChuteProblem, start: ChuteSolution, target: float,
                     parameter: str = "theta", step: float = 0.25, min_step: float = 1e-3,
                     tol: float = 1e-10, max_iter: int = TRIAL_ITER
                     ) -> tuple[ChuteSolution, list[ChuteSolution]]:
    """Step `parameter` ("theta" in degrees or "holdup" in particles per d^2) from the value of
    `problem` (where `start` is a converged solution) to `target`, each solve started from the
    previous profile; halves the step on failure. Returns (solution at target, path).

    Raises NoSteadySolution when the step falls below `min_step` (typically at a fold: the branch
    ends between the last converged value and the next, and no steady solution of this branch
    exists beyond)."""
    if parameter not in ("theta", "holdup"):
        raise ValueError(f"parameter must be 'theta' or 'holdup', not {parameter!r}")
    value = problem.theta_deg if parameter == "theta" else problem.holdup
    replace = _with_theta if parameter == "theta" else _with_holdup
    sol, path = start, [start]
    h = math.copysign(min(step, abs(target - value)) if target != value else 0.0, target - value)
    while abs(target - value) > 1e-12:
        nxt = value + h if abs(h) < abs(target - value) else target
        try:
            new_pb = replace(problem, nxt)
            sol_new = solve_chute(new_pb, initial=(sol.P * new_pb.p_base / sol.P[0], sol.T),
                                  tol=tol, max_iter=max_iter)
        except NoSteadySolution as exc:
            h *= 0.5
            if abs(h) < min_step:
                raise NoSteadySolution(
                    f"continuation in {parameter} from {start_value(problem, parameter)} stopped at "
                    f"{value:.6g}: no solution of this branch at {value + 2 * h:.6g} (a fold or the "
                    f"end of the branch; last error: {exc})", exc.residual) from None
            continue
        value, sol = nxt, sol_new
        path.append(sol)
        h = math.copysign(min(abs(h) * 1.5, step), target - value)
    return sol, path


def start_value(problem: ChuteProblem, parameter: str) -> float:
    return problem.theta_deg if parameter == "theta" else problem.holdup


# ---------------------------------------------------------------- pseudo-arclength in theta
def _residual_and_jacobian(problem: ChuteProblem, theta: float, u: Array, scale: float,
                           dtheta: float = 1e-6) -> tuple[Array, Array, Array]:
    """F/scale at (u, theta), its banded u-Jacobian, and dF/dtheta (forward difference)."""
    disc = _disc_at(problem, theta, scale)
    F = lambda v: _scaled_residual(disc, v, scale)   # noqa: E731
    f0 = F(u)
    ab = banded_jacobian(F, u, f0, BANDS, BANDS)
    disc_h = _disc_at(problem, theta + dtheta, scale)
    f_theta = (_scaled_residual(disc_h, u, scale) - f0) / dtheta
    return f0, ab, f_theta


def _dense_from_banded(ab: Array, lower: int, upper: int) -> Array:
    n = ab.shape[1]
    J = np.zeros((n, n))
    for j in range(n):
        i0, i1 = max(0, j - upper), min(n, j + lower + 1)
        J[i0:i1, j] = ab[upper + np.arange(i0, i1) - j, j]
    return J


def _bordered(ab: Array, f_theta: Array, row: Array) -> Array:
    """The (N+1) x (N+1) matrix [[J, dF/dtheta], [row]]."""
    n = ab.shape[1]
    A = np.zeros((n + 1, n + 1))
    A[:n, :n] = _dense_from_banded(ab, BANDS, BANDS)
    A[:n, n] = f_theta
    A[n, :] = row
    return A


def _weights(n: int) -> Array:
    w = np.full(n + 1, 1.0 / n)
    w[-1] = 1.0
    return w


def _tangent(ab: Array, f_theta: Array, previous: Array) -> Array:
    """Unit (in the W-norm) tangent of F(u, theta) = 0, oriented along `previous`."""
    w = _weights(ab.shape[1])
    A = _bordered(ab, f_theta, previous * w)
    rhs = np.zeros(ab.shape[1] + 1)
    rhs[-1] = 1.0
    t = np.linalg.solve(A, rhs)
    t /= math.sqrt(float(np.sum(w * t * t)))
    return t if float(np.sum(w * t * previous)) >= 0.0 else -t


def _correct(problem: ChuteProblem, x_pred: Array, t: Array, lu: tuple, scale: float, tol: float,
             max_iter: int = 12) -> tuple[Array, float] | None:
    """Chord-Newton on [F(u, theta); t.W(x - x_pred)] = 0 with the bordered Jacobian factorised at
    the previous curve point (`lu`); None when it fails to converge."""
    w = _weights(x_pred.size - 1)
    x = x_pred.copy()
    last = math.inf
    for _ in range(max_iter):
        try:
            disc = _disc_at(problem, x[-1], scale)
            f0 = _scaled_residual(disc, x[:-1], scale)
        except (ValueError, FloatingPointError):
            return None
        g = float(np.sum(w * t * (x - x_pred)))
        norm = float(np.max(np.abs(f0)))
        if not np.isfinite(norm) or norm > 2.0 * last:
            return None
        if norm < tol and abs(g) < 1e-9:
            return x, norm
        last = norm
        dx = lu_solve(lu, -np.concatenate([f0, [g]]))
        if not np.all(np.isfinite(dx)) or np.max(np.abs(dx[:-1])) > 1.0:
            return None
        x = x + dx
    return None


RUNAWAY_T = 1e4             # T_base beyond which the curve is called a runaway (T -> infinity)
NU_MAX_MARGIN = 1e-3        # stop this close to the closure's maximum density


def trace_arclength(problem: ChuteProblem, start: ChuteSolution, direction: float = +1.0,
                    theta_window: tuple[float, float] = (5.0, 40.0), ds: float = 0.05,
                    ds_min: float = 1e-4, ds_max: float = 0.4, max_steps: int = 400,
                    tol: float = 1e-7, stop_theta: float | None = None,
                    need_fold: bool = False) -> Curve:
    """Follow the solution curve through `start` (a converged solution of `problem`) with
    pseudo-arclength steps, initially towards increasing theta if direction > 0.

    Stops (reason in `Curve.stop_reason`) when theta leaves `theta_window`; when the densest point
    comes within NU_MAX_MARGIN of the closure's maximum density; when T_base exceeds RUNAWAY_T
    (the layer heats up without bound: no steady state beyond); when the step falls below
    `ds_min`; after `max_steps`; or, with `stop_theta`, when theta crosses it (after a fold if
    need_fold)."""
    u0 = state_from_profile(problem, start.P, start.T)
    scale = make_discretisation(problem, u0)[1]
    theta0 = problem.theta_deg
    nu_cap = problem.closure.nu_max - NU_MAX_MARGIN
    curve = Curve(points=[_point(problem, theta0, u0, start.residual, scale)])
    x = np.concatenate([u0, [theta0]])
    previous = np.zeros_like(x)
    previous[-1] = math.copysign(1.0, direction)
    f0, ab, f_theta = _residual_and_jacobian(problem, theta0, u0, scale)
    t = _tangent(ab, f_theta, previous)
    lu = lu_factor(_bordered(ab, f_theta, _weights(u0.size) * t))
    for _ in range(max_steps):
        res = _correct(problem, x + ds * t, t, lu, scale, tol)
        if res is None:
            ds *= 0.5
            if ds < ds_min:
                curve.stop_reason = (f"step below {ds_min} at theta = {x[-1]:.5f} deg: the curve "
                                     "cannot be followed further")
                return curve
            continue
        x_new, norm = res
        try:
            f0, ab, f_theta = _residual_and_jacobian(problem, x_new[-1], x_new[:-1], scale)
            t_new = _tangent(ab, f_theta, t)
            lu_new = lu_factor(_bordered(ab, f_theta, _weights(u0.size) * t_new))
        except (ValueError, FloatingPointError, np.linalg.LinAlgError):
            ds *= 0.5
            continue
        lu = lu_new
        if t_new[-1] * t[-1] < 0.0:
            curve.folds.append(_fold_theta(x, x_new, t, t_new))
        crossed = (stop_theta is not None and (x_new[-1] - stop_theta) * (x[-1] - stop_theta) <= 0.0
                   and x[-1] != stop_theta and (curve.folds or not need_fold))
        x, t = x_new, t_new
        point = _point(problem, x[-1], x[:-1], norm, scale)
        curve.points.append(point)
        if crossed:
            curve.stop_reason = "crossed the target theta"
            return curve
        if not (theta_window[0] <= x[-1] <= theta_window[1]):
            curve.stop_reason = f"theta left the window [{theta_window[0]}, {theta_window[1]}] deg"
            return curve
        if point.nu_max > nu_cap:
            curve.stop_reason = (f"max nu reached {point.nu_max:.4f}, the closure's limit, at "
                                 f"theta = {x[-1]:.5f} deg: the branch ends there")
            return curve
        if point.T_base > RUNAWAY_T:
            curve.stop_reason = (f"T_base > {RUNAWAY_T:g} at theta = {x[-1]:.5f} deg: the layer "
                                 "heats up without bound, no steady state beyond")
            return curve
        ds = min(ds * 1.3, ds_max)
    curve.stop_reason = f"{max_steps} steps"
    return curve


def _fold_theta(x0: Array, x1: Array, t0: Array, t1: Array) -> float:
    """theta at the fold between two points: where d theta/ds, linear between them, vanishes."""
    a, b = t0[-1], t1[-1]
    s = a / (a - b)
    return float(x0[-1] + s * (x1[-1] - x0[-1]))


def _polish_at(problem: ChuteProblem, a: CurvePoint, b: CurvePoint, tol: float) -> ChuteSolution:
    """Newton at problem's theta from the curve interpolated between points a and b."""
    theta0 = problem.theta_deg
    s = (theta0 - a.theta_deg) / (b.theta_deg - a.theta_deg) if b.theta_deg != a.theta_deg else 1.0
    u = (1.0 - s) * a.u + s * b.u
    P = ChuteDiscretisation(problem).P
    return solve_chute(problem, initial=(np.concatenate([P, [problem.p_base]]), np.exp(u)), tol=tol)


def reach_theta(problem: ChuteProblem, seed_problem: ChuteProblem, seed: ChuteSolution,
                tol: float = 1e-10, **trace_kw) -> tuple[ChuteSolution, Curve]:
    """The solution at problem's theta on the curve through `seed` (a solution of seed_problem,
    which differs from problem only in theta), by pseudo-arclength continuation."""
    target = problem.theta_deg
    direction = 1.0 if target >= seed_problem.theta_deg else -1.0
    lo, hi = sorted((seed_problem.theta_deg, target))
    window = trace_kw.pop("theta_window", (lo - 5.0, hi + 5.0))
    curve = trace_arclength(seed_problem, seed, direction, window, stop_theta=target, **trace_kw)
    if curve.stop_reason != "crossed the target theta":
        raise NoSteadySolution(f"the solution curve from theta = {seed_problem.theta_deg} deg does "
                               f"not reach {target} deg: {curve.stop_reason}", np.inf)
    return _polish_at(problem, curve.points[-2], curve.points[-1], tol), curve


def other_branch(problem: ChuteProblem, start: ChuteSolution,
                 theta_window: tuple[float, float] | None = None, tol: float = 1e-10,
                 **trace_kw) -> tuple[ChuteSolution, list[Curve]]:
    """A different solution at the same theta on the solution curve through `start`.

    Traces in both directions of theta until the curve, after a fold, crosses start's theta
    again, then polishes there with `solve_chute` (Newton, tolerance `tol`). Raises
    NoSteadySolution when neither direction returns within the window (default theta0 -+ 5 deg),
    i.e. when the curve through `start` is single-valued in theta there; the message says where
    each direction ended."""
    theta0 = problem.theta_deg
    window = theta_window or (max(theta0 - 5.0, 0.5), min(theta0 + 5.0, 89.5))
    reasons, curves = [], []
    for direction in (+1.0, -1.0):
        curve = trace_arclength(problem, start, direction, window, stop_theta=theta0,
                                need_fold=True, **trace_kw)
        curves.append(curve)
        side = "larger" if direction > 0 else "smaller"
        if curve.stop_reason != "crossed the target theta":
            folds = ", ".join(f"{f:.4f}" for f in curve.folds) or "none"
            reasons.append(f"towards {side} theta: {curve.stop_reason} (folds: {folds})")
            continue
        sol = _polish_at(problem, curve.points[-2], curve.points[-1], tol)
        if np.max(np.abs(np.log(sol.T / start.T))) < 1e-6:
            reasons.append(f"towards {side} theta the curve came back to the starting solution")
            continue
        return sol, curves
    raise NoSteadySolution(f"no other steady solution at theta = {theta0} deg on the solution "
                           f"curve through this one (theta in [{window[0]}, {window[1]}] deg): "
                           + "; ".join(reasons), np.inf)


def solve_branch(problem: ChuteProblem, branch: str, tol: float = 1e-10,
                 seed_offsets: tuple[float, ...] = (0.5, 1.0, 2.0)) -> ChuteSolution:
    """A converged solution labelled `branch` ("dense" or "dilute", criterion
    `solver.branch_label`) at problem's theta, or NoSteadySolution saying why not.

    1. Newton from the branch's initial guess (`solver.initial_guess`).
    2. If that fails or lands on the other label: a seed of the requested label is sought at
       theta offset by `seed_offsets` degrees (towards smaller theta for dense, larger for
       dilute, where that branch is easy to hit) and followed by pseudo-arclength continuation
       to problem's theta.
    3. If that curve arrives with the other label, `other_branch` looks for a second solution
       on it."""
    if branch not in ("dense", "dilute"):
        raise ValueError(f"branch must be 'dense' or 'dilute', not {branch!r}")
    notes = []
    try:
        sol = solve_chute(problem, branch=branch, tol=tol)
        if sol.branch == branch:
            return _note(sol, "direct Newton from the branch's initial guess")
        notes.append(f"Newton from the {branch} guess found the {sol.branch} solution")
    except NoSteadySolution as exc:
        notes.append(f"Newton from the {branch} guess: {exc}")
    sign = -1.0 if branch == "dense" else 1.0
    found = None
    for offset in seed_offsets:
        seed_pb = _with_theta(problem, problem.theta_deg + sign * offset)
        try:
            seed = solve_chute(seed_pb, branch=branch, tol=tol, max_iter=TRIAL_ITER)
            if seed.branch == branch:
                found = reach_theta(problem, seed_pb, seed, tol=tol)[0]
                break
            notes.append(f"seed at {seed_pb.theta_deg} deg is {seed.branch}")
        except NoSteadySolution as exc:
            notes.append(f"seed at {seed_pb.theta_deg} deg: {exc}")
            if "does not reach" in str(exc):
                break
    if found is None:
        raise NoSteadySolution(f"no {branch} steady solution found at theta = {problem.theta_deg} "
                               "deg: " + "; ".join(notes), np.inf)
    if found.branch == branch:
        return _note(found, f"continued from a {branch} seed at {seed_pb.theta_deg} deg")
    notes.append(f"the curve from the {branch} seed at {seed_pb.theta_deg} deg arrives as "
                 f"{found.branch} (max nu {float(np.max(found.nu)):.4f})")
    try:
        other = other_branch(problem, found, tol=tol)[0]
    except NoSteadySolution as exc:
        raise NoSteadySolution(f"no {branch} steady solution at theta = {problem.theta_deg} deg: "
                               + "; ".join(notes) + f"; {exc}", np.inf) from None
    if other.branch != branch:
        raise NoSteadySolution(f"no {branch} steady solution at theta = {problem.theta_deg} deg: "
                               + "; ".join(notes) + "; the other solution on the curve is "
                               f"{other.branch} too", np.inf)
    return _note(other, "other solution on the curve from a seed")


def _note(sol: ChuteSolution, how: str) -> ChuteSolution:
    sol.meta["found_by"] = how
    return sol


# ---------------------------------------------------------------- the Picard trap, measured
@dataclass(frozen=True)
class PicardReport:
    source: str                      # "implicit" (dissipation implicit) or "lagged" (all lagged)
    perturbation: float              # the start: ln T_newton + perturbation (uniform shift)
    sweeps: int
    newton_residual: float           # scaled residual of the Newton solution
    final_residual: float            # scaled (Newton) residual after the last sweep
    distance: list[float]            # max |ln T - ln T_newton| after each sweep
    T_base: list[float]
    nu_max: list[float]
    rate: float                      # mean factor per sweep by which the distance changes
    drifted: bool                    # the distance grew 10-fold (or, unperturbed, beyond 1e-6)
    diverged: bool                   # the iteration left the closure's domain or stopped being finite


def picard_drift(problem: ChuteProblem, start: ChuteSolution, sweeps: int = 30,
                 perturbation: float = 0.0, source: str = "implicit") -> PicardReport:
    """Plain Picard sweeps started from a converged Newton solution (optionally perturbed by a
    uniform shift of ln T): each sweep freezes the coefficients (nu from the EOS Eq. 42, kappa,
    mu_q, mu, the density gradient, the wall law's coefficients) at the current T, so that the
    discrete energy balance (Eq. 38 with Eq. 45, the same FiPy face values as the residual) is
    linear in T, and solves it for the new T.

    source = "implicit": heating (P tan(theta))^2/mu lagged, dissipation (Gamma/T)_old * T_new;
    source = "lagged": the whole net source from the previous sweep.
    The report gives the distance from the Newton solution after each sweep: a stable fixed point
    pulls a perturbed start back (rate < 1), an unstable one pushes it away (rate > 1)."""
    if source not in ("implicit", "lagged"):
        raise ValueError(f"source must be 'implicit' or 'lagged', not {source!r}")
    u_newton = state_from_profile(problem, start.P, start.T)
    disc, scale = make_discretisation(problem, u_newton)
    newton_residual = float(np.max(np.abs(disc.residual(u_newton)))) / scale
    u = u_newton + perturbation
    d0 = float(np.max(np.abs(u - u_newton)))
    dist: list[float] = []
    Tb: list[float] = []
    nmax: list[float] = []
    diverged = False
    for _ in range(sweeps):
        try:
            with np.errstate(all="raise"):
                T_new = _picard_sweep(disc, u, implicit=(source == "implicit"))
            if not (np.all(np.isfinite(T_new)) and np.all(T_new > 0.0)):
                raise ValueError("non-positive temperature")
            u = np.log(T_new)
            f = disc.cell_fields(u)
        except (ValueError, FloatingPointError, np.linalg.LinAlgError):
            diverged = True
            break
        dist.append(float(np.max(np.abs(u - u_newton))))
        Tb.append(float(f["Tb"]))
        nmax.append(float(max(np.max(f["nu"]), f["nub"])))
    try:
        final = float(np.max(np.abs(disc.residual(u)))) / scale
    except ValueError:
        final = math.inf
    ref = d0 if d0 > 0.0 else (dist[0] if dist else 0.0)
    rate = (dist[-1] / ref) ** (1.0 / len(dist)) if dist and ref > 0.0 else math.nan
    grew = bool(dist) and dist[-1] > (10.0 * d0 if d0 > 0.0 else 1e-6)
    return PicardReport(source=source, perturbation=perturbation, sweeps=len(dist),
                        newton_residual=newton_residual, final_residual=final, distance=dist,
                        T_base=Tb, nu_max=nmax, rate=float(rate), drifted=bool(diverged or grew),
                        diverged=diverged)


def _interior_face_values(disc: ChuteDiscretisation, a: Array) -> Array:
    """FiPy's arithmetic face values (distance-weighted) at the N-1 interior faces, as in the
    residual."""
    var = CellVariable(mesh=disc.mesh, value=a)
    return np.asarray(var.arithmeticFaceValue)[1:-1]


def _picard_sweep(disc: ChuteDiscretisation, u: Array, implicit: bool = True) -> Array:
    """One linear solve for [T_i, T_b] with coefficients frozen at exp(u)."""
    f = disc.cell_fields(u)
    T = f["T"]
    P, g = disc.P, disc.grid
    faces = g.faces
    N = P.size
    c = disc.cos
    # frozen face conductances: flux_f = cos n_f (kappa_f dT/dP + mu_q,f dn/dP); dn/dP frozen
    n, kap, mq = f["n"], f["kappa"], f["mu_q"]
    n_f, k_f, m_f = (_interior_face_values(disc, a) for a in (n, kap, mq))
    dP = np.diff(P)
    a_int = c * n_f * k_f / dP                       # coefficient of (T_{i+1} - T_i) on interior faces
    b_int = c * n_f * m_f * np.diff(n) / dP          # frozen density-gradient part
    vol = np.diff(faces)
    # wall face (index N): second-order one-sided derivative coefficients
    xb, x1, x2 = faces[-1], P[-1], P[-2]
    cb = 1.0 / (xb - x1) + 1.0 / (xb - x2)
    c1 = (xb - x2) / ((x1 - xb) * (x1 - x2))
    c2 = (xb - x1) / ((x2 - xb) * (x2 - x1))
    kw = c * f["nb"] * f["kappab"]
    dn_w = cb * f["nb"] + c1 * n[-1] + c2 * n[-2]
    bw = c * f["nb"] * f["mu_qb"] * dn_w
    A = np.zeros((N + 1, N + 1))
    rhs = np.zeros(N + 1)
    heat = disc.heating(f) + disc.extra
    loss = f["Gamma"] / T if implicit else np.zeros_like(T)
    if not implicit:
        heat = heat - f["Gamma"]
    for i in range(N):
        pre = n[i] * c / vol[i]
        if i + 1 < N:       # upper face i+1 (interior)
            A[i, i + 1] += pre * a_int[i]
            A[i, i] -= pre * a_int[i]
            rhs[i] -= pre * b_int[i]
        else:               # the wall face
            A[i, N] += pre * kw * cb
            A[i, N - 1] += pre * kw * c1
            A[i, N - 2] += pre * kw * c2
            rhs[i] -= pre * bw
        if i > 0:           # lower face i (interior)
            A[i, i] -= pre * a_int[i - 1]
            A[i, i - 1] += pre * a_int[i - 1]
            rhs[i] += pre * b_int[i - 1]
        else:               # free surface: imposed flux
            rhs[i] += pre * disc.top_flux
        A[i, i] -= loss[i]
        rhs[i] -= heat[i]
    base = disc.pb.base
    Tb = f["Tb"]
    if getattr(base, "kind", "") == "temperature":
        A[N, N] = 1.0
        rhs[N] = base.T
    else:
        # wall row: kw (cb T_b + c1 T_{N-1} + c2 T_{N-2}) + bw = q_wall(T_b), q_wall linearised as
        # (q_wall(T_b_old)/T_b_old) T_b (frozen coefficient, the Picard choice)
        q_old = base.wall_flux(f["Gb"], Tb, disc.shear_b)
        A[N, N] = kw * cb - q_old / Tb
        A[N, N - 1] = kw * c1
        A[N, N - 2] = kw * c2
        rhs[N] = -bw
    return np.linalg.solve(A, rhs)


__all__ = ["Curve", "CurvePoint", "PicardReport", "continue_natural", "other_branch",
           "picard_drift", "reach_theta", "solve_branch", "trace_arclength"]
