"""The data contract of docs/data-format.md, shared by every model and by `analysis/`:
profile files, state groups (warm starts) and the steady criterion.  Depends on numpy and h5py
only, so `continuum/`, `analysis/` and `yade_scripts/` can each import it without the others."""
