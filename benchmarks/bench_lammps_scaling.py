"""How the LAMMPS chute's cost grows with the scene (prints figures, is not a test).

    .venv/bin/python benchmarks/bench_lammps_scaling.py --init STATE.h5 [--sizes 10 20 40] [--ranks 1 2]

The engine alone (soft/lammps/scene.py: the chute's box, base, contact law and gravity;
no sampling): the steady state of --init (the paper's 10 x 10 chute, e.g. a hard steady state
of ed_c/edchute) tiled r x r in x and z, so that every size starts from the same flow per unit
area, on a base of lx = lz = 10 r; --warm steps, then --steps timed. Each size runs on 1 rank
and, for every --ranks above 1, under `mpirun -np R` (LAMMPS's own domain decomposition; the
whole chute on several ranks, with its sampling and run file: bench_lammps_ranks.py). The runs are interleaved size by size, and each figure is a
median over --repeats: microseconds per sphere and step, and for R ranks the speed-up over one
rank of the same size, measured beside it. k in mg/d, θ in degrees, dt = t_col / divisor.
"""
from __future__ import annotations

import argparse
import json
import os
import statistics
import subprocess
import sys
import tempfile
import time
from pathlib import Path

REPO = Path(__file__).resolve().parents[1]

import numpy as np

from contract import commands, physics
from contract.provenance import cpu_flags, cpu_model
from soft import options


def tiled(pos: np.ndarray, vel: np.ndarray, lx: int, lz: int, r: int) -> tuple[np.ndarray, np.ndarray]:
    """The state repeated r x r times in x and z (the cell is periodic there)."""
    shifts = [(i * lx, 0.0, j * lz) for i in range(r) for j in range(r)]
    return (np.concatenate([pos + np.array(s) for s in shifts]), np.concatenate([vel] * (r * r)))


def worker(path: str, steps: int, warm: int) -> int:
    """Under /usr/bin/python3 (python3-lammps), on every rank: build, warm up, time --steps."""
    from soft.lammps import scene as lammps_scene
    from soft import scene
    z = np.load(path)
    lx, lz, layers = int(z["lx"]), int(z["lz"]), int(z["layers"])
    k, theta, divisor = float(z["k"]), float(z["theta"]), float(z["divisor"])
    gamma = physics.gamma_from_e(k, 0.9)
    dt = physics.time_step(k, gamma, divisor)
    lmp = lammps_scene.load_lammps().lammps(cmdargs=["-screen", "none", "-log", "none", "-nocite"])
    lammps_scene.build(lmp, lx, scene.cell_height(layers), lz, k, gamma, dt, 0.1,
                       physics.base_positions(lx, lz), z["pos"], z["vel"], theta)
    lmp.command(f"run {warm}")
    t0 = time.perf_counter()
    lmp.command(f"run {steps}")
    sec = time.perf_counter() - t0
    if int(lmp.extract_setting("world_rank")) == 0:
        print(json.dumps({"seconds": sec, "steps": steps, "atoms": int(lmp.get_natoms()),
                          "ranks": int(lmp.extract_setting("world_size"))}))
    lmp.close()
    return 0


def run_one(npz: str, ranks: int, steps: int, warm: int) -> dict:
    cmd = commands.lammps_script(__file__, ["--worker", npz, "--steps", str(steps), "--warm", str(warm)], ranks,
                                 mpirun_flags=("--allow-run-as-root", "--oversubscribe"))
    r = subprocess.run(cmd, capture_output=True, text=True)
    if r.returncode != 0:
        raise RuntimeError(f"{' '.join(cmd[:6])} ... failed (rc {r.returncode}): {r.stderr[-1500:]}")
    line = [x for x in r.stdout.splitlines() if x.startswith("{")][-1]
    return json.loads(line)


def cpu_line() -> str:
    flags = cpu_flags()
    ext = [f for f in ("avx2", "fma", "avx512f") if f in flags]
    return f"{cpu_model()}, {os.cpu_count()} logical CPUs, {' '.join(ext) or 'no AVX2'}; load average {os.getloadavg()[0]:.1f}"


def main(argv=None) -> int:
    p = argparse.ArgumentParser(description=__doc__, formatter_class=argparse.RawDescriptionHelpFormatter)
    p.add_argument("--init", help="state file with /final_state on the paper's 10 x 10 base (e.g. make bench-soft's)")
    p.add_argument("--sizes", type=int, nargs="+", default=[10, 20, 40], help="lx = lz, multiples of --init's lx")
    p.add_argument("--ranks", type=int, nargs="+", default=[1, 2], help="MPI ranks (1: no mpirun)")
    options.add_k(p)
    p.add_argument("--theta", type=float, default=13.4, help="inclination in degrees (default 13.4)")
    options.add_dt_divisor(p)
    p.add_argument("--steps", type=int, default=3000, help="timed steps per run at lx = 10; larger scenes "
                   "run fewer, in proportion to the spheres, down to 300 (default 3000)")
    p.add_argument("--warm", type=int, default=200, help="untimed steps first (neighbor lists, caches)")
    p.add_argument("--repeats", type=int, default=2)
    p.add_argument("--worker", help=argparse.SUPPRESS)
    a = p.parse_args(argv)
    if a.worker:
        return worker(a.worker, a.steps, a.warm)
    if not a.init or not os.path.isfile(a.init):
        p.error(f"--init: no file {a.init!r} (make bench-soft makes bench-out/hard_13.4.h5)")
    from contract import state as cstate
    s = cstate.read_state(a.init)
    lx0, lz0 = int(s.lx), int(s.lz)
    if any(n % lx0 or n % lz0 for n in a.sizes):
        p.error(f"--sizes must be multiples of the state's lx = {lx0}, lz = {lz0}")
    if any(r < 1 for r in a.ranks):
        p.error("--ranks must be >= 1")
    layers = int(round(s.pos.shape[0] / (int(lx0 / 1.1) * int(lz0 / 1.1))))
    print(f"machine: {cpu_line()}")
    print(f"scene: --init {a.init} tiled, {layers} layers, k = {a.k:g}, theta = {a.theta:g}, dt = t_col/{a.dt_divisor:g}; "
          f"median of {a.repeats}, interleaved")
    res: dict[tuple[int, int], list[float]] = {}
    with tempfile.TemporaryDirectory() as tmp:
        files, steps = {}, {}
        for n in a.sizes:
            pos, vel = tiled(s.pos, s.vel, lx0, lz0, n // lx0)
            files[n] = os.path.join(tmp, f"state_{n}.npz")
            np.savez(files[n], pos=pos, vel=vel, lx=n, lz=n, layers=layers, k=a.k, theta=a.theta, divisor=a.dt_divisor)
            steps[n] = max(300, int(a.steps * (lx0 / n) ** 2))
        for rep in range(a.repeats):
            for n in a.sizes:
                for r in a.ranks:
                    m = run_one(files[n], r, steps[n], a.warm)
                    us = 1e6 * m["seconds"] / (m["steps"] * m["atoms"])
                    res.setdefault((n, r), []).append(us)
                    print(f"  run {rep + 1}: lx = lz = {n} ({m['atoms']} atoms), {r} rank(s): {m['steps']} steps in "
                          f"{m['seconds']:.2f} s, {us:.3f} us per atom-step", flush=True)
    base = statistics.median(res[(a.sizes[0], 1)]) if 1 in a.ranks else None
    print(f"{'lx = lz':>8} {'atoms':>7} {'ranks':>5} {'us/atom-step':>13} {'vs smallest':>12} {'speed-up':>9}")
    for n in a.sizes:
        for r in a.ranks:
            us = statistics.median(res[(n, r)])
            rel = f"{us / base:.2f}" if base else "-"
            sp = f"{statistics.median(res[(n, 1)]) / us:.2f}" if (r > 1 and 1 in a.ranks) else "-"
            atoms = n * n + (int(n / 1.1) ** 2) * layers
            print(f"{n:>8} {atoms:>7} {r:>5} {us:>13.3f} {rel:>12} {sp:>9}")
    return 0


if __name__ == "__main__":
    sys.exit(main())
