"""Damped Newton iteration for F(u) = 0 with a banded Jacobian built by coloured finite differences.

The discretised chute equations couple each unknown only to its neighbours, so columns that are
more than the bandwidth apart can be perturbed together: a Jacobian costs (lower + upper + 1)
residual evaluations whatever the grid size, and each step is a banded LU solve.
"""

from __future__ import annotations

from dataclasses import dataclass
from typing import Callable

import numpy as np
from numpy.typing import NDArray
from scipy.linalg import solve_banded

Array = NDArray[np.float64]


@dataclass
class NewtonResult:
    u: Array
    residual: float        # final max |F| / scale
    iterations: int
    converged: bool
    message: str


def banded_jacobian(F: Callable[[Array], Array], u: Array, f0: Array, lower: int, upper: int,
                    rel_step: float = 1e-7) -> Array:
    """J in scipy's banded storage ab[upper + i - j, j] = dF_i/du_j."""
    n = u.size
    width = lower + upper + 1
    ab = np.zeros((width, n))
    h = rel_step * np.maximum(1.0, np.abs(u))
    for colour in range(width):
        cols = np.arange(colour, n, width)
        up = u.copy()
        up[cols] += h[cols]
        df = (F(up) - f0)
        for j in cols:
            i0, i1 = max(0, j - upper), min(n, j + lower + 1)
            ab[upper + np.arange(i0, i1) - j, j] = df[i0:i1] / h[j]
    return ab


def newton(F: Callable[[Array], Array], u0: Array, lower: int, upper: int, scale: float,
           tol: float = 1e-10, max_iter: int = 60, max_step: float = 1.0) -> NewtonResult:
    """Newton with backtracking on |F|_2; |du| is capped at max_step per component and step.

    Converged when max|F|/scale < tol. Never raises on failure: the caller decides.
    """
    u = np.array(u0, dtype=float)
    try:
        f = F(u)
    except (ValueError, FloatingPointError) as exc:
        return NewtonResult(u, np.inf, 0, False, f"residual undefined at the initial guess: {exc}")
    norm = float(np.max(np.abs(f))) / scale
    for it in range(1, max_iter + 1):
        if not np.isfinite(norm):
            return NewtonResult(u, norm, it - 1, False, "residual not finite")
        if norm < tol:
            return NewtonResult(u, norm, it - 1, True, "converged")
        ab = banded_jacobian(F, u, f, lower, upper)
        try:
            du = solve_banded((lower, upper), ab, -f)
        except (np.linalg.LinAlgError, ValueError) as exc:
            return NewtonResult(u, norm, it, False, f"singular Jacobian: {exc}")
        if not np.all(np.isfinite(du)):
            return NewtonResult(u, norm, it, False, "Newton step not finite")
        big = np.max(np.abs(du))
        if big > max_step:
            du *= max_step / big
        lam = 1.0
        l2 = float(np.linalg.norm(f))
        while lam > 1e-4:
            trial = u + lam * du
            try:
                ft = F(trial)
                nt = float(np.max(np.abs(ft))) / scale
                l2t = float(np.linalg.norm(ft))
            except (ValueError, FloatingPointError):
                nt = l2t = np.inf
            # descent in the 2-norm, for which the Newton direction is a descent direction
            if np.isfinite(l2t) and l2t < (1.0 - 1e-4 * lam) * l2:
                break
            lam *= 0.5
        else:
            return NewtonResult(u, norm, it, False, "line search failed (no descent)")
        u, f, norm = trial, ft, nt
    return NewtonResult(u, norm, max_iter, norm < tol,
                        "converged" if norm < tol else f"no convergence in {max_iter} iterations")
