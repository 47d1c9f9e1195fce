"""Where a result came from: the code version written into every output file, and the one
spelling of a stiffness in file names.  Standard library only, so the workflow can import it
under any Python."""
from __future__ import annotations

import os
import platform
import subprocess
from pathlib import Path

REPO = Path(__file__).resolve().parents[1]


def git_commit(*paths: str | os.PathLike) -> str:
    """HEAD of the repository holding `paths` (default: the whole repository), with '-dirty' if
    the work tree differs under any of them; 'unknown' outside a repository. Read-only git."""
    dirs = [Path(p).resolve() for p in paths] or [REPO]
    here = str(dirs[0] if dirs[0].is_dir() else dirs[0].parent)
    try:
        head = subprocess.run(["git", "-C", here, "rev-parse", "HEAD"], capture_output=True,
                              text=True, check=True, timeout=10).stdout.strip()
        dirty = subprocess.run(["git", "-C", here, "status", "--porcelain", "--", *map(str, dirs)],
                               capture_output=True, text=True, check=True, timeout=10).stdout.strip()
    except (OSError, subprocess.SubprocessError):
        return "unknown"
    return head + ("-dirty" if dirty else "") if head else "unknown"


def k_name(k: float) -> str:
    """A stiffness as file names spell it: 2e5 for 200000, 5e4 for 50000, 2.5e6 for 2500000.

    >>> [k_name(k) for k in (200000, 5e4, 2.5e6, 2e7)]
    ['2e5', '5e4', '2.5e6', '2e7']
    """
    m, e = f"{float(k):e}".split("e")
    return f"{float(m):g}e{int(e)}"


def _cpuinfo() -> dict[str, str]:
    """The first value of every field of /proc/cpuinfo ({} where it cannot be read)."""
    info: dict[str, str] = {}
    try:
        text = Path("/proc/cpuinfo").read_text()
    except OSError:
        return info
    for line in text.splitlines():
        key, sep, value = line.partition(":")
        if sep:
            info.setdefault(key.strip(), value.strip())
    return info


def cpu_model() -> str:
    """The CPU's model name ('?' where unknown): what a speed figure names its machine by."""
    return _cpuinfo().get("model name", "?")


def cpu_flags() -> list[str]:
    """The CPU's feature flags (avx2, fma, avx512f, ...), [] where unknown."""
    return _cpuinfo().get("flags", "").split()


def machine() -> str:
    """The machine kind a bit-level result belongs to: CPU model, family and widest vector
    extension, e.g. 'AMD EPYC (family 25), AVX2'."""
    info = _cpuinfo()
    flags = info.get("flags", "").split()
    vec = "AVX-512" if "avx512f" in flags else "AVX2" if "avx2" in flags else "no AVX2"
    return f"{info.get('model name', platform.machine())} (family {info.get('cpu family', '?')}), {vec}"
