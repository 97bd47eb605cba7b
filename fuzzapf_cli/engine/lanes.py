"""The layout of the lockstep arrays: a leading episode axis, fastest in memory.

Every array of a lockstep state is (E, ...) with the episodes contiguous (`_lanes`), and the
helpers here take rows, pairs and kept episodes of such arrays without changing that layout
(docs/model.md, "Engine in sweeps")."""

from __future__ import annotations

from collections.abc import Mapping

import numpy as np
from numpy.typing import NDArray

FloatArray = NDArray[np.float64]


IntArray = NDArray[np.int64]


def _lanes(a: FloatArray) -> FloatArray:
    """`a` (E, ...) with the episode axis fastest in memory (Fortran order), for E > 1.

    The lockstep phases reduce over the obstacle axis (the resultant's sum, each episode's
    nearest obstacle) and work on (E, k, 2) arrays: with the episodes contiguous those are
    long vectorized loops, where row-major (E, k, 2) makes numpy loop over rows of 2 or k
    numbers (docs/model.md, "Engine in sweeps").
    Only the memory order changes: every elementwise result is the same, and a sum over
    the obstacles runs in obstacle order either way, as it does for one episode's (k, 2)
    rows. One episode stays row-major, the layout `simulate` evaluates (there a sum over
    the contiguous obstacle axis would be numpy's pairwise sum, not the sequential one)."""
    if a.ndim < 2:
        return a
    return np.asfortranarray(a) if len(a) > 1 else np.ascontiguousarray(a)


def _all_but(n: int, rows: Mapping[int, object]) -> NDArray[np.bool_]:
    """A mask over n episode rows, False at `rows` (the episodes that end at a step)."""
    mask = np.ones(n, dtype=bool)
    if rows:
        mask[np.fromiter(rows, dtype=np.int64, count=len(rows))] = False
    return mask


def _nonzero(flags: NDArray[np.bool_]) -> tuple[IntArray, IntArray]:
    """The (row, column) pairs where an (E, k) mask is set, in any order (in the order of
    memory: for the layout of `_lanes`, one pass over it instead of numpy's row-major walk)."""
    if not flags.flags.f_contiguous:
        return np.nonzero(flags)
    cols, rows = np.divmod(np.flatnonzero(flags.ravel(order="K")), flags.shape[0])
    return rows, cols


def _pairs(a: FloatArray, rows: IntArray, cols: IntArray) -> FloatArray:
    """a[rows, cols] (P, 2) of an (E, k, 2) array: for the layout of `_lanes`, two 1-D takes
    from its memory instead of a 2-D fancy index (the same numbers)."""
    if not a.flags.f_contiguous:
        return a[rows, cols]
    e, k = a.shape[:2]
    flat, at = a.ravel(order="K"), rows + e * cols
    out = np.empty((2, len(at)))
    np.take(flat, at, out=out[0])
    np.take(flat, at + e * k, out=out[1])
    return out.T


def _keep(a: FloatArray, keep: NDArray[np.bool_]) -> FloatArray:
    """a[keep] along the episode axis, in the layout of `_lanes`."""
    if a.ndim < 2:
        return a[keep]
    out = np.compress(keep, a.T, axis=-1).T  # the episode axis stays fastest
    return out if len(out) > 1 else np.ascontiguousarray(out)
