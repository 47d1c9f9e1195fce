"""The report builds from small fixture files and contains every listed figure (analysis/report/build.py
and its sections in analysis/report/sections/)."""

import re
from pathlib import Path

import numpy as np
import pytest

from analysis.report.build import FIGURE_IDS, build_report

PNG = b"\x89PNG\r\n\x1a\n"


@pytest.fixture(scope="module")
def fixtures(report_inputs):
    return report_inputs


def sections(html: str) -> dict[str, str]:
    parts = re.findall(r'<section id="([^"]+)">(.*?)</section>', html, flags=re.S)
    return dict(parts)


def test_full_report_has_every_figure(fixtures, full_report):
    out, ids = full_report
    assert set(ids) == set(FIGURE_IDS)
    html = (out / "index.html").read_text(encoding="utf-8")
    secs = sections(html)
    secs.pop("runs")
    secs.pop("steadiness")
    assert set(secs) == set(FIGURE_IDS)
    for fig_id, body in secs.items():
        assert "No input" not in body, fig_id
        imgs = re.findall(r'<img src="([^"]+)"', body)
        assert imgs, fig_id
        for name in imgs:
            assert (out / name).read_bytes()[:8] == PNG
    # every comparison states numbers and the error-bar verdict
    for fig_id in ("fig06_vx", "fig10_11_balances", "fig12_15_closures", "fig17_Dyy", "continuum_vs_particles"):
        assert "max |rel. dev.|" in secs[fig_id] and "within combined error bars" in secs[fig_id]
    assert re.search(r"p = -?\d\.\d+ ± \d", secs["fig05_contacts_vs_k"])
    # the fixtures record no verdict: it is recomputed from /timeseries, and the one that is not
    # steady is marked everywhere (a file without vx_mean: test_fig04_recomputes_a_missing_verdict...)
    assert "verdict not_steady (recomputed from /timeseries" in secs["fig04_ke"]
    assert '<span class="notsteady">[NOT STEADY: not_steady]</span>' in secs["fig06_vx"]
    assert "steady solution (converged)" in html
    # provenance: every input file and its code version are named
    for p in fixtures:
        assert p.name in html
    assert "fixture" in html


def test_missing_inputs_are_noted(one_input_report):
    secs = sections((one_input_report / "index.html").read_text(encoding="utf-8"))
    assert "No input" in secs["fig05_contacts_vs_k"] and "two or more stiffnesses" in secs["fig05_contacts_vs_k"]
    assert "No input" in secs["continuum_vs_particles"]
    assert "<img" in secs["fig06_vx"]


def test_report_replaces_old_directory_only_when_done(fixtures, tmp_path):
    out = tmp_path / "rep2"
    out.mkdir()
    (out / "stale.png").write_bytes(b"old")
    build_report([str(fixtures[2])], str(out), (0.2, 1.0))
    assert not (out / "stale.png").exists() and (out / "index.html").exists()
    assert [p.name for p in tmp_path.iterdir() if p.name.startswith(".")] == []


def test_inputs_sharing_a_label_are_told_apart():
    from analysis.report.build import distinct_labels
    from analysis.schema import Profile

    def hard(theta, path):
        return Profile(path=path, attrs={"model": "hard", "theta_deg": theta}, groups={})
    ps = distinct_labels([hard(14.0, "/r/a.h5"), hard(14.5, "/r/b.h5"), hard(14.5, "/r/c.h5"),
                          Profile(path="/r/s.h5", attrs={"model": "soft", "k": 2e5}, groups={})])
    labels = [p.label for p in ps]
    assert len(set(labels)) == 4
    assert labels[0] == "hard θ=14°" and labels[1] == "hard θ=14.5° (b.h5)"
    assert labels[3] == "soft k=2e+05"


def test_reference_is_the_hard_run_at_the_compared_angle():
    """Soft runs at 13.4375° are compared with hard at 13.4375°, not with the first hard input
    (the window's centre run at 13.5°); the continuum with hard at its own θ."""
    from analysis.report.build import common_theta, reference_profile
    from analysis.schema import Profile

    def prof(model, theta, path, **kw):
        return Profile(path=path, attrs={"model": model, "theta_deg": theta, **kw}, groups={})
    centre, same = prof("hard", 13.5, "/r/c.h5"), prof("hard", 13.4375, "/r/s.h5")
    softs = [prof("soft", 13.4375, f"/r/k{k}.h5", k=k) for k in (2e5, 2e6)] + [prof("soft", 12.75, "/r/lo.h5")]
    ps = [centre, same] + softs
    assert common_theta(softs) == 13.4375
    assert reference_profile(ps, common_theta(softs)) is same
    assert reference_profile(ps, 13.5) is centre
    assert reference_profile(ps) is centre                      # no θ: the first hard input
    assert reference_profile(ps, common_theta([])) is centre
    assert reference_profile(softs, 13.4375).attrs["k"] == 2e6   # no hard: the stiffest soft


def _stopped_copy(src: Path, dst: Path, reason: str = "inelastic collapse at t=3 (test)") -> Path:
    """A hard run stopped before its averaging window: /timeseries but no /profiles."""
    import shutil

    import h5py

    shutil.copy(src, dst)
    with h5py.File(dst, "r+") as f:
        del f["profiles"]
        f.attrs["complete"] = 0
        f.attrs["stop_reason"] = reason
    return dst


def test_run_stopped_before_averaging_appears_in_fig04_only(fixtures, tmp_path):
    import h5py

    from analysis.errors import AnalysisError
    from analysis.schema import read_profile

    hard = next(p for p in fixtures if h5py.File(p, "r").attrs["model"] == "hard")
    stopped = _stopped_copy(hard, tmp_path / "stopped.h5")
    prof = read_profile(stopped)
    assert prof.groups == {} and "ke_per_particle" in prof.timeseries
    out = tmp_path / "rep3"
    build_report([str(hard), str(stopped)], str(out), (0.2, 1.0))
    html = (out / "index.html").read_text(encoding="utf-8")
    secs = sections(html)
    assert "stopped.h5" in secs["fig04_ke"] and "inelastic collapse at t=3 (test)" in secs["fig04_ke"]
    assert "stopped.h5" not in secs["fig06_vx"]
    assert "1 run(s) stopped before their averaging window" in html
    # without a stop reason, a file with no /profiles is still refused, as is one with nothing
    with h5py.File(stopped, "r+") as f:
        f.attrs["stop_reason"] = ""
    with pytest.raises(AnalysisError, match="no /profiles group"):
        read_profile(stopped)
    with h5py.File(stopped, "r+") as f:
        f.attrs["stop_reason"] = "signal"
        del f["timeseries"]
    with pytest.raises(AnalysisError, match="neither /profiles nor /timeseries"):
        read_profile(stopped)


# ----------------------------------------------------------------------- steadiness (§4.3)

NAN = float("nan")
T = np.arange(0.0, 100.0 + 1e-9, 0.5)


def series_file(path: Path, ke, vx=None, profiles_from: Path | None = None, **attrs) -> Path:
    """A small hard run file written directly: root attributes + /timeseries (t, ke_per_particle and,
    unless vx is False, vx_mean); with profiles_from, the /profiles of that fixture are copied in."""
    import shutil

    import h5py

    from contract.profile_file import SCHEMA_VERSION, set_attr

    a = {"schema_version": SCHEMA_VERSION, "model": "hard", "theta_deg": 14.5, "e": 0.9, "seed": 7, "complete": 1,
         "stop_reason": "", "until_steady": 1, "t_avg_start": NAN, "t_end": NAN, "dt_series": 0.5,
         "steady_window": 20.0, "steady_tol": 0.05, "steady_z": 3.0, "t_switch": 10.0, "spin_up_ke": 0.0,
         "ke_at_switch": float(ke[20]), "steady_windows_dropped": 0, "git_commit": "test",
         "protocol": f"hard seed=7: test series {path.stem}"}
    a.update(attrs)
    if profiles_from is not None:
        shutil.copy(profiles_from, path)
    with h5py.File(path, "r+" if profiles_from is not None else "w") as f:
        for k, v in a.items():
            if k in f.attrs:
                del f.attrs[k]
            set_attr(f, k, v)
        if "timeseries" in f:
            del f["timeseries"]
        g = f.create_group("timeseries")
        g["t"] = T
        g["ke_per_particle"] = np.asarray(ke, dtype=float)
        if vx is not False:
            g["vx_mean"] = np.asarray(vx if vx is not None else np.full(T.shape, 2.0), dtype=float)
    return path


def flat(level: float, seed: int = 0) -> np.ndarray:
    return level * (1.0 + 0.01 * np.random.default_rng(seed).standard_normal(T.size))


RECORDED_STOPPING = {"steady_verdict": "stopping", "steady_t_check": 100.0, "t_steady": NAN,
                     "steady_ke_mean": 4.0, "steady_ke_drift": -0.8, "steady_ke_drift_err": 0.05,
                     "steady_vx_mean": 2.0, "steady_vx_drift": -0.1, "steady_vx_drift_err": 0.01}


def test_verdict_table_marks_a_non_steady_input(fixtures, tmp_path):
    hard = fixtures[0]
    # a run with profiles whose recorded verdict is accelerating, and one that never became steady
    acc = series_file(tmp_path / "acc.h5", flat(5.0), profiles_from=hard, until_steady=0, t_avg_start=0.0,
                      t_end=2.0, steady_verdict="accelerating", steady_t_check=100.0, t_steady=40.0,
                      steady_ke_mean=5.0, steady_ke_drift=0.6, steady_ke_drift_err=0.01, steady_vx_mean=2.0,
                      steady_vx_drift=0.2, steady_vx_drift_err=0.01)
    stop = series_file(tmp_path / "stop.h5", flat(4.0), **RECORDED_STOPPING)
    ok = series_file(tmp_path / "ok.h5", flat(5.0, 3), profiles_from=fixtures[1], model="soft", k=2e5,
                     until_steady=0, t_avg_start=50.0, t_end=100.0, steady_verdict="steady",
                     steady_t_check=100.0, t_steady=30.0, steady_ke_mean=5.0, steady_ke_drift=0.0,
                     steady_ke_drift_err=0.05, steady_vx_mean=2.0, steady_vx_drift=0.0,
                     steady_vx_drift_err=0.01)
    out = tmp_path / "rep"
    build_report([str(acc), str(stop), str(ok)], str(out), (0.2, 1.0))
    html = (out / "index.html").read_text(encoding="utf-8")
    secs = sections(html)
    assert html.index('id="steadiness"') < html.index('id="runs"') < html.index('id="fig04_ke"')
    rows = re.findall(r"<tr>(.*?)</tr>", secs["steadiness"], flags=re.S)
    row = {name: next(r for r in rows if name in r) for name in ("acc.h5", "stop.h5", "ok.h5")}
    assert '<span class="notsteady">[NOT STEADY: accelerating]</span>' in row["acc.h5"]
    assert '<span class="notsteady">[NOT STEADY: stopping]</span>' in row["stop.h5"]
    assert "NOT STEADY" not in row["ok.h5"] and "<td>steady</td>" in row["ok.h5"]
    assert "— (never opened)" in row["stop.h5"] and "[50, 100]" in row["ok.h5"]
    assert "hard seed=7: test series stop" in row["stop.h5"]
    assert "2 of 3 inputs are not steady" in secs["steadiness"]
    # the profiles of the accelerating run are marked in the caption, the comparison table and the legend
    assert "[NOT STEADY: accelerating]" in secs["fig06_vx"]
    assert "acc.h5" in secs["fig06_vx"] and "stop.h5" not in secs["fig06_vx"]
    assert "Not steady (or no verdict) here" in secs["fig10_11_balances"]
    # nothing not steady is called steady
    assert not re.search(r"\((?:hard|soft)[^)]*\) \(steady\)", html)


def test_fig04_shows_the_recorded_verdict(tmp_path):
    # a flat series that a fit would call steady, but the file records stopping: the record wins
    stop = series_file(tmp_path / "stop.h5", flat(4.0), **RECORDED_STOPPING)
    out = tmp_path / "rep"
    build_report([str(stop)], str(out), (0.2, 1.0))
    fig4 = sections((out / "index.html").read_text(encoding="utf-8"))["fig04_ke"]
    assert "[NOT STEADY: stopping]" in fig4 and "verdict stopping (recorded)" in fig4
    assert "⟨KE/N⟩ = 4" in fig4 and "-20.0 % ± 1.2 %" in fig4          # drift as % of the mean
    assert "t_switch = 10" in fig4 and "protocol: hard seed=7: test series stop" in fig4
    assert "recomputed from /timeseries gives steady, not the recorded stopping" in fig4
    assert (out / "fig04_ke.png").read_bytes()[:8] == PNG


def test_fig04_recomputes_a_missing_verdict_with_the_contract(tmp_path):
    from contract.steady import recorded

    from analysis.estimators.timeseries import run_verdict

    ke = flat(6.0, 5)
    f = series_file(tmp_path / "old.h5", ke)           # no steady_* attributes at all
    nov = series_file(tmp_path / "novx.h5", ke, vx=False)
    import h5py

    with h5py.File(f) as h:
        attrs = dict(h.attrs)
    t_steady, c = recorded(T, ke, np.full(T.shape, 2.0), attrs)
    assert c.verdict == "steady"
    v = run_verdict({k: (x.item() if hasattr(x, "item") else x) for k, x in attrs.items()},
                    {"t": T, "ke_per_particle": ke, "vx_mean": np.full(T.shape, 2.0)})
    assert v.verdict == "steady" and v.source == "recomputed from /timeseries" and v.t_steady == t_steady
    out = tmp_path / "rep"
    build_report([str(f), str(nov)], str(out), (0.2, 1.0))
    secs = sections((out / "index.html").read_text(encoding="utf-8"))
    assert "verdict steady (recomputed from /timeseries)" in secs["fig04_ke"]
    assert "no verdict (no vx_mean series)" in secs["fig04_ke"]
    assert "[NO VERDICT]" in secs["steadiness"]


def test_window_section_from_a_result_json(fixtures, tmp_path):
    from analysis.studies.window.search import Edge, Point, write_result

    pts = [Point(13.0, 1, "stopping", "below"), Point(13.5, 1, "steady", "steady", ke=11.0, nu_bulk=0.5),
           Point(14.0, 1, "steady", "steady", ke=14.0, nu_bulk=0.45), Point(14.5, 1, "accelerating", "above"),
           Point(14.25, 1, "not_steady", "open", t_reached=3000.0)]
    edges = [Edge("lower", 1, 13.0, 13.5, "stopping", "steady"),
             Edge("upper", 1, 14.0, 14.5, "steady", "accelerating", note="bracket left at this width")]
    js = tmp_path / "win.json"
    write_result(str(js), "hard", "hard test", pts, edges)
    out = tmp_path / "rep"
    ids = build_report([str(fixtures[0])], str(out), (0.2, 1.0), window=[str(js)])
    assert "window_theta" in ids
    sec = sections((out / "index.html").read_text(encoding="utf-8"))["window_theta"]
    assert "Steady window in θ" in sec and (out / "window_theta.png").read_bytes()[:8] == PNG
    assert "<td>lower</td><td>1</td><td>13</td><td>stopping</td><td>13.5</td><td>steady</td>" in sec
    assert "<td>upper</td><td>1</td><td>14</td><td>steady</td><td>14.5</td><td>accelerating</td>" in sec
    assert "[13, 13.5]°" in sec and "[14, 14.5]°" in sec          # combined edges
    assert "[NOT STEADY: not_steady]" in sec
    from analysis.errors import AnalysisError

    bad = tmp_path / "bad.json"
    bad.write_text('{"model": "hard"}')
    with pytest.raises(AnalysisError, match="not a window result"):
        build_report([str(fixtures[0])], str(tmp_path / "rep2"), (0.2, 1.0), window=[str(bad)])


def test_two_basins_figure(fixtures, tmp_path):
    from analysis.errors import AnalysisError

    dense = series_file(tmp_path / "dense.h5", flat(5.0, 1), spin_up_ke=0.0, t_switch=10.0,
                        protocol="hard seed=7: theta 30 until t=10; theta 14.5 until steady (dense)",
                        **{**RECORDED_STOPPING, "steady_verdict": "steady", "steady_ke_mean": 5.0,
                           "steady_ke_drift": 0.01, "t_steady": 40.0})
    ke_hot = 12.0 + 50.0 * np.exp(-T / 15.0)
    hot = series_file(tmp_path / "hot.h5", ke_hot, spin_up_ke=50.0, t_switch=2.0, ke_at_switch=55.0,
                      protocol="hard seed=7: theta 30 until KE/N >= 50 (t=2); theta 14.5 (energetic)",
                      **{**RECORDED_STOPPING, "steady_ke_mean": 13.0})
    out = tmp_path / "rep"
    # energetic first on the command line: the section still puts the dense start first
    ids = build_report([str(fixtures[0])], str(out), (0.2, 1.0), basins=[str(hot), str(dense)])
    assert "two_basins" in ids
    html = (out / "index.html").read_text(encoding="utf-8")
    sec = sections(html)["two_basins"]
    assert (out / "two_basins.png").read_bytes()[:8] == PNG
    assert sec.index("dense.h5") < sec.index("hot.h5")
    assert "hard dense start" in sec and "hard energetic start" in sec
    assert "(dense)" in sec and "(energetic)" in sec and "[NOT STEADY: stopping]" in sec
    assert "log y axis" in sec                                     # 5 against 62: more than 10x
    assert "Not both runs are steady" in sec
    assert "dense.h5" in sections(html)["steadiness"] and "hot.h5" in sections(html)["steadiness"]
    # a basins file that is also a report input has one row in the steadiness table
    build_report([str(hot)], str(tmp_path / "rep3"), (0.2, 1.0), basins=[str(hot), str(dense)])
    steady_sec = sections((tmp_path / "rep3" / "index.html").read_text(encoding="utf-8"))["steadiness"]
    assert steady_sec.count("<td>hot.h5</td>") == 1 and "Fig. 4 only (no /profiles), two basins" in steady_sec
    other = series_file(tmp_path / "other.h5", flat(5.0), theta_deg=15.0)
    with pytest.raises(AnalysisError, match="same θ"):
        build_report([str(fixtures[0])], str(tmp_path / "rep2"), (0.2, 1.0), basins=[str(dense), str(other)])


def test_msd_lags_stop_at_twice_the_fit_window(tmp_path):
    """A long record (4000 frames): the MSD is computed to lag 2 x the window's end only (its
    cost is frames x lags); a random walk with D = 0.05 gives its D_yy figure."""
    from analysis.report.build import section_diffusion
    from contract.profile_file import Profile, ProfileGroup
    rng = np.random.default_rng(3)
    dt, nf, n, D = 0.1, 4000, 400, 0.05
    y0 = rng.uniform(1.0, 7.0, n)
    y = y0 + np.cumsum(rng.normal(0.0, np.sqrt(2 * D * dt), (nf, n)), axis=0)
    y = np.vstack([y0, y[:-1]])
    coarse = ProfileGroup(attrs={"kind": "coarse", "y_top": 8.0}, data={"y": np.arange(8) + 0.5})
    p = Profile(path=str(tmp_path / "walk.h5"), attrs={"model": "hard", "e": 0.9},
                groups={"coarse": coarse}, diffusion={"t": np.arange(nf) * dt, "y": y})
    s16, s17 = section_diffusion([p], str(tmp_path), None, "test", (1.0, 5.0))
    html = s16.html()
    m = re.search(r"lags up to ([0-9.]+)", html)
    assert float(m.group(1)) == pytest.approx(10.0)
    assert (tmp_path / "fig16_msd_0.png").read_bytes()[:8] == PNG
    assert (tmp_path / "fig17_Dyy_0.png").read_bytes()[:8] == PNG


def test_profile_panels_end_at_the_flow_surface(tmp_path, monkeypatch):
    """A continuum domain reaching y = 30 over a flow that ends at y ≈ 5: every profile panel's
    height axis ends a little above the highest surface shown, not at the domain top, and no
    line or point is drawn above it."""
    from matplotlib.figure import Figure

    from analysis.report.section import SURFACE_MARGIN, flow_top
    from analysis.report.sections.continuum import section_continuum
    from analysis.report.sections.profiles import section_profiles
    from contract.profile_file import Profile, ProfileGroup

    y = np.arange(40) * 0.25 + 0.125                       # strips to y = 10
    fine = ProfileGroup(attrs={"dy": 0.25}, data={"y": y, "nu": np.where(y < 5.0, 0.5, 0.0), "vx": y,
                                                   "P": 5.0 - np.minimum(y, 5.0)})
    hard = Profile(path=str(tmp_path / "h.h5"), attrs={"model": "hard", "theta_deg": 14.0}, groups={"fine": fine})
    yc = np.linspace(0.0, 30.0, 121)
    cont = Profile(path=str(tmp_path / "c.h5"), attrs={"model": "continuum", "theta_deg": 14.0, "surface_height": 5.5},
                   groups={"fine": ProfileGroup(attrs={}, data={"y": yc, "nu": np.where(yc < 5.5, 0.5, 0.0),
                                                               "vx": yc, "P": np.maximum(5.5 - yc, 0.0)})})
    top = flow_top([hard, cont])
    assert top == pytest.approx(5.5 + SURFACE_MARGIN)
    panels = []
    real_savefig = Figure.savefig

    def savefig(fig, *a, **k):
        for ax in fig.axes:
            if ax.axison:
                panels.append((ax.get_ylim(), [float(np.max(ln.get_ydata())) for ln in ax.get_lines()]))
        return real_savefig(fig, *a, **k)

    monkeypatch.setattr(Figure, "savefig", savefig)
    section_continuum([hard], [cont], str(tmp_path))
    section_profiles([hard], [cont], str(tmp_path))
    assert len(panels) == 3 + 2                              # continuum: vx, nu, P; profiles: vx, P
    for (lo, hi), line_tops in panels:
        assert hi == pytest.approx(top) and lo <= 0.0
        # the continuum line runs one grid point past the axis' end at most, the strips not at all
        assert line_tops and max(line_tops) <= top + 0.25 + 1e-9


def test_no_report_module_imports_build():
    """build.py assembles the sections; no other module of analysis/report imports it (no cycle)."""
    import ast

    root = Path(__file__).resolve().parents[1]
    offenders = []
    for path in sorted((root / "analysis" / "report").rglob("*.py")):
        if path == root / "analysis" / "report" / "build.py":
            continue
        pkg = ".".join(path.relative_to(root).with_suffix("").parts[:-1])
        for node in ast.walk(ast.parse(path.read_text(encoding="utf-8"))):
            if isinstance(node, ast.Import):
                names = [a.name for a in node.names]
            elif isinstance(node, ast.ImportFrom):
                base = pkg.split(".")[: len(pkg.split(".")) - node.level + 1] if node.level else []
                mod = ".".join(base + ([node.module] if node.module else []))
                names = [mod] + [f"{mod}.{a.name}" for a in node.names]
            else:
                continue
            if any(n == "analysis.report.build" or n.startswith("analysis.report.build.") for n in names):
                offenders.append(f"{path.relative_to(root)}:{node.lineno}")
    assert offenders == []


def test_the_held_verdict_and_lifetime_are_shown():
    """docs/data-format.md §4.4: the steadiness and inputs tables say whether the state held."""
    from analysis.report.sections.steadiness import held_text, is_metastable

    meta = {"verdict_held": "metastable", "hold_time": 2000.0, "lifetime": 110.6}
    assert held_text(meta) == "metastable (hold 2000; failed 110.6 after its window)" and is_metastable(meta)
    assert held_text({"verdict_held": "steady", "hold_time": 2000.0}) == "steady (hold 2000)"
    assert "not followed" in held_text({"verdict_held": "steady", "hold_time": 0.0})
    assert held_text({"steady_verdict": "steady"}) == "not recorded" and not is_metastable({})
