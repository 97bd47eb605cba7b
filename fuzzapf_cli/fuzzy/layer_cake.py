"""Exact centroid of a min-max aggregate from sorted envelope tables (the layer-cake identity).

For Mamdani inference with min implication and max aggregation, the area and moment of the
sampled aggregate are read from tables built once per output variable, in O(u log N) per point
instead of O(u·N) (u used output sets, N samples). Equal to the direct sums up to rounding.

Every step is elementwise over points (a sorting network of minimum/maximum, one lookup per
query, sums in a fixed order), so a point's result does not depend on which other points are
evaluated with it, bit for bit (`Controller` relies on it: docs/model.md, "Batch invariance").
"""

from __future__ import annotations

import math
from bisect import bisect_left

import numpy as np
from numpy.typing import NDArray

FloatArray = NDArray[np.float64]
IntArray = NDArray[np.intp]


class LayerCake:
    """Area and moment of the sampled aggregate max_s min(w_s, μ_s(y_i)) in O(u log N) per point.

    Layer-cake identity: with the strengths sorted w_(1) ≥ … ≥ w_(u), w_(u+1) = 0, and S_j the
    sets of the j largest, agg_i = Σ_j [min(G_j(i), w_(j)) − min(G_j(i), w_(j+1))], where
    G_j = max_{s ∈ S_j} μ_s is the upper envelope of S_j. Any linear functional Σ_i W_i agg_i
    (area, moment) is then Σ_j [H_j(w_(j)) − H_j(w_(j+1))] with H_S(c) = Σ_i W_i min(G_S(i), c),
    which is read off the sorted envelope values and their prefix sums. The result equals the
    dense sum up to rounding; the tables hold 2^u − 1 envelopes of N samples.

    Ties among the strengths may be ordered either way: a term with w_(j) = w_(j+1) is exactly
    0, and wherever w_(j) > w_(j+1) the set S_j does not depend on how ties were broken.
    """

    __slots__ = ("_key_list", "_keys", "_network", "_tab", "_tab_list", "_u")

    #: Up to this many points are evaluated one by one in Python floats (a few numpy calls
    #: cost more than the arithmetic); the same IEEE operations in the same order, so the
    #: same bits as the vectorised path.
    SCALAR_MAX = 4

    #: Table budget (envelopes × samples); beyond it the dense aggregation is used.
    MAX_ENTRIES = 1 << 19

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
        # sum of W·g, R the suffix sum of W. One row per (envelope, r), so a lookup is a
        # single gather; row r_global + mask, with r_global the position in the key array.
        q = np.zeros((len(masks), n + 1, 2))
        q[:, 1:] = np.cumsum(w * g[:, :, None], axis=1)
        p = np.zeros_like(q)
        p[:, 1:] = np.cumsum(w, axis=1)
        r_suffix = p[:, n:] - p
        tab = np.concatenate([q, r_suffix], axis=2).reshape(-1, 4)
        self._tab = np.concatenate([np.zeros((1, 4)), tab])  # a dummy row: mask m >= 1
        # one sorted key array for all envelopes: 2·mask + g keeps segments apart (0 <= g <= 1)
        self._keys = (2.0 * masks[:, None] + g).ravel()
        self._key_list: list[float] = self._keys.tolist()
        self._tab_list: list[tuple[float, float, float, float]] = [
            tuple(r) for r in self._tab.tolist()]
        # compare-exchange pairs of an insertion sorting network (descending)
        self._network = tuple((j - 1, j) for i in range(1, u) for j in range(i, 0, -1))

    @classmethod
    def build(cls, mu: FloatArray, weights: FloatArray) -> LayerCake | None:
        u, n = mu.shape
        if ((1 << u) - 1) * (n + 1) > cls.MAX_ENTRIES:
            return None
        return cls(mu, weights)

    def area_moment(self, w: FloatArray) -> FloatArray:
        """(2, k) area and moment for (k, u) set strengths w in [0, 1]."""
        return self.area_moment_rows([w[:, s] for s in range(self._u)])

    def area_moment_rows(self, rows: list[FloatArray]) -> FloatArray:
        """(2, k) area and moment for the strengths of the u sets, one (k,) array per set."""
        u = self._u
        vals = [np.ascontiguousarray(r, dtype=np.float64) for r in rows]
        k = vals[0].shape[0]
        if k <= self.SCALAR_MAX:
            cols = [v.tolist() for v in vals]
            return np.array([self._point([col[i] for col in cols]) for i in range(k)],
                            dtype=np.float64).reshape(k, 2).T
        bits = [np.full(k, 1 << s, dtype=np.intp) for s in range(u)]
        for a, b in self._network:  # after it, vals[0] >= vals[1] >= ... (NaN: all NaN)
            va, vb = vals[a], vals[b]
            swap = va < vb
            vals[a], vals[b] = np.maximum(va, vb), np.minimum(va, vb)
            ba, bb = bits[a], bits[b]
            bits[a], bits[b] = np.where(swap, bb, ba), np.where(swap, ba, bb)
        masks = [bits[0]]
        for s in range(1, u):
            masks.append(masks[-1] | bits[s])
        # queries: S_j at its upper end w_(j) (j = 1..u) and at its lower end w_(j+1)
        # (j = 1..u−1; H(0) = 0 for j = u)
        c = np.empty((2 * u - 1, k))
        m = np.empty((2 * u - 1, k), dtype=np.intp)
        c[:u], m[:u] = vals, masks
        if u > 1:
            c[u:], m[u:] = vals[1:], masks[:-1]
        t = self._tab[np.searchsorted(self._keys, (2.0 * m + c).ravel()) + m.ravel()]
        h = (t[:, :2] + c.reshape(-1, 1) * t[:, 2:]).reshape(2 * u - 1, k, 2)
        total = h[0] - h[u] if u > 1 else h[0]
        for j in range(1, u - 1):  # layer j: H_j(w_(j)) − H_j(w_(j+1)), in order
            total = total + (h[j] - h[u + j])
        if u > 1:
            total = total + h[u - 1]
        return total.T

    def _point(self, w: list[float]) -> tuple[float, float]:
        """`area_moment_rows` for one point in Python floats: the same lookups and the same
        operations in the same order (IEEE double either way), hence the same bits."""
        u = self._u
        if any(x != x for x in w):  # NaN: the network would make every strength NaN
            return math.nan, math.nan
        idx = sorted(range(u), key=w.__getitem__, reverse=True)
        vals = [w[s] for s in idx]
        masks = []
        m = 0
        for s in idx:
            m |= 1 << s
            masks.append(m)
        keys, tab = self._key_list, self._tab_list

        def h(mask: int, c: float) -> tuple[float, float]:
            qa, qm, ra, rm = tab[bisect_left(keys, 2.0 * mask + c) + mask]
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
