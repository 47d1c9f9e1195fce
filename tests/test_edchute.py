"""Tests of the hard-sphere event-driven program ed_c/edchute: bad input, the profile
schema of docs/data-format.md section 3, inelastic-collapse stop, and resume after a kill."""
import os
import re
import signal
import subprocess
import time
from pathlib import Path

import h5py
import numpy as np
import pytest

from contract.profile_file import SCHEMA_VERSION

ROOT = Path(__file__).resolve().parents[1]
EXE = ROOT / "ed_c" / "edchute"

SHORT = ["--layers", "4", "--t-start", "1", "--t-avg-start", "2", "--t-end", "4",
         "--dt-sample", "0.1", "--n-blocks", "2", "--checkpoint-every", "1", "--quiet"]

PROFILE_SCALARS = ["n", "nu", "vx", "T", "P", "tau_xy", "q_y", "Gamma"]
PROFILE_VECTORS = ["v", "q_s", "q_c", "q"]
PROFILE_TENSORS = ["sigma_s", "sigma_c", "sigma"]
ROOT_ATTRS = ["schema_version", "model", "theta_deg", "e", "holdup", "lx", "lz", "n_flow", "layers",
              "seed", "theta_start_deg", "t_start", "t_avg_start", "t_end", "tc", "tc_mode",
              "n_collisions", "n_tc_elastic", "dt_sample", "geometry", "git_commit", "complete",
              "created_by"]


@pytest.fixture(scope="session")
def exe():
    subprocess.run(["make", "-s", "-C", str(ROOT / "ed_c")], check=True)
    return str(EXE)


def run(exe, args, **kw):
    return subprocess.run([exe] + args, capture_output=True, text=True, timeout=120, **kw)


BAD = [
    ["--e", "0"], ["--e", "1.5"], ["--e", "abc"], ["--theta", "90"], ["--theta", "-1"],
    ["--theta-start", "95"], ["--t-start", "10", "--t-avg-start", "5"],
    ["--t-avg-start", "100", "--t-end", "50"], ["--t-start", "-1"], ["--dt-series", "0"],
    ["--dt-sample", "-0.1"], ["--n-blocks", "1"], ["--lx", "3"], ["--lz", "2.5"], ["--layers", "0"],
    ["--tc", "-1e-5"], ["--tc-mode", "both"], ["--geometry", "sphere"], ["--y-top", "2.5"],
    ["--checkpoint-every", "0"], ["--geometry", "box", "--nu", "0.8"], ["--geometry", "box", "--n", "20"],
    ["--t-avg-start", "10", "--t-end", "10.2", "--n-blocks", "5"], ["--frobnicate"], ["stray"],
    ["--theta"], ["--progress-every", "-1"], ["--kill-at", "-1"], ["--kill-at", "inf"],
]


@pytest.mark.parametrize("args", BAD, ids=[" ".join(a) for a in BAD])
def test_bad_input(exe, tmp_path, args):
    out = tmp_path / "x.h5"
    r = run(exe, ["--out", str(out)] + args)
    assert r.returncode != 0
    lines = r.stderr.strip().splitlines()
    assert len(lines) == 1 and lines[0].startswith("edchute: error:"), r.stderr
    assert not out.exists() and not Path(str(out) + ".ckpt").exists()
    assert list(tmp_path.iterdir()) == []


def test_bad_output_paths(exe, tmp_path):
    r = run(exe, SHORT)                                        # no --out
    assert r.returncode != 0 and len(r.stderr.strip().splitlines()) == 1
    r = run(exe, ["--out", str(tmp_path / "missing" / "x.h5")] + SHORT)
    assert r.returncode != 0 and len(r.stderr.strip().splitlines()) == 1
    assert not (tmp_path / "missing").exists()
    existing = tmp_path / "old.h5"
    existing.write_bytes(b"keep me")
    r = run(exe, ["--out", str(existing)] + SHORT)
    assert r.returncode != 0 and len(r.stderr.strip().splitlines()) == 1
    assert existing.read_bytes() == b"keep me"
    r = run(exe, ["--out", str(tmp_path / "none.h5"), "--resume"])
    assert r.returncode != 0 and len(r.stderr.strip().splitlines()) == 1
    assert not (tmp_path / "none.h5").exists()


def test_help(exe):
    r = run(exe, ["--help"])
    assert r.returncode == 0
    for opt in ["--out", "--overwrite", "--theta", "--theta-start", "--t-start", "--e", "--layers",
                "--lx", "--lz", "--seed", "--t-avg-start", "--t-end", "--dt-series", "--dt-sample",
                "--n-blocks", "--y-top", "--tc", "--tc-mode", "--geometry", "--n", "--nu",
                "--checkpoint-every", "--resume"]:
        assert opt + " " in r.stdout, opt
    assert "--build-info " in r.stdout


VECTOR_PATHS = ("AVX-512", "AVX2", "AVX", "portable")
PAIR_KERNELS = ("scalar", "avx2", "vec8")


def build_info(exe):
    """edchute --build-info: its one line as {field: value} (compiler, cflags, vector)."""
    r = run(exe, ["--build-info"])
    assert r.returncode == 0 and r.stderr == "", r.stderr
    lines = r.stdout.splitlines()
    assert len(lines) == 1, r.stdout
    version, *fields = lines[0].split("; ")
    assert version.startswith("edchute "), lines[0]
    return dict(f.split(": ", 1) for f in fields)


def test_build_info(exe):
    """The binary names the compiler, the flags, the vector path it was built with and the
    pair-time kernel the build chose (timed at build, or given as make PAIR_KERNEL=)."""
    info = build_info(exe)
    assert set(info) == {"compiler", "cflags", "vector", "kernel"}, info
    assert info["vector"] in VECTOR_PATHS, info
    name, how = info["kernel"].split(" ", 1)
    assert name in PAIR_KERNELS and how in ("(calibrated)", "(given)"), info
    assert name != "avx2" or info["vector"] in ("AVX2", "AVX-512"), info
    assert "-ffp-contract=off" in info["cflags"] and info["compiler"] not in ("", "unknown"), info


@pytest.fixture(scope="module")
def short_run(exe, tmp_path_factory):
    out = tmp_path_factory.mktemp("short") / "run.h5"
    r = run(exe, ["--out", str(out)] + SHORT)
    assert r.returncode == 0, r.stderr
    return out


def test_schema(short_run):
    with h5py.File(short_run, "r") as f:
        for a in ROOT_ATTRS:
            assert a in f.attrs, a
        assert f.attrs["model"] == "hard" and f.attrs["schema_version"] == SCHEMA_VERSION
        assert bool(f.attrs["complete"]) and f.attrs["geometry"] == "chute"
        assert f.attrs["stop_reason"] == ""                      # written, empty, when not stopped
        N = int(f.attrs["n_flow"])
        assert N == 9 * 9 * 4 and f.attrs["holdup"] == pytest.approx(N / 100)
        assert f.attrs["n_collisions"] > 0 and 0 <= f.attrs["n_tc_elastic"] <= f.attrs["n_collisions"]
        assert 0 <= f.attrs["max_overlap"] < 1e-9                  # round-off only, at every collision
        assert f.attrs["max_contact_gap"] < 1e-9
        for res, dy in (("fine", 0.1), ("coarse", 1.0)):
            g = f["profiles/" + res]
            assert g.attrs["dy"] == pytest.approx(dy) and g.attrs["n_blocks"] == 2
            assert g.attrs["kind"] == "strip" and g.attrs["y_top"] == 10
            ny = int(round(10 / dy))
            assert g["y"].shape == (ny,)
            np.testing.assert_allclose(g["y"][:], (np.arange(ny) + 0.5) * dy)
            shapes = {**{k: (ny,) for k in PROFILE_SCALARS}, **{k: (ny, 3) for k in PROFILE_VECTORS},
                      **{k: (ny, 3, 3) for k in PROFILE_TENSORS}}
            for k, shp in shapes.items():
                assert g[k].shape == shp, k
                assert g[k + "_err"].shape == shp, k
                assert g["blocks/" + k].shape == (2,) + shp, k
                assert g[k].dtype == np.float64
            # value = mean of block values; P = tr(sigma)/3; tau_xy = sigma_xy; q_y = q[:, 1]
            np.testing.assert_allclose(g["n"][:], g["blocks/n"][:].mean(axis=0))
            sig = g["sigma"][:]
            np.testing.assert_allclose(sig, g["sigma_s"][:] + g["sigma_c"][:], atol=1e-12)
            np.testing.assert_allclose(g["P"][:], np.trace(sig, axis1=1, axis2=2) / 3, atol=1e-12)
            np.testing.assert_allclose(g["tau_xy"][:], sig[:, 0, 1], atol=1e-12)
            np.testing.assert_allclose(g["q_y"][:], g["q"][:, 1], atol=1e-12)
            np.testing.assert_allclose(g["q"][:], g["q_s"][:] + g["q_c"][:], atol=1e-12)
            nonempty = g["n"][:] > 0
            np.testing.assert_allclose(g["vx"][nonempty], g["v"][nonempty, 0])
            assert np.all(np.isnan(g["T"][~nonempty]))
            assert np.all(g["Gamma"][:] >= 0) and np.all(g["nu"][:] >= 0)
            # the strips hold (almost) every sphere; volume = pi/6 per centre
            dyv = g.attrs["dy"]
            held = (g["n"][:] * 100 * dyv).sum()
            assert 0.97 * N < held <= N * (1 + 1e-12)
            assert (g["nu"][:] * 100 * dyv).sum() == pytest.approx(held * np.pi / 6, rel=3e-3)
        fine, coarse = f["profiles/fine"], f["profiles/coarse"]
        # coarse strips are unions of ten fine strips: contact sums agree
        for k in ("sigma_c", "Gamma"):
            b = fine["blocks/" + k][:]
            b = b.reshape((2, 10, 10) + b.shape[2:]).mean(axis=2)
            np.testing.assert_allclose(coarse["blocks/" + k][:], b, rtol=1e-9, atol=1e-12)
        ts = f["timeseries"]
        S = int(np.floor(4 / 0.5)) + 1
        for k in ("t", "ke_per_particle", "T", "collisions", "tc_elastic"):
            assert ts[k].shape == (S,), k
        np.testing.assert_allclose(ts["t"][:], np.arange(S) * 0.5)
        assert ts["collisions"][:].sum() == f.attrs["n_collisions"]
        assert ts["tc_elastic"][:].sum() == f.attrs["n_tc_elastic"]
        F = 20
        assert f["diffusion/t"].shape == (F,) and f["diffusion/y"].shape == (F, N)
        np.testing.assert_allclose(f["diffusion/t"][:], 2 + 0.1 * np.arange(F))
        assert np.all(f["diffusion/y"][:] > 1.0)


def test_box_mode(exe, tmp_path):
    out = tmp_path / "box.h5"
    r = run(exe, ["--out", str(out), "--geometry", "box", "--n", "256", "--nu", "0.3", "--e", "1",
                  "--t-avg-start", "2", "--t-end", "12", "--quiet"])
    assert r.returncode == 0, r.stderr
    with h5py.File(out, "r") as f:
        assert f.attrs["geometry"] == "box" and bool(f.attrs["complete"])
        nu, T, P = f.attrs["nu"], f.attrs["temperature"], f.attrs["pressure"]
        n = 6 * nu / np.pi
        Zcs = (1 + nu + nu**2 - 2 / 3 * (nu**3 + nu**4)) / (1 - nu) ** 3     # Kolafa's EOS
        assert T == pytest.approx(1.0, rel=1e-6)                 # elastic: T stays 1
        assert P / (n * T) == pytest.approx(Zcs, rel=0.05)
        assert f.attrs["collisions_per_particle_per_time"] > 0


def box_z(path) -> tuple[float, float, str]:
    """Compressibility factor Z = P/(nT) of a box file, Carnahan-Starling's Z at its nu, its start."""
    with h5py.File(path, "r") as f:
        nu, T, P, start = f.attrs["nu"], f.attrs["temperature"], f.attrs["pressure"], f.attrs["box_start"]
    z_cs = (1 + nu + nu**2 - nu**3) / (1 - nu) ** 3
    return P / (6 * nu / np.pi * T), z_cs, start.decode() if isinstance(start, bytes) else start


def test_box_at_nu_0_5_is_a_fluid(exe, tmp_path):
    """Above the freezing point (nu_f = 0.494) an fcc start stays a crystal (Z = 9.5 at 0.5, N = 500),
    so the box starts from random centres pushed apart (ed_c/src/box_start.c).  Measured (N = 500,
    t in [5, 25], seeds 1, 2): Z = 13.09, 13.15 against Carnahan-Starling's 13.0 (+0.7 %, +1.2 %;
    CS is within ~1 % of the fluid there, and N = 500 adds ~+0.5 %); fcc: Z = 9.50 (-27 %)."""
    args = ["--geometry", "box", "--n", "500", "--nu", "0.5", "--e", "1", "--t-avg-start", "5",
            "--t-end", "25", "--dt-sample", "1", "--n-blocks", "4", "--quiet"]
    fluid, fcc = tmp_path / "fluid.h5", tmp_path / "fcc.h5"
    assert run(exe, ["--out", str(fluid)] + args).returncode == 0
    assert run(exe, ["--out", str(fcc), "--box-start", "fcc"] + args).returncode == 0
    z, z_cs, start = box_z(fluid)
    assert start == "fluid" and z == pytest.approx(z_cs, rel=0.03)
    z, _, start = box_z(fcc)
    assert start == "fcc" and z < 0.85 * z_cs                   # the crystal's pressure, far below


def _collapse(exe, out, scene):
    r = run(exe, ["--out", str(out), "--layers", "4", "--theta", "0", "--theta-start", "0",
                  "--e", "0.5", "--tc", "0", "--t-start", "0", "--t-avg-start", "1", "--t-end", "50",
                  "--quiet"] + scene)
    assert r.returncode == 3, r.stderr
    assert "collapse" in r.stderr
    with h5py.File(out, "r") as f:
        assert not bool(f.attrs["complete"])
        assert "collapse" in f.attrs["stop_reason"]
    return r.stderr


def test_collapse_stops_with_valid_file(exe, tmp_path):
    """Without TC a layer at rest collapses; on this 8 x 8 base the run ends on the streak of
    events less than 1e-14 apart."""
    assert "consecutive events" in _collapse(exe, tmp_path / "c.h5", ["--lx", "8", "--lz", "8"])


def test_collapse_by_the_event_rate_stops_with_valid_file(exe, tmp_path):
    """The same collapse on the default base ends on the events-per-particle rate instead."""
    assert "events per particle per unit time" in _collapse(exe, tmp_path / "c.h5", [])


def _same_files(a, b, skip=("wall_seconds",)):
    skip = set(skip)
    with h5py.File(a, "r") as fa, h5py.File(b, "r") as fb:
        assert set(fa.attrs) - skip == set(fb.attrs) - skip
        for k in fa.attrs:
            if k not in skip:
                x, y = fa.attrs[k], fb.attrs[k]
                nan_ok = np.asarray(x).dtype.kind == "f"
                assert np.array_equal(x, y, equal_nan=nan_ok), k
        names = []
        fa.visititems(lambda n, o: names.append(n) if isinstance(o, h5py.Dataset) else None)
        assert len(names) > 90
        for n in names:
            x, y = fa[n][()], fb[n][()]
            assert x.shape == y.shape, n
            assert np.array_equal(x, y, equal_nan=True), n


RESUME_ARGS = ["--t-start", "10", "--t-avg-start", "15", "--t-end", "25", "--checkpoint-every", "2", "--quiet"]


def _full_and_interrupted(exe, tmp_path, sig, wait: float):
    """The uninterrupted run, and the same run sent `sig` `wait` s after its first checkpoint;
    returns (full, part, checkpoint path, the interrupted run's exit status)."""
    full = tmp_path / "full.h5"
    r = run(exe, ["--out", str(full)] + RESUME_ARGS)
    assert r.returncode == 0, r.stderr
    part = tmp_path / "part.h5"
    ck = Path(str(part) + ".ckpt")
    p = subprocess.Popen([exe, "--out", str(part)] + RESUME_ARGS, stderr=subprocess.PIPE)
    deadline = time.time() + 60
    while not ck.exists() and time.time() < deadline and p.poll() is None:
        time.sleep(0.02)
    time.sleep(wait)
    p.send_signal(sig)
    p.wait()
    return full, part, ck, p.returncode


def test_resume_after_kill(exe, tmp_path):
    full, part, ck, rc = _full_and_interrupted(exe, tmp_path, signal.SIGKILL, 0.3)
    assert rc == -signal.SIGKILL, "the run ended before it could be killed"
    with h5py.File(part, "r") as f:                          # a killed run leaves a readable file
        assert not bool(f.attrs["complete"])
        assert f["timeseries/t"].shape[0] >= 3
    # options given on resume must match the checkpoint: one of each kind of value (double, int,
    # seed, choice, flag, file name), each named in the one line
    for opt in (["--e", "0.8"], ["--lx", "12"], ["--seed", "2"], ["--tc-mode", "pair"], ["--until-steady"],
                ["--init", "other.h5"]):
        r = run(exe, ["--out", str(part), "--resume"] + opt)
        lines = r.stderr.strip().splitlines()
        assert r.returncode == 2 and lines == [f"edchute: error: {opt[0]} differs from the checkpoint being resumed"], r.stderr
    # the checkpoint's own values given again are accepted
    r = run(exe, ["--out", str(part), "--resume", "--quiet", "--e", "0.9", "--lx", "10", "--seed", "1",
                  "--tc-mode", "particle", "--t-end", "25"])
    assert r.returncode == 0, r.stderr
    assert not ck.exists()
    _same_files(full, part)
    r = run(exe, ["--out", str(part), "--resume"])             # nothing left to do
    assert r.returncode == 0 and "already complete" in r.stderr


def test_resume_of_a_file_damaged_by_the_kill_starts_again(exe, tmp_path):
    """A SIGKILL during a flush can leave the chunk index pointing at a place the cut write had
    reused: the file opens but a chunk no longer inflates (seen in about 1 of 6 random kills).
    Made here on purpose: a run stopped by SIGTERM at a checkpoint, then one compressed chunk
    overwritten.  --resume must say so in one line, start the run again with the checkpoint's
    options, and end with the uninterrupted run's file."""
    full, part, ck, rc = _full_and_interrupted(exe, tmp_path, signal.SIGTERM, 0.2)
    assert rc == 5, "the run ended before it could be stopped"
    with h5py.File(part, "r") as f:
        info = f["timeseries/t"].id.get_chunk_info(0)
    with open(part, "r+b") as fh:                  # the chunk's bytes, as a cut write leaves them
        fh.seek(info.byte_offset)
        fh.write(b"\xff" * info.size)
    r = run(exe, ["--out", str(part), "--resume", "--quiet"])
    assert r.returncode == 0, r.stderr
    lines = r.stderr.strip().splitlines()
    assert len(lines) == 1 and "cannot be read back" in lines[0] and "starts again" in lines[0], r.stderr
    assert not ck.exists()
    _same_files(full, part)


def test_output_does_not_depend_on_vector_width(exe, tmp_path):
    """The batched pair-time kernels (ed_c/src/cells.c): 8 lanes in whatever vector registers
    -march gives, 4 lanes of AVX2, or one pair at a time.  Every kernel of the native build
    (--pair-kernel) and the portable build's 8 lanes (ARCH=, SSE2 only; given, so the build
    skips timing the kernels) must write the same file bit for bit, event counters included,
    for the chute and for the box with neighbour lists and with cell exits."""
    src = tmp_path / "ed_c"
    (src / "src").mkdir(parents=True)
    (src / "Makefile").write_bytes((ROOT / "ed_c" / "Makefile").read_bytes())
    for f in (ROOT / "ed_c" / "src").iterdir():
        if f.suffix in (".c", ".h"):
            (src / "src" / f.name).write_bytes(f.read_bytes())
    subprocess.run(["make", "-s", "-C", str(src), "edchute", "ARCH=", "PAIR_KERNEL=vec8"], check=True,
                   capture_output=True)
    portable = str(src / "edchute")
    info = build_info(portable)
    assert info["vector"] == "portable" and "-march" not in info["cflags"], info
    assert info["kernel"].startswith("vec8"), info
    native = build_info(exe)
    kernels = [k for k in PAIR_KERNELS if k != "avx2" or native["vector"] in ("AVX2", "AVX-512")]
    cases = {"chute": ["--t-start", "10", "--t-avg-start", "10", "--t-end", "13", "--checkpoint-every", "5", "--quiet"],
             "box": ["--geometry", "box", "--n", "1372", "--nu", "0.5", "--e", "0.95",
                     "--t-avg-start", "1", "--t-end", "3", "--dt-sample", "0.5", "--n-blocks", "2",
                     "--quiet"],
             "box_cells": ["--geometry", "box", "--n", "1372", "--nu", "0.3", "--e", "0.95",
                           "--t-avg-start", "1", "--t-end", "3", "--dt-sample", "0.5", "--n-blocks", "2",
                           "--quiet"]}
    for name, args in cases.items():
        ref = tmp_path / f"{name}_portable.h5"
        r = run(portable, ["--out", str(ref)] + args)
        assert r.returncode == 0, r.stderr
        for k in kernels:
            out = tmp_path / f"{name}_native_{k}.h5"
            r = run(exe, ["--out", str(out), "--pair-kernel", k] + args)
            assert r.returncode == 0, r.stderr
            _same_files(ref, out, skip=("wall_seconds", "git_commit"))     # the copy is not in git


def test_pair_kernel_option(exe, tmp_path):
    """--pair-kernel takes the kernel names only; the run's summary names the kernel and the
    pair times evaluated per collision."""
    r = run(exe, ["--out", str(tmp_path / "x.h5"), "--pair-kernel", "fast"])
    assert r.returncode == 2 and "--pair-kernel must be" in r.stderr, r.stderr
    out = tmp_path / "b.h5"
    r = run(exe, ["--out", str(out), "--pair-kernel", "scalar", "--geometry", "box", "--n", "500", "--nu", "0.4",
                  "--t-avg-start", "0.5", "--t-end", "1", "--dt-sample", "0.25", "--n-blocks", "2"])
    assert r.returncode == 0, r.stderr
    assert re.search(r"pair times evaluated: \d+ \(kernel scalar\), [0-9.]+ per collision", r.stderr), r.stderr


def test_frequent_flushes_do_not_fill_the_file_with_holes(exe, tmp_path):
    """Every checkpoint reopens the file and rewrites each dataset's last gzip chunk; with the
    persistent free-space manager the freed space is reused, so 40 flushes leave the file close
    to its stored bytes (without the manager each flush adds a chunk's worth of holes)."""
    out = tmp_path / "r.h5"
    r = run(exe, ["--theta", "13.4", "--t-start", "20", "--t-avg-start", "25", "--t-end", "40",
                  "--checkpoint-every", "1", "--quiet", "--out", str(out)])
    assert r.returncode == 0, r.stderr
    stored = 0
    with h5py.File(out, "r") as f:
        def add(_name, obj):
            nonlocal stored
            if isinstance(obj, h5py.Dataset):
                stored += obj.id.get_storage_size()
        f.visititems(add)
    assert os.path.getsize(out) < 1.5 * stored, (os.path.getsize(out), stored)
