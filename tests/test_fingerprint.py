"""tools/fingerprint.py: a changed bit, a missing dataset or an extra file is reported; a copy is not."""
import json
import subprocess
import sys
from pathlib import Path

import h5py
import numpy as np

TOOL = Path(__file__).resolve().parents[1] / "tools" / "fingerprint.py"


def _write(path: Path, x: np.ndarray, extra: bool = False) -> None:
    with h5py.File(path, "w") as f:
        f["profiles/v_x"] = x
        f["n"] = np.arange(3, dtype=np.int32)
        f.attrs["commit"] = str(path)          # attributes are not fingerprinted
        if extra:
            f["extra"] = np.zeros(2)


def _run(*args: str) -> subprocess.CompletedProcess:
    return subprocess.run([sys.executable, str(TOOL), *args], capture_output=True, text=True)


def test_identical_copy_passes_and_one_ulp_fails(tmp_path):
    x = np.linspace(0.0, 1.0, 7)
    (tmp_path / "a").mkdir(); (tmp_path / "b").mkdir()
    _write(tmp_path / "a" / "f.h5", x)
    fp = tmp_path / "fp.json"
    assert _run(str(tmp_path / "a" / "f.h5"), "-o", str(fp)).returncode == 0
    assert set(json.loads(fp.read_text())["f.h5"]) == {"n", "profiles/v_x"}
    _write(tmp_path / "b" / "f.h5", x.copy())
    assert _run(str(tmp_path / "b" / "f.h5"), "--check", str(fp)).returncode == 0
    y = x.copy(); y[3] = np.nextafter(y[3], 2.0)
    _write(tmp_path / "b" / "f.h5", y, extra=True)
    r = _run(str(tmp_path / "b" / "f.h5"), "--check", str(fp))
    assert r.returncode == 1
    assert "f.h5:/profiles/v_x: differs" in r.stdout and "f.h5:/extra: not in the reference" in r.stdout


def test_missing_file_is_one_line_and_exit_2(tmp_path):
    r = _run(str(tmp_path / "none.h5"), "-o", str(tmp_path / "fp.json"))
    assert r.returncode == 2 and "no such file" in r.stderr
    assert not (tmp_path / "fp.json").exists()


def test_one_matching_set_of_several_passes_and_a_miss_names_the_closest(tmp_path):
    """Sets per machine kind: a match with any set passes; otherwise the closest set is named
    with the machine it was made on."""
    x = np.linspace(0.0, 1.0, 7)
    _write(tmp_path / "f.h5", x)
    here, other = tmp_path / "here.json", tmp_path / "other.json"
    assert _run(str(tmp_path / "f.h5"), "-o", str(here)).returncode == 0
    assert json.loads(here.read_text())["_made_on"]            # the machine is recorded
    ref = json.loads(here.read_text())
    ref["_made_on"] = "another CPU"
    ref["f.h5"]["profiles/v_x"] = "0" * 64
    other.write_text(json.dumps(ref))
    assert _run(str(tmp_path / "f.h5"), "--check", str(other), str(here)).returncode == 0
    y = x.copy(); y[0] = 0.5
    _write(tmp_path / "f.h5", y)
    ref["f.h5"]["n"] = "1" * 64                                  # 'other' now misses two datasets
    other.write_text(json.dumps(ref))
    r = _run(str(tmp_path / "f.h5"), "--check", str(other), str(here))
    assert r.returncode == 1 and f"closest set, {here}" in r.stdout and "1 of 2 datasets" in r.stdout
