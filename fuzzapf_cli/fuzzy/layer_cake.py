"""Exact centroid of a min-max aggregate from sorted envelope tables (the layer-cake identity).

For Mamdani inference with min implication and max aggregation, the area and moment of the
sampled aggregate are read from tables built once per output variable, in O(u) lookups per
point instead of O(u·N) sums (u used output sets, N samples). Equal to the direct sums up to
rounding.

Every step is per point (each point's strengths sorted on their own, one lookup per
query, sums in a fixed order), so a point's result does not depend on which other points are
evaluated with it, bit for bit (`Controller` relies on it: docs/model.md, "Batch invariance").
"""

from __future__ import annotations

import math
from bisect import bisect_left

import numpy as np
from numpy.typing import NDArray

FloatArray = NDArray[np.float64]
IntArray = NDArray[np.int64]


#: `LayerCake.build`'s tables by their inputs, most recently used last
_BUILT: dict[tuple[object, ...], LayerCake] = {}
_BUILT_MAX = 16


class SortedRows:
    """rank(row, c) = the number of values of a sorted row below c, exactly, for many queries
    at once: ``np.searchsorted`` without its binary search.

    Values are put in buckets by a monotone function of the value: below 1/2 by the IEEE bit
    pattern of c shifted right by ``shift`` (log-spaced buckets, fine near 0), from 1/2 on by
    that of 1 − c (exact there: Sterbenz), so buckets are log-spaced toward 1 too, where a
    Gaussian's flat top packs many samples. A table gives the count below each bucket, so
    rank = that count + the number of the bucket's own values below c. Buckets are fine enough
    that most hold at most one value (one comparison; the paper's tables: at most two); a
    query in a fuller one takes a short branch-free binary search inside it. Exact for every
    c, whatever the bucket function (it only has to be monotone), NaN included (any rank then;
    the callers' arithmetic turns it into NaN).
    """

    __slots__ = ("_b_hi", "_b_lo", "_below", "_n", "_n_hi", "_n_lo", "_rows", "_shift",
                 "_steps")

    #: Budget of bucket-table entries (int32), over all rows.
    MAX_BUCKETS = 1 << 18

    def __init__(self, rows: FloatArray) -> None:
        n_rows, n = rows.shape
        self._n = n
        low = rows[(rows > 0) & (rows < 0.5)]
        lo_exp = min(math.frexp(float(low.min()))[1] - 1, -2) if low.size else -2
        gap = 1.0 - rows[(rows >= 0.5) & (rows < 1.0)]
        hi_exp = min(math.frexp(float(gap.min()))[1] - 1, -1) if gap.size else -1
        # c < 1/2: octaves [2^lo_exp, 2^-1) of c; c >= 1/2: octaves [2^hi_exp, 1) of 1 − c
        octaves = (-1 - lo_exp) + (-hi_exp)
        mant = int(np.clip(np.floor(np.log2(self.MAX_BUCKETS / (n_rows * octaves))), 0, 20))
        self._shift = 52 - mant
        self._b_lo = int(np.float64(2.0 ** lo_exp).view(np.int64))
        self._b_hi = int(np.float64(2.0 ** hi_exp).view(np.int64))
        self._n_lo = ((-1 - lo_exp) << mant) + 1  # bucket 0: everything below 2**lo_exp
        self._n_hi = ((-hi_exp) << mant) + 1  # the top bucket: 1 − c below 2**hi_exp
        nb = self._n_lo + self._n_hi
        below = np.empty((n_rows, nb + 1), dtype=np.int64)
        edges = np.arange(nb + 1)
        for i in range(n_rows):
            below[i] = np.searchsorted(self.bucket(rows[i]), edges)  # monotone: sorted
        # row i's values then a sentinel: row r of a query reads _rows[r * (n + 1) + j]
        self._rows = np.concatenate([rows, np.full((n_rows, 1), np.inf)], axis=1).ravel()
        # row r, bucket b: the count below it at _below[r * (nb + 1) + b], below the next
        # bucket one further on
        self._below = below.ravel().astype(np.int32)
        width = int((below[:, 1:] - below[:, :-1]).max(initial=0))
        self._steps = max(0, width - 1).bit_length()  # halvings of the fullest bucket

    @property
    def tables(self) -> tuple[object, ...]:
        """(rows with sentinels, bucket counts, b_lo, b_hi, shift, n_lo, n_hi, values per
        row): what `rank` reads, for the compiled kernel (fuzzy.kernel, whose `_bucket` is
        `bucket`)."""
        return (self._rows, self._below, self._b_lo, self._b_hi, self._shift, self._n_lo,
                self._n_hi, self._n)

    def bucket(self, c: FloatArray) -> IntArray:
        """The bucket of each value, non-decreasing in the value (NaN: any bucket)."""
        c = c + 0.0  # -0.0 -> +0.0: its sign bit would make the bit pattern negative
        # floored at 0 before the bit patterns: a negative one would wrap around below
        lo = (np.maximum(c, 0.0).view(np.int64) - self._b_lo) >> self._shift
        lo = np.minimum(np.maximum(lo + 1, 0), self._n_lo - 1)
        hi = (np.maximum(1.0 - c, 0.0).view(np.int64) - self._b_hi) >> self._shift
        hi = np.minimum(np.maximum(hi + 1, 0), self._n_hi - 1)
        return np.where(c >= 0.5, self._n_lo + self._n_hi - 1 - hi, lo)

    def rank(self, row: IntArray, c: FloatArray) -> IntArray:
        """Number of values of row `row[q]` below `c[q]`, for each query q."""
        at = row * (self._n_lo + self._n_hi + 1) + self.bucket(c)
        lo = self._below[at].astype(np.int64)
        base = row * (self._n + 1)
        r = lo + (self._rows[base + lo] < c)
        width = self._below[at + 1] - lo
        full = np.flatnonzero(width > 1)
        if full.size:  # lower bound inside the bucket [lo, lo + width)
            cf, bf = c[full], base[full]
            start, size = lo[full], width[full]
            for _ in range(self._steps):
                half = size >> 1
                start = np.where(self._rows[bf + start + half] < cf, start + half, start)
                size = size - half
            r[full] = start + (self._rows[bf + start] < cf)
        return r


class LayerCake:
    """Area and moment of the sampled aggregate max_s min(w_s, μ_s(y_i)) in O(u) lookups.

    Layer-cake identity: with the strengths sorted w_(1) ≥ … ≥ w_(u), w_(u+1) = 0, and S_j the
    sets of the j largest, agg_i = Σ_j [min(G_j(i), w_(j)) − min(G_j(i), w_(j+1))], where
    G_j = max_{s ∈ S_j} μ_s is the upper envelope of S_j. Any linear functional Σ_i W_i agg_i
    (area, moment) is then Σ_j [H_j(w_(j)) − H_j(w_(j+1))] with H_S(c) = Σ_i W_i min(G_S(i), c),
    which is read off the sorted envelope values and their prefix sums. The result equals the
    dense sum up to rounding; the tables hold 2^u − 1 envelopes of N samples.

    Ties among the strengths may be ordered either way: a term with w_(j) = w_(j+1) is exactly
    0, and wherever w_(j) > w_(j+1) the set S_j does not depend on how ties were broken.
    """

    __slots__ = ("_at", "_lists", "_q", "_r", "_rank", "_tab", "_u",
                 "_union", "_width")

    #: Up to this many points are evaluated one by one in Python floats (a few numpy calls
    #: cost more than the arithmetic); the same IEEE operations in the same order, so the
    #: same bits as the vectorised path.
    SCALAR_MAX = 2

    #: Table budget (envelopes × samples); beyond it the dense aggregation is used.
    MAX_ENTRIES = 1 << 19

    #: Below this many points a query's rank is found through the union of all envelope
    #: values (one `np.searchsorted` and one gather: fewer numpy calls than `SortedRows`,
    #: whose table lookups are faster per query); the same exact rank either way.
    UNION_BELOW = 256
    #: Budget of the union's table (envelopes × distinct values); beyond it `SortedRows` only.
    MAX_UNION = 1 << 20

    def __init__(self, mu: FloatArray, weights: FloatArray) -> None:
        u, n = mu.shape
        self._u = u
        masks = np.arange(1, 1 << u)
        member = ((masks[:, None] >> np.arange(u)) & 1).astype(bool)  # (M, u)
        env = np.max(np.where(member[:, :, None], mu[None], 0.0), axis=1)  # (M, N), μ >= 0
        order = np.argsort(env, axis=1, kind="stable")
        g = np.take_along_axis(env, order, axis=1)
        w = weights[order]  # (M, N, 2): area and moment weights in envelope order
        # H_S(c) = Q_S(r) + c·R_S(r), r = number of envelope values below c: Q is the prefix
        # sum of W·g, R the suffix sum of W. One row per (envelope, r): envelope S (mask
        # m = 1 … 2^u − 1) at r is row (m − 1)(N + 1) + r.
        q = np.zeros((len(masks), n + 1, 2))
        q[:, 1:] = np.cumsum(w * g[:, :, None], axis=1)
        p = np.zeros_like(q)
        p[:, 1:] = np.cumsum(w, axis=1)
        r_suffix = p[:, n:] - p
        # The kernel reads the rows of `tab` (one cache line for all four); the numpy path
        # the columns end to end, Q_area then Q_moment and R likewise (1-d gathers of them:
        # 10-15% faster on 10-100 points than gathers of `tab`'s rows, measured); `point` its
        # rows as Python tuples, made on its first call (a lockstep run never makes them)
        self._tab = tab = np.concatenate([q, r_suffix], axis=2).reshape(-1, 4)
        self._q = np.concatenate((tab[:, 0], tab[:, 1]))
        self._r = np.concatenate((tab[:, 2], tab[:, 3]))
        self._lists: tuple[list[list[float]], list[tuple[float, ...]]] | None = None
        self._width = n + 1
        self._rank = SortedRows(g)
        # Every envelope value is one of the union U's. For a query c with p = #{U < c},
        # #{g_e < c} = #{g_e < U[p]} (p < |U|; all n of them for p = |U|), so the table
        # _at[e(|U| + 1) + p] = e(N + 1) + #{g_e < c} is exact for every c (NaN: p = |U|).
        union = np.unique(g)
        self._union: FloatArray | None = None
        self._at: IntArray | None = None
        if len(masks) * (union.size + 1) <= self.MAX_UNION:
            at = np.empty((len(masks), union.size + 1), dtype=np.int64)
            for e in range(len(masks)):
                at[e, :-1] = np.searchsorted(g[e], union)
            at[:, -1] = n
            at += (np.arange(len(masks)) * (n + 1))[:, None]
            self._union, self._at = union, at.ravel()

    @property
    def tables(self) -> tuple[object, ...]:
        """`SortedRows.tables` of the envelopes, then the H table: envelope e at rank r is
        row e(N + 1) + r, (Q_area, Q_moment, R_area, R_moment); for the compiled kernel."""
        return (*self._rank.tables, self._tab)

    @classmethod
    def build(cls, mu: FloatArray, weights: FloatArray) -> LayerCake | None:
        """The tables for output sets `mu` (u, N) and weights (N, 2), None beyond the
        budget. Equal inputs give the same (read-only) object: controllers with the same
        output sets (the paper's two) share their tables, one copy in the cache for both."""
        u, n = mu.shape
        if ((1 << u) - 1) * (n + 1) > cls.MAX_ENTRIES:
            return None
        mu = np.ascontiguousarray(mu, dtype=np.float64)
        weights = np.ascontiguousarray(weights, dtype=np.float64)
        key = (mu.shape, mu.tobytes(), weights.tobytes())
        cake = _BUILT.pop(key, None)
        if cake is None:
            cake = cls(mu, weights)
            cake._freeze()
            if len(_BUILT) >= _BUILT_MAX:
                del _BUILT[next(iter(_BUILT))]  # the least recently built or used
        _BUILT[key] = cake
        return cake

    def _freeze(self) -> None:
        for name in self.__slots__:
            value = getattr(self, name, None)
            if isinstance(value, np.ndarray):
                value.setflags(write=False)
        for value in self._rank.tables:
            if isinstance(value, np.ndarray):
                value.setflags(write=False)

    def area_moment(self, w: FloatArray) -> FloatArray:
        """(2, k) area and moment for (k, u) set strengths w in [0, 1]."""
        return self.area_moment_rows([w[:, s] for s in range(self._u)])

    def area_moment_rows(self, rows: list[FloatArray]) -> FloatArray:
        """(2, k) area and moment for the strengths of the u sets, one (k,) array per set."""
        w = np.asarray(rows, dtype=np.float64)  # (u, k)
        k = w.shape[1]
        if k <= self.SCALAR_MAX:
            cols = w.tolist()
            return np.array([self.point([col[i] for col in cols]) for i in range(k)],
                            dtype=np.float64).reshape(k, 2).T
        # Each column sorted on its own (exact, whatever k): descending strengths; ties in
        # either order give the same bits (see the class docstring). A NaN strength sorts
        # last and enters the last layer's two terms, so area and moment are NaN, as in
        # `point`.
        order = np.argsort(-w, axis=0, kind="stable")
        w = w[order, np.arange(k)]
        masks = np.bitwise_or.accumulate(np.left_shift(1, order), axis=0)
        # queries: S_j at its upper end w_(j) (j = 1..u) and at its lower end w_(j+1)
        # (j = 1..u−1; H(0) = 0 for j = u); envelope row: mask − 1
        cf = np.concatenate((w, w[1:])).ravel()
        ef = np.concatenate((masks, masks[:-1])).ravel() - 1
        if k < self.UNION_BELOW and self._at is not None:
            at = self._at[ef * (self._union.size + 1) + np.searchsorted(self._union, cf)]  # type: ignore[union-attr]
        else:
            at = ef * self._width + self._rank.rank(ef, cf)
        # area and moment in one pass: the area tables then the moment tables, end to end
        at = np.concatenate((at, at + self._tab.shape[0]))
        cf = np.concatenate((cf, cf))
        h = (self._q[at] + cf * self._r[at]).reshape(2, -1, k)
        return self._sum_layers(h)

    def _sum_layers(self, h: FloatArray) -> FloatArray:
        """Σ_j [H_j(w_(j)) − H_j(w_(j+1))] from the (2, 2u − 1, k) queried H (area and
        moment), in layer order."""
        u = self._u
        if u == 1:
            return h[:, 0]
        total = h[:, 0] - h[:, u]
        for j in range(1, u - 1):
            total = total + (h[:, j] - h[:, u + j])
        return total + h[:, u - 1]

    def point(self, w: list[float]) -> tuple[float, float]:
        """`area_moment_rows` for one point in Python floats: the same lookups and the same
        operations in the same order (IEEE double either way), hence the same bits."""
        u = self._u
        if any(x != x for x in w):  # NaN: every strength NaN, as in area_moment_rows
            return math.nan, math.nan
        idx = sorted(range(u), key=w.__getitem__, reverse=True)
        vals = [w[s] for s in idx]
        masks = []
        m = 0
        for s in idx:
            m |= 1 << s
            masks.append(m)
        if self._lists is None:
            rows = self._rank.tables[0].reshape(self._tab.shape[0] // self._width, -1)
            self._lists = (rows[:, :-1].tolist(), [tuple(r) for r in self._tab.tolist()])
        (envs, tab), width = self._lists, self._width

        def h(mask: int, c: float) -> tuple[float, float]:
            qa, qm, ra, rm = tab[(mask - 1) * width + bisect_left(envs[mask - 1], c)]
            return qa + c * ra, qm + c * rm

        if u == 1:
            return h(masks[0], vals[0])
        hi, lo = h(masks[0], vals[0]), h(masks[0], vals[1])
        area, moment = hi[0] - lo[0], hi[1] - lo[1]
        for j in range(1, u - 1):
            hi, lo = h(masks[j], vals[j]), h(masks[j], vals[j + 1])
            area, moment = area + (hi[0] - lo[0]), moment + (hi[1] - lo[1])
        top = h(masks[u - 1], vals[u - 1])
        return area + top[0], moment + top[1]
