"""continuum/serial_fipy.py: the continuum imports FiPy without initialising MPI (no singleton,
no orted), and mpi4py stays importable after it."""
import subprocess
import sys

import pytest

CHECK = """
import sys
import continuum.solver
assert "mpi4py.MPI" not in sys.modules, "importing the continuum initialised MPI"
from fipy.solvers import _Nproc
assert _Nproc == 1
try:
    import mpi4py
except ImportError:
    print("no mpi4py")
else:
    assert sys.modules["mpi4py"] is mpi4py      # importable again, not left hidden
    print("mpi4py importable")
"""


def test_the_continuum_imports_fipy_without_mpi():
    r = subprocess.run([sys.executable, "-c", CHECK], capture_output=True, text=True, timeout=120)
    assert r.returncode == 0, r.stderr
    assert r.stdout.strip() in ("mpi4py importable", "no mpi4py")


def test_a_process_that_imported_mpi4py_first_keeps_it():
    pytest.importorskip("mpi4py")
    code = "import mpi4py, sys\nimport continuum.solver\nassert sys.modules['mpi4py'] is mpi4py\n"
    r = subprocess.run([sys.executable, "-c", code], capture_output=True, text=True, timeout=120)
    assert r.returncode == 0, r.stderr
