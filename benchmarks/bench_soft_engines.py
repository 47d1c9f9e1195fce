"""Speed of the two soft engines on the same chute (prints figures, is not a test).

    .venv/bin/python benchmarks/bench_soft_engines.py [--init STATE.h5] [--span 10] [--repeats 2]

Both chutes (yade_scripts/chute.py in YADE with one thread, lammps_scripts/chute.py in LAMMPS
with one rank) run the same scene and protocol: the paper's chute (--lx 10 --lz 10 --layers 12),
k = --k at the default dt divisor, --span time units with the averaging window (snapshots and
contacts every 0.1) over its second half; warm-started from /final_state of --init if given
(both from the same state), else each from the lattice with the spin-up at 30 degrees.  The runs
are interleaved A B A B (--repeats pairs) because the machine may be shared; the median of each
is reported.  Figures per engine: steps per second and simulated time units per wall minute,
for the whole process (start to exit: interpreter, engine start-up, scene, run, file), for the
run loop with its sampling and export (the run file's wall_seconds: what a long run costs per
time unit) and for the engine alone (wall_seconds - export_seconds), and the LAMMPS/YADE ratios
pair by pair (each LAMMPS run against the YADE run just before it; median and range).  Units:
time in sqrt(d/g).
"""
from __future__ import annotations

import argparse
import os
import statistics
import subprocess
import sys
import tempfile
import time
from pathlib import Path

REPO = Path(__file__).resolve().parents[1]

from contract import commands, run_file
from contract.provenance import cpu_model
from soft import options

SCENE = ["--lx", "10", "--lz", "10", "--layers", "12"]


def chute_args(k: float, theta: float, span: float, init: str, out: Path) -> list[str]:
    """The options both engines get (a warm start has no spin-up options)."""
    a = [*SCENE, "--k", repr(k), "--theta", repr(theta), "--t-avg-start", repr(span / 2),
         "--t-end", repr(span), "--checkpoint-every", repr(span), "--out", str(out), "--overwrite"]
    if init:
        a += ["--init", init]
    else:
        a += ["--t-start", repr(min(span / 4, 5.0))]
    return a


def command(engine: str, args: list[str]) -> list[str]:
    return commands.yade_chute(args) if engine == "yade" else commands.lammps_chute(args)


def measure(engine: str, args: list[str], out: Path) -> dict[str, float]:
    """One run: whole-process seconds, engine seconds, steps and simulated time."""
    t0 = time.perf_counter()
    r = subprocess.run(command(engine, args), capture_output=True, text=True)
    whole = time.perf_counter() - t0
    if r.returncode != 0:
        raise RuntimeError(f"{engine} run failed (rc {r.returncode}): {r.stderr[-2000:]}")
    a = run_file.read_attrs(str(out))
    steps = int(a["n_steps"])
    return {"whole": whole, "loop": float(a["wall_seconds"]),
            "engine": float(a["wall_seconds"]) - float(a["export_seconds"]),
            "steps": steps, "t": steps * float(a["dt"]), "engine_name": str(a["engine"])}


def rates(m: dict[str, float], which: str) -> tuple[float, float]:
    """(steps per second, time units per wall minute) over `which` seconds."""
    return m["steps"] / m[which], 60.0 * m["t"] / m[which]


def main(argv=None) -> int:
    p = argparse.ArgumentParser(description=__doc__, formatter_class=argparse.RawDescriptionHelpFormatter)
    p.add_argument("--init", default="", help="warm start both engines from /final_state of this file "
                   "(e.g. a hard steady state of ed_c/edchute at the same lx, lz, layers)")
    options.add_k(p)
    p.add_argument("--theta", type=float, default=13.4, help="inclination, degrees")
    p.add_argument("--span", type=float, default=20.0, help="simulated time of each run, sqrt(d/g)")
    p.add_argument("--repeats", type=int, default=3, help="A B pairs (YADE, LAMMPS), interleaved")
    a = p.parse_args(argv)
    runs: dict[str, list[dict]] = {"yade": [], "lammps": []}
    with tempfile.TemporaryDirectory(prefix="bench_soft_engines_") as tmp:
        for rep in range(a.repeats):
            for engine in ("yade", "lammps"):
                out = Path(tmp) / f"{engine}.h5"
                m = measure(engine, chute_args(a.k, a.theta, a.span, a.init, out), out)
                runs[engine].append(m)
                print(f"  {engine} run {rep + 1}: {m['whole']:.2f} s whole, {m['loop']:.2f} s run loop, "
                      f"{m['engine']:.2f} s engine, {m['steps']} steps, load average {os.getloadavg()[0]:.1f}",
                      flush=True)
    print(f"machine: {cpu_model()}, {os.cpu_count()} logical CPUs")
    print(f"scene: {' '.join(SCENE)}, k = {a.k:g}, theta = {a.theta:g}, span {a.span:g}, "
          f"{'warm start from ' + a.init if a.init else 'spin-up from the lattice'}; medians of {a.repeats}")
    ways = (("whole", "whole process"), ("loop", "run loop incl. export"), ("engine", "engine only"))
    for engine, ms in runs.items():
        parts = []
        for w, name in ways:
            sps = statistics.median(rates(m, w)[0] for m in ms)
            tpm = statistics.median(rates(m, w)[1] for m in ms)
            parts.append(f"{name} {sps:7.0f} steps/s {tpm:6.1f} t/min")
        print(f"{ms[0]['engine_name']:>20}: " + " | ".join(parts))
    for w, name in ways:
        r = [y[w] / lam[w] for y, lam in zip(runs["yade"], runs["lammps"])]  # same steps: time ratio
        print(f"LAMMPS/YADE steps per second ({name}): {statistics.median(r):.2f} "
              f"(pairs {min(r):.2f} … {max(r):.2f})")
    return 0


if __name__ == "__main__":
    sys.exit(main())
