"""Kinetic-energy time series (Fig. 4) and the stopping / steady / accelerating classification.

Criterion (stated in the report with its numbers): over the judged window — the averaging window
[t_avg_start, t_end] when the series covers it, else the second half of the part after t_start —
fit KE(t) = a + b t by least squares. R = b·(window length)/⟨KE⟩ is the fitted relative change
across the window. The run is
  stopping      if R < −tol, or the final KE is below ke_floor (the flow has come to rest);
  accelerating  if R > +tol;
  steady        otherwise.
Defaults tol = 0.1 (10 % change over the window) and ke_floor = 1e-3 (in m g d).
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np


@dataclass(frozen=True)
class Classification:
    verdict: str  # "stopping", "steady", "accelerating" or "undetermined"
    t0: float
    t1: float
    ke_mean: float
    slope: float
    slope_err: float
    relative_change: float
    ke_final: float
    tol: float
    ke_floor: float

    def sentence(self) -> str:
        return (f"{self.verdict}: over t ∈ [{self.t0:.4g}, {self.t1:.4g}] ⟨KE⟩ = {self.ke_mean:.4g}, "
                f"dKE/dt = {self.slope:.3g} ± {self.slope_err:.2g}, relative change R = "
                f"{self.relative_change:+.3f} (|R| ≤ {self.tol} is steady), final KE = {self.ke_final:.4g} "
                f"(stopped below {self.ke_floor:g})")


def judged_window(t: np.ndarray, t_start: float, t_avg_start: float | None, t_end: float | None) -> tuple[float, float]:
    """The window the classification looks at (see module docstring)."""
    t = np.asarray(t, dtype=float)
    if t_avg_start is not None and t_end is not None and t.size and t[0] <= t_avg_start < t_end <= t[-1] + 1e-9:
        return float(t_avg_start), float(t_end)
    after = t[t >= t_start] if np.any(t >= t_start) else t
    mid = 0.5 * (after[0] + after[-1]) if after.size else 0.0
    return float(mid), float(after[-1]) if after.size else 0.0


def classify(t: np.ndarray, ke: np.ndarray, t0: float, t1: float, tol: float = 0.1,
             ke_floor: float = 1e-3) -> Classification:
    """Classify the KE series on [t0, t1] (criterion in the module docstring)."""
    t = np.asarray(t, dtype=float)
    ke = np.asarray(ke, dtype=float)
    sel = (t >= t0) & (t <= t1) & np.isfinite(ke)
    if sel.sum() < 3:
        nan = float("nan")
        return Classification("undetermined", t0, t1, nan, nan, nan, nan, nan, tol, ke_floor)
    ts, ks = t[sel], ke[sel]
    A = np.stack([np.ones_like(ts), ts - ts.mean()], axis=1)
    coef, *_ = np.linalg.lstsq(A, ks, rcond=None)
    resid = ks - A @ coef
    dof = max(ts.size - 2, 1)
    slope_err = float(np.sqrt(resid @ resid / dof / np.sum((ts - ts.mean()) ** 2)))
    mean = float(ks.mean())
    rel = float(coef[1] * (ts[-1] - ts[0]) / mean) if mean > 0 else float("inf")
    final = float(ks[-1])
    if rel < -tol or final < ke_floor:
        verdict = "stopping"
    elif rel > tol:
        verdict = "accelerating"
    else:
        verdict = "steady"
    return Classification(verdict, float(ts[0]), float(ts[-1]), mean, float(coef[1]), slope_err, rel,
                          final, tol, ke_floor)
