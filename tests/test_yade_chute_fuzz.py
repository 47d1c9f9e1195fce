"""chute.py fed generated bad input: out-of-range, non-numeric and non-finite values,
inconsistent, missing and unknown options, and --init / --resume files that are missing,
directories, empty, text, truncated HDF5, foreign HDF5 or of the wrong schema_version.

Every case must exit non-zero with exactly one stderr line `chute.py: error: ...` (no traceback)
and leave the directory of --out as it was: no new --out, no temporary or checkpoint file, an
existing --out (a --resume target) byte for byte unchanged.

The cases come from a seeded generator (random.Random(SEED)).  Most run in-process against
chute.prepare, the one function the script calls on its argv before YADE builds anything; a
sample runs through `yade -n -x chute.py` to check that the real script reports the same line.
"""
from __future__ import annotations

import os
import random
import shutil
from pathlib import Path

import h5py
import numpy as np
import pytest

from soft.yade import chute
from contract import run_file
from contract.profile_file import SCHEMA_VERSION
from soft import options
from soft import scene
from contract import physics
from conftest import CHUTE, needs_yade, run_shim, run_yade, script_stderr_lines

SEED = 20261216
N_CASES = 240
N_YADE = 16
# a small valid scene; every case breaks one thing on top of it
SCENE = ["--lx", "5", "--lz", "5", "--layers", "4"]
N_FLOW = scene.flow_positions(5, 5, 4).shape[0]

# (option, kind, bad values) -- kind 'f' float, 'i' int; `needs` is prepended to the argv
# (the --until-steady-only options are out of range only with --until-steady)
RANGES = [
    ("--theta", "f", lambda r: r.choice([90.0, 90 + r.uniform(0, 1e3), -r.uniform(1e-6, 90)]), []),
    ("--theta-start", "f", lambda r: r.choice([90.0, 180.0, -r.uniform(1e-6, 30)]), []),
    ("--spin-up-ke", "f", lambda r: -r.uniform(1e-9, 1e3), []),
    ("--t-start", "f", lambda r: r.choice([-r.uniform(1e-6, 50), r.uniform(100.5, 1e4)]), []),
    ("--e", "f", lambda r: r.choice([0.0, -r.uniform(0, 1), 1 + r.uniform(1e-6, 10)]), []),
    ("--k", "f", lambda r: r.choice([0.0, -r.uniform(1, 1e7)]), []),
    ("--dt-divisor", "f", lambda r: r.uniform(-100, 4.999), []),
    ("--layers", "i", lambda r: r.randint(-1000, 0), []),
    ("--layers", "i", lambda r: r.randint(40001, 10**9), []),      # > 10^6 flowing spheres
    ("--lx", "i", lambda r: r.randint(-1000, 2), []),
    ("--lz", "i", lambda r: r.randint(-1000, 2), []),
    ("--lx", "i", lambda r: r.randint(10**5, 10**12), []),
    ("--seed", "i", lambda r: r.randint(-10**9, -1), []),
    ("--t-avg-start", "f", lambda r: r.choice([-r.uniform(1, 100), r.uniform(600, 1e5)]), []),
    ("--t-end", "f", lambda r: r.uniform(-100, 100), []),
    ("--steady-window", "f", lambda r: -r.uniform(0, 100), []),
    ("--steady-tol", "f", lambda r: -r.uniform(1e-9, 1), []),
    ("--steady-z", "f", lambda r: -r.uniform(1e-9, 10), []),
    ("--t-max", "f", lambda r: r.uniform(-100, 100), ["--until-steady"]),
    ("--block-length", "f", lambda r: -r.uniform(0, 100), ["--until-steady"]),
    ("--n-blocks", "i", lambda r: r.randint(-100, 1), []),
    ("--dt-series", "f", lambda r: -r.uniform(0, 1), []),
    ("--dt-snapshot", "f", lambda r: -r.uniform(0, 1), []),
    ("--checkpoint-every", "f", lambda r: -r.uniform(0, 100), []),
    ("--verlet-dist", "f", lambda r: -r.uniform(0, 1), []),
    ("--progress-every", "f", lambda r: -r.uniform(0, 100), []),
    ("--kill-at", "f", lambda r: -r.uniform(1e-9, 100), []),
]
FLOAT_OPTS = sorted({o for o, k, _, _ in RANGES if k == "f"})
INT_OPTS = sorted({o for o, k, _, _ in RANGES if k == "i"})
NOT_A_NUMBER = ["abc", "", "1.2.3", "1e", "twelve", "0x1A", "1,5", "∞", "None", "--", "5 m", "½"]
NON_FINITE = ["nan", "NaN", "-nan", "inf", "-inf", "Infinity", "+inf", "1e999", "-1e999"]
NOT_AN_INT = ["2.5", "1e3", "5.0", "nan", "inf", "0b11", "3/2"]
UNKNOWN = [["--bogus"], ["--kk", "3"], ["--the", "3"], ["-x"], ["extra"], ["--out2", "y.h5"],
           ["--theta=1", "--nope=2"], ["--init-file", "x"], ["--resume=yes"], ["-"], ["--t", "5"]]
# inconsistent combinations ({init} is a valid warm-start file)
INCONSISTENT = [
    ["--until-steady", "--t-end", "500"], ["--until-steady", "--t-avg-start", "200"],
    ["--until-steady", "--t-avg-start", "200", "--t-end", "400"],
    ["--t-max", "500"], ["--block-length", "50"], ["--t-max", "500", "--block-length", "50"],
    ["--init", "{init}", "--spin-up-ke", "10"], ["--init", "{init}", "--t-start", "5"],
    ["--init", "{init}", "--theta-start", "30"],
    ["--init", "{init}", "--t-start", "0", "--spin-up-ke", "0", "--theta-start", "14.5"],
    ["--init", "{init}", "--resume"], ["--resume", "--overwrite"],
    ["--t-avg-start", "300", "--t-end", "200"], ["--t-avg-start", "300", "--t-end", "300"],
    ["--t-start", "150", "--t-avg-start", "120"],
    ["--until-steady", "--t-start", "600", "--t-max", "500"],
    ["--until-steady", "--steady-window", "5"], ["--until-steady", "--dt-series", "20"],
    ["--until-steady", "--steady-window", "9.99", "--dt-series", "0.5"],
]
MISSING = [[], ["--out"], ["--k"], ["--init"], ["--theta"], ["--out", ""], ["--init", ""],
           ["--init", "  "], ["--t-avg-start", "--t-end", "5"]]
INIT_FILES = ["missing", "dir", "empty", "text", "truncated", "foreign", "no_final_state",
              "final_state_dataset", "no_vel", "pos_2d", "vel_shape", "nonfinite", "no_attr_t",
              "lx_text", "other_lx", "other_n_flow", "above_top", "below_base", "version_1",
              "version_text", "strings", "pos_1d"]  # no schema_version is fine (section 4.2)
RESUME_FILES = ["missing", "dir", "empty", "text", "truncated", "foreign", "hard", "no_attr_k",
                "theta_text", "no_checkpoint", "version_1", "no_version", "checkpoint_only"]


def _state_file(path: Path, *, pos=None, vel=None, attrs=None, root=None, group="final_state") -> None:
    """A file with a --init state: by default one that fits SCENE."""
    p = scene.flow_positions(5, 5, 4) if pos is None else pos
    v = np.zeros_like(p) if vel is None else vel
    a = {"t": 10.0, "model": "soft", "theta_deg": 14.5, "lx": 5, "lz": 5, "protocol": "synthetic"}
    a.update(attrs or {})
    with h5py.File(path, "w") as f:
        for k, x in {"schema_version": SCHEMA_VERSION, "model": "soft", **(root or {})}.items():
            if x is not None:
                f.attrs[k] = x
        if group:
            g = f.create_group(group)
            g["pos"], g["vel"] = p, v
            for k, x in a.items():
                if x is not None:
                    g.attrs[k] = x


def _run_file(path: Path, **attr_over) -> None:
    """A soft run file as chute.py creates it (run_file.create), then attributes changed."""
    ns = options.parse([*SCENE, "--out", str(path.parent / "never.h5")])
    attrs = {chute.ATTR_OF_OPTION[k]: getattr(ns, k) for k in chute.ATTR_OF_OPTION}
    run_file.create(str(path), attrs, physics.base_positions(5, 5), N_FLOW)
    with h5py.File(path, "r+") as f:
        for k, x in attr_over.items():
            if x is None:
                del f.attrs[k]
            else:
                f.attrs[k] = x


def _truncated(src: Path, dst: Path) -> None:
    data = src.read_bytes()
    dst.write_bytes(data[: len(data) // 2])


def build_files(d: Path) -> dict[str, dict[str, Path]]:
    """The --init and --resume inputs, keyed like INIT_FILES and RESUME_FILES."""
    d.mkdir(parents=True, exist_ok=True)
    n = N_FLOW
    good = scene.flow_positions(5, 5, 4)
    init = {"good": d / "init_good.h5", "missing": d / "nothing_here.h5", "dir": d / "a_dir.h5",
            "empty": d / "empty.h5", "text": d / "text.h5", "truncated": d / "init_cut.h5",
            "foreign": d / "foreign.h5"}
    _state_file(init["good"])
    init["dir"].mkdir()
    init["empty"].write_bytes(b"")
    init["text"].write_text("theta,k\n14.5,2e6\n")
    _truncated(init["good"], init["truncated"])
    with h5py.File(init["foreign"], "w") as f:
        f["data"] = np.arange(10)
        f.attrs["schema_version"] = 2
    variants = {
        "no_final_state": dict(group="initial_state"), "no_vel": None, "final_state_dataset": None,
        "pos_2d": dict(pos=good[:, :2], vel=np.zeros((n, 2))), "vel_shape": dict(vel=np.zeros((n - 1, 3))),
        "nonfinite": dict(vel=np.full((n, 3), np.nan)), "no_attr_t": dict(attrs={"t": None}),
        "lx_text": dict(attrs={"lx": "five"}), "other_lx": dict(attrs={"lx": 6}),
        "other_n_flow": dict(pos=good[:-1], vel=np.zeros((n - 1, 3))),
        "above_top": dict(pos=good + [0.0, 1e3, 0.0]), "below_base": dict(pos=good - [0.0, 5.0, 0.0]),
        "version_1": dict(root={"schema_version": 1}),
        "version_text": dict(root={"schema_version": "two"}),
        "strings": dict(pos=np.array([["a", "b", "c"]] * n, dtype="S1"), vel=np.zeros((n, 3))),
        "pos_1d": dict(pos=np.zeros(n), vel=np.zeros(n)),
    }
    for name, kw in variants.items():
        init[name] = d / f"init_{name}.h5"
        if kw is not None:
            _state_file(init[name], **kw)
    with h5py.File(init["no_vel"], "w") as f:
        f.attrs["schema_version"] = 2
        f["final_state/pos"] = good
    with h5py.File(init["final_state_dataset"], "w") as f:
        f.attrs["schema_version"] = 2
        f["final_state"] = good
    res = {"missing": d / "no_run.h5", "dir": init["dir"], "empty": init["empty"], "text": init["text"],
           "foreign": init["foreign"], "truncated": d / "run_cut.h5"}
    for name, over in {"hard": {"model": "hard"}, "no_attr_k": {"k": None}, "theta_text": {"theta_deg": "steep"},
                       "no_checkpoint": {}, "version_1": {"schema_version": 1},
                       "no_version": {"schema_version": None}}.items():
        res[name] = d / f"run_{name}.h5"
        _run_file(res[name], **over)
    _truncated(res["no_checkpoint"], res["truncated"])
    # a checkpoint copy but no checkpoint itself (the kill came between the two)
    res["checkpoint_only"] = d / "run_checkpoint_only.h5"
    _run_file(res["checkpoint_only"])
    shutil.copyfile(res["checkpoint_only"], run_file.copy_path(str(res["checkpoint_only"])))
    return {"init": init, "resume": res}


def generate(seed: int = SEED, n: int = N_CASES) -> list[tuple[str, list[str], str]]:
    """n distinct cases (name, args before --out, resume source or ''); {init:NAME} stands for
    a file of INIT_FILES.  Every family appears; the values are drawn from random.Random(seed)."""
    r = random.Random(seed)
    fmt = lambda v: repr(v) if isinstance(v, float) else str(v)  # noqa: E731

    def range_case():
        opt, _, bad, needs = r.choice(RANGES)
        return f"range{opt}", [*needs, opt, fmt(bad(r))], ""

    def non_numeric():
        opt = r.choice(FLOAT_OPTS + INT_OPTS)
        return f"text{opt}", [opt, r.choice(NOT_A_NUMBER)], ""

    def non_finite():
        opt = r.choice(FLOAT_OPTS)
        return f"nonfinite{opt}", ([] if opt not in ("--t-max", "--block-length") or r.random() < 0.3
                                   else ["--until-steady"]) + [opt, r.choice(NON_FINITE)], ""

    def not_int():
        opt = r.choice(INT_OPTS)
        return f"notint{opt}", [opt, r.choice(NOT_AN_INT)], ""

    def inconsistent():
        args = r.choice(INCONSISTENT)
        return "inconsistent", [a.replace("{init}", "{init:good}") for a in args], ""

    def missing():
        args = list(r.choice(MISSING))
        return ("missing-out" if args in ([], ["--out"], ["--out", ""]) else "missing"), args, ""

    def unknown():
        return "unknown", list(r.choice(UNKNOWN)), ""

    def init_file():
        name = r.choice(INIT_FILES)
        extra = r.choice([[], ["--theta", fmt(round(r.uniform(5, 30), 2))], ["--until-steady"]])
        return f"init:{name}", [*extra, "--init", f"{{init:{name}}}"], ""

    def resume_file():
        return f"resume:{(name := r.choice(RESUME_FILES))}", ["--resume"], name

    def out_place():
        kind = r.choice(["no_dir", "under_file", "is_dir", "is_dir_overwrite", "exists"])
        return f"out:{kind}", [], "@" + kind

    families = [range_case] * 5 + [non_numeric] * 2 + [non_finite] * 2 + [not_int, inconsistent,
                missing, unknown, out_place] + [init_file] * 2 + [resume_file] * 2
    cases: dict[tuple, tuple[str, list[str], str]] = {}
    for fam in families:  # every family at least once
        c = fam()
        cases[(tuple(c[1]), c[2])] = c
    while len(cases) < n:
        c = r.choice(families)()
        if r.random() < 0.3 and not c[2] and c[0] != "missing-out":  # noise that is valid on its own, in front
            c = (c[0], list(r.choice([("--theta", "13"), ("--k", "2e5"), ("--e", "0.8")])) + c[1], c[2])
        cases.setdefault((tuple(c[1]), c[2]), c)
    return list(cases.values())


CASES = generate()


@pytest.fixture(scope="module")
def files(tmp_path_factory) -> dict[str, dict[str, Path]]:
    return build_files(tmp_path_factory.mktemp("fuzz_inputs"))


def materialise(case, files, work: Path) -> tuple[list[str], Path]:
    """argv for the case with real paths; --out in `work` (a --resume source copied there)."""
    name, args, source = case
    out = work / "x.h5"
    argv = []
    for a in args:
        if a.startswith("{init:"):
            a = str(files["init"][a[6:-1]])
        argv.append(a)
    if source.startswith("@"):
        kind = source[1:]
        if kind == "no_dir":
            out = work / "missing" / "x.h5"
        elif kind == "under_file":
            (work / "file").write_text("a file, not a directory")
            out = work / "file" / "x.h5"
        elif kind in ("is_dir", "is_dir_overwrite"):
            out.mkdir()
            argv += ["--overwrite"] if kind == "is_dir_overwrite" else []
        else:
            out.write_bytes(b"precious")
    elif source:
        src = files["resume"][source]
        if src.is_dir():
            out.mkdir()
        elif src.exists():
            shutil.copyfile(src, out)
            if os.path.exists(run_file.copy_path(str(src))):
                shutil.copyfile(run_file.copy_path(str(src)), run_file.copy_path(str(out)))
    if name == "missing-out":
        return SCENE + argv, out  # the --out is what is missing (or empty)
    return SCENE + argv + ["--out", str(out)], out


def listing(d: Path) -> dict[str, bytes | str]:
    return {str(p.relative_to(d)): ("dir" if p.is_dir() else p.read_bytes()) for p in sorted(d.rglob("*"))}


def check_one_line(stderr: str) -> str:
    """The rule: no traceback, exactly one non-empty line (YADE's banner aside), and it is
    `chute.py: error: <message>`."""
    assert "Traceback" not in stderr, stderr
    lines = script_stderr_lines(stderr)
    assert len(lines) == 1, stderr
    assert lines[0].startswith("chute.py: error: ") and len(lines[0]) > len("chute.py: error: ") + 5
    return lines[0]


def test_the_generator_covers_every_family():
    assert len(CASES) >= 200
    fams = {c[0].split(":")[0].split("-")[0] for c in CASES}
    assert {"range", "text", "nonfinite", "notint", "inconsistent", "missing", "unknown", "init",
            "resume", "out"} <= fams
    assert {c[0] for c in CASES if c[0].startswith("init:")} >= {"init:truncated", "init:foreign",
                                                                 "init:empty", "init:dir", "init:missing"}
    assert generate() == CASES  # seeded: the same cases every run


def test_the_good_inputs_are_accepted(files, tmp_path):
    """The files the cases break are themselves good: a bad case fails for its one defect."""
    ns, s = chute.prepare([*SCENE, "--init", str(files["init"]["good"]), "--out", str(tmp_path / "a.h5")])
    assert s.n_flow == N_FLOW and ns.init == str(files["init"]["good"])
    no_version = tmp_path / "no_version.h5"  # --init reads /final_state of any file (section 4.2)
    _state_file(no_version, root={"schema_version": None})
    assert chute.prepare([*SCENE, "--init", str(no_version), "--out", str(tmp_path / "b.h5")])[1].n_flow == N_FLOW
    out = tmp_path / "r.h5"
    _run_file(out)
    Path(chute.checkpoint_path(str(out))).write_bytes(b"checkpoint")
    ns, s = chute.prepare([*SCENE, "--resume", "--out", str(out)])
    assert ns.resume and s is None and (ns.lx, ns.lz, ns.layers) == (5, 5, 4)


@pytest.mark.parametrize("case", CASES, ids=[f"{i}-{c[0]}" for i, c in enumerate(CASES)])
def test_bad_input_in_process(case, files, tmp_path, capsys):
    work = tmp_path / "w"
    work.mkdir()
    argv, _ = materialise(case, files, work)
    before = listing(work)
    with pytest.raises(SystemExit) as ex:
        chute.prepare(argv)
    assert ex.value.code not in (0, None)
    captured = capsys.readouterr()
    check_one_line(captured.err)
    assert captured.out == ""
    assert listing(work) == before  # nothing written, nothing left behind, nothing changed


# YADE's launcher parses abbreviations of its own options (--threads, --test) wherever they
# stand, before chute.py sees argv; its usage + error are YADE's, not chute.py's
YADE_OWN = {"--t", "--te", "--th", "--thr"}


def yade_sample() -> list:
    """N_YADE cases for the real script, one per family where possible (seeded)."""
    r = random.Random(SEED + 1)
    by_family: dict[str, list] = {}
    for c in CASES:
        if YADE_OWN.intersection(c[1]):
            continue
        by_family.setdefault(c[0].split(":")[0].split("-")[0], []).append(c)
    pick = [r.choice(v) for _, v in sorted(by_family.items())]
    named = {c[0]: c for c in CASES}
    # the file cases whose message comes from h5py or numpy deep inside, and a negative value
    pick += [named[n] for n in ("init:final_state_dataset", "init:truncated", "resume:truncated",
                                "init:strings") if n in named]
    pick += [c for c in CASES if any(a in ("-inf", "-1e999") for a in c[1])][:1]
    return pick[:N_YADE]


# the first N_UNDER_YADE of the sample through YADE's launcher, all of it through Debian's python
# (the same shim and input checks, without YADE's start-up of a few seconds)
N_UNDER_YADE = 5


def _same_line_and_nothing_left(case, files, tmp_path, capsys, run):
    work = tmp_path / "w"
    work.mkdir()
    argv, _ = materialise(case, files, work)
    before = listing(work)
    with pytest.raises(SystemExit):
        chute.prepare(argv)
    expected = check_one_line(capsys.readouterr().err)
    r = run(CHUTE, argv, timeout=120)
    assert r.returncode == 2, r.stderr
    assert check_one_line(r.stderr) == expected
    assert listing(work) == before


@needs_yade
@pytest.mark.parametrize("case", yade_sample()[:N_UNDER_YADE], ids=lambda c: c[0])
def test_bad_input_under_yade(case, files, tmp_path, capsys):
    """The real script: the same one line as chute.prepare in-process (so the in-process cases
    test the path `yade -n -x chute.py` takes), exit 2, nothing left behind."""
    _same_line_and_nothing_left(case, files, tmp_path, capsys, run_yade)


@pytest.mark.parametrize("case", yade_sample(), ids=lambda c: c[0])
def test_bad_input_through_the_shim(case, files, tmp_path, capsys):
    """The script's own file under Debian's python: input is checked before YADE is imported."""
    _same_line_and_nothing_left(case, files, tmp_path, capsys, run_shim)
