"""The averaging map: how long to average. One long steady hard run, warm-started, with many
short profile blocks. The statistical error of an average over a length L is measured directly,
as the spread of the means of the run's independent segments of length L, and compared with
the integrated autocorrelation time of the series (err(L) ≈ σ √(2 τ_int / L) for L ≫ τ_int)."""
from __future__ import annotations

import argparse
import math
import os
import shlex
from typing import Sequence

import numpy as np

from contract.profile_file import Profile

from analysis.studies.accuracy.base import (EDCHUTE, QUANTITIES, execute, load, new_figure, pct, save_figure,
                                            write_map)
from analysis.studies.accuracy.block_calibration import calibrate, describe
from analysis.studies.accuracy.interface import (AccuracyMap, Run, output_option, positive, run_args_option,
                                                 runs_dir, start_options)
from contract.bulk import bulk_range, surface_height

TARGETS = (2.0, 0.5)   # % : how long to average for a 2 % or a 0.5 % standard error
T_END = 5000.0         # length of the run
BLOCK = 5.0            # block length of its profile blocks
MIN_BLOCKS = 20


def run_path(runs: str, theta: float, t_end: float) -> str:
    return os.path.join(runs, f"averaging_hard_theta{theta:g}_t{t_end:g}.h5")


def plan(runs: str, init: str, theta: float, t_end: float, block: float, extra: Sequence[str] = ()) -> Run:
    n_blocks = int(round(t_end / block))
    if n_blocks < MIN_BLOCKS:
        raise ValueError(f"--t-end / --block gives {n_blocks} blocks; need at least {MIN_BLOCKS}")
    out = run_path(runs, theta, t_end)
    # samples every 0.5 (not 0.1): τ_int (docs/validation/accuracy.md) is far longer than 0.5, and
    # the /diffusion frames of 5000 time units at 0.1 would be 1 GB that this map never reads
    return Run((str(EDCHUTE), "--init", init, "--theta", repr(theta), "--t-avg-start", "0", "--t-end", repr(t_end),
                "--n-blocks", str(n_blocks), "--dt-sample", "0.5", *extra, "--out", out, "--overwrite", "--quiet"),
               out)


def build(runs: str, init: str, theta: float, t_end: float, block: float, extra: Sequence[str] = ()) -> Profile:
    os.makedirs(runs, exist_ok=True)
    return load(execute(plan(runs, init, theta, t_end, block, extra)))


def bulk_blocks(p: Profile, q: str) -> np.ndarray:
    """Per-block values of q on the bulk strips (analysis/estimators/compare.py's bulk) of the coarse group:
    (blocks, strips)."""
    g = p.coarse
    y = g.data["y"]
    lo, hi = bulk_range(surface_height(y, g.data["nu"]))
    sel = (y >= lo) & (y <= hi)
    return np.asarray(g.blocks[q])[:, sel]


def bulk_block_series(p: Profile, q: str) -> np.ndarray:
    """Per-block mean of q over the bulk strips."""
    return np.nanmean(bulk_blocks(p, q), axis=1)


def autocorrelation(x: np.ndarray) -> np.ndarray:
    x = np.asarray(x, dtype=float) - np.mean(x)
    n = x.size
    f = np.fft.rfft(x, 2 * n)
    acf = np.fft.irfft(f * np.conj(f))[:n]
    return acf / acf[0] if acf[0] > 0 else np.zeros(n)


def tau_int(x: np.ndarray, dt: float, c: float = 5.0) -> float:
    """Integrated autocorrelation time, Sokal's self-consistent window (sum to the first lag
    M ≥ c τ(M)), in the series' time units: τ = dt (1/2 + Σ_{k≥1} ρ_k)."""
    rho = autocorrelation(x)
    s = 0.5
    for m in range(1, rho.size):
        s += rho[m]
        if m >= c * s:
            return dt * s
    return math.nan


def segment_errors(series: np.ndarray, dt: float, lengths: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
    """For each averaging length L (multiple of dt): the relative standard deviation (%) of the
    means of the ⌊N dt / L⌋ consecutive segments, and the number of segments."""
    series = np.asarray(series, dtype=float)
    mu = abs(float(np.mean(series)))
    errs, counts = [], []
    for L in lengths:
        m = int(round(L / dt))
        k = series.size // m
        if m < 1 or k < 4:
            errs.append(math.nan); counts.append(k); continue
        means = series[: k * m].reshape(k, m).mean(axis=1)
        errs.append(100.0 * float(np.std(means, ddof=1)) / mu)
        counts.append(k)
    return np.array(errs), np.array(counts)


def fit_amplitude(lengths: np.ndarray, errs: np.ndarray, l_min: float) -> float:
    """A of err(L) = A / √L, least squares in log over the lengths L ≥ l_min."""
    sel = np.isfinite(errs) & (lengths >= l_min) & (errs > 0)
    if not np.any(sel):
        return math.nan
    return float(np.exp(np.mean(np.log(errs[sel]) + 0.5 * np.log(lengths[sel]))))


def analyse(p: Profile) -> dict:
    block = (float(p.attrs["t_end"]) - float(p.attrs["t_avg_start"])) / int(p.coarse.attrs["n_blocks"])
    ts = p.timeseries
    dt_s = float(p.attrs.get("dt_series", 0.5))
    t0 = float(p.attrs["t_avg_start"])
    win = ts["t"] >= t0
    # every bulk quantity the profile has blocks of: the error budget (analysis/studies/error_budget.py)
    # sizes a window by the slowest of them
    bulk = {"vx": "bulk v_x", "T": "bulk T", "nu": "bulk ν", "P": "bulk P", "Gamma": "bulk Γ"}
    series = {
        **{name: (bulk_block_series(p, q), block) for q, name in bulk.items() if q in p.coarse.blocks},
        "KE/N": (ts["ke_per_particle"][win], dt_s),
        "mean v_x (all spheres)": (ts["vx_mean"][win], dt_s),
    }
    span = float(p.attrs["t_end"]) - t0
    lengths = np.unique(np.round(np.geomspace(block, span / 4, 14) / block) * block)
    res = {}
    for name, (x, dt) in series.items():
        tau = tau_int(x, dt)
        errs, counts = segment_errors(x, dt, lengths)
        l_min = max(5.0 * tau if math.isfinite(tau) else block, block)
        A = fit_amplitude(lengths, errs, l_min)
        res[name] = {"tau_int": tau, "dt": dt, "errs": errs, "counts": counts, "A": A,
                     "sigma_rel": 100.0 * float(np.std(x)) / abs(float(np.mean(x))), "x": x,
                     "need": {t: (A / t) ** 2 if math.isfinite(A) else math.nan for t in TARGETS}}
    calib = calibrate({q: bulk_blocks(p, q) for q in QUANTITIES if q in p.coarse.blocks}, block)
    return {"lengths": lengths, "block": block, "series": res, "span": span, "calibration": calib}


def make_map(p: Profile, out_dir: str, command_line: str) -> str:
    a = analyse(p)
    L = a["lengths"]
    cols = ["series", "sampled every [√(d/g)]", "τ_int [√(d/g)]", "σ/mean of one sample [%]",
            "A in err = A/√L [% √(√(d/g))]"] + [f"L for {t:g} % [√(d/g)]" for t in TARGETS] + [
            f"err at L = {L[i]:g} [%]" for i in (0, len(L) // 2, len(L) - 1)]
    rows, findings = [], []
    for name, r in a["series"].items():
        rows.append([name, r["dt"], pct(r["tau_int"], 2), pct(r["sigma_rel"], 2), pct(r["A"], 2)]
                    + [pct(r["need"][t], 0) for t in TARGETS]
                    + [pct(r["errs"][i], 3) for i in (0, len(L) // 2, len(L) - 1)])
    for name in ("bulk v_x", "bulk T"):
        r = a["series"][name]
        findings.append(f"{name}: τ_int ≈ {r['tau_int']:.3g} √(d/g) (from {a['block']:g}-long blocks; a block "
                        f"longer than τ_int makes this an upper-side estimate); averaging {r['need'][2.0]:.0f} "
                        f"√(d/g) gives a 2 % standard error, {r['need'][0.5]:.0f} gives 0.5 %")
    r = a["series"]["KE/N"]
    findings.append(f"KE/N sampled every {r['dt']:g}: τ_int ≈ {r['tau_int']:.3g} √(d/g); the steady criterion's "
                    f"window (200) spans {200 / r['tau_int']:.0f} τ_int" if math.isfinite(r["tau_int"]) else "KE/N: τ_int not found")
    for c in a["calibration"]:
        findings.append(f"block errors of {c['n_blocks']} × {c['block']:g} √(d/g) blocks: the measured error of the "
                        f"mean (spread of {c['windows']} window means) is the reported one "
                        f"{describe(c['ratio'])} (analysis/studies/accuracy/block_calibration.py; the ratio's own error ≈ "
                        f"{100 / math.sqrt(2 * (c['windows'] - 1)):.0f} %)")
    findings.append(f"one run of {a['span']:g} √(d/g) at θ = {float(p.attrs['theta_deg']):g}° "
                    f"(warm start), {float(p.attrs.get('wall_seconds', math.nan)):.0f} s of wall time")
    fig = figure(a, out_dir)
    return write_map(out_dir, {
        "map": "averaging", "title": "How long to average: statistical error against the averaging time",
        "command": command_line,
        "reference": "the spread of the means of independent segments of one long steady run",
        "error_definition": "relative standard deviation of segment means, in %; bulk = analysis/estimators/compare.py's bulk "
                            "strips, mean over them per block",
        "columns": cols, "rows": rows, "figure": fig, "choice": (
            f"for bulk v_x within 2 %: average ≥ {a['series']['bulk v_x']['need'][2.0]:.0f} √(d/g) "
            f"(the default 5 × 100 = 500 gives {a['series']['bulk v_x']['A'] / math.sqrt(500):.2f} %)"),
        "findings": findings,
        "block_calibration": [dict(c, theta_deg=float(p.attrs["theta_deg"]), model="hard") for c in a["calibration"]]})


def figure(a: dict, out_dir: str) -> str:
    fig, (a1, a2) = new_figure(2, (11, 4))
    L = a["lengths"]
    for name, r in a["series"].items():
        ok = np.isfinite(r["errs"])
        a1.plot(L[ok], r["errs"][ok], "o", ms=4, label=name)
        if math.isfinite(r["A"]):
            a1.plot(L[ok], r["A"] / np.sqrt(L[ok]), "-", color=a1.lines[-1].get_color(), lw=0.8)
    for t in TARGETS:
        a1.axhline(t, color="k", ls="--", lw=0.7)
    a1.set_xscale("log"); a1.set_yscale("log")
    a1.set_xlabel("averaging time L  [√(d/g)]"); a1.set_ylabel("standard error of the mean  [%]")
    a1.set_title("error of an average over L (points: segments; lines: A/√L)", fontsize=9)
    a1.legend(fontsize=7)
    for name in ("KE/N", "mean v_x (all spheres)"):
        r = a["series"][name]
        rho = autocorrelation(r["x"])
        lag = np.arange(rho.size) * r["dt"]
        n = int(min(rho.size, max(10, 10 * (r["tau_int"] if math.isfinite(r["tau_int"]) else 10) / r["dt"])))
        a2.plot(lag[:n], rho[:n], label=f"{name}, τ_int = {r['tau_int']:.3g}")
    a2.axhline(0, color="k", lw=0.5)
    a2.set_xlabel("lag  [√(d/g)]"); a2.set_ylabel("autocorrelation"); a2.legend(fontsize=7)
    a2.set_title("autocorrelation of the time series", fontsize=9)
    return save_figure(fig, out_dir, "averaging.png")


class AveragingMap(AccuracyMap):
    name = "averaging"
    help = "statistical error against the averaging time"
    description = ("One long steady hard run (warm start, many short blocks): the integrated autocorrelation time "
                   "of KE/N and the bulk v_x, and the standard error of bulk v_x and T against the averaging time, "
                   "measured from independent segments.")

    def add_options(self, p: argparse.ArgumentParser) -> None:
        start_options(p, "a steady hard run file at --theta")
        p.add_argument("--t-end", type=positive, default=T_END, help=f"length of the run [{T_END:g}]")
        p.add_argument("--block", type=positive, default=BLOCK, help=f"block length of the profile blocks [{BLOCK:g}]")
        run_args_option(p)
        output_option(p)

    @staticmethod
    def _inputs(args: argparse.Namespace) -> tuple:
        return runs_dir(args), args.init, args.theta, args.t_end, args.block, shlex.split(args.run_args)

    def runs(self, args: argparse.Namespace) -> list[Run]:
        return [plan(*self._inputs(args))]

    def make_map(self, args: argparse.Namespace, command_line: str) -> str:
        return make_map(build(*self._inputs(args)), args.output, command_line)


MAP = AveragingMap()
