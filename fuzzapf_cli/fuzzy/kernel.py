"""The paper's path for large batches as one compiled loop (numba, the optional ``fast`` extra).

Imported only by an evaluation that asks for it (``Controller.evaluate(..., compiled=True)``:
the fuzzy planner with many episodes in lockstep), never at start-up nor by a single run;
numba caches the compiled code on disk (``cache=True``), so only the first use on a machine
compiles. It computes, per point, exactly the numpy path's operations on exactly the same
values, so it gives the same bits (docs/model.md, "Speed"; tested against the numpy path):

* the memberships stay numpy's (the caller passes them in): numpy's ``exp`` is its own SIMD
  code on some machines, not the C library's that numba would call;
* set strengths are max over the rules of min(a_i, b_j): min and max only select, so any
  order gives the same value (and a NaN input makes the point NaN, as in ``LayerCake``);
* each query's rank in its sorted envelope is an exact count (the ``SortedRows`` buckets,
  then a binary search inside the bucket), whatever the algorithm;
* H = Q + c·R and the layer sums are the same IEEE operations in the same order; numba
  compiles without fastmath, so nothing is reassociated or fused into an FMA.
"""

from __future__ import annotations

import numba
import numpy as np
from numpy.typing import NDArray

FloatArray = NDArray[np.float64]
IntArray = NDArray[np.int64]


@numba.njit(cache=True, nogil=True, error_model="numpy")
def min_max_centroid(a: FloatArray, b: FloatArray, col_a: IntArray, col_b: IntArray,
                     seg: IntArray, vals: FloatArray, below: NDArray[np.int32], b0: int,
                     shift: int, nb: int, n: int, tab: FloatArray, fallback: float,
                     out: FloatArray) -> None:  # pragma: no cover - compiled
    """Centroids of k points into `out` from their (k, na), (k, nb_sets) input memberships.

    Rule r of the used set s (rules seg[s] <= r < seg[s + 1]) fires min(a[:, col_a[r]],
    b[:, col_b[r]]). The tables are `LayerCake.tables`: envelope e's n sorted values at
    vals[e(n + 1):], its bucket counts at below[e(nb + 1):] (`SortedRows`), and at rank r
    its (Q_area, Q_moment, R_area, R_moment) in row e(n + 1) + r of `tab`."""
    k = a.shape[0]
    u = seg.shape[0] - 1
    # set strengths for all points first, set by set over contiguous rows (SIMD)
    a_rows, b_rows = a.T.copy(), b.T.copy()
    strength = np.empty((u, k))
    for s in range(u):
        r0 = seg[s]
        x, y = a_rows[col_a[r0]], b_rows[col_b[r0]]
        ws = strength[s]
        for p in range(k):
            ws[p] = min(x[p], y[p])
        for r in range(r0 + 1, seg[s + 1]):
            x, y = a_rows[col_a[r]], b_rows[col_b[r]]
            for p in range(k):
                ws[p] = max(ws[p], min(x[p], y[p]))
    w = np.empty(u)
    idx = np.empty(u, dtype=np.int64)
    c = np.empty(2 * u - 1)
    env = np.empty(2 * u - 1, dtype=np.int64)
    area_h = np.empty(2 * u - 1)
    moment_h = np.empty(2 * u - 1)
    bits = np.empty(1)
    bits_i = bits.view(np.int64)
    for p in range(k):
        # min and max do not propagate NaN here; a NaN strength makes the point NaN (as
        # LayerCake does): a NaN membership comes only from a NaN (or, periodic, infinite)
        # input, which makes every membership of that input NaN
        nan = False
        for s in range(u):
            w[s] = strength[s, p]
        for i in range(a.shape[1]):
            nan |= a_rows[i, p] != a_rows[i, p]
        for i in range(b.shape[1]):
            nan |= b_rows[i, p] != b_rows[i, p]
        if nan:
            out[p] = np.nan
            continue
        # descending, ties in set order (np.argsort(-w, kind="stable")): each set's place
        for s in range(u):
            place = 0
            for t in range(u):
                place += w[t] > w[s] or (w[t] == w[s] and t < s)
            idx[place] = s
        # queries: S_j at w_(j) (j < u) and at w_(j+1) (j < u - 1); envelope row mask - 1
        mask = 0
        for j in range(u):
            mask |= 1 << idx[j]
            c[j] = w[idx[j]]
            env[j] = mask - 1
            if j < u - 1:
                c[u + j] = w[idx[j + 1]]
                env[u + j] = mask - 1
        for q in range(2 * u - 1):
            cq = c[q]
            e = env[q]
            bits[0] = cq + 0.0  # -0.0 -> +0.0, as SortedRows.rank
            bucket = ((bits_i[0] - b0) >> shift) + 1
            if bucket < 0:
                bucket = 0
            elif bucket > nb - 1:
                bucket = nb - 1
            at = e * (nb + 1) + bucket
            lo = np.int64(below[at])
            hi = np.int64(below[at + 1])
            base = e * (n + 1)
            size = hi - lo
            while size > 1:  # a fuller bucket (few): halve it down to one value
                half = size >> 1
                if vals[base + lo + half] < cq:
                    lo += half
                size -= half
            lo += vals[base + lo] < cq  # (an empty bucket: the next value, >= cq)
            t = base + lo
            area_h[q] = tab[t, 0] + cq * tab[t, 2]
            moment_h[q] = tab[t, 1] + cq * tab[t, 3]
        # LayerCake._sum_layers, in its order
        if u == 1:
            area, moment = area_h[0], moment_h[0]
        else:
            area = area_h[0] - area_h[u]
            moment = moment_h[0] - moment_h[u]
            for j in range(1, u - 1):
                area = area + (area_h[j] - area_h[u + j])
                moment = moment + (moment_h[j] - moment_h[u + j])
            area = area + area_h[u - 1]
            moment = moment + moment_h[u - 1]
        out[p] = moment / area if area != 0.0 else fallback
