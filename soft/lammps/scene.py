"""The bumpy chute in a LAMMPS instance (python3-lammps): box, atoms, contact law, gravity, and
the state and contacts read back as numpy arrays.  The command texts are pure functions; the
rest needs a `lammps.lammps` object.

Atoms: base spheres are ids 1 .. n_base (type 2, frozen: `fix freeze`, never integrated), flowing
spheres ids n_base + 1 .. n_base + n_flow (type 1, `fix nve`, gravity).  Units m = d = g = 1
(`units lj`), diameter 1, mass 1.

Contact law (Eq. 5): `pair_style gran/hooke kn kt gamma_n gamma_t xmu dampflag limit_damping`
gives the normal force k alpha - m_eff gamma_n v_n with m_eff = m_i m_j / (m_i + m_j), or the
free partner's mass against an atom of the `fix freeze` group: m_eff = 1/2 (pairs) and 1 (base)
with gamma_n = gamma of Eq. 10.  kt = gamma_t = xmu = 0: smooth spheres, no torque.
limit_damping drops a tensile total normal force, as YADE's law clips it.
"""
from __future__ import annotations

import math
import os
from dataclasses import dataclass

import numpy as np

from contract import physics

INSTALL_HINT = "apt-get install python3-lammps liblammps-dev"
FLOW_TYPE, BASE_TYPE = 1, 2
COMPUTE_DIST = "bc_dist"     # compute pair/local dist: the health check's overlaps
COMPUTE_FORCE = "bc_force"   # compute pair/local dist fx fy fz: the exported contacts
COMPUTE_PAIRS = "bc_pairs"   # compute property/local patom1 patom2: who touches whom
COMPUTE_UNWRAP = "bc_unwrap"  # compute property/atom xu yu zu


class LammpsMissing(RuntimeError):
    """The `lammps` python module (or its shared library) cannot be loaded."""


def load_lammps():
    """The `lammps` module, or LammpsMissing with the install hint."""
    try:
        import lammps  # noqa: F401
        from lammps import lammps as _ctor  # noqa: F401  (the shared library is loaded here)
    except (ImportError, OSError) as ex:
        raise LammpsMissing(f"LAMMPS's python module is not available ({type(ex).__name__}: {ex}); "
                            f"install it with `{INSTALL_HINT}`") from None
    return lammps


def new_instance(ranks=None):
    """A LAMMPS instance with no screen or log output: serial, or over the ranks' communicator
    (soft/lammps/ranks.py) when there are several."""
    lammps = load_lammps()
    args = ["-screen", "none", "-log", "none", "-nocite"]
    if ranks is not None and ranks.several:
        return lammps.lammps(cmdargs=args, comm=ranks.comm)
    # liblammps is built with MPI, so a serial instance initialises MPI as a singleton, and Open MPI
    # forks an orted daemon for it unless the singleton is isolated; nothing here spawns processes
    # (--ranks starts its ranks with mpirun), so the daemon would only cost start-up time. No
    # effect if MPI is already initialised or another MPI is installed.
    os.environ.setdefault("OMPI_MCA_ess_singleton_isolated", "1")
    return lammps.lammps(cmdargs=args)


def version(lmp) -> str:
    """'LAMMPS 29 Sep 2021'-style engine name from the instance's version number (YYYYMMDD)."""
    v = str(lmp.version())
    months = "Jan Feb Mar Apr May Jun Jul Aug Sep Oct Nov Dec".split()
    try:
        return f"LAMMPS {int(v[6:8])} {months[int(v[4:6]) - 1]} {v[:4]}"
    except (ValueError, IndexError):
        return f"LAMMPS {v}"


def pair_style(k: float, gamma: float) -> str:
    """Eq. 5 in gran/hooke (module docstring): kn = k, gamma_n = gamma, no tangential force."""
    return f"pair_style gran/hooke {k!r} 0.0 {gamma!r} 0.0 0.0 0 limit_damping"


def gravity_commands(theta_deg: float) -> list[str]:
    """Equal-style variables of g = (sin theta, -cos theta, 0) (|g| = 1), which `fix gravity`
    reads every step: redefining them switches the inclination without a new setup."""
    g = np.array([math.sin(math.radians(theta_deg)), -math.cos(math.radians(theta_deg)), 0.0])
    return [f"variable bc_gx equal {float(g[0])!r}", f"variable bc_gy equal {float(g[1])!r}"]


def box_commands(lx: float, ly: float, lz: float, skin: float) -> list[str]:
    """A box periodic in x, y and z ([0, lx) x [0, ly) x [0, lz), the YADE cell), two atom types,
    no atom sorting (the order of the atoms is the order they were created in, so a checkpoint
    restores the same neighbor lists), ghost velocities (granular pair styles need them)."""
    return [
        "units lj", "atom_style sphere", "dimension 3", "boundary p p p",
        "processors * 1 *",  # ranks split x and z: the flow fills only the bottom of the tall cell
        "atom_modify map array sort 0 0.0", "newton off",
        f"region bc_box block 0 {float(lx)!r} 0 {float(ly)!r} 0 {float(lz)!r} units box",
        "create_box 2 bc_box", "comm_modify vel yes",
        f"neighbor {float(skin)!r} bin", "neigh_modify delay 0 every 1 check yes",
    ]


def law_commands(k: float, gamma: float, dt: float) -> list[str]:
    """Groups, contact law, integrator, gravity and the sampling computes (after the atoms)."""
    return [
        f"group bc_flow type {FLOW_TYPE}", f"group bc_base type {BASE_TYPE}",
        pair_style(k, gamma), "pair_coeff * *",
        f"neigh_modify exclude type {BASE_TYPE} {BASE_TYPE}",  # frozen base pairs: no work
        "fix bc_freeze bc_base freeze",
        "fix bc_nve bc_flow nve",
        "fix bc_grav bc_flow gravity 1.0 vector v_bc_gx v_bc_gy 0.0",
        f"compute {COMPUTE_DIST} all pair/local dist cutoff radius",
        f"compute {COMPUTE_FORCE} all pair/local dist fx fy fz cutoff radius",
        f"compute {COMPUTE_PAIRS} all property/local patom1 patom2 cutoff radius",
        f"compute {COMPUTE_UNWRAP} all property/atom xu yu zu",
        "thermo 0", f"timestep {float(dt)!r}",
    ]


def add_atoms(lmp, pos: np.ndarray, vel: np.ndarray, atom_type: int, first_id: int) -> None:
    """Unit spheres of mass 1 at `pos` with velocities `vel`, ids first_id, first_id + 1, ..."""
    n = int(pos.shape[0])
    if n == 0:
        return
    ids = list(range(first_id, first_id + n))
    lmp.create_atoms(n, ids, [atom_type] * n, [float(x) for x in np.asarray(pos).ravel()],
                     [float(x) for x in np.asarray(vel).ravel()])
    lmp.command(f"set atom {first_id}*{first_id + n - 1} diameter 1.0")
    lmp.command(f"set atom {first_id}*{first_id + n - 1} mass 1.0")


def build(lmp, lx: int, ly: float, lz: int, k: float, gamma: float, dt: float, skin: float,
          base_pos: np.ndarray, pos: np.ndarray, vel: np.ndarray, theta_deg: float) -> None:
    """The whole scene: box, base (ids 1..n_base), flowing spheres, law, gravity at theta_deg."""
    for c in box_commands(lx, ly, lz, skin):
        lmp.command(c)
    add_atoms(lmp, base_pos, np.zeros_like(base_pos), BASE_TYPE, 1)
    add_atoms(lmp, pos, vel, FLOW_TYPE, base_pos.shape[0] + 1)
    for c in gravity_commands(theta_deg) + law_commands(k, gamma, dt):
        lmp.command(c)


def set_gravity(lmp, theta_deg: float) -> None:
    for c in gravity_commands(theta_deg):
        lmp.command(c)


# ------------------------------------------------------------------------------ reading back

def nlocal(lmp) -> int:
    return int(lmp.extract_global("nlocal"))


def order(lmp) -> np.ndarray:
    """Local index of every atom in id order (ids are 1 .. n_atoms)."""
    ids = np.asarray(lmp.numpy.extract_atom("id"))[: nlocal(lmp)]
    idx = np.empty(ids.shape[0], dtype=np.int64)
    idx[ids.astype(np.int64) - 1] = np.arange(ids.shape[0])
    return idx


def natoms(lmp) -> int:
    """Atoms on all ranks."""
    return int(lmp.get_natoms())


def local_ids(lmp) -> np.ndarray:
    """Ids of this rank's atoms, in its local order."""
    return np.array(np.asarray(lmp.numpy.extract_atom("id"))[: nlocal(lmp)], dtype=np.int64)


def _unwrapped(lmp) -> np.ndarray:
    """This rank's unwrapped positions (compute property/atom xu yu zu), (nlocal, 3)."""
    from lammps.constants import LMP_STYLE_ATOM, LMP_TYPE_ARRAY
    return np.asarray(lmp.numpy.extract_compute(COMPUTE_UNWRAP, LMP_STYLE_ATOM, LMP_TYPE_ARRAY))[: nlocal(lmp)]


def gathered(lmp, ranks, *rows: np.ndarray) -> list[np.ndarray]:
    """Per-atom arrays of this rank (its local order) for all atoms in id order, on every rank
    (one gather: the arrays side by side)."""
    from soft.lammps.ranks import by_id
    widths = [r.shape[1] if r.ndim > 1 else 1 for r in rows]
    both = np.concatenate([np.asarray(r, dtype=np.float64).reshape(len(r), -1) for r in rows], axis=1)
    allr = by_id(ranks, local_ids(lmp), both, natoms(lmp))
    edges = np.cumsum([0] + widths)
    return [allr[:, a:b] for a, b in zip(edges[:-1], edges[1:])]


def flow_state(lmp, n_base: int, ranks=None) -> tuple[np.ndarray, np.ndarray]:
    """(N, 3) unwrapped positions and velocities of the flowing spheres in index order (over
    several ranks: gathered from all, the same on every rank)."""
    if ranks is not None and ranks.several:
        n = nlocal(lmp)
        xu, v = gathered(lmp, ranks, _unwrapped(lmp), np.asarray(lmp.numpy.extract_atom("v"))[:n])
        return np.ascontiguousarray(xu[n_base:]), np.ascontiguousarray(v[n_base:])
    from lammps.constants import LMP_STYLE_ATOM, LMP_TYPE_ARRAY
    n = nlocal(lmp)
    idx = order(lmp)[n_base:]
    xu = np.asarray(lmp.numpy.extract_compute(COMPUTE_UNWRAP, LMP_STYLE_ATOM, LMP_TYPE_ARRAY))[:n]
    v = np.asarray(lmp.numpy.extract_atom("v"))[:n]
    return np.array(xu[idx], dtype=np.float64), np.array(v[idx], dtype=np.float64)


def flow_velocities(lmp, n_base: int, ranks=None) -> np.ndarray:
    if ranks is not None and ranks.several:
        (v,) = gathered(lmp, ranks, np.asarray(lmp.numpy.extract_atom("v"))[: nlocal(lmp)])
        return np.ascontiguousarray(v[n_base:])
    return np.array(np.asarray(lmp.numpy.extract_atom("v"))[: nlocal(lmp)][order(lmp)[n_base:]])


def local_flow_ok(lmp, n_base: int, y_max: float) -> bool:
    """This rank's flowing spheres: finite positions and velocities, no centre above y_max."""
    n = nlocal(lmp)
    flow = local_ids(lmp) > n_base
    xu = _unwrapped(lmp)[flow]
    v = np.asarray(lmp.numpy.extract_atom("v"))[:n][flow]
    return bool(np.all(np.isfinite(v)) and np.all(np.isfinite(xu))
                and (xu[:, 1].max() if len(xu) else -np.inf) <= y_max)


def _local_array(lmp, compute: str) -> np.ndarray:
    """(rows, cols) of a local compute, invoked at this step if it was not yet (the library
    invokes it when its data is asked for; the row count alone does not)."""
    from lammps.constants import (LMP_SIZE_COLS, LMP_SIZE_ROWS, LMP_STYLE_LOCAL, LMP_TYPE_ARRAY,
                                  LMP_TYPE_VECTOR)
    cols = int(lmp.extract_compute(compute, LMP_STYLE_LOCAL, LMP_SIZE_COLS) or 0)
    kind = LMP_TYPE_ARRAY if cols else LMP_TYPE_VECTOR  # one value per row: a local vector
    ptr = lmp.extract_compute(compute, LMP_STYLE_LOCAL, kind)  # invokes it
    rows = int(lmp.extract_compute(compute, LMP_STYLE_LOCAL, LMP_SIZE_ROWS) or 0)
    width = max(cols, 1)
    if rows == 0 or not ptr:
        return np.zeros((0, width))
    # (lammps.numpy's wrapper asks a local vector for a global size; LAMMPS's 2-d arrays are
    # contiguous, row after row)
    first = ptr[0] if cols else ptr
    return np.array(np.ctypeslib.as_array(first, shape=(rows * width,)),
                    dtype=np.float64).reshape(rows, width)


def max_overlap(lmp, ranks=None) -> float:
    """Largest overlap 1 - dist of any touching pair (0 if none): compute pair/local dist, from
    the positions of the last step (ghost positions are current after every step); over several
    ranks the largest of all."""
    d = _local_array(lmp, COMPUTE_DIST)
    if ranks is not None and ranks.several:
        return 1.0 - ranks.min(float(d[:, 0].min()) if d.size else 1.0)
    return float(1.0 - d[:, 0].min()) if d.size else 0.0


def refresh(lmp, ranks=None) -> None:
    """Make the ghost atoms' velocities current (LAMMPS communicates them with the positions,
    at the half step): `run 0` (a setup: wrap, neighbor lists, forces), then put back the
    forces of the last step, which the next step's first half-kick uses, so that sampling
    changes the trajectory only by the setup's re-wrapping and neighbor order (round-off).
    Over several ranks the setup moves atoms between ranks: the forces go back by atom id."""
    n = nlocal(lmp)
    f = np.asarray(lmp.numpy.extract_atom("f"))
    saved = np.array(f[:n])
    if ranks is not None and ranks.several:
        from soft.lammps.ranks import by_id
        every = by_id(ranks, local_ids(lmp), saved, natoms(lmp))
        lmp.command("run 0 post no")
        np.asarray(lmp.numpy.extract_atom("f"))[: nlocal(lmp)] = every[local_ids(lmp) - 1]
        return
    lmp.command("run 0 post no")
    np.asarray(lmp.numpy.extract_atom("f"))[:n] = saved


@dataclass(frozen=True)
class Cell:
    lx: float
    ly: float
    lz: float

    def minimum_image(self, d: np.ndarray) -> np.ndarray:
        L = np.array([self.lx, self.ly, self.lz])
        return d - L * np.round(d / L)


def contacts(lmp, n_base: int, cell: Cell, ranks=None) -> dict[str, np.ndarray]:
    """The touching pairs as exported (docs/data-format.md section 2), after refresh():
    compute property/local gives the atom ids, compute pair/local (the same neighbor list,
    the same row order) the distance and LAMMPS's force on patom1 from the pair style's
    single(); i is always the flowing sphere, j a flowing index or a base index.  The branch
    vector x_i - x_j is the minimum image of the two atoms; its length must be LAMMPS's distance
    to round-off (a RuntimeError otherwise: the two computes' rows would not match).
    Over several ranks each rank lists the pairs of its atoms, a pair across two ranks on one
    of them (`newton off`: the computes keep a local-ghost pair on one rank by the parity of the
    two ids, as LAMMPS's half neighbor lists do), and the rows of all ranks, in rank order, and
    the atoms' x and v are gathered to every rank."""
    n = nlocal(lmp)
    ids = _local_array(lmp, COMPUTE_PAIRS)
    fd = _local_array(lmp, COMPUTE_FORCE)
    if ranks is not None and ranks.several:
        parts = ranks.allgather((ids, fd))
        bad = [(r, a.shape[0], b.shape[0]) for r, (a, b) in enumerate(parts) if a.shape[0] != b.shape[0]]
        if bad:
            raise RuntimeError(f"rank {bad[0][0]}: compute property/local has {bad[0][1]} rows, pair/local {bad[0][2]}")
        ids = np.concatenate([a.reshape(-1, 2) for a, _ in parts])
        fd = np.concatenate([b.reshape(-1, 4) for _, b in parts])
        x, v = gathered(lmp, ranks, np.asarray(lmp.numpy.extract_atom("x"))[:n],
                        np.asarray(lmp.numpy.extract_atom("v"))[:n])
        return _contacts_of(ids, fd, x, v, n_base, cell)
    if ids.shape[0] != fd.shape[0]:
        raise RuntimeError(f"compute property/local has {ids.shape[0]} rows, pair/local {fd.shape[0]}")
    idx = order(lmp)
    x = np.asarray(lmp.numpy.extract_atom("x"))[:n][idx]
    v = np.asarray(lmp.numpy.extract_atom("v"))[:n][idx]
    return _contacts_of(ids, fd, x, v, n_base, cell)


def _contacts_of(ids: np.ndarray, fd: np.ndarray, x: np.ndarray, v: np.ndarray, n_base: int,
                 cell: Cell) -> dict[str, np.ndarray]:
    """contacts() from the rows of the two computes (patom1 patom2; dist fx fy fz) and every
    atom's x and v in id order."""
    a = ids[:, 0].astype(np.int64) - 1 if ids.size else np.zeros(0, np.int64)
    b = ids[:, 1].astype(np.int64) - 1 if ids.size else np.zeros(0, np.int64)
    dist = fd[:, 0] if fd.size else np.zeros(0)
    f_on_a = fd[:, 1:4] if fd.size else np.zeros((0, 3))
    swap = a < n_base  # the base atom is patom1: the flowing patom2 becomes i
    i_id, j_id = np.where(swap, b, a), np.where(swap, a, b)
    branch = cell.minimum_image(x[i_id] - x[j_id]) if len(i_id) else np.zeros((0, 3))
    force = np.where(swap[:, None], -f_on_a, f_on_a)
    blen = np.linalg.norm(branch, axis=1)
    if len(blen) and np.max(np.abs(blen - dist)) > 1e-9:
        raise RuntimeError("compute pair/local and property/local rows do not match "
                           f"(distance off by {np.max(np.abs(blen - dist)):.3g})")
    is_base = j_id < n_base
    n_ij = branch / blen[:, None] if len(blen) else branch
    vn = np.einsum("ij,ij->i", v[i_id] - v[j_id], n_ij) if len(blen) else np.zeros(0)
    return {
        "i": (i_id - n_base).astype(np.int32),
        "j": np.where(is_base, j_id, j_id - n_base).astype(np.int32),
        "base": is_base,
        "branch": branch,
        "force": force,
        "overlap": 1.0 - blen,
        "vn": vn,
        "meff": np.where(is_base, physics.MEFF_BASE, physics.MEFF_PAIR),
    }


# ------------------------------------------------------------------------------ checkpoint

RAW = ("id", "type", "x", "v", "f", "image")


def raw_atoms(lmp, ranks=None) -> dict[str, np.ndarray] | None:
    """The atoms as LAMMPS holds them, in its local order: what a checkpoint restores.  Over
    several ranks, on rank 0 (None elsewhere): every rank's atoms in its local order, rank after
    rank, with `rank` (which rank held each row)."""
    n = nlocal(lmp)
    mine = {name: np.array(np.asarray(lmp.numpy.extract_atom(name))[:n]) for name in RAW}
    if ranks is None or not ranks.several:
        return mine
    parts = ranks.gather(mine)
    if parts is None:
        return None
    raw = {name: np.concatenate([p[name] for p in parts]) for name in RAW}
    raw["rank"] = np.concatenate([np.full(len(p["id"]), r, dtype=np.int32) for r, p in enumerate(parts)])
    return raw


def restore_atoms(lmp, raw: dict[str, np.ndarray], lx: int, ly: float, lz: int, k: float,
                  gamma: float, dt: float, skin: float, n_base: int, theta_deg: float, step: int,
                  ranks=None) -> None:
    """Rebuild the scene from raw_atoms() in the same local order with the same positions, image
    flags, velocities and step; the forces of the checkpoint's step go back after a setup.
    Over several ranks (raw on every rank): see _restore_on_ranks."""
    for c in box_commands(lx, ly, lz, skin):
        lmp.command(c)
    if ranks is not None and ranks.several:
        _restore_on_ranks(lmp, raw, k, gamma, dt, theta_deg, step, ranks)
        return
    ids, types = raw["id"].astype(int), raw["type"].astype(int)
    n = len(ids)
    lmp.create_atoms(n, [int(i) for i in ids], [int(t) for t in types],
                     [float(c) for c in raw["x"].ravel()], [float(c) for c in raw["v"].ravel()])
    lmp.command("set atom * diameter 1.0")
    lmp.command("set atom * mass 1.0")
    for c in gravity_commands(theta_deg) + law_commands(k, gamma, dt):
        lmp.command(c)
    lmp.command(f"reset_timestep {int(step)}")
    m = nlocal(lmp)
    if m != n or not np.array_equal(np.asarray(lmp.numpy.extract_atom("id"))[:m], ids):
        raise RuntimeError("the checkpoint's atoms did not come back in their order")
    np.asarray(lmp.numpy.extract_atom("x"))[:n] = raw["x"]
    np.asarray(lmp.numpy.extract_atom("image"))[:n] = raw["image"]
    lmp.command("run 0 post no")
    np.asarray(lmp.numpy.extract_atom("f"))[:n] = raw["f"]


def _restore_on_ranks(lmp, raw: dict[str, np.ndarray], k: float, gamma: float, dt: float,
                      theta_deg: float, step: int, ranks) -> bool:
    """restore_atoms over several ranks.  A checkpoint of as many ranks: each rank creates its
    own rows in their order (the same sub-domains hold them), so that local order, ghosts and
    neighbor lists are those of the checkpointed run after its setup.  Any other checkpoint:
    every rank is given every atom and keeps those in its sub-domain (LAMMPS's create_atoms).
    Then x, v, image flags and, after a setup, the forces by atom id.  Returns whether the local
    order was kept."""
    ids_all = raw["id"].astype(np.int64)
    n = len(ids_all)
    rank_of = raw.get("rank")
    same = rank_of is not None and np.array_equal(np.unique(rank_of), np.arange(ranks.size))
    rows = np.flatnonzero(rank_of == ranks.rank) if same else np.arange(n)
    lmp.create_atoms(len(rows), [int(i) for i in ids_all[rows]], [int(t) for t in raw["type"][rows]],
                     [float(c) for c in raw["x"][rows].ravel()], [float(c) for c in raw["v"][rows].ravel()])
    lmp.command("set atom * diameter 1.0")
    lmp.command("set atom * mass 1.0")
    for c in gravity_commands(theta_deg) + law_commands(k, gamma, dt):
        lmp.command(c)
    lmp.command(f"reset_timestep {int(step)}")
    if natoms(lmp) != n:
        raise RuntimeError(f"the checkpoint's {n} atoms came back as {natoms(lmp)} over {ranks.size} ranks")
    where = np.empty(int(ids_all.max()), dtype=np.int64)
    where[ids_all - 1] = np.arange(n)
    mine = where[local_ids(lmp) - 1]
    if same and not ranks.all(np.array_equal(mine, rows)):
        raise RuntimeError("the checkpoint's atoms did not come back in their ranks' order")
    m = nlocal(lmp)
    np.asarray(lmp.numpy.extract_atom("x"))[:m] = raw["x"][mine]
    np.asarray(lmp.numpy.extract_atom("v"))[:m] = raw["v"][mine]
    np.asarray(lmp.numpy.extract_atom("image"))[:m] = raw["image"][mine]
    lmp.command("run 0 post no")
    np.asarray(lmp.numpy.extract_atom("f"))[: nlocal(lmp)] = raw["f"][where[local_ids(lmp) - 1]]
    return same
