"""The validation report: REPORT_DIR/index.html with PNG figures and tables from any mix of profile
files (hard, soft at several k, continuum). Sections follow the paper (Figs. 4–17):

  fig04  kinetic energy time series and the stopping/steady/accelerating classification
  fig05  contacts per unit volume against k, fitted exponent p of N_c ∝ k^p
  fig06–fig11  hard vs soft profiles (v_x, T, n, ν, Γ, P, τ_xy, q_y) with error bars
  fig10–11 balances  P, τ_xy, q_y against the integrated balances Eqs. 39–41
  fig12–15 closures  P, Γ, μ, q_y, κ against the closures with measured ν, T (Eqs. 42–47)
  fig16–17  mean-square displacement in y and D_yy against Eq. 48
  continuum  the continuum solution against the particle profiles

A section whose inputs are missing says so instead of drawing a figure. Every comparison prints
the numbers defined in analysis/compare.py.
"""

from __future__ import annotations

import html
import os
import shutil
import tempfile
from collections.abc import Sequence
from dataclasses import dataclass, field

import numpy as np

from . import __version__
from .compare import BULK_BASE, BULK_SURFACE, Deviation, deviation, match_strips
from .contacts_vs_k import fit_power_law
from .diffusion import diffusivity, msd_by_height
from .errors import AnalysisError
from .figures import new_figure, plot_profile, save
from .profiles import surface_height
from .schema import Profile, ProfileGroup, git_commit
from .theory import (CLOSURES, balance_predictions, closure_predictions, load_continuum,
                     measured_conductivity, measured_viscosity)
from .timeseries import judged_window, classify

# (figure id, quantity, group, axis label, paper figure)
PROFILE_FIGURES = (
    ("fig06_vx", "vx", "fine", "v_x  [√(gd)]", "Fig. 6"),
    ("fig07_T", "T", "fine", "T  [gd]", "Fig. 7"),
    ("fig08a_n", "n", "fine", "n  [d⁻³]", "Fig. 8a"),
    ("fig08b_nu", "nu", "coarse", "ν", "Fig. 8b"),
    ("fig09_Gamma", "Gamma", "fine", "Γ  [m g^{3/2} d^{-5/2}]", "Fig. 9"),
    ("fig10a_P", "P", "fine", "P  [mg/d²]", "Fig. 10a"),
    ("fig10b_tau_xy", "tau_xy", "fine", "τ_xy  [mg/d²]", "Fig. 10b"),
    ("fig11_q_y", "q_y", "fine", "q_y  [m g^{3/2} d^{-3/2}]", "Fig. 11"),
)
FIGURE_IDS = ("fig04_ke", "fig05_contacts_vs_k") + tuple(f[0] for f in PROFILE_FIGURES) + (
    "fig10_11_balances", "fig12_15_closures", "fig16_msd", "fig17_Dyy", "continuum_vs_particles")


@dataclass
class Section:
    fig_id: str
    title: str
    body: list[str] = field(default_factory=list)

    def note(self, text: str) -> None:
        self.body.append(f'<p class="note">{html.escape(text)}</p>')

    def para(self, text: str) -> None:
        self.body.append(f"<p>{html.escape(text)}</p>")

    def image(self, name: str, caption: str) -> None:
        self.body.append(f'<figure><img src="{html.escape(name)}" alt="{html.escape(name)}">'
                         f"<figcaption>{html.escape(caption)}</figcaption></figure>")

    def table(self, header: Sequence[str], rows: Sequence[Sequence[object]]) -> None:
        h = "".join(f"<th>{html.escape(str(c))}</th>" for c in header)
        r = "".join("<tr>" + "".join(f"<td>{html.escape(_fmt(c))}</td>" for c in row) + "</tr>" for row in rows)
        self.body.append(f"<table><tr>{h}</tr>{r}</table>")

    def html(self) -> str:
        return f'<section id="{self.fig_id}"><h2>{html.escape(self.title)}</h2>{"".join(self.body)}</section>'


def _fmt(c: object) -> str:
    if isinstance(c, float):
        return "—" if not np.isfinite(c) else f"{c:.4g}"
    return str(c)


def _names(ps: Sequence[Profile]) -> str:
    return "; ".join(f"{p.label} ({os.path.basename(p.path)})" for p in ps)


def reference_profile(particles: Sequence[Profile]) -> Profile | None:
    """Hard if present, else the stiffest soft run: the paper's reference for comparisons."""
    hard = [p for p in particles if p.model == "hard"]
    if hard:
        return hard[0]
    soft = sorted((p for p in particles if p.model == "soft"), key=lambda p: -float(p.attrs.get("k", 0)))
    return soft[0] if soft else None


def profile_height(p: Profile) -> float:
    """Surface height: the continuum's attribute, else the §3 rule on the coarse (or fine) ν."""
    if p.model == "continuum" and "surface_height" in p.attrs:
        return float(p.attrs["surface_height"])
    g = p.coarse or p.fine
    return surface_height(g.data["y"], g.data["nu"])


def _dev_row(name: str, a_label: str, b_label: str, d: Deviation) -> list[object]:
    return [name, a_label, b_label, d.n_bulk, d.max_rel, d.rms_rel, d.scale, d.verdict()]


DEV_HEADER = ("quantity", "profile", "reference", "bulk points", "max |rel. dev.|", "RMS rel. dev.",
              "scale S", "within combined error bars")


def compare_groups(q: str, a: ProfileGroup, b: ProfileGroup, h: float) -> Deviation:
    """Deviation of quantity q of strip group a from strip group b on their common strips."""
    dy = float(b.attrs.get("dy", 0.1))
    ia, ib = match_strips(a.data["y"], b.data["y"], dy)
    return deviation(b.data["y"][ib], a.data[q][ia], b.data[q][ib], h,
                     None if a.err(q) is None else a.err(q)[ia], None if b.err(q) is None else b.err(q)[ib])


def compare_continuum(q: str, c: ProfileGroup, b: ProfileGroup, h: float) -> Deviation:
    """Continuum (pointwise, interpolated to the strip centres) against a particle strip group."""
    yb = b.data["y"]
    a = np.interp(yb, c.data["y"], c.data[q], left=np.nan, right=np.nan)
    return deviation(yb, a, b.data[q], h, None, b.err(q))


# ------------------------------------------------------------------------------------ sections


def section_ke(particles: Sequence[Profile], out: str, tol: float) -> Section:
    s = Section("fig04_ke", "Fig. 4 — kinetic energy per particle and run classification")
    have = [p for p in particles if "t" in p.timeseries and "ke_per_particle" in p.timeseries]
    if not have:
        s.note("No input: no hard or soft profile file with /timeseries.")
        return s
    fig, (ax,) = new_figure(1, 6.0, 4.0)
    rows = []
    for p in have:
        t, ke = p.timeseries["t"], p.timeseries["ke_per_particle"]
        ax.plot(t, ke, lw=0.8, label=p.label)
        a = p.attrs
        t0, t1 = judged_window(t, float(a.get("t_start", 0.0)), a.get("t_avg_start"), a.get("t_end"))
        c = classify(t, ke, t0, t1, tol=tol)
        stop = str(a.get("stop_reason", "")).strip()
        rows.append([p.label, os.path.basename(p.path), c.verdict, c.t0, c.t1, c.ke_mean, c.slope,
                     c.slope_err, c.relative_change, c.ke_final, stop or "—"])
    ax.set_xlabel("t  [√(d/g)]")
    ax.set_ylabel("KE per particle  [mgd]")
    ax.legend(fontsize=7)
    save(fig, os.path.join(out, "fig04_ke.png"), have)
    s.image("fig04_ke.png", f"Kinetic energy per particle (lab frame) against time. Runs: {_names(have)}.")
    s.para(f"Criterion: least-squares line KE = a + b t over the judged window (the averaging window, "
           f"else the second half after t_start); R = b·(window)/⟨KE⟩. Stopping if R < −{tol} or final "
           f"KE < 1e-3; accelerating if R > {tol}; steady otherwise.")
    s.table(("run", "file", "verdict", "t0", "t1", "⟨KE⟩", "dKE/dt", "± (std. err.)", "R", "final KE",
             "stopped by the program"), rows)
    if any(r[-1] != "—" for r in rows):
        s.para("A run stopped by the program (e.g. inelastic collapse, docs/data-format.md §3) is judged on "
               "the part it ran: when that ends before the averaging window, on the second half after t_start.")
    return s


def section_contacts(particles: Sequence[Profile], out: str) -> Section:
    s = Section("fig05_contacts_vs_k", "Fig. 5 — contacts per unit volume against stiffness")
    soft = [p for p in particles if p.model == "soft" and "contacts_per_volume_mean" in p.attrs]
    ks = sorted({float(p.attrs["k"]) for p in soft})
    if len(ks) < 2:
        s.note(f"No input: needs soft profile files at two or more stiffnesses k (have {len(ks)}).")
        return s
    k = np.array([float(p.attrs["k"]) for p in soft])
    nc = np.array([float(p.attrs["contacts_per_volume_mean"]) for p in soft])
    ne = np.array([float(p.attrs.get("contacts_per_volume_mean_err", np.nan)) for p in soft])
    fit = fit_power_law(k, nc, ne if np.all(np.isfinite(ne)) else None)
    fig, (ax,) = new_figure(1, 5.0, 4.0)
    ax.errorbar(k, nc, yerr=np.nan_to_num(ne), fmt="o", mfc="none", label="soft runs")
    kk = np.geomspace(k.min(), k.max(), 50)
    ax.plot(kk, np.exp(fit.log_a) * kk**fit.p, "-", label=f"fit p = {fit.p:.3f} ± {fit.p_err:.2g}")
    ax.plot(kk, nc[np.argmin(k)] * (kk / k.min()) ** -0.5, ":", label="slope −1/2 (paper)")
    ax.set_xscale("log")
    ax.set_yscale("log")
    ax.set_xlabel("k  [mg/d]")
    ax.set_ylabel("N_c per unit volume  [d⁻³]")
    ax.legend(fontsize=7)
    save(fig, os.path.join(out, "fig05_contacts_vs_k.png"), soft)
    s.image("fig05_contacts_vs_k.png", f"Mean contacts per unit volume (over the flowing layer of height h) "
            f"against k. Runs: {_names(soft)}.")
    s.para(f"Fit log N_c = log A + p log k over {fit.n_points} runs: p = {fit.p:.4f} ± {fit.p_err:.3g} "
           f"(uncertainty from {fit.method}); the paper finds p = −1/2, deviation "
           f"{(fit.p + 0.5):+.3f} = {((fit.p + 0.5) / fit.p_err) if fit.p_err > 0 else float('nan'):+.2f} σ.")
    s.table(("run", "k", "N_c/V", "± (blocks)"), [[p.label, float(p.attrs["k"]), n, e] for p, n, e in zip(soft, nc, ne)])
    return s


def section_profiles(particles: Sequence[Profile], continua: Sequence[Profile], out: str) -> list[Section]:
    secs = []
    ref = reference_profile(particles)
    for fig_id, q, gname, label, paper in PROFILE_FIGURES:
        s = Section(fig_id, f"{paper} — {q} profiles (hard vs soft)")
        have = [p for p in particles if p.groups.get(gname) is not None and q in p.groups[gname].data]
        cont = [c for c in continua if c.fine is not None and q in c.fine.data]
        if not have:
            s.note(f"No input: no hard or soft profile file with /profiles/{gname}/{q}.")
            secs.append(s)
            continue
        fig, (ax,) = new_figure(1, 4.5, 5.0)
        every = 3 if gname == "fine" else 1
        for i, p in enumerate(have):
            g = p.groups[gname]
            plot_profile(ax, p, g.data["y"], g.data[q], g.err(q), i, every)
        for c in cont:
            plot_profile(ax, c, c.fine.data["y"], c.fine.data[q], None, 0)
        ax.set_xlabel(label)
        ax.set_ylabel("y  [d]")
        ax.legend(fontsize=7)
        save(fig, os.path.join(out, f"{fig_id}.png"), list(have) + list(cont))
        s.image(f"{fig_id}.png", f"{q} in strips of {have[0].groups[gname].attrs.get('dy')} d "
                f"(every {every}{'rd' if every == 3 else 'st'} strip plotted, 1 standard error bars over "
                f"time blocks). Runs: {_names(list(have) + list(cont))}.")
        rows = []
        h = profile_height(ref)
        for p in have:
            if p is ref:
                continue
            rows.append(_dev_row(q, p.label, ref.label, compare_groups(q, p.groups[gname], ref.groups[gname], h)))
        for c in cont:
            rows.append(_dev_row(q, c.label, ref.label, compare_continuum(q, c.fine, ref.groups[gname], h)))
        if rows:
            s.table(DEV_HEADER, rows)
        else:
            s.note("Only one profile: nothing to compare with.")
        if q == "Gamma" and any(p.model == "soft" for p in have):
            s.para("Soft Γ is Eq. 34, γ m_eff c_n² (data-format §3). Where YADE clips the normal force at zero "
                   "(separating contacts with kα < γ m_eff v_n) the power actually dissipated is v_n (kα − |F|), "
                   "smaller than Eq. 34, so Eq. 34 slightly overestimates the dissipation (a measurement on a short "
                   "test chute is in analysis/README.md; it is not recomputed from these files).")
        secs.append(s)
    return secs


def section_balances(particles: Sequence[Profile], out: str, balances, why: str) -> Section:
    s = Section("fig10_11_balances", "Figs. 10–11 — P, τ_xy and q_y against the integrated balances (Eqs. 39–41)")
    if balances is None:
        s.note(f"No input: {why}.")
        return s
    if not particles:
        s.note("No input: no hard or soft profile file.")
        return s
    rows = []
    for i, p in enumerate(particles):
        g = p.fine
        d = g.data
        try:
            pred = balance_predictions(balances, d["y"], d["n"], float(p.attrs["theta_deg"]), d["tau_xy"], d["vx"], d["Gamma"])
        except Exception as exc:
            s.note(f"{p.label}: continuum.balances failed: {exc!r}")
            continue
        fig, axes = new_figure(4, 3.6, 4.5)
        h = profile_height(p)
        nan = np.full(d["y"].shape, np.nan)
        sig = d.get("sigma")
        meas = {"sigma_yy": nan if sig is None else sig[:, 1, 1], "P": d["P"], "tau_xy": d["tau_xy"],
                "q_y": d["q_y"]}
        errs = {"sigma_yy": None if g.err("sigma") is None else g.err("sigma")[:, 1, 1], "P": g.err("P"),
                "tau_xy": g.err("tau_xy"), "q_y": g.err("q_y")}
        pred["sigma_yy"] = pred["P"]
        for ax, q, lab, eq in zip(axes, meas, ("σ_yy", "P = tr σ/3", "τ_xy", "q_y"),
                                  ("Eq. 40", "Eq. 40", "Eq. 39", "Eq. 41")):
            plot_profile(ax, p, d["y"], meas[q], errs[q], 0, 3)
            ax.plot(pred[q], d["y"], "-k", lw=1.2, label=f"balance {eq}")
            ax.set_xlabel(lab)
            ax.set_ylabel("y  [d]")
            ax.legend(fontsize=7)
            rows.append(_dev_row(q, p.label, f"balance {eq}", deviation(d["y"], meas[q], pred[q], h, errs[q], None)))
        name = f"fig10_11_balances_{i}.png"
        save(fig, os.path.join(out, name), [p])
        s.image(name, f"{p.label}: measured σ_yy, P, τ_xy, q_y (fine strips) against Eqs. 40, 39 (from the "
                f"measured n) and Eq. 41 (from the measured τ_xy, v_x, Γ). Run: {_names([p])}.")
    s.para("The y-momentum balance (Eq. 37) constrains the normal stress σ_yy; the paper plots it as P. Both are "
           "compared with Eq. 40; they differ by the normal-stress anisotropy. Eqs. 39 and 41 assume steady flow "
           "(no x acceleration): for a run classified accelerating or stopping in Fig. 4, τ_xy and q_y are not "
           "expected to match.")
    s.table(DEV_HEADER, rows)
    return s


def section_closures(particles: Sequence[Profile], out: str, closures, why: str) -> Section:
    s = Section("fig12_15_closures", "Figs. 12–15 — P, Γ, μ, q_y, κ against kinetic-theory closures (measured ν, T)")
    if closures is None:
        s.note(f"No input: {why}.")
        return s
    have = [p for p in particles if p.coarse is not None]
    if not have:
        s.note("No input: no hard or soft profile file with /profiles/coarse (1 d strips, as the paper uses for ν, T).")
        return s
    rows = []
    for i, p in enumerate(have):
        g = p.coarse
        d = g.data
        y = d["y"]
        meas = {"P": d["P"], "Gamma": d["Gamma"], "mu": measured_viscosity(y, d["tau_xy"], d["vx"]),
                "q_y": d["q_y"], "kappa": measured_conductivity(y, d["q_y"], d["T"])}
        errs = {"P": g.err("P"), "Gamma": g.err("Gamma"), "q_y": g.err("q_y"), "mu": None, "kappa": None}
        fig, axes = new_figure(5, 3.4, 4.5)
        for ax, q in zip(axes, meas):
            plot_profile(ax, p, y, meas[q], errs[q], 0)
            ax.set_xlabel(q)
            ax.set_ylabel("y  [d]")
        h = profile_height(p)
        for name in CLOSURES:
            try:
                cl = closures.get_closure(name, float(p.attrs["e"]))
                pred = closure_predictions(cl, y, d["nu"], d["T"])
            except Exception as exc:
                s.note(f"{p.label}: closure {name} failed: {exc!r}")
                continue
            for ax, q in zip(axes, meas):
                ax.plot(pred[q], y, "-", lw=1.0, label=name)
                rows.append(_dev_row(q, p.label, f"closure {name}", deviation(y, meas[q], pred[q], h, errs[q], None)))
        axes[0].legend(fontsize=7)
        fname = f"fig12_15_closures_{i}.png"
        save(fig, os.path.join(out, fname), [p])
        s.image(fname, f"{p.label}: measured P, Γ, μ = −τ_xy/(dv_x/dy), q_y, κ = −q_y/(dT/dy) in 1 d strips "
                f"(points) against the closures at the measured ν and T (lines). Run: {_names([p])}.")
    s.para("Here the deviation is of the measurement from the closure (reference = closure); μ and κ carry no "
           "error bars because the block errors of a ratio of a derivative are not propagated.")
    s.table(DEV_HEADER, rows)
    return s


def section_diffusion(particles: Sequence[Profile], out: str, closures, why: str,
                      window: tuple[float, float]) -> list[Section]:
    s16 = Section("fig16_msd", "Fig. 16 — mean-square displacement in y by initial height")
    s17 = Section("fig17_Dyy", "Fig. 17 — D_yy against Eq. 48")
    have = [p for p in particles if "t" in p.diffusion and "y" in p.diffusion]
    if not have:
        for s in (s16, s17):
            s.note("No input: no hard or soft profile file with /diffusion.")
        return [s16, s17]
    rows = []
    for i, p in enumerate(have):
        t, yy = p.diffusion["t"], p.diffusion["y"]
        try:
            y_top = float((p.coarse or p.fine).attrs.get("y_top", np.nanmax(yy)))
            m = msd_by_height(t, yy, 1.0, y_top)
        except ValueError as exc:
            s16.note(f"{p.label}: {exc}")
            continue
        lo, hi = window
        note = ""
        if m.lag[-1] < hi:
            lo, hi = m.lag[-1] / 5.0, m.lag[-1]
            note = (f" The record (longest lag {m.lag[-1]:.3g}) is shorter than the requested window "
                    f"[{window[0]:g}, {window[1]:g}]; used [{lo:.3g}, {hi:.3g}] instead.")
        dd = diffusivity(m, lo, hi)
        fig, (ax,) = new_figure(1, 5.0, 4.0)
        sel = (m.lag >= lo) & (m.lag <= hi)
        for b in range(m.y_bin.size):
            if m.samples[b] < 10 or not np.isfinite(dd.D[b]):
                continue
            line = ax.plot(m.lag, m.msd[b], lw=0.8, label=f"y = {m.y_bin[b]:.1f}")[0]
            x = m.lag[sel]
            c = np.mean(m.msd[b, sel]) - 2 * dd.D[b] * np.mean(x)
            ax.plot(x, c + 2 * dd.D[b] * x, "--", color=line.get_color(), lw=0.8)
        ax.set_xlabel("lag t  [√(d/g)]")
        ax.set_ylabel("⟨Δy²⟩  [d²]")
        ax.legend(fontsize=6, ncol=2)
        fname = f"fig16_msd_{i}.png"
        save(fig, os.path.join(out, fname), [p], f"fit window [{lo:.3g}, {hi:.3g}]")
        s16.image(fname, f"{p.label}: MSD in y against lag, grouped by height at the time origin (1 d bins; "
                  f"all frames are origins); dashed: linear fits on [{lo:.3g}, {hi:.3g}].{note} Run: {_names([p])}.")
        fig, (ax,) = new_figure(1, 4.5, 5.0)
        ok = np.isfinite(dd.D) & (m.samples >= 10)
        ax.errorbar(dd.D[ok], dd.y[ok], xerr=np.nan_to_num(dd.D_err[ok]), fmt="o", mfc="none", label="simulation")
        if closures is not None and p.coarse is not None:
            cg = p.coarse.data
            nu = np.interp(dd.y, cg["y"], cg["nu"], left=np.nan, right=np.nan)
            T = np.interp(dd.y, cg["y"], cg["T"], left=np.nan, right=np.nan)
            h = profile_height(p)
            try:
                cl = closures.get_closure("jr85", float(p.attrs["e"]))
                a_values = (("Hsiau & Hunt a=8(1+e)", closures.a_hsiau_hunt(float(p.attrs["e"]))),
                            ("Jenkins & Mancini a=4√6", closures.A_JENKINS_MANCINI),
                            ("a=16", closures.A_SIXTEEN))
                valid = np.isfinite(nu) & np.isfinite(T) & (nu > 0) & (T >= 0) & (nu < cl.nu_max)
                for lab, a in a_values:
                    pred = np.full(dd.y.shape, np.nan)
                    pred[valid] = np.asarray(closures.diffusivity(nu[valid], T[valid], a, cl), dtype=float)
                    ax.plot(pred, dd.y, "-", label=lab)
                    r = deviation(dd.y[ok], dd.D[ok], pred[ok], h, dd.D_err[ok], None)
                    rows.append(_dev_row("D_yy", p.label, f"Eq. 48, {lab}", r))
            except Exception as exc:
                s17.note(f"{p.label}: Eq. 48 evaluation failed: {exc!r}")
        else:
            s17.note(f"{p.label}: Eq. 48 not drawn: {why or 'no coarse ν, T profile'}.")
        ax.set_xlabel("D_yy  [d √(gd)]")
        ax.set_ylabel("y  [d]")
        ax.legend(fontsize=7)
        fname = f"fig17_Dyy_{i}.png"
        save(fig, os.path.join(out, fname), [p], f"fit window [{lo:.3g}, {hi:.3g}]")
        s17.image(fname, f"{p.label}: D_yy = ½ slope of the MSD on [{lo:.3g}, {hi:.3g}] (error: scatter about "
                  f"the line only), against Eq. 48 with G of JR85 and the measured ν, T (1 d strips). "
                  f"Run: {_names([p])}.")
    if rows:
        s17.table(DEV_HEADER, rows)
    return [s16, s17]


def section_continuum(particles: Sequence[Profile], continua: Sequence[Profile], out: str) -> Section:
    s = Section("continuum_vs_particles", "Continuum solution against the particle profiles")
    ref = reference_profile(particles)
    if not continua:
        s.note("No input: no continuum profile file.")
        return s
    if ref is None:
        s.note("No input: no hard or soft profile file to compare the continuum with.")
        return s
    qs = [q for q in ("vx", "nu", "T", "P", "tau_xy", "q_y", "Gamma") if all(q in c.fine.data for c in continua)]
    fig, axes = new_figure(len(qs), 3.2, 4.5)
    rows = []
    h = profile_height(ref)
    for ax, q in zip(axes, qs):
        gname = "coarse" if q == "nu" and ref.coarse is not None else "fine"
        for i, p in enumerate(particles):
            g = p.groups.get(gname)
            if g is not None and q in g.data:
                plot_profile(ax, p, g.data["y"], g.data[q], g.err(q), i, 3 if gname == "fine" else 1)
        for c in continua:
            plot_profile(ax, c, c.fine.data["y"], c.fine.data[q], None, 0)
            rows.append(_dev_row(q, c.label, ref.label, compare_continuum(q, c.fine, ref.groups[gname], h)))
        ax.set_xlabel(q)
        ax.set_ylabel("y  [d]")
    axes[0].legend(fontsize=6)
    save(fig, os.path.join(out, "continuum_vs_particles.png"), list(particles) + list(continua))
    s.image("continuum_vs_particles.png", f"Continuum solution(s) (lines, interpolated to strip centres for the "
            f"numbers) against the particle profiles. Runs: {_names(list(particles) + list(continua))}.")
    s.table(DEV_HEADER, rows)
    return s


# -------------------------------------------------------------------------------------- report


CSS = """body{font-family:sans-serif;max-width:1100px;margin:auto;padding:1em}
table{border-collapse:collapse;font-size:0.85em;margin:0.5em 0}td,th{border:1px solid #bbb;padding:2px 6px}
img{max-width:100%}.note{color:#a33;font-style:italic}figcaption{font-size:0.85em;color:#333}"""


def runs_table(profiles: Sequence[Profile]) -> str:
    s = Section("runs", "Inputs")
    rows = []
    for p in profiles:
        a = p.attrs
        rows.append([p.label, p.path, p.model, a.get("theta_deg", float("nan")), a.get("e", float("nan")),
                     a.get("k", "—"), a.get("holdup", float("nan")),
                     f"[{a.get('t_avg_start', '—')}, {a.get('t_end', '—')}]", (p.fine.attrs.get("n_blocks", "—") if p.fine else "—"),
                     str(a.get("git_commit", "unknown")), "yes" if a.get("complete") else "NO",
                     str(a.get("created_by", "?"))])
    s.table(("label", "file", "model", "θ [°]", "e", "k", "N_A", "averaging window", "blocks", "git_commit",
             "complete", "created_by"), rows)
    s.para(f"Comparison numbers (analysis/compare.py): bulk = strip centres with {BULK_BASE} ≤ y ≤ h − {BULK_SURFACE}, "
           "h the reference profile's surface height (first strip centre above the densest strip with ν < 0.01); "
           "relative deviation = (a − b)/S with S = max |b| over the bulk; 'within combined error bars' means "
           "|a − b| ≤ err_a + err_b (1 standard error each) at every bulk point. The reference is the hard "
           "profile if present, else the stiffest soft one.")
    return s.html()


def distinct_labels(profiles: list[Profile]) -> list[Profile]:
    """Inputs that share a legend label (e.g. hard runs at several θ) get θ, then the file name,
    appended, so every figure and table row says which run it is."""
    for extra in (lambda p: f" θ={float(p.attrs.get('theta_deg', float('nan'))):g}°",
                  lambda p: f" ({os.path.basename(p.path)})"):
        labels = [p.label for p in profiles]
        for p in profiles:
            if labels.count(p.label) > 1:
                p.label_override = p.label + extra(p)
    return profiles


def build_report(paths: Sequence[str], out_dir: str, msd_window: tuple[float, float] = (1.0, 5.0),
                 tol: float = 0.1) -> list[str]:
    """Read the profile files and write out_dir/index.html + PNGs; returns the figure ids written
    or noted. The directory is replaced only once everything has been written."""
    from .schema import read_profile

    profiles = distinct_labels([read_profile(p) for p in paths])
    boxes = [p for p in profiles if p.attrs.get("geometry") == "box"]
    profiles = [p for p in profiles if p.attrs.get("geometry") != "box"]
    runs = [p for p in profiles if p.model in ("hard", "soft")]
    particles = [p for p in runs if p.groups]          # runs stopped before averaging: Fig. 4 only
    stopped = [p for p in runs if not p.groups]
    continua = [p for p in profiles if p.model == "continuum"]
    parent = os.path.dirname(os.path.abspath(out_dir))
    if not os.path.isdir(parent):
        raise AnalysisError(f"{out_dir}: parent directory {parent} does not exist")
    if os.path.exists(out_dir) and not os.path.isdir(out_dir):
        raise AnalysisError(f"{out_dir}: exists and is not a directory")
    try:
        tmp = tempfile.mkdtemp(prefix=".report-", dir=parent)
    except OSError as exc:
        raise AnalysisError(f"{out_dir}: cannot write ({exc.strerror})") from None
    try:
        closures, balances, why = load_continuum()
        secs = [section_ke(runs, tmp, tol), section_contacts(particles, tmp)]
        secs += section_profiles(particles, continua, tmp)
        secs.append(section_balances(particles, tmp, balances, why))
        secs.append(section_closures(particles, tmp, closures, why))
        secs += section_diffusion(particles, tmp, closures, why, msd_window)
        secs.append(section_continuum(particles, continua, tmp))
        extra = ""
        if boxes:
            extra = f'<p class="note">{len(boxes)} box-mode file(s) ignored: {html.escape(_names(boxes))}</p>'
        if stopped:
            extra += (f'<p class="note">{len(stopped)} run(s) stopped before their averaging window and have no '
                      f'profiles; they appear only in Fig. 4: {html.escape(_names(stopped))}</p>')
        page = (f"<!DOCTYPE html><html><head><meta charset='utf-8'><title>bumpychute validation report</title>"
                f"<style>{CSS}</style></head><body><h1>bumpychute validation report</h1>"
                f"<p>Written by bumpychute analysis report {__version__}, code version {html.escape(git_commit())}; "
                f"reference: Tripathi &amp; Khakhar, PRE 81, 041307 (2010). Units m = d = g = 1.</p>"
                f"{runs_table(profiles)}{extra}"
                f"<nav>{' · '.join(f'<a href=#{s.fig_id}>{s.fig_id}</a>' for s in secs)}</nav>"
                f"{''.join(s.html() for s in secs)}</body></html>")
        with open(os.path.join(tmp, "index.html"), "w", encoding="utf-8") as f:
            f.write(page)
        os.chmod(tmp, 0o755)
        if os.path.isdir(out_dir):
            old = tempfile.mkdtemp(prefix=".report-old-", dir=parent)
            os.rename(out_dir, os.path.join(old, "r"))
            os.rename(tmp, out_dir)
            shutil.rmtree(old, ignore_errors=True)
        else:
            os.rename(tmp, out_dir)
    except BaseException:
        shutil.rmtree(tmp, ignore_errors=True)
        raise
    return [s.fig_id for s in secs]
