"""The steady criterion of docs/data-format.md §4.3 (the same rules as ed_c/steady.c).

A verdict on the last window of two uniformly sampled series, KE per particle and the bulk
velocity vx_mean: the drift between the window's two halves against its block error.  Sums run
in row order in double precision, as in C, so both implementations give the same verdict on
the same rows.
"""
from __future__ import annotations

import math
from dataclasses import dataclass
from typing import Sequence

VERDICTS = ("steady", "stopping", "accelerating", "collapsed", "not_steady")
N_SUB = 10          # sub-blocks per window (5 per half)
KE_FLOOR = 1e-3     # m g d: below this the flow has come to rest
RUNAWAY_FACTOR = 2.0  # --until-steady: accelerating above this many times KE/N at the switch
DEFAULT_WINDOW = 200.0
DEFAULT_TOL = 0.05
DEFAULT_Z = 3.0


@dataclass(frozen=True)
class Drift:
    mean: float
    drift: float
    err: float


@dataclass(frozen=True)
class Check:
    verdict: str
    t: float
    ke: Drift
    vx: Drift

    def attrs(self) -> dict[str, float | str]:
        """The file attributes of §4.3 for this check."""
        return {"steady_verdict": self.verdict, "steady_t_check": self.t,
                "steady_ke_mean": self.ke.mean, "steady_ke_drift": self.ke.drift,
                "steady_ke_drift_err": self.ke.err, "steady_vx_mean": self.vx.mean,
                "steady_vx_drift": self.vx.drift, "steady_vx_drift_err": self.vx.err}


def rows_per_sub(window: float, dt_series: float) -> int:
    """m of §4.3: rows per sub-block (0 when a window holds too few rows for a check)."""
    M = math.floor(window / dt_series + 1e-9)
    m = M // N_SUB
    return m if m >= 2 else 0


def _mean(v: Sequence[float]) -> float:
    s = 0.0
    for x in v:
        s += x
    return s / len(v)


def _var(v: Sequence[float], mu: float) -> float:
    s = 0.0
    for x in v:
        s += (x - mu) * (x - mu)
    return s / (len(v) - 1)


def drift(values: Sequence[float], m: int) -> Drift:
    """Half-window drift of the last N_SUB*m values (step 2 of §4.3)."""
    last = [float(x) for x in values[len(values) - N_SUB * m:]]
    mu = [_mean(last[b * m:(b + 1) * m]) for b in range(N_SUB)]
    h = N_SUB // 2
    a, b = _mean(mu[:h]), _mean(mu[h:])
    err = math.sqrt((_var(mu[:h], a) + _var(mu[h:], b)) / h)
    return Drift((a + b) / 2.0, b - a, err)


def verdict(ke: Drift, vx: Drift, tol: float = DEFAULT_TOL, z: float = DEFAULT_Z) -> str:
    """Step 3 of §4.3."""
    b_ke = ke.mean + ke.drift / 2.0
    if b_ke < KE_FLOOR:
        return "collapsed"
    if all(abs(s.drift) <= z * s.err and abs(s.drift) <= tol * abs(s.mean) for s in (ke, vx)):
        return "steady"
    if ke.drift > z * ke.err and ke.drift > tol * ke.mean:
        return "accelerating"
    if ke.drift < -z * ke.err and ke.drift < -tol * ke.mean:
        return "stopping"
    return "not_steady"


def check(t: Sequence[float], ke: Sequence[float], vx: Sequence[float], dt_series: float,
          window: float = DEFAULT_WINDOW, tol: float = DEFAULT_TOL, z: float = DEFAULT_Z) -> Check:
    """The check at the last row of series that start after t_switch (the caller's cut)."""
    nan = Drift(math.nan, math.nan, math.nan)
    m = rows_per_sub(window, dt_series)
    if m == 0 or len(ke) < N_SUB * m or len(t) == 0:
        return Check("not_steady", float(t[-1]) if len(t) else math.nan, nan, nan)
    dk, dv = drift(ke, m), drift(vx, m)
    return Check(verdict(dk, dv, tol, z), float(t[-1]), dk, dv)


def scan(t: Sequence[float], ke: Sequence[float], vx: Sequence[float], dt_series: float,
         t_switch: float = 0.0, window: float = DEFAULT_WINDOW, tol: float = DEFAULT_TOL,
         z: float = DEFAULT_Z) -> tuple[float, Check]:
    """What a run records (§4.3 "Runs"): the first time the verdict is steady (NaN if never)
    and the check at the last row, evaluating every row with t - t_switch >= window.

    Rows before t_switch are dropped; the series are the run's own /timeseries."""
    rows = [k for k in range(len(t)) if t[k] >= t_switch - 1e-9]
    tt = [float(t[k]) for k in rows]
    kk = [float(ke[k]) for k in rows]
    vv = [float(vx[k]) for k in rows]
    t_steady = math.nan
    last = Check("not_steady", tt[-1] if tt else math.nan,
                 Drift(math.nan, math.nan, math.nan), Drift(math.nan, math.nan, math.nan))
    for n in range(1, len(tt) + 1):
        if tt[n - 1] - t_switch < window - 1e-9:
            continue
        last = check(tt[:n], kk[:n], vv[:n], dt_series, window, tol, z)
        if last.verdict == "steady" and math.isnan(t_steady):
            t_steady = last.t
    return t_steady, last


def window_check(t: Sequence[float], ke: Sequence[float], vx: Sequence[float], dt_series: float,
                 t0: float, t1: float, tol: float = DEFAULT_TOL, z: float = DEFAULT_Z) -> Check:
    """The check on an averaging window [t0, t1] itself (§4.3 "Runs"): the same rules with the
    window length t1 - t0, on the rows inside it."""
    rows = [k for k in range(len(t)) if t0 - 1e-9 <= t[k] <= t1 + 1e-9]
    return check([float(t[k]) for k in rows], [float(ke[k]) for k in rows],
                 [float(vx[k]) for k in rows], dt_series, t1 - t0, tol, z)


def runaway(c: Check, ke_at_switch: float) -> bool:
    """§4.3: an --until-steady search ends as a runaway."""
    return c.verdict == "accelerating" and c.ke.mean > RUNAWAY_FACTOR * ke_at_switch



def recorded(t: Sequence[float], ke: Sequence[float], vx: Sequence[float],
             attrs: dict) -> tuple[float, Check]:
    """What a run file should hold (§4.3 "Runs"), recomputed from its own /timeseries and
    attributes: t_steady, and the final check — on the averaging window once the run has
    completed it, else the last row's check.  (A stop by inelastic collapse overrides the
    verdict with `collapsed`; that is for the caller, who sees stop_reason.)"""
    dt = float(attrs["dt_series"])
    ts = float(attrs.get("t_switch", math.nan))
    w, tol, z = float(attrs["steady_window"]), float(attrs["steady_tol"]), float(attrs["steady_z"])
    if not math.isfinite(ts):
        return math.nan, Check("not_steady", math.nan, Drift(math.nan, math.nan, math.nan),
                               Drift(math.nan, math.nan, math.nan))
    t_steady, last = scan(t, ke, vx, dt, ts, w, tol, z)
    t0, t1 = float(attrs.get("t_avg_start", math.nan)), float(attrs.get("t_end", math.nan))
    if bool(attrs.get("complete")) and math.isfinite(t0) and math.isfinite(t1):
        last = window_check(t, ke, vx, dt, t0, t1, tol, z)
    return t_steady, last
