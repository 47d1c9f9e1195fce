"""The file contract of docs/data-format.md (schema_version 1): read and check soft run files
(§2), read, check and write profile files (§3). This is the one Python reader of profile files.

Writing is atomic: data go to a temporary file next to the target, renamed only when complete,
so a failure never leaves a partial output behind.
"""

from __future__ import annotations

import os
import subprocess
import tempfile
from dataclasses import dataclass, field
from pathlib import Path
from typing import Any

import h5py
import numpy as np

from .errors import AnalysisError

SCHEMA_VERSION = 1
MODELS = ("hard", "soft", "continuum")

RUN_ATTRS = (
    "schema_version", "model", "theta_deg", "theta_start_deg", "t_start", "e", "k", "gamma", "dt",
    "t_col", "lx", "lz", "layers", "n_flow", "n_base", "seed", "t_avg_start", "t_end",
)
RUN_DATASETS = (
    "timeseries/t", "timeseries/ke_per_particle", "timeseries/n_contacts", "base/pos",
    "snapshots/t", "snapshots/pos", "snapshots/pos_unwrapped", "snapshots/vel",
    "contacts/frame_offset", "contacts/i", "contacts/j", "contacts/base", "contacts/branch",
    "contacts/force", "contacts/overlap", "contacts/vn", "contacts/meff",
)
PROFILE_FIELDS = (
    "n", "nu", "vx", "v", "T", "sigma_s", "sigma_c", "sigma", "P", "tau_xy", "q_s", "q_c", "q",
    "q_y", "Gamma", "contacts_per_volume",
)
PROFILE_REQUIRED = ("y", "n", "nu", "vx", "T", "P", "tau_xy", "q_y", "Gamma")


def _attr(v: Any) -> Any:
    if isinstance(v, bytes):
        return v.decode("utf-8")
    if isinstance(v, np.ndarray) and v.shape == ():
        return v.item()
    if isinstance(v, np.generic):
        return v.item()
    return v


def read_attrs(obj: h5py.HLObject) -> dict[str, Any]:
    return {k: _attr(v) for k, v in obj.attrs.items()}


def _open(path: str | os.PathLike) -> h5py.File:
    p = Path(path)
    if not p.is_file():
        raise AnalysisError(f"{p}: no such file")
    try:
        return h5py.File(p, "r")
    except OSError as exc:
        raise AnalysisError(f"{p}: not an HDF5 file ({exc})") from None


def _check_version(attrs: dict[str, Any], path: str | os.PathLike) -> None:
    if "schema_version" not in attrs:
        raise AnalysisError(f"{path}: no schema_version attribute, not a bumpychute file")
    if int(attrs["schema_version"]) != SCHEMA_VERSION:
        raise AnalysisError(
            f"{path}: schema_version {attrs['schema_version']} is not the supported {SCHEMA_VERSION}"
        )


# --------------------------------------------------------------------------------------- runs


@dataclass
class RunData:
    """A soft run file (§2) loaded into memory (not /snapshots/pos_unwrapped: y, the only
    coordinate the profiles and the y-diffusion need, is not periodic)."""

    path: str
    attrs: dict[str, Any]
    timeseries: dict[str, np.ndarray]
    base_pos: np.ndarray
    t: np.ndarray
    pos: np.ndarray
    vel: np.ndarray
    contacts: dict[str, np.ndarray]


def read_run(path: str | os.PathLike) -> RunData:
    """Load and check a soft run file; raises AnalysisError naming the first problem found."""
    with _open(path) as f:
        attrs = read_attrs(f)
        _check_version(attrs, path)
        if attrs.get("model") != "soft":
            raise AnalysisError(f"{path}: model is {attrs.get('model')!r}, not a soft run file")
        for a in RUN_ATTRS:
            if a not in attrs:
                raise AnalysisError(f"{path}: missing root attribute {a!r}")
        for d in RUN_DATASETS:
            if d not in f:
                raise AnalysisError(f"{path}: missing dataset /{d}")
        ts = {k: f["timeseries"][k][()] for k in f["timeseries"]}
        run = RunData(
            path=str(path), attrs=attrs, timeseries=ts, base_pos=f["base/pos"][()],
            t=f["snapshots/t"][()], pos=f["snapshots/pos"][()], vel=f["snapshots/vel"][()],
            contacts={k: f["contacts"][k][()] for k in f["contacts"]},
        )
    nf = run.t.shape[0]
    n = int(attrs["n_flow"])
    if run.pos.shape != (nf, n, 3) or run.vel.shape != (nf, n, 3):
        raise AnalysisError(f"{path}: /snapshots arrays are not (F={nf}, n_flow={n}, 3)")
    off = run.contacts["frame_offset"]
    nc = run.contacts["i"].shape[0]
    if off.shape != (nf + 1,) or off[0] != 0 or off[-1] != nc or np.any(np.diff(off) < 0):
        raise AnalysisError(f"{path}: /contacts/frame_offset is not a valid (F+1) offset table")
    return run


# ----------------------------------------------------------------------------------- profiles


@dataclass
class ProfileGroup:
    """One of /profiles/fine or /profiles/coarse."""

    attrs: dict[str, Any]
    data: dict[str, np.ndarray]
    blocks: dict[str, np.ndarray] = field(default_factory=dict)

    @property
    def kind(self) -> str:
        return str(self.attrs.get("kind", "strip"))

    def get(self, name: str) -> np.ndarray | None:
        return self.data.get(name)

    def err(self, name: str) -> np.ndarray | None:
        return self.data.get(name + "_err")


@dataclass
class Profile:
    """A profile file (§3) in memory."""

    path: str
    attrs: dict[str, Any]
    groups: dict[str, ProfileGroup]
    timeseries: dict[str, np.ndarray] = field(default_factory=dict)
    diffusion: dict[str, np.ndarray] = field(default_factory=dict)
    label_override: str | None = None

    @property
    def model(self) -> str:
        return str(self.attrs["model"])

    @property
    def label(self) -> str:
        """Short name for legends: model, k for soft runs, closure for the continuum (or the
        name a report gave it to tell apart inputs that would otherwise share one)."""
        if self.label_override:
            return self.label_override
        a = self.attrs
        if self.model == "soft":
            return f"soft k={a.get('k', float('nan')):.3g}"
        if self.model == "continuum":
            return f"continuum {a.get('closure', '')}".strip()
        return "hard"

    @property
    def fine(self) -> ProfileGroup | None:
        return self.groups.get("fine")

    @property
    def coarse(self) -> ProfileGroup | None:
        return self.groups.get("coarse")


def _read_group(g: h5py.Group) -> ProfileGroup:
    data = {k: g[k][()] for k in g if isinstance(g[k], h5py.Dataset)}
    blocks = {k: g["blocks"][k][()] for k in g["blocks"]} if "blocks" in g else {}
    return ProfileGroup(attrs=read_attrs(g), data=data, blocks=blocks)


def read_profile(path: str | os.PathLike) -> Profile:
    """Load and check a profile file; raises AnalysisError naming the first problem found."""
    with _open(path) as f:
        attrs = read_attrs(f)
        _check_version(attrs, path)
        model = attrs.get("model")
        if model not in MODELS:
            raise AnalysisError(f"{path}: model {model!r} is not one of {', '.join(MODELS)}")
        if "profiles" not in f and attrs.get("geometry") != "box" and not stopped_early(attrs):
            kind = "a soft run file, not a profile file" if "snapshots" in f else "no /profiles group"
            raise AnalysisError(f"{path}: {kind}")
        groups: dict[str, ProfileGroup] = {}
        if "profiles" in f:
            for name in ("fine", "coarse"):
                if name in f["profiles"]:
                    groups[name] = _read_group(f["profiles"][name])
        ts = {k: f["timeseries"][k][()] for k in f["timeseries"]} if "timeseries" in f else {}
        di = {k: f["diffusion"][k][()] for k in f["diffusion"]} if "diffusion" in f else {}
    prof = Profile(path=str(path), attrs=attrs, groups=groups, timeseries=ts, diffusion=di)
    check_profile(prof)
    return prof


def stopped_early(attrs: dict) -> bool:
    """A particle run stopped (e.g. by inelastic collapse) before its first averaging block was
    complete: docs/data-format.md section 3 lets such a file hold /timeseries without /profiles."""
    return (attrs.get("model") in ("hard", "soft") and not attrs.get("complete")
            and bool(str(attrs.get("stop_reason", "")).strip()))


def check_profile(prof: Profile) -> None:
    """Contract checks a reader relies on: required datasets present with consistent shapes."""
    if prof.attrs.get("geometry") == "box":
        return
    if not prof.groups and stopped_early(prof.attrs):
        if "t" not in prof.timeseries or "ke_per_particle" not in prof.timeseries:
            raise AnalysisError(f"{prof.path}: stopped early and has neither /profiles nor /timeseries")
        return
    if "fine" not in prof.groups:
        raise AnalysisError(f"{prof.path}: missing /profiles/fine")
    for name, g in prof.groups.items():
        for d in PROFILE_REQUIRED:
            if d not in g.data:
                raise AnalysisError(f"{prof.path}: missing /profiles/{name}/{d}")
        ny = g.data["y"].shape[0]
        for d, arr in g.data.items():
            if arr.shape[:1] != (ny,):
                raise AnalysisError(f"{prof.path}: /profiles/{name}/{d} has {arr.shape[0]} rows, y has {ny}")
        if "dy" not in g.attrs and g.kind == "strip":
            raise AnalysisError(f"{prof.path}: /profiles/{name} has no dy attribute")


def _set_attr(obj: h5py.HLObject, k: str, v: Any) -> None:
    if isinstance(v, str):
        obj.attrs.create(k, v, dtype=h5py.string_dtype("utf-8"))
    elif isinstance(v, (bool, np.bool_)):
        obj.attrs[k] = np.int8(bool(v))
    else:
        obj.attrs[k] = v


def _dataset(g: h5py.Group, name: str, arr: np.ndarray) -> None:
    arr = np.asarray(arr)
    if arr.size >= 4096:
        g.create_dataset(name, data=arr, chunks=True, compression="gzip", shuffle=True)
    else:
        g.create_dataset(name, data=arr)


def write_profile(path: str | os.PathLike, prof: Profile) -> None:
    """Write a profile file atomically (temporary file + rename)."""
    target = Path(path)
    directory = target.parent if str(target.parent) else Path(".")
    if not directory.is_dir():
        raise AnalysisError(f"{target}: directory {directory} does not exist")
    try:
        fd, tmp = tempfile.mkstemp(prefix=f".{target.name}.", suffix=".tmp", dir=directory)
    except OSError as exc:
        raise AnalysisError(f"{target}: cannot write ({exc.strerror})") from None
    os.close(fd)
    try:
        with h5py.File(tmp, "w") as f:
            for k, v in prof.attrs.items():
                _set_attr(f, k, v)
            pg = f.create_group("profiles")
            for name, grp in prof.groups.items():
                g = pg.create_group(name)
                for k, v in grp.attrs.items():
                    _set_attr(g, k, v)
                for k, v in grp.data.items():
                    _dataset(g, k, v)
                if grp.blocks:
                    b = g.create_group("blocks")
                    for k, v in grp.blocks.items():
                        _dataset(b, k, v)
            for gname, content in (("timeseries", prof.timeseries), ("diffusion", prof.diffusion)):
                if content:
                    g = f.create_group(gname)
                    for k, v in content.items():
                        _dataset(g, k, v)
        umask = os.umask(0)
        os.umask(umask)
        os.chmod(tmp, 0o666 & ~umask)  # mkstemp makes 0600; give the file the usual permissions
        os.replace(tmp, target)
    except BaseException:
        if os.path.exists(tmp):
            os.unlink(tmp)
        raise


def git_commit(start: str | os.PathLike | None = None) -> str:
    """HEAD of the repository holding this code, with '-dirty' if the work tree differs; 'unknown'
    outside a repository. Read-only git."""
    here = Path(start) if start else Path(__file__).resolve().parent
    try:
        head = subprocess.run(["git", "-C", str(here), "rev-parse", "HEAD"], capture_output=True,
                              text=True, check=True, timeout=10).stdout.strip()
        dirty = subprocess.run(["git", "-C", str(here), "status", "--porcelain", "--", "."],
                               capture_output=True, text=True, check=True, timeout=10).stdout.strip()
    except (OSError, subprocess.SubprocessError):
        return "unknown"
    return head + ("-dirty" if dirty else "")
