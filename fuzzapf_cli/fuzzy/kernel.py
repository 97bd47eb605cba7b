"""The paper's path for large batches as compiled loops (numba, the optional ``fast`` extra).

Imported only by an evaluation that asks for it (``Controller.evaluate(..., compiled=True)``
and `controller.Joint`: the fuzzy planner with many episodes in lockstep), never at start-up
nor by a single run; numba caches the compiled code on disk (``cache=True``), so only the
first use on a machine compiles. Each loop computes, per point, exactly the numpy path's
operations on exactly the same values, so it gives the same bits (docs/model.md, "Speed";
tested against the numpy path):

* `gauss_exponents` writes the argument of each Gaussian set's ``exp``, (x − c)²·(−1/2σ²)
  (the periodic distance wrapped by rint first), for all sets of all inputs in one pass; the
  caller takes one numpy ``exp`` over all of them: numpy's ``exp`` is its own SIMD code on
  some machines, not the C library's that numba would call. Clipping, wrapping, subtraction,
  rint and products are exactly rounded IEEE operations, the same in any implementation;
* set strengths are max over the rules of min(a_i, b_j), with the max over an input's sets
  factored out as in the numpy path (`controller._factor_rules`): min and max only select,
  so any order gives the same value (and a NaN input makes the point NaN, as in `LayerCake`);
* the strengths are sorted by a sorting network (four sets: the paper's) or an insertion
  sort; ties may fall in either order (`LayerCake`: the same bits);
* each query's rank in its sorted envelope is an exact count (the `SortedRows` buckets,
  then a binary search inside the bucket), whatever the algorithm;
* H = Q + c·R and the layer sums are the same IEEE operations in the same order; numba
  compiles without fastmath, so nothing is reassociated or fused into an FMA.
"""

from __future__ import annotations

import numba
import numpy as np
from numba.core import types
from numba.extending import intrinsic
from numpy.typing import NDArray

FloatArray = NDArray[np.float64]
IntArray = NDArray[np.int64]

_OPTIONS = {"cache": True, "nogil": True, "error_model": "numpy"}


@intrinsic
def _bits(typingctx, x):  # type: ignore[no-untyped-def]  # pragma: no cover - compiled
    """The IEEE bit pattern of a float64 as an int64 (a register move, no memory trip)."""
    if x != types.float64:
        return None

    def codegen(context, builder, signature, args):  # type: ignore[no-untyped-def]
        return builder.bitcast(args[0], context.get_value_type(types.int64))
    return types.int64(types.float64), codegen


@numba.njit(**_OPTIONS)
def gauss_exponents(x: FloatArray, lo: FloatArray, hi: FloatArray, period: FloatArray,
                    inv: FloatArray, row_input: IntArray, mean: FloatArray, coef: FloatArray,
                    z: FloatArray) -> None:  # pragma: no cover - compiled
    """z[r, p] = (x' − mean[r])²·coef[r] for the (inputs, k) inputs x, x' being input
    row_input[r] prepared as `Memberships` does: clipped to [lo, hi], or, where period > 0,
    wrapped once into [lo, lo + period] when outside it (hi holds lo + period) and the
    distance reduced by P·rint(distance / P) (`membership._group`'s `gauss_periodic`)."""
    n_in, k = x.shape
    prep = np.empty((n_in, k))
    for i in range(n_in):
        a, b, p_i, inv_i = lo[i], hi[i], period[i], inv[i]
        src, dst = x[i], prep[i]
        if p_i == 0.0:
            for p in range(k):
                v = src[p]
                # np.minimum(np.maximum(x, lo), hi); NaN stays NaN
                v = a if v < a else v
                dst[p] = b if v > b else v
        else:
            inside = 0
            for p in range(k):
                v = src[p]
                inside += (a <= v) & (v <= b)
                dst[p] = v
            if inside < k:  # (rare) Memberships._wrap: fmod is exact
                for p in range(k):
                    v = src[p]
                    if not (a <= v <= b):
                        r = np.fmod(v, p_i)
                        dst[p] = r + p_i * np.ceil((a - r) * inv_i)
    for r in range(row_input.shape[0]):
        i = row_input[r]
        xr, out, m, c = prep[i], z[r], mean[r], coef[r]
        p_i, inv_i = period[i], inv[i]
        if p_i == 0.0:
            for p in range(k):
                d = xr[p] - m
                d = d * d
                out[p] = d * c
        else:
            for p in range(k):
                d = xr[p] - m
                t = np.rint(d * inv_i)
                t = t * p_i
                d = d - t
                d = d * d
                out[p] = d * c


@numba.njit(inline="always")
def _bucket(cq: float, b_lo: int, b_hi: int, shift: int, n_lo: int,
            n_hi: int) -> int:  # pragma: no cover - compiled
    """`SortedRows.bucket` of one value, in the same operations."""
    c = cq + 0.0  # -0.0 -> +0.0
    lo = ((_bits(max(c, 0.0)) - b_lo) >> shift) + 1
    lo = min(max(lo, 0), n_lo - 1)
    hi = ((_bits(max(1.0 - c, 0.0)) - b_hi) >> shift) + 1
    hi = min(max(hi, 0), n_hi - 1)
    return n_lo + n_hi - 1 - hi if c >= 0.5 else lo


@numba.njit(inline="always")
def _h(e: int, cq: float, bucket: int, vals: FloatArray, below: NDArray[np.int32], nb: int,
       n: int, tab: FloatArray) -> tuple[float, float]:  # pragma: no cover - compiled
    """(area, moment) of H_e(cq) = Q + cq·R at cq's rank in envelope e (`SortedRows.rank`;
    `bucket`: cq's, of nb buckets)."""
    at = e * (nb + 1) + bucket
    r = np.int64(below[at])
    size = np.int64(below[at + 1]) - r
    base = e * (n + 1)
    while size > 1:  # a fuller bucket (few): halve it down to one value
        half = size >> 1
        if vals[base + r + half] < cq:
            r += half
        size -= half
    r += vals[base + r] < cq  # (an empty bucket: the next value, >= cq)
    t = base + r
    return tab[t, 0] + cq * tab[t, 2], tab[t, 1] + cq * tab[t, 3]


@numba.njit(**_OPTIONS)
def min_max_centroid(z: FloatArray, nan_rows: IntArray, inner_ptr: IntArray,
                     inner_rows: IntArray, set_ptr: IntArray, outer: IntArray,
                     inner: IntArray, vals: FloatArray, below: NDArray[np.int32],
                     b_lo: int, b_hi: int, shift: int, n_lo: int, n_hi: int, n: int,
                     tab: FloatArray, fallback: float,
                     out: FloatArray) -> None:  # pragma: no cover - compiled
    """Centroids of the k points (columns) of the membership rows z into `out`.

    A point is NaN where any of its nan_rows is. Inner row j is the max of the rows
    inner_rows[inner_ptr[j]:inner_ptr[j + 1]] of z; used set s fires max over its groups g
    (set_ptr[s] <= g < set_ptr[s + 1]) of min(z[outer[g]], inner row inner[g]). The tables
    are `LayerCake.tables`: envelope e's n sorted values at vals[e(n + 1):], its bucket counts
    at below[e(n_lo + n_hi + 1):] (`SortedRows`), and at rank r its (Q_area, Q_moment, R_area,
    R_moment) in row e(n + 1) + r of `tab`."""
    k = z.shape[1]
    u = set_ptr.shape[0] - 1
    nan = np.zeros(k, dtype=np.bool_)
    for i in range(nan_rows.shape[0]):
        x = z[nan_rows[i]]
        for p in range(k):
            nan[p] |= x[p] != x[p]
    m = np.empty((inner_ptr.shape[0] - 1, k))
    for j in range(inner_ptr.shape[0] - 1):
        mj = m[j]
        x = z[inner_rows[inner_ptr[j]]]
        for p in range(k):
            mj[p] = x[p]
        for i in range(inner_ptr[j] + 1, inner_ptr[j + 1]):
            x = z[inner_rows[i]]
            for p in range(k):
                mj[p] = max(mj[p], x[p])
    w = np.empty((u, k))
    for s in range(u):
        ws = w[s]
        g = set_ptr[s]
        x, y = z[outer[g]], m[inner[g]]
        for p in range(k):
            ws[p] = min(x[p], y[p])
        for g in range(set_ptr[s] + 1, set_ptr[s + 1]):
            x, y = z[outer[g]], m[inner[g]]
            for p in range(k):
                ws[p] = max(ws[p], min(x[p], y[p]))
    bk = np.empty((u, k), dtype=np.int64)  # each strength's bucket, SIMD over the points
    for s in range(u):
        ws, bs = w[s], bk[s]
        for p in range(k):
            bs[p] = _bucket(ws[p], b_lo, b_hi, shift, n_lo, n_hi)
    nb = n_lo + n_hi
    if u == 4:
        _centroids4(w, bk, nan, vals, below, nb, n, tab, fallback, out)
    else:
        _centroids(w, bk, nan, vals, below, nb, n, tab, fallback, out)


@numba.njit(inline="always")
def _centroids4(w: FloatArray, bk: IntArray, nan: NDArray[np.bool_], vals: FloatArray,
                below: NDArray[np.int32], nb: int, n: int, tab: FloatArray, fallback: float,
                out: FloatArray) -> None:  # pragma: no cover - compiled
    """`_centroids` for four sets: a five-comparator sorting network, all in registers."""
    for p in range(w.shape[1]):
        if nan[p]:
            out[p] = np.nan
            continue
        a0, a1, a2, a3 = w[0, p], w[1, p], w[2, p], w[3, p]
        i0, i1, i2, i3 = 0, 1, 2, 3
        if a1 > a0:
            a0, a1, i0, i1 = a1, a0, i1, i0
        if a3 > a2:
            a2, a3, i2, i3 = a3, a2, i3, i2
        if a2 > a0:
            a0, a2, i0, i2 = a2, a0, i2, i0
        if a3 > a1:
            a1, a3, i1, i3 = a3, a1, i3, i1
        if a2 > a1:
            a1, a2, i1, i2 = a2, a1, i2, i1
        k0, k1, k2, k3 = bk[i0, p], bk[i1, p], bk[i2, p], bk[i3, p]
        # envelope of the j largest sets: the row of their mask, mask − 1 (all four: 14)
        e0 = (1 << i0) - 1
        e1 = e0 + (1 << i1)
        e2 = e1 + (1 << i2)
        ha, hm = _h(e0, a0, k0, vals, below, nb, n, tab)
        la, lm = _h(e0, a1, k1, vals, below, nb, n, tab)
        area, moment = ha - la, hm - lm
        ha, hm = _h(e1, a1, k1, vals, below, nb, n, tab)
        la, lm = _h(e1, a2, k2, vals, below, nb, n, tab)
        area, moment = area + (ha - la), moment + (hm - lm)
        ha, hm = _h(e2, a2, k2, vals, below, nb, n, tab)
        la, lm = _h(e2, a3, k3, vals, below, nb, n, tab)
        area, moment = area + (ha - la), moment + (hm - lm)
        ha, hm = _h(14, a3, k3, vals, below, nb, n, tab)
        area, moment = area + ha, moment + hm
        out[p] = moment / area if area != 0.0 else fallback


@numba.njit(inline="always")
def _centroids(w: FloatArray, bk: IntArray, nan: NDArray[np.bool_], vals: FloatArray,
               below: NDArray[np.int32], nb: int, n: int, tab: FloatArray, fallback: float,
               out: FloatArray) -> None:  # pragma: no cover - compiled
    """Per point: the (u, k) strengths w (buckets bk) sorted descending, then
    `LayerCake._sum_layers` over the 2u − 1 queries, in its order."""
    u, k = w.shape
    ws = np.empty(u)
    ms = np.empty(u, dtype=np.int64)
    for p in range(k):
        if nan[p]:
            out[p] = np.nan
            continue
        for s in range(u):  # insertion sort, descending
            v = w[s, p]
            j = s
            while j > 0 and ws[j - 1] < v:
                ws[j] = ws[j - 1]
                ms[j] = ms[j - 1]
                j -= 1
            ws[j] = v
            ms[j] = s
        mask = 1 << ms[0]
        ha, hm = _h(mask - 1, ws[0], bk[ms[0], p], vals, below, nb, n, tab)
        area = moment = 0.0
        for j in range(1, u):
            kj = bk[ms[j], p]
            la, lm = _h(mask - 1, ws[j], kj, vals, below, nb, n, tab)
            if j == 1:
                area, moment = ha - la, hm - lm
            else:
                area, moment = area + (ha - la), moment + (hm - lm)
            mask |= 1 << ms[j]
            ha, hm = _h(mask - 1, ws[j], kj, vals, below, nb, n, tab)
        if u == 1:
            area, moment = ha, hm
        else:
            area, moment = area + ha, moment + hm
        out[p] = moment / area if area != 0.0 else fallback
