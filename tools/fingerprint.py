"""Fingerprints of every dataset of HDF5 files: the check that a move of code left outputs the
same to the bit (`make demo-check` compares the demo's five files against the sets in tests/data/demo_fingerprints/).

  python tools/fingerprint.py FILE.h5 ... -o FP.json          write {file name: {dataset: sha256}}
  python tools/fingerprint.py FILE.h5 ... --check FP.json [FP2.json ...]
                                                      exit 0 if the files match one of the sets, else
                                                      exit 1 and list what differs from the closest

A dataset's fingerprint is the SHA-256 of its dtype, its shape and its bytes in C order.
Attributes are left out: they hold provenance (commit, date, run time) that a move changes.
A set records the machine it was made on (key "_made_on"): some profiles computed in numpy come
out different in their last bits on another CPU kind from the same inputs and code
(tests/data/README.md), so a set is kept per machine kind.

"""
from __future__ import annotations

import argparse
import hashlib
import json
import sys
from pathlib import Path

import h5py
import numpy as np

from contract.provenance import machine


def dataset_digest(d: h5py.Dataset) -> str:
    """SHA-256 over the dataset's dtype, shape and C-order bytes."""
    a = np.ascontiguousarray(d[()])
    h = hashlib.sha256()
    h.update(str(a.dtype.descr if a.dtype.fields else a.dtype.str).encode())
    h.update(repr(a.shape).encode())
    h.update(a.tobytes())
    return h.hexdigest()


def file_digests(path: str | Path) -> dict[str, str]:
    """{dataset path: digest} for every dataset of one file, in name order."""
    out: dict[str, str] = {}
    with h5py.File(path, "r") as f:
        def visit(name: str, obj) -> None:
            if isinstance(obj, h5py.Dataset):
                out[name] = dataset_digest(obj)
        f.visititems(visit)
    return dict(sorted(out.items()))


def compare(ref: dict, new: dict[str, dict[str, str]]) -> list[str]:
    """Lines naming every file or dataset that is missing, extra or different (keys of `ref`
    that start with "_" are about the set, not files)."""
    bad = []
    for fname in sorted({k for k in ref if not k.startswith("_")} | set(new)):
        a, b = ref.get(fname), new.get(fname)
        if a is None or b is None:
            bad.append(f"{fname}: {'not in the reference' if a is None else 'missing'}")
            continue
        for ds in sorted(set(a) | set(b)):
            if a.get(ds) != b.get(ds):
                what = "missing" if ds not in b else "not in the reference" if ds not in a else "differs"
                bad.append(f"{fname}:/{ds}: {what}")
    return bad


def main(argv: list[str] | None = None) -> int:
    ap = argparse.ArgumentParser(description=__doc__, formatter_class=argparse.RawDescriptionHelpFormatter)
    ap.add_argument("files", nargs="+", help="HDF5 files (keyed by file name, not path)")
    g = ap.add_mutually_exclusive_group(required=True)
    g.add_argument("-o", "--out", help="write the fingerprints to this JSON file")
    g.add_argument("--check", nargs="+", metavar="FP.json",
                   help="compare with these sets of fingerprints (one per machine kind): a match with one is a pass")
    a = ap.parse_args(argv)
    for p in a.files:
        if not Path(p).is_file():
            print(f"fingerprint: error: {p}: no such file", file=sys.stderr)
            return 2
    new = {Path(p).name: file_digests(p) for p in a.files}
    n = sum(map(len, new.values()))
    if a.out:
        Path(a.out).write_text(json.dumps({"_made_on": machine(), **new}, indent=1) + "\n")
        print(f"fingerprint: {n} datasets of {len(new)} files -> {a.out}")
        return 0
    results = []
    for path in a.check:
        ref = json.loads(Path(path).read_text())
        diff = compare(ref, new)
        results.append((len(diff), path, ref.get("_made_on", "a machine not recorded"), diff))
    nbad, path, made_on, bad = min(results, key=lambda r: r[0])
    if not bad:
        print(f"fingerprint: all {n} datasets of {len(new)} files identical to {path} (made on {made_on}; "
              f"this machine: {machine()})")
        return 0
    print(f"fingerprint: {nbad} of {n} datasets differ from the closest set, {path} (made on {made_on}; "
          f"this machine: {machine()}):", *bad, sep="\n  ")
    return 1


if __name__ == "__main__":
    sys.exit(main())
