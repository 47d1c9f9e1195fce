"""Bad input to `python -m continuum` (solve, grid-map, sweep): generated out-of-range,
non-numeric, inconsistent and missing options, and input files that are empty, truncated, not
HDF5, foreign HDF5 or HDF5 without what the reader needs.

Every case must give exactly one line on stderr ("continuum: error: ..."), a non-zero exit, no
traceback, and leave no output file behind. The solver and the map builders are replaced by a
function that fails the test, so a case that slips through the checks is caught instead of
running a solve. Most cases call continuum.cli.main in-process; a few go through a subprocess.
"""

from __future__ import annotations

import itertools
import os
import subprocess
import sys
from pathlib import Path

import h5py
import numpy as np
import pytest

import continuum.cli as cli
import continuum.grid_map as grid_map
import continuum.sweep as sweep
from contract.profile_file import SCHEMA_VERSION

ROOT = Path(__file__).resolve().parents[1]
GOOD = {"--theta": "14.5", "--holdup": "9.72"}
MEASURED = ["--base-slip", "1.0", "--base-T", "0.5"]


def solve_argv(out: str, *extra: str, theta: str | None = "14.5", holdup: str | None = "9.72",
               base: list[str] | None = None) -> list[str]:
    argv = ["solve"]
    if theta is not None:
        argv += ["--theta", theta]
    if holdup is not None:
        argv += ["--holdup", holdup]
    argv += MEASURED if base is None else base
    return argv + list(extra) + ["-o", out]


NON_NUMERIC = ["abc", "", "1,5", "0x10", "1e", "--", "14.5deg", "one"]
SOLVE_FLOAT_OPTIONS = ["--theta", "--holdup", "--e", "--base-slip", "--base-T", "--tol",
                       "--holdup-step"]
OUT_OF_RANGE = [
    ("--theta", v) for v in ("0", "-1", "90", "91", "1e308", "-0.0", "nan", "inf", "-inf")
] + [
    ("--holdup", v) for v in ("0", "-5", "-1e-9", "nan", "inf")
] + [
    ("--e", v) for v in ("0", "-0.1", "1.0001", "2", "nan")
] + [
    ("--base-T", v) for v in ("0", "-1", "nan", "inf")
] + [
    ("--base-slip", v) for v in ("nan", "inf", "-inf")
] + [
    ("--tol", v) for v in ("0", "-1", "1", "2", "nan")
] + [
    ("--holdup-step", v) for v in ("0", "-1", "nan")
] + [
    ("--cells", v) for v in ("-5", "0", "7", "1000000000")
]


def solve_cases(tmp: Path) -> list[tuple[str, list[str]]]:
    """(id, argv) of bad `solve` command lines that need no input file."""
    out = str(tmp / "c.h5")
    cases = []
    for opt, v in OUT_OF_RANGE:
        cases.append((f"range{opt}={v}", replace_opt(solve_argv(out), opt, v)))
    for opt, v in itertools.product(SOLVE_FLOAT_OPTIONS + ["--cells"], NON_NUMERIC):
        cases.append((f"text{opt}={v!r}", replace_opt(solve_argv(out), opt, v)))
    jj = ["--base-bc", "johnson-jackson"]
    for opt, v in (("--specularity", "0"), ("--specularity", "1.5"), ("--specularity", "-1"),
                   ("--specularity", "nan"), ("--e-wall", "0"), ("--e-wall", "2"), ("--e-wall", "nan")):
        cases.append((f"jj{opt}={v}", solve_argv(out, *jj, opt, v, base=[])))
    inconsistent = [
        ("T_and_q", solve_argv(out, "--base-q", "0.1")),
        ("measured_no_slip", solve_argv(out, base=["--base-T", "0.5"])),
        ("measured_no_T_q", solve_argv(out, base=["--base-slip", "1"])),
        ("measured_nothing", solve_argv(out, base=[])),
        ("jj_with_slip", solve_argv(out, "--base-bc", "johnson-jackson", base=["--base-slip", "1"])),
        ("jj_with_T", solve_argv(out, "--base-bc", "johnson-jackson", base=["--base-T", "1"])),
        ("jj_with_q", solve_argv(out, "--base-bc", "johnson-jackson", base=["--base-q", "0"])),
        ("measured_with_specularity", solve_argv(out, "--specularity", "0.3")),
        ("measured_with_e_wall", solve_argv(out, "--e-wall", "0.9")),
        ("use_base_q_alone", solve_argv(out, "--use-base-q")),
        ("initial_and_continue", solve_argv(out, "--initial", str(tmp / "a.h5"), "--continue-from",
                                            str(tmp / "b.h5"))),
        ("no_theta", solve_argv(out, theta=None)),
        ("no_holdup", solve_argv(out, holdup=None)),
        ("no_theta_no_holdup", solve_argv(out, theta=None, holdup=None)),
        ("no_output", solve_argv(out)[:-2]),
        ("output_no_value", solve_argv(out)[:-1]),
        ("output_missing_dir", solve_argv(str(tmp / "nodir" / "c.h5"))),
        ("output_is_dir", solve_argv(str(tmp))),
        ("output_empty", solve_argv("")),
        ("plot_missing_dir", solve_argv(out, "--plot", str(tmp / "nodir" / "p.png"))),
        ("plot_is_dir", solve_argv(out, "--plot", str(tmp))),
        ("plot_same_as_output", solve_argv(out, "--plot", out)),
        ("unknown_closure", solve_argv(out, "--closure", "navier")),
        ("unknown_branch", solve_argv(out, "--branch", "middle")),
        ("unknown_base", solve_argv(out, "--base-bc", "smooth")),
        ("unknown_option", solve_argv(out, "--gravity", "9.81")),
        ("stray_word", solve_argv(out, "extra")),
        ("theta_twice_values", solve_argv(out, "--theta", "1", "2")),
        ("no_command", []),
        ("bad_command", ["solv", "--theta", "14"]),
        ("only_flag", ["--theta", "14"]),
    ]
    return cases + inconsistent


def replace_opt(argv: list[str], opt: str, value: str) -> list[str]:
    """argv with opt's value replaced (or opt=value appended before -o); `=` form keeps values
    that start with '-' from being taken for options."""
    a = list(argv)
    if opt in a:
        i = a.index(opt)
        del a[i:i + 2]
    return a[:-2] + [f"{opt}={value}"] + a[-2:]


# ------------------------------------------------------------------------------ input files
def _continuum_file(path: Path, **over) -> Path:
    attrs = dict(schema_version=SCHEMA_VERSION, model="continuum", theta_deg=14.5, holdup=9.72, e=0.9,
                 complete=1)
    attrs.update({k: v for k, v in over.items() if not k.startswith("data_")})
    with h5py.File(path, "w") as f:
        for k, v in attrs.items():
            if v is not None:
                f.attrs[k] = v
        g = f.create_group("profiles/fine")
        g.attrs.update({"kind": "pointwise", "dy": 0.0, "n_blocks": 0, "y_top": 12.0})
        y = np.linspace(1.0, 12.0, 30)
        data = {k: np.full(30, 0.3) for k in ("nu", "n", "vx", "tau_xy", "q_y", "Gamma", "mu", "kappa")}
        data.update(y=y, T=np.linspace(0.5, 0.1, 30), P=np.linspace(8.0, 1e-6, 30))
        for k, v in over.items():
            if k.startswith("data_"):
                data[k[5:]] = v
        for k, v in data.items():
            g.create_dataset(k, data=v)
    return path


def _particle_file(path: Path, **over) -> Path:
    attrs = dict(schema_version=SCHEMA_VERSION, model="hard", theta_deg=14.5, e=0.9, holdup=9.72)
    attrs.update(over)
    with h5py.File(path, "w") as f:
        for k, v in attrs.items():
            if v is not None:
                f.attrs[k] = v
        for name, dy in (("coarse", 1.0), ("fine", 0.1)):
            y = np.arange(0.5 * dy, 20.0, dy)
            g = f.create_group(f"profiles/{name}")
            g.attrs["dy"] = dy
            for k in ("n", "nu", "vx", "T", "P", "tau_xy", "q_y", "Gamma"):
                g.create_dataset(k, data=np.full(y.shape, 0.5))
            g.create_dataset("y", data=y)
    return path


def bad_files(tmp: Path) -> dict[str, Path]:
    """Files no reader may accept, each named by what is wrong with it."""
    d = tmp / "files"
    d.mkdir()
    files = {}
    (d / "empty.h5").write_bytes(b"")
    files["empty"] = d / "empty.h5"
    (d / "text.h5").write_text("theta_deg = 14.5\nthis is not HDF5\n")
    files["text"] = d / "text.h5"
    (d / "zeros.h5").write_bytes(bytes(4096))
    files["zeros"] = d / "zeros.h5"
    (d / "png.h5").write_bytes(b"\x89PNG\r\n\x1a\n" + bytes(100))
    files["png_magic"] = d / "png.h5"
    good = _continuum_file(d / "good_c.h5")
    raw = good.read_bytes()
    for frac in (0.1, 0.5, 0.9):
        p = d / f"trunc_c_{frac}.h5"
        p.write_bytes(raw[:int(len(raw) * frac)])
        files[f"truncated_continuum_{frac}"] = p
    praw = _particle_file(d / "good_p.h5").read_bytes()
    for frac in (0.2, 0.6):
        p = d / f"trunc_p_{frac}.h5"
        p.write_bytes(praw[:int(len(praw) * frac)])
        files[f"truncated_particle_{frac}"] = p
    with h5py.File(d / "foreign.h5", "w") as f:
        f.create_dataset("images/cat", data=np.zeros((4, 4)))
        f.attrs["creator"] = "someone else"
    files["foreign"] = d / "foreign.h5"
    with h5py.File(d / "foreign_versioned.h5", "w") as f:
        f.attrs["schema_version"] = SCHEMA_VERSION
        f.create_group("something")
    files["foreign_with_version"] = d / "foreign_versioned.h5"
    with h5py.File(d / "no_profiles.h5", "w") as f:
        f.attrs.update(schema_version=SCHEMA_VERSION, model="continuum", theta_deg=14.5, holdup=9.72, e=0.9)
    files["continuum_no_profiles"] = d / "no_profiles.h5"
    files["wrong_version"] = _continuum_file(d / "v99.h5", schema_version=99)
    files["model_unknown"] = _continuum_file(d / "model_x.h5", model="lattice-boltzmann")
    files["dir"] = d
    files["missing"] = d / "does_not_exist.h5"
    return files


def continuum_only_bad(tmp: Path) -> dict[str, Path]:
    """Readable bumpychute files that are no continuum starting profile."""
    d = tmp / "cfiles"
    d.mkdir()
    return {
        "particle_not_continuum": _particle_file(d / "hard.h5"),
        "no_theta_attr": _continuum_file(d / "no_theta.h5", theta_deg=None),
        "text_theta_attr": _continuum_file(d / "text_theta.h5", theta_deg="steep"),
        "nan_theta_attr": _continuum_file(d / "nan_theta.h5", theta_deg=float("nan")),
        "holdup_negative_attr": _continuum_file(d / "neg_holdup.h5", holdup=-3.0),
        "e_out_of_range_attr": _continuum_file(d / "e2.h5", e=2.0),
        "negative_P": _continuum_file(d / "negP.h5", data_P=np.linspace(-1.0, 1.0, 30)),
        "nan_T": _continuum_file(d / "nanT.h5", data_T=np.full(30, np.nan)),
        "short_profile": _continuum_file(d / "short.h5", data_P=np.array([1.0, 0.5]),
                                         data_T=np.array([1.0, 0.5]), data_y=np.array([1.0, 2.0]),
                                         **{f"data_{k}": np.ones(2) for k in
                                            ("nu", "n", "vx", "tau_xy", "q_y", "Gamma", "mu", "kappa")}),
    }


def particle_only_bad(tmp: Path) -> dict[str, Path]:
    """Readable files that are no particle profile for --from-profile."""
    d = tmp / "pfiles"
    d.mkdir()
    return {
        "continuum_not_particle": _continuum_file(d / "c.h5"),
        "no_holdup_attr": _particle_file(d / "noN.h5", holdup=None),
        "nan_theta_attr": _particle_file(d / "nanth.h5", theta_deg=float("nan")),
        "theta_out_of_range_attr": _particle_file(d / "th95.h5", theta_deg=95.0),
        "e_zero_attr": _particle_file(d / "e0.h5", e=0.0),
    }


def file_cases(tmp: Path) -> list[tuple[str, list[str]]]:
    out = str(tmp / "c.h5")
    files = bad_files(tmp)
    cases = []
    for name, p in files.items():
        cases.append((f"from-profile:{name}", ["solve", "--from-profile", str(p), "-o", out]))
        cases.append((f"continue-from:{name}", ["solve", "--continue-from", str(p), *MEASURED, "-o", out]))
        cases.append((f"initial:{name}", solve_argv(out, "--initial", str(p))))
    for name, p in continuum_only_bad(tmp).items():
        cases.append((f"continue-from:{name}", ["solve", "--continue-from", str(p), *MEASURED, "-o", out]))
        cases.append((f"initial:{name}", solve_argv(out, "--initial", str(p))))
    for name, p in particle_only_bad(tmp).items():
        cases.append((f"from-profile:{name}", ["solve", "--from-profile", str(p), "-o", out]))
    return cases


# ------------------------------------------------------------------------------ map commands
def map_cases(tmp: Path) -> list[tuple[str, list[str]]]:
    d = str(tmp / "maps")
    afile = tmp / "a_file"
    afile.write_text("x")
    cases = []
    for cmd in ("grid-map", "sweep"):
        base = [cmd, "-o", d]
        common = [
            ("no_output", [cmd]),
            ("output_is_file", [cmd, "-o", str(afile)]),
            ("output_parent_missing", [cmd, "-o", str(tmp / "no" / "where")]),
            ("output_empty", [cmd, "-o", ""]),
            ("unknown_closure", base + ["--closures", "jr85", "lbm"]),
            ("no_closure", base + ["--closures"]),
            ("e_zero", base + ["--e", "0"]),
            ("e_text", base + ["--e", "high"]),
            ("e_nan", base + ["--e", "nan"]),
            ("specularity_big", base + ["--base-bc", "johnson-jackson", "--specularity", "3"]),
            ("base_T_negative", base + ["--base-bc", "measured", "--base-T", "-1"]),
            ("base_slip_inf", base + ["--base-bc", "measured", "--base-slip", "inf"]),
            ("base_unknown", base + ["--base-bc", "sticky"]),
            ("unknown_option", base + ["--grid", "fine"]),
        ]
        cases += [(f"{cmd}:{n}", a) for n, a in common]
    g = ["grid-map", "-o", d]
    cases += [(f"grid-map:{n}", g + a) for n, a in [
        ("cells_small", ["--cells", "4", "8"]), ("cells_text", ["--cells", "many"]),
        ("cells_float", ["--cells", "50.5"]), ("cells_above_ref", ["--cells", "50", "6400"]),
        ("cells_empty", ["--cells"]), ("only_ref", ["--cells", "3200"]),
        ("ref_small", ["--ref-cells", "5"]), ("theta_zero", ["--theta", "0"]),
        ("theta_90", ["--theta", "90"]), ("holdup_negative", ["--holdup=-1"]),
        ("holdup_text", ["--holdup", "deep"]), ("bound_zero", ["--bound", "0"]),
        ("bound_nan", ["--bound", "nan"]), ("repeats_zero", ["--repeats", "0"]),
        ("dy_zero", ["--dy", "0"]), ("dy_big", ["--dy", "5"]), ("theta_inf", ["--theta", "inf"]),
    ]]
    s = ["sweep", "-o", d]
    cases += [(f"sweep:{n}", s + a) for n, a in [
        ("theta_reversed", ["--theta", "25", "10"]), ("theta_one_value", ["--theta", "10"]),
        ("theta_three_values", ["--theta", "10", "15", "20"]), ("theta_zero", ["--theta", "0", "10"]),
        ("theta_100", ["--theta", "10", "100"]), ("theta_nan", ["--theta", "nan", "20"]),
        ("theta_text", ["--theta", "low", "high"]), ("holdup_reversed", ["--holdup", "20", "5"]),
        ("holdup_zero", ["--holdup", "0", "5"]), ("holdup_inf", ["--holdup", "5", "inf"]),
        ("dtheta_zero", ["--dtheta", "0"]), ("dtheta_negative", ["--dtheta=-1"]),
        ("dholdup_nan", ["--dholdup", "nan"]), ("too_many_points", ["--dtheta", "0.001"]),
        ("cells_small", ["--cells", "3"]), ("cells_text", ["--cells", "ten"]),
    ]]
    return cases


def all_cases(tmp: Path) -> list[tuple[str, list[str]]]:
    return solve_cases(tmp) + file_cases(tmp) + map_cases(tmp)


@pytest.fixture
def nothing_runs(monkeypatch):
    """A case that passes every check would start a solve or a map: fail the test instead."""
    def boom(*a, **k):
        raise AssertionError("bad input went past the checks")
    monkeypatch.setattr(cli, "_find_solution", boom)
    monkeypatch.setattr(grid_map, "build_map", boom)
    monkeypatch.setattr(sweep, "build_map", boom)


def _files_in(tmp: Path) -> set[str]:
    return {str(p.relative_to(tmp)) for p in tmp.rglob("*")}


def test_at_least_200_cases(tmp_path):
    cases = all_cases(tmp_path)
    assert len(cases) >= 200, len(cases)
    assert len({c for c, _ in cases}) == len(cases), "case ids must be unique"


def test_every_bad_input_gives_one_line_and_leaves_nothing(tmp_path, nothing_runs, capsys):
    cases = all_cases(tmp_path)
    before = _files_in(tmp_path)
    failures = []
    for name, argv in cases:
        code = cli.main(argv)
        cap = capsys.readouterr()
        lines = [ln for ln in cap.err.splitlines() if ln.strip()]
        new = _files_in(tmp_path) - before
        problem = None
        if code == 0:
            problem = "exit 0"
        elif len(lines) != 1:
            problem = f"{len(lines)} stderr lines: {cap.err!r}"
        elif not lines[0].startswith("continuum: error: "):
            problem = f"stderr line {lines[0]!r}"
        elif "Traceback" in cap.err:
            problem = "traceback"
        elif cap.out.strip():
            problem = f"stdout {cap.out!r}"
        elif new:
            problem = f"left {sorted(new)}"
        if problem:
            failures.append(f"{name}: {argv}: {problem}")
    assert not failures, f"{len(failures)} of {len(cases)} cases:\n" + "\n".join(failures)


def test_bad_values_are_named_in_the_message(tmp_path, nothing_runs, capsys):
    """The one line says which option is wrong (not just that something is)."""
    out = str(tmp_path / "c.h5")
    for opt, v in OUT_OF_RANGE:
        assert cli.main(replace_opt(solve_argv(out), opt, v)) == 2
        err = capsys.readouterr().err
        assert opt in err, (opt, v, err)


def test_file_errors_name_the_file(tmp_path, nothing_runs, capsys):
    files = bad_files(tmp_path)
    for name in ("empty", "text", "truncated_continuum_0.5", "foreign", "missing"):
        p = str(files[name])
        assert cli.main(["solve", "--continue-from", p, *MEASURED, "-o", str(tmp_path / "c.h5")]) == 2
        err = capsys.readouterr().err
        assert p in err, (name, err)


SUBPROCESS_CASES = [
    ["solve", "--theta", "abc", "--holdup", "9.72", *MEASURED, "-o", "{tmp}/c.h5"],
    ["solve", "--theta", "14.5", "--holdup", "0", *MEASURED, "-o", "{tmp}/c.h5"],
    ["solve", "--continue-from", "{tmp}/empty.h5", *MEASURED, "-o", "{tmp}/c.h5"],
    ["solve", "--from-profile", "{tmp}/foreign.h5", "-o", "{tmp}/c.h5"],
    ["sweep", "-o", "{tmp}/m", "--theta", "25", "10"],
    ["grid-map", "-o", "{tmp}/m", "--cells", "4"],
    ["frobnicate"],
]


@pytest.mark.parametrize("argv", SUBPROCESS_CASES, ids=lambda a: " ".join(a[:3]))
def test_through_a_subprocess(argv, tmp_path):
    (tmp_path / "empty.h5").write_bytes(b"")
    with h5py.File(tmp_path / "foreign.h5", "w") as f:
        f.create_group("not/ours")
    before = _files_in(tmp_path)
    args = [a.format(tmp=tmp_path) for a in argv]
    r = subprocess.run([sys.executable, "-m", "continuum", *args], cwd=ROOT, capture_output=True,
                       text=True, timeout=120, env=dict(os.environ, MPLBACKEND="Agg"))
    lines = [ln for ln in r.stderr.splitlines() if ln.strip()]
    assert r.returncode == 2, (r.returncode, r.stderr)
    assert len(lines) == 1 and lines[0].startswith("continuum: error: "), r.stderr
    assert "Traceback" not in r.stderr
    assert _files_in(tmp_path) == before
