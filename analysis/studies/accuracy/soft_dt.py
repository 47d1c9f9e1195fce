"""The soft time-step map: at one k, every dt divisor (dt = t_col/divisor, t_col
from Eq. 8) starts from the same steady state (`--init`) and averages over the same fixed
window, so that only the time step differs; the error is against the largest divisor."""
from __future__ import annotations

import argparse
import math
import os
import shlex
import sys
from typing import Sequence

from contract import commands
from contract.profile_file import Profile

from analysis.errors import AnalysisError
from analysis.studies.accuracy.base import (ERROR_DEFINITION, QUANTITIES, bulk_errors, execute, layout, load,
                                            new_figure, pct, save_figure, soft_profile, write_map)
from analysis.studies.accuracy.block_calibration import calibration_from_args, describe, factors
from analysis.studies.accuracy.interface import (AccuracyMap, Run, calibration_option, numbers, output_option,
                                                 positive, run_args_option, runs_dir, start_options)
from contract.provenance import k_name
from analysis.estimators.timeseries import run_verdict
from analysis.studies.window.runs import _attrs as run_attrs

BOUND = 1.0   # % : the time-step error a default divisor must stay under
DIVISORS = (10, 15, 20, 35, 70, 140)   # the largest is the reference
T_AVG_START = 10.0   # the averaging window [T_AVG_START, T_END] of every run, in N_BLOCKS blocks
T_END = 110.0
N_BLOCKS = 5


def run_path(runs: str, k: float, div: float, engine: str = "yade") -> str:
    """A LAMMPS run's name carries its engine, so that both engines' maps can share a folder."""
    tag = "" if engine == "yade" else f"{engine}_"
    return os.path.join(runs, f"soft_dt_{tag}k{k_name(k)}_div{div:g}.h5")


def command(init: str, theta: float, k: float, div: float, t0: float, t1: float, out: str,
            extra: Sequence[str] = (), engine: str = "yade") -> list[str]:
    return commands.soft_chute(engine, ["--theta", repr(theta), "--k", repr(k), "--dt-divisor", repr(div),
                                        "--init", init, "--t-avg-start", repr(t0), "--t-end", repr(t1),
                                        "--n-blocks", str(N_BLOCKS), *extra, "--continue", "--out", out])


def plan(runs: str, init: str, theta: float, k: float, divisors: Sequence[float], t0: float,
         t1: float, extra: Sequence[str] = (), engine: str = "yade") -> dict[float, Run]:
    """divisor → run, the cheap divisors first: an interrupted map has its fast points."""
    return {div: Run(tuple(command(init, theta, k, div, t0, t1, run_path(runs, k, div, engine), extra, engine)),
                     run_path(runs, k, div, engine), continues=True)
            for div in sorted(divisors)}


def build(runs: str, init: str, theta: float, k: float, divisors: Sequence[float], t0: float,
          t1: float, extra: Sequence[str] = (), engine: str = "yade") -> dict[float, Profile]:
    """Make the runs of `plan`, each with its profile file."""
    os.makedirs(runs, exist_ok=True)
    ps = {}
    for div, r in plan(runs, init, theta, k, divisors, t0, t1, extra, engine).items():
        run = execute(r)
        prof = load(soft_profile(run, run[:-3] + "_prof.h5"))
        for key, v in run_attrs(run).items():       # the cost and the divisor live in the run file
            prof.attrs.setdefault(key, v)
        ps[div] = prof
    return ps


def cost(p: Profile) -> float:
    """Wall seconds per √(d/g) over the whole run."""
    t = float(p.attrs.get("t_end", math.nan))
    return float(p.attrs.get("wall_seconds", math.nan)) / t if t > 0 else math.nan


def choose(errs: dict[float, dict], ref_div: float) -> tuple[float | None, str]:
    """The cheapest divisor from which on every quantity is either under BOUND or not resolved
    from the reference (deviation ≤ 2 combined σ): below the map's resolution, the runs cannot
    tell a time-step error from noise, and the deterministic bound is the binary-collision map's."""
    def ok(e) -> bool:
        return math.isfinite(e.rms) and (e.rms < BOUND or not e.resolved)
    good = None
    for d in sorted(errs, reverse=True):
        if not all(ok(e) for e in errs[d].values()):
            break
        good = d
    if good is None:
        return None, f"the largest divisor below {ref_div:g} already deviates from it by more than {BOUND:g} % (resolved)"
    under = [e for d in errs if d >= good for e in errs[d].values()]
    unresolved = all(not e.resolved for e in under)
    smax = max(e.stat for e in under)
    return good, (f"from divisor {good:g} on, every bulk deviation from divisor {ref_div:g} is "
                  + (f"within its statistical error (none resolved above 2 σ; σ up to {smax:.1f} %): the time-step "
                     "error is below this map's resolution, and the binary-collision map bounds it"
                     if unresolved else f"under {BOUND:g} % or within 2 σ of the statistical error"))


def make_map(ps: dict[float, Profile], out_dir: str, command_line: str, init: str, theta: float, k: float,
             calibration: Sequence[dict] | None = None, calibration_source: str = "") -> str:
    """calibration: the averaging map's block_calibration (analysis/studies/accuracy/block_calibration.py); with
    it, the statistical errors are those of the runs' block layout times its measured ratio."""
    ref_div = max(ps)
    ref = ps[ref_div]
    raw = {d: bulk_errors(p, ref) for d, p in ps.items() if d != ref_div}
    n, blk = layout(ref)
    f = factors(calibration, n, blk) if calibration else None
    # every run has the reference's layout: the same ratios on both sides of each difference
    errs = {d: bulk_errors(p, ref, fa=f, fb=f) for d, p in ps.items() if d != ref_div} if f else raw
    c_ref = cost(ref)
    cols = (["divisor", "window check", "KE/N (window)", "wall per τ [s]", "cost / cost(ref)"]
            + [f"{q} RMS (stat) [%]" for q in QUANTITIES] + [f"{q} max [%]" for q in ("vx", "T")])
    rows = []
    for d in sorted(ps):
        p = ps[d]
        e = errs.get(d, {})
        ke = p.timeseries.get("ke_per_particle")
        t = p.timeseries.get("t")
        win = (t >= float(p.attrs.get("t_avg_start", 0))) if t is not None else None
        rows.append([f"{d:g}", run_verdict(p.attrs, p.timeseries).name,
                     pct(float(ke[win].mean()), 3) if ke is not None and win is not None and win.any() else None,
                     pct(cost(p), 3), pct(cost(p) / c_ref, 3)]
                    + [f"{e[q].rms:.2f} ({e[q].stat:.2f})" if q in e else "reference" for q in QUANTITIES]
                    + [pct(e[q].max, 2) if q in e else None for q in ("vx", "T")])
    chosen, why = choose(errs, ref_div)
    findings = [f"divisor {d:g}: " + ", ".join(f"{q} {errs[d][q].rms:.2f} ± {errs[d][q].stat:.2f} %" for q in QUANTITIES)
                + f"; cost ×{cost(ps[d]) / c_ref:.2f} of divisor {ref_div:g}" for d in sorted(errs)]
    a0 = ref.attrs
    findings.append(f"averaging window [{float(a0.get('t_avg_start', math.nan)):g}, {float(a0.get('t_end', math.nan)):g}] "
                    f"in {n} blocks: the statistical error sets how small an error this map can resolve")
    if f:
        raw_choice, _ = choose(raw, ref_div)
        findings.append(f"statistical errors are the {n} × {blk:g} blocks' times the ratio measured for that layout "
                        f"({describe(f)}; {calibration_source or 'the averaging map'}): {blk:g}-long blocks are "
                        f"about one autocorrelation time, and their own error is biased low. With the uncorrected "
                        f"block errors the rule would choose divisor "
                        + (f"{raw_choice:g}" if raw_choice is not None else "none"))
    elif calibration is not None:
        findings.append(f"the block calibration has no {n} × {blk:g} layout: statistical errors are the blocks' own, "
                        f"biased low if a block is not much longer than τ_int")
    fig = figure(ps, errs, ref_div, out_dir, k)
    return write_map(out_dir, {
        "map": f"soft_dt_k{k_name(k)}",
        "title": f"Soft spheres, k = {k_name(k)}: time-step divisor at θ = {theta:g}°"
                 + "".join(f" ({e})" for e in sorted({p.engine for p in ps.values()} - {"YADE", ""})),
        "command": command_line,
        "reference": f"divisor {ref_div:g} at the same k; every run warm-started from {os.path.basename(init)}",
        "error_definition": ERROR_DEFINITION, "columns": cols, "rows": rows, "figure": fig,
        "choice": why, "chosen_divisor": chosen, "findings": findings})


def figure(ps: dict[float, Profile], errs: dict, ref_div: float, out_dir: str, k: float) -> str:
    import matplotlib.ticker
    fig, (a1, a2) = new_figure(2, (11, 4))
    ds = sorted(errs)
    for q, mk in zip(QUANTITIES, "osd^v"):
        r = [errs[d][q].rms for d in ds]
        s = [2.0 * errs[d][q].stat for d in ds]     # the rule's threshold: solid above dotted = resolved
        a1.plot(ds, r, mk + "-", label=f"{q} RMS")
        a1.plot(ds, s, mk + ":", color=a1.lines[-1].get_color(), alpha=0.6, lw=1)
    a1.axhline(BOUND, color="k", lw=0.8, ls="--", label=f"{BOUND:g} % bound")
    a1.set_xscale("log"); a1.set_yscale("log")
    a1.set_xlabel("dt divisor (dt = t_col / divisor)"); a1.set_ylabel(f"bulk deviation from divisor {ref_div:g}  [%]")
    a1.set_title(f"k = {k_name(k)}: error (solid) and 2 σ statistical error (dotted)", fontsize=9)
    a1.legend(fontsize=7)
    dd = sorted(ps)
    a2.plot(dd, [cost(ps[d]) for d in dd], "ko-", label="measured (each run on its own: load varies)")
    a2.plot(dd, [cost(ps[ref_div]) * d / ref_div for d in dd], "k--", lw=0.8,
            label=f"∝ divisor (steps per √(d/g)) through {ref_div:g}")
    a2.set_xscale("log"); a2.set_yscale("log")
    for ax, ticks in ((a1, ds), (a2, dd)):     # the divisors themselves, in plain numbers
        ax.set_xticks(ticks)
        ax.xaxis.set_major_formatter(matplotlib.ticker.ScalarFormatter())
        ax.xaxis.set_minor_locator(matplotlib.ticker.NullLocator())
        ax.yaxis.set_major_formatter(matplotlib.ticker.FormatStrFormatter("%g"))
        ax.yaxis.set_minor_formatter(matplotlib.ticker.FormatStrFormatter("%g"))
    a2.set_xlabel("dt divisor"); a2.set_ylabel("wall seconds per √(d/g) (one thread)")
    a2.set_title("cost", fontsize=9)
    a2.legend(fontsize=7)
    return save_figure(fig, out_dir, f"soft_dt_k{k_name(k)}.png")


class SoftDtMap(AccuracyMap):
    name = "soft-dt"
    help = "soft spheres: dt divisor at fixed k from one steady state"
    description = ("Soft runs at one k and several dt divisors (dt = t_col/divisor, Eq. 8), warm-started from "
                   "the same steady state, averaged over the same window: profile error against the largest "
                   "divisor, and wall seconds per √(d/g).")

    def add_options(self, p: argparse.ArgumentParser) -> None:
        start_options(p, "a steady run file (hard or soft) at --theta")
        p.add_argument("--k", type=positive, required=True, help="stiffness, mg/d")
        p.add_argument("--divisors", type=positive, nargs="+", default=list(DIVISORS),
                       help=f"dt divisors; the largest is the reference [{numbers(DIVISORS)}]")
        p.add_argument("--t-avg-start", type=positive, default=T_AVG_START,
                       help=f"start of the averaging window [{T_AVG_START:g}]")
        p.add_argument("--t-end", type=positive, default=T_END, help=f"end of the run [{T_END:g}]")
        p.add_argument("--engine", choices=commands.SOFT_ENGINES, default="yade",
                       help="the soft engine whose chute runs (default yade; the runs of lammps carry its name)")
        run_args_option(p)
        p.add_argument("--runs-only", action="store_true", help="make the runs (DIR/runs) and their profiles, "
                       "and write no map: a workflow runs each divisor as its own job, then the map")
        calibration_option(p, f"the runs' block layout ({N_BLOCKS} blocks of {(T_END - T_AVG_START) / N_BLOCKS:g} "
                           "√(d/g) by default)")
        output_option(p)

    @staticmethod
    def _inputs(args: argparse.Namespace) -> tuple:
        return (runs_dir(args), args.init, args.theta, args.k, sorted(args.divisors), args.t_avg_start, args.t_end,
                shlex.split(args.run_args), args.engine)

    def runs(self, args: argparse.Namespace) -> list[Run]:
        return list(plan(*self._inputs(args)).values())

    def make_map(self, args: argparse.Namespace, command_line: str) -> str | None:
        if not args.t_end > args.t_avg_start:
            raise AnalysisError(f"--t-end {args.t_end:g} must be after --t-avg-start {args.t_avg_start:g}")
        # read first: a bad path fails before the runs
        calib, where = (None, "") if args.runs_only else calibration_from_args(args)
        ps = build(*self._inputs(args))
        if args.runs_only:
            print(f"accuracy: soft-dt runs done: {', '.join(run_path(runs_dir(args), args.k, d, args.engine) for d in sorted(ps))}",
                  file=sys.stderr)
            return None
        if len(ps) < 2:
            raise AnalysisError("a time-step map needs at least two divisors (the largest is the reference)")
        return make_map(ps, args.output, command_line, args.init, args.theta, args.k, calib, where)


MAP = SoftDtMap()
