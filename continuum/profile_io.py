"""Profile files (docs/data-format.md §3): write a continuum solution, read a particle profile's
base condition. Writing is atomic (temporary file in the target directory, renamed when complete),
so a failure never leaves an output file behind.
"""

from __future__ import annotations

import math
import os
import subprocess
import tempfile
from dataclasses import dataclass
from pathlib import Path
from typing import Any

import h5py
import numpy as np

from .solver import WALL_Y, ChuteSolution

SCHEMA_VERSION = 1
CREATED_BY = "continuum solve 1.0"
FIELDS = ("y", "nu", "n", "vx", "T", "P", "tau_xy", "q_y", "Gamma", "mu", "kappa")


class ProfileFileError(ValueError):
    """A profile file that cannot be read or written."""


def git_commit() -> str:
    """HEAD of the repository holding this code (+ '-dirty'), 'unknown' outside one (read-only git)."""
    here = Path(__file__).resolve().parent
    try:
        head = subprocess.run(["git", "-C", str(here), "rev-parse", "HEAD"], capture_output=True,
                              text=True, check=True, timeout=10).stdout.strip()
        dirty = subprocess.run(["git", "-C", str(here), "status", "--porcelain", "--", "."],
                               capture_output=True, text=True, check=True, timeout=10).stdout.strip()
    except (OSError, subprocess.SubprocessError):
        return "unknown"
    return head + ("-dirty" if dirty else "")


def _set_attr(obj: h5py.HLObject, key: str, value: Any) -> None:
    if isinstance(value, str):
        obj.attrs.create(key, value, dtype=h5py.string_dtype("utf-8"))
    elif isinstance(value, (bool, np.bool_)):
        obj.attrs[key] = np.int8(bool(value))
    else:
        obj.attrs[key] = value


def solution_attrs(sol: ChuteSolution, theta_deg: float, e: float, holdup: float) -> dict[str, Any]:
    """Root attributes of §3 for model = "continuum", plus the base values actually used."""
    return {
        "schema_version": SCHEMA_VERSION, "model": "continuum", "theta_deg": float(theta_deg),
        "e": float(e), "holdup": float(holdup), "closure": sol.meta["closure"],
        "base_bc": sol.meta["base_bc"], "branch": sol.branch, "residual": float(sol.residual),
        "converged": True, "surface_height": float(sol.surface_height), "git_commit": git_commit(),
        "complete": True, "created_by": CREATED_BY, "base_slip": sol.slip, "base_T": sol.T_base,
        "base_q_y": sol.q_base, "wall_y": WALL_Y, "n_cells": int(sol.meta["n_cells"]),
        "p_top_ratio": float(sol.meta["p_top_ratio"]), "newton_iterations": int(sol.iterations),
        "nu_max_profile": float(sol.nu.max()),
    }


def write_solution(path: str | os.PathLike, sol: ChuteSolution, attrs: dict[str, Any]) -> None:
    """/profiles/fine, kind = "pointwise": the wall point and the solver's cell centres."""
    target = Path(path)
    directory = target.parent if str(target.parent) else Path(".")
    if not directory.is_dir():
        raise ProfileFileError(f"{target}: directory {directory} does not exist")
    fd, tmp = tempfile.mkstemp(prefix=f".{target.name}.", suffix=".tmp", dir=directory)
    os.close(fd)
    try:
        with h5py.File(tmp, "w") as f:
            for k, v in attrs.items():
                _set_attr(f, k, v)
            g = f.create_group("profiles").create_group("fine")
            for k, v in {"kind": "pointwise", "dy": 0.0, "n_blocks": 0,
                         "y_top": float(math.ceil(sol.y[-1]))}.items():
                _set_attr(g, k, v)
            for name in FIELDS:
                g.create_dataset(name, data=np.asarray(getattr(sol, name), dtype=float))
        os.replace(tmp, target)
    except BaseException:
        if os.path.exists(tmp):
            os.unlink(tmp)
        raise


@dataclass(frozen=True)
class ParticleBase:
    """What --from-profile takes from a particle model's profile file."""
    theta_deg: float
    e: float
    holdup: float
    slip: float        # vx in the first coarse strip above the wall
    T: float           # T in that strip
    q_y: float         # q_y in that strip
    strip_y: float     # its centre


def read_particle_base(path: str | os.PathLike, base_y: float = WALL_Y) -> ParticleBase:
    """theta, e, hold-up from the root attributes; the base values from /profiles/coarse, the
    strip [base_y, base_y + dy) (dy = 1: the first coarse strip above the base sphere tops at
    y = 1, centre 1.5), falling back to /profiles/fine averaged over the same slab."""
    p = Path(path)
    if not p.is_file():
        raise ProfileFileError(f"{p}: no such file")
    try:
        f = h5py.File(p, "r")
    except OSError as exc:
        raise ProfileFileError(f"{p}: not an HDF5 file ({exc})") from None
    with f:
        a = {k: (v.decode() if isinstance(v, bytes) else v) for k, v in f.attrs.items()}
        if int(a.get("schema_version", -1)) != SCHEMA_VERSION:
            raise ProfileFileError(f"{p}: not a schema_version {SCHEMA_VERSION} profile file")
        if a.get("model") not in ("hard", "soft"):
            raise ProfileFileError(f"{p}: model {a.get('model')!r} is not a particle model")
        for k in ("theta_deg", "e", "holdup"):
            if k not in a:
                raise ProfileFileError(f"{p}: missing root attribute {k}")
        prof = f.get("profiles")
        name = "coarse" if prof is not None and "coarse" in prof else "fine"
        if prof is None or name not in prof:
            raise ProfileFileError(f"{p}: no /profiles/coarse or /profiles/fine")
        g = prof[name]
        try:
            y = g["y"][()]
            cols = {k: g[k][()] for k in ("vx", "T", "q_y", "n")}
        except KeyError as exc:
            raise ProfileFileError(f"{p}: /profiles/{name} lacks {exc}") from None
        dy = float(g.attrs.get("dy", y[1] - y[0]))
    width = 1.0
    sel = (y - 0.5 * dy >= base_y - 1e-9) & (y + 0.5 * dy <= base_y + width + 1e-9)
    if not np.any(sel):
        raise ProfileFileError(f"{p}: no strip inside [{base_y}, {base_y + width})")
    n = cols["n"][sel]
    if not np.sum(n) > 0.0:
        raise ProfileFileError(f"{p}: no particles in the base strip [{base_y}, {base_y + width})")
    # number-weighted, the ratio-of-sums estimator of the contract for vx and T; q_y volume mean
    vx = float(np.sum(n * cols["vx"][sel]) / np.sum(n))
    T = float(np.sum(n * cols["T"][sel]) / np.sum(n))
    q = float(np.mean(cols["q_y"][sel]))
    return ParticleBase(theta_deg=float(a["theta_deg"]), e=float(a["e"]), holdup=float(a["holdup"]),
                        slip=vx, T=T, q_y=q, strip_y=base_y + 0.5 * width)
