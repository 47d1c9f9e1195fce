#!/usr/bin/env bash
# Installs what bumpychute needs on a Debian 12 machine; idempotent and quiet when already done.
# Debian packages: YADE and LAMMPS (both run on Debian's /usr/bin/python3; LAMMPS's python module needs
# liblammps-dev for liblammps.so), HDF5 for C, Debian's numerical Python, and python3-wheel for the
# editable install of the project below (pip builds it without isolation).
# A venv .venv with --system-site-packages so the same numpy/h5py serve YADE, pytest and analysis.
set -euo pipefail
cd "$(dirname "$0")/.."
PKGS="yade libhdf5-dev pkg-config gcc make python3-numpy python3-wheel python3-scipy python3-h5py python3-matplotlib python3-pytest python3-pytest-xdist python3-venv chromium python3-lammps liblammps-dev python3-mpi4py openmpi-bin"
missing=()
for p in $PKGS; do
  dpkg-query -W -f='${Status}' "$p" 2>/dev/null | grep -q "install ok installed" || missing+=("$p")
done
if [ ${#missing[@]} -gt 0 ]; then
  SUDO=""; [ "$(id -u)" = 0 ] || SUDO=sudo
  echo "setup: installing Debian packages: ${missing[*]}" >&2
  $SUDO apt-get update -qq
  # without the recommended packages (documentation, examples, desktop services: about 185
  # packages that nothing here uses) and without a sync after every file dpkg unpacks, which on a
  # VM's disk is most of the install's time (docs/validation/test-time.md)
  DEBIAN_FRONTEND=noninteractive $SUDO apt-get install -y -qq --no-install-recommends \
    -o Dpkg::Options::=--force-unsafe-io "${missing[@]}" >/dev/null
fi
if [ ! -x .venv/bin/python ]; then
  echo "setup: creating .venv from /usr/bin/python3 (with Debian's site-packages)" >&2
  /usr/bin/python3 -m venv --system-site-packages .venv
fi
if ! .venv/bin/python -c "import fipy" 2>/dev/null; then
  echo "setup: installing fipy into .venv" >&2
  .venv/bin/pip install -q "fipy==4.0.3"
fi
# Snakemake runs the study (workflow/Snakefile, `make study`); 9.x needs Python >= 3.11.
SNAKEMAKE_VERSION=9.27.1
if ! .venv/bin/python -c "import importlib.metadata as m, sys; sys.exit(m.version('snakemake') != '$SNAKEMAKE_VERSION')" 2>/dev/null; then
  echo "setup: installing snakemake $SNAKEMAKE_VERSION into .venv" >&2
  .venv/bin/pip install -q "snakemake==$SNAKEMAKE_VERSION"
fi
# the project's own packages (contract, continuum, analysis, benchmarks, soft), editable: pyproject.toml
if ! .venv/bin/python -P -c "import importlib.metadata as m; m.version('bumpychute'); import soft" 2>/dev/null; then
  echo "setup: installing bumpychute (editable) into .venv" >&2
  .venv/bin/pip install -q --no-deps --no-build-isolation --config-settings editable_mode=compat -e .
fi
# Debian python's bumpychute.pth (YADE and LAMMPS find soft/ through it): tools/site_pth.sh, which
# `make setup` runs every time, so that it names the clone last made.
bash tools/site_pth.sh
