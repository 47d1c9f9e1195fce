"""Time blocks: which frame belongs to which block, block means and standard errors.

The paper (Sec. V C) averages over five consecutive sets; data-format §3 fixes the estimator:
value = mean of the block values, error = std(block values, ddof=1)/√n_blocks.
"""

from __future__ import annotations

import numpy as np


def block_of_time(t: np.ndarray, t_start: float, t_end: float, n_blocks: int, tol: float = 0.0) -> np.ndarray:
    """Block index (0 … n_blocks−1) of each time in [t_start − tol, t_end + tol]; −1 outside.

    The window is split into n_blocks equal consecutive durations; t_end belongs to the last one.
    `tol` admits frames a fraction of a time step outside the window (a fixed-step integrator
    samples at the step nearest to the requested time).
    """
    if n_blocks < 1:
        raise ValueError("n_blocks must be ≥ 1")
    if not t_end > t_start:
        raise ValueError(f"empty averaging window [{t_start}, {t_end}]")
    t = np.asarray(t, dtype=float)
    tol = max(tol, 1e-9 * max(1.0, abs(t_end)))
    b = np.floor((t - t_start) / (t_end - t_start) * n_blocks).astype(np.int64)
    b = np.minimum(b, n_blocks - 1)
    outside = (t < t_start - tol) | (t > t_end + tol)
    b = np.where(t < t_start, 0, b)
    return np.where(outside, -1, b)


def block_sums(values: np.ndarray, block: np.ndarray, n_blocks: int) -> np.ndarray:
    """Sum of per-frame values (F, ...) over the frames of each block → (n_blocks, ...)."""
    out = np.zeros((n_blocks,) + values.shape[1:], dtype=float)
    for b in range(n_blocks):
        sel = block == b
        if np.any(sel):
            out[b] = values[sel].sum(axis=0)
    return out


def frames_per_block(block: np.ndarray, n_blocks: int) -> np.ndarray:
    """Number of frames in each block."""
    return np.bincount(block[block >= 0], minlength=n_blocks)[:n_blocks]


def block_means(values: np.ndarray, block: np.ndarray, n_blocks: int) -> np.ndarray:
    """Equal-weight frame average within each block → (n_blocks, ...); NaN for an empty block."""
    counts = frames_per_block(block, n_blocks).astype(float)
    sums = block_sums(values, block, n_blocks)
    shape = (n_blocks,) + (1,) * (values.ndim - 1)
    with np.errstate(invalid="ignore", divide="ignore"):
        return sums / counts.reshape(shape)


def mean_and_error(blocks: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
    """Mean over blocks (axis 0) and its standard error std(ddof=1)/√n.

    Blocks where a quantity is undefined (NaN, e.g. a velocity in a strip no particle visited in
    that block) are left out of both; with fewer than two defined blocks the error is NaN.
    """
    blocks = np.asarray(blocks, dtype=float)
    ok = np.isfinite(blocks)
    m = ok.sum(axis=0)
    filled = np.where(ok, blocks, 0.0)
    with np.errstate(invalid="ignore", divide="ignore"):
        mean = filled.sum(axis=0) / m
        dev = np.where(ok, blocks - mean, 0.0)
        var = (dev**2).sum(axis=0) / (m - 1)
        err = np.sqrt(var / m)
    mean = np.where(m > 0, mean, np.nan)
    err = np.where(m > 1, err, np.nan)
    return mean, err
