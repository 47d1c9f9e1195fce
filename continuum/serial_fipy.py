"""FiPy for the continuum's serial 1D solve, imported without MPI.

FiPy 4 imports `mpi4py.MPI` whenever mpi4py is installed (Debian's python3-mpi4py is, for the
LAMMPS chute's ranks), and that import initialises MPI: every `continuum` process became an MPI
singleton, started an `orted` daemon and waited for it, and one inside an MPI or SLURM job would
join it. With mpi4py hidden while FiPy is imported, FiPy takes one process and its serial
solvers; mpi4py stays importable afterwards, and a process that had imported it already is left
as it was.
"""
from __future__ import annotations

import sys


def _import_fipy_serial():
    hide = "mpi4py" not in sys.modules
    if hide:
        sys.modules["mpi4py"] = None        # `from mpi4py import MPI` raises ImportError
    try:
        import fipy
    finally:
        if hide:
            del sys.modules["mpi4py"]
    return fipy


fipy = _import_fipy_serial()
CellVariable, FaceVariable, Grid1D = fipy.CellVariable, fipy.FaceVariable, fipy.Grid1D
