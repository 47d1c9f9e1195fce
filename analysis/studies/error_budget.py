"""The soft runs' time step and averaging window for a target error on the bulk quantities,
from two accuracy maps (docs/accuracy-maps.md): `python -m analysis budget`.

- **The time step's bias** b(D) at divisor D (dt = t_col / D): the binary-collision map's
  deterministic phase-mean errors of 1 − e² (the energy one collision takes out, which sets the
  granular temperature through the energy balance, Eq. 39) and of the contact time t_col (Eq. 8),
  the larger of the two over pair and base contacts. It is a bound taken from one collision, not a
  flow's measured bias; the soft time-step maps of `make study` measure that one afterwards.
- **The statistical error** of an average over a window L: the averaging map's err_q(L) = A_q / √L
  for each bulk quantity q it measured (the spread of the means of independent segments of one
  long steady run).

They add in quadrature. For each candidate divisor whose bias is below the target, the window
L(D) = max_q A_q² / (target² − b(D)²) meets the target with the slowest quantity; the plan takes
the cheapest pair, a run's steps being proportional to D (W + L), W the steady criterion's window
that precedes the averaging. The window is cut into `n_blocks` blocks of a whole number of
`round_to`, each at least `min_block_tau` times the longest integrated autocorrelation time, so
that the blocks' error bars are not biased low (docs/validation/accuracy.md, "How long to average").
"""
from __future__ import annotations

import argparse
import json
import math
import os
from dataclasses import asdict, dataclass
from typing import Mapping, Sequence

from analysis.errors import AnalysisError
from contract.provenance import k_name

# the soft time-step map's divisors (analysis/studies/accuracy/soft_dt.py, config accuracy.soft_dt_divisors):
# the plan never picks a divisor that no flow map checks
CANDIDATE_DIVISORS = (10.0, 15.0, 20.0, 35.0, 70.0, 140.0)
# the averaging map's rows that are bulk quantities of the profile (its KE/N and mean v_x rows are
# whole-layer series, not bulk profiles)
BULK_PREFIX = "bulk "
TAU_COLUMN = "τ_int [√(d/g)]"
A_COLUMN = "A in err = A/√L [% √(√(d/g))]"
BIAS_COLUMNS = ("1 − e² error, phase mean [%]", "t_col error [%]")


@dataclass(frozen=True)
class Averaging:
    """What the plan reads from an averaging map: A_q (%·√τ) and τ_int (√(d/g)) per bulk quantity."""
    amplitude: Mapping[str, float]
    tau_int: Mapping[str, float]
    theta_deg: float | None = None


@dataclass(frozen=True)
class Plan:
    k: str
    dt_divisor: float
    bias_pct: float
    stat_pct: float
    total_pct: float
    limiting: str
    n_blocks: int
    block_length: float
    window: float
    t_max: float
    run_args: str


def _column(m: dict, name: str) -> int:
    try:
        return list(m["columns"]).index(name)
    except (KeyError, ValueError):
        raise AnalysisError(f"{m.get('map', '?')} map: no column {name!r} (columns: {m.get('columns')})") from None


def read_averaging(m: dict) -> Averaging:
    """The bulk rows of an averaging map file (analysis/studies/accuracy/averaging.py)."""
    if m.get("map") != "averaging":
        raise AnalysisError(f"not an averaging map: map = {m.get('map')!r}")
    ia, it = _column(m, A_COLUMN), _column(m, TAU_COLUMN)
    amp, tau = {}, {}
    for r in m["rows"]:
        name = str(r[0])
        if name.startswith(BULK_PREFIX) and r[ia] is not None and math.isfinite(float(r[ia])):
            amp[name] = float(r[ia])
            tau[name] = float(r[it]) if r[it] is not None else math.nan
    if not amp:
        raise AnalysisError("the averaging map has no bulk quantity with a fitted amplitude A")
    theta = next((c.get("theta_deg") for c in m.get("block_calibration", [])), None)
    return Averaging(amp, tau, theta)


def read_bias(m: dict) -> dict[str, dict[float, float]]:
    """{k name: {divisor: bias %}} from a binary-collision map file (analysis/studies/accuracy/binary.py):
    the largest |phase-mean error| of 1 − e² and t_col over its contacts. A failed case is an infinite bias."""
    if not str(m.get("map", "")).startswith("binary"):
        raise AnalysisError(f"not a binary-collision map: map = {m.get('map')!r}")
    ik, idv = _column(m, "k [mg/d]"), _column(m, "divisor")
    ib = [_column(m, c) for c in BIAS_COLUMNS]
    out: dict[str, dict[float, float]] = {}
    for r in m["rows"]:
        vals = [r[i] for i in ib]
        b = max(abs(float(v)) for v in vals) if all(isinstance(v, (int, float)) for v in vals) else math.inf
        d = out.setdefault(k_name(float(r[ik])), {})
        div = float(r[idv])
        d[div] = max(d.get(div, 0.0), b)
    return out


def window_for(avg: Averaging, stat_pct: float) -> tuple[float, str]:
    """The averaging length whose statistical error is stat_pct for every bulk quantity, and the
    quantity that sets it: L = max_q (A_q / stat)²."""
    need = {q: (a / stat_pct) ** 2 for q, a in avg.amplitude.items()}
    q = max(need, key=need.get)
    return need[q], q


def blocks_for(length: float, n_blocks: int, tau_max: float, min_block_tau: float, round_to: float) -> float:
    """The block length: length / n_blocks rounded up to a whole number of round_to, and at least
    min_block_tau · τ_int."""
    b = max(length / n_blocks, min_block_tau * tau_max if math.isfinite(tau_max) else 0.0)
    return round_to * math.ceil(b / round_to - 1e-9)


def plan_k(k: str, bias: Mapping[float, float], avg: Averaging, target_pct: float, *,
           divisors: Sequence[float] = CANDIDATE_DIVISORS, n_blocks: int = 5, steady_window: float = 100.0,
           wait: float = 300.0, min_block_tau: float = 2.0, round_to: float = 5.0) -> Plan:
    """The cheapest (divisor, window) at k that meets target_pct in quadrature (module docstring).

    >>> avg = Averaging({"bulk v_x": 21.0, "bulk T": 33.0}, {"bulk v_x": 14.0, "bulk T": 10.0})
    >>> p = plan_k("2e5", {10.0: 0.95, 15.0: 0.54, 20.0: 0.37}, avg, 2.0, divisors=(10, 15, 20))
    >>> p.dt_divisor, p.limiting, p.n_blocks * p.block_length == p.window, p.total_pct <= 2.0
    (10.0, 'bulk T', True, True)
    """
    if not target_pct > 0:
        raise AnalysisError(f"the error target must be > 0 %, got {target_pct}")
    tau_max = max((t for t in avg.tau_int.values() if math.isfinite(t)), default=math.nan)
    best = None
    for d in sorted(float(x) for x in divisors):
        b = bias.get(d)
        if b is None or not b < target_pct:
            continue
        stat = math.sqrt(target_pct ** 2 - b ** 2)
        need, q = window_for(avg, stat)
        block = blocks_for(need, n_blocks, tau_max, min_block_tau, round_to)
        window = n_blocks * block
        cost = d * (steady_window + window)
        if best is None or cost < best[0]:
            best = (cost, d, b, q, block, window)
    if best is None:
        have = ", ".join(f"{d:g}: {bias[d]:.2f} %" for d in sorted(bias) if d in {float(x) for x in divisors})
        raise AnalysisError(f"k = {k}: no divisor of {', '.join(f'{float(d):g}' for d in divisors)} has a time-step "
                            f"bias below the target {target_pct:g} % (the binary map gives {have or 'none of them'})")
    _, d, b, q, block, window = best
    stat = max(a / math.sqrt(window) for a in avg.amplitude.values())
    t_max = steady_window + window + wait
    args = (f"--dt-divisor {d:g} --steady-window {steady_window:g} --n-blocks {n_blocks} "
            f"--block-length {block:g} --t-max {t_max:g}")
    return Plan(k, d, b, stat, math.hypot(b, stat), q, n_blocks, block, window, t_max, args)


def plan_file(averaging: dict, binary: dict, ks: Sequence[str], target_pct: float, sources: Mapping[str, str],
              **kw) -> dict:
    """The plan of every k, with what it was made from (the JSON `python -m analysis budget` writes)."""
    avg, bias = read_averaging(averaging), read_bias(binary)
    plans = {}
    for k in ks:
        name = k_name(float(k))
        if name not in bias:
            raise AnalysisError(f"the binary map has no k = {name} (it has {', '.join(sorted(bias)) or 'none'})")
        plans[name] = asdict(plan_k(name, bias[name], avg, target_pct, **kw))
    return {"target_pct": target_pct, "rule": "cheapest divisor x window with sqrt(bias^2 + stat^2) <= target",
            "sources": dict(sources), "averaging_theta_deg": avg.theta_deg,
            "amplitude_pct_sqrt_tau": dict(avg.amplitude), "tau_int": dict(avg.tau_int),
            "options": {k: (list(v) if isinstance(v, tuple) else v) for k, v in kw.items()}, "per_k": plans}


def describe(plan: dict) -> list[str]:
    """One line per k, in words."""
    return [f"k = {k}: divisor {p['dt_divisor']:g} (time-step bias ≤ {p['bias_pct']:.2f} %), "
            f"{p['n_blocks']} × {p['block_length']:g} = {p['window']:g} √(d/g) of averaging "
            f"(statistical {p['stat_pct']:.2f} %, set by {p['limiting']}), {p['total_pct']:.2f} % in all; "
            f"--t-max {p['t_max']:g}" for k, p in plan["per_k"].items()]


def _load(path: str) -> dict:
    try:
        with open(path) as f:
            return json.load(f)
    except (OSError, json.JSONDecodeError) as ex:
        raise AnalysisError(f"{path}: {ex}") from None


def add_parser(sub) -> None:
    p = sub.add_parser("budget", help="the soft runs' divisor and averaging window for an error target (JSON plan)",
                       description=__doc__.split("\n\n")[0] + " Times in √(d/g), errors in per cent of the "
                       "bulk mean (the averaging map's measure).",
                       formatter_class=argparse.RawDescriptionHelpFormatter)
    p.add_argument("--averaging", required=True, help="averaging map file (python -m analysis accuracy averaging)")
    p.add_argument("--binary", required=True, help="binary-collision map file (python -m analysis accuracy binary)")
    p.add_argument("--k", nargs="+", required=True, help="stiffnesses to plan, mg/d (each must be in the binary map)")
    p.add_argument("--target", type=float, default=2.0, help="error target on every bulk quantity, %% (default 2)")
    p.add_argument("--divisors", type=float, nargs="+", default=list(CANDIDATE_DIVISORS),
                   help="candidate dt divisors (default: the soft time-step map's)")
    p.add_argument("--n-blocks", type=int, default=5, help="blocks of the averaging window (default 5)")
    p.add_argument("--steady-window", type=float, default=100.0,
                   help="the steady criterion's window before the averaging starts, √(d/g) (default 100)")
    p.add_argument("--wait", type=float, default=300.0,
                   help="how much longer a run may take to turn steady: --t-max = window + this, √(d/g) (default 300)")
    p.add_argument("--min-block-tau", type=float, default=2.0,
                   help="shortest block in units of the longest τ_int (default 2)")
    p.add_argument("-o", "--output", required=True, help="plan file to write (JSON)")


def main(args: argparse.Namespace) -> int:
    if args.n_blocks < 2:
        raise AnalysisError(f"--n-blocks must be >= 2, got {args.n_blocks}")
    for name in ("steady_window", "wait", "min_block_tau"):
        if not getattr(args, name) >= 0:
            raise AnalysisError(f"--{name.replace('_', '-')} must be >= 0, got {getattr(args, name)}")
    plan = plan_file(_load(args.averaging), _load(args.binary), args.k, args.target,
                     {"averaging": args.averaging, "binary": args.binary},
                     divisors=tuple(args.divisors), n_blocks=args.n_blocks, steady_window=args.steady_window,
                     wait=args.wait, min_block_tau=args.min_block_tau)
    plan["findings"] = describe(plan)
    os.makedirs(os.path.dirname(os.path.abspath(args.output)), exist_ok=True)
    with open(args.output + ".tmp", "w") as f:
        json.dump(plan, f, indent=1)
        f.write("\n")
    os.replace(args.output + ".tmp", args.output)
    for line in plan["findings"]:
        print(line)
    return 0
