"""Baseline for benchmarks/fuzzy_bench.py: the two-input, one-output Mamdani engine as it was
before the general engine (commit 7b792fa, fuzzapf_cli/fuzzy.py), kept verbatim but for its
imports (its centroid weights, unchanged, come from the package), with the layer cake as it
was before issue 13 (below, verbatim: binary search over all envelopes, dense sums below 3
points), so that old and new are timed in one run. Not used by the package."""

from __future__ import annotations

from typing import Any

import numpy as np
from numpy.typing import ArrayLike, NDArray

from fuzzapf_cli.fuzzy.defuzzify import Grid
from fuzzapf_cli.fuzzy.spec import FuzzySystem as ControllerSpec
from fuzzapf_cli.fuzzy.spec import FuzzyVariable, GaussSet, TriSet

FloatArray = NDArray[np.float64]

#: Batches are evaluated in chunks of this many points (layer-cake path: a few hundred bytes
#: of work arrays per point).
_CHUNK = 4096
#: Dense path: at most this many aggregate samples (chunk × u × N) at once, 2 MB of float64.
_DENSE_SAMPLES = 1 << 18
#: Below this many points the dense aggregation is faster than the layer-cake's fixed cost.
_CAKE_MIN = 3

class _LayerCake:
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

    __slots__ = ("_bits", "_hi_lo", "_keys", "_masks_of", "_sign", "_tab")

    #: Table budget (envelopes × samples); beyond it the dense aggregation is used.
    MAX_ENTRIES = 1 << 19

    def __init__(self, mu: FloatArray, weights: FloatArray) -> None:
        u, n = mu.shape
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
        self._bits = np.left_shift(1, np.arange(u))
        # queries: the upper ends w_(j) with S_j (j = 1..u), then the lower ends w_(j+1) with
        # S_j (j = 1..u−1; H(0) = 0 for j = u is dropped), with signs + and −
        self._hi_lo = np.concatenate([np.arange(u), np.arange(1, u)])
        self._masks_of = np.concatenate([np.arange(u), np.arange(u - 1)])
        self._sign = np.concatenate([np.ones(u), -np.ones(u - 1)])

    @classmethod
    def build(cls, mu: FloatArray, weights: FloatArray) -> _LayerCake | None:
        u, n = mu.shape
        if ((1 << u) - 1) * (n + 1) > cls.MAX_ENTRIES:
            return None
        return cls(mu, weights)

    def area_moment(self, w: FloatArray) -> FloatArray:
        """(2, k) area and moment for (k, u) set strengths w in [0, 1]."""
        order = np.argsort(w, axis=1)[:, ::-1]
        c = np.sort(w, axis=1)[:, ::-1][:, self._hi_lo]  # descending strengths as queried
        m = np.bitwise_or.accumulate(self._bits[order], axis=1)[:, self._masks_of]
        t = self._tab[np.searchsorted(self._keys, 2.0 * m + c) + m]  # (k, 2u − 1, 4)
        h = t[..., :2] + c[..., None] * t[..., 2:]
        return (self._sign @ h).T


#: Keys of the paper's controllers, in the order of section 3.2.
CONTROLLER_KEYS: tuple[str, str] = ("eta", "k_v_rep")


class _Memberships:
    """All membership functions of one fuzzy variable, compiled to parameter arrays.

    Calling it with a flat array x of k values returns the (k, n) memberships of its n sets.
    """

    __slots__ = (
        "_all_gauss",
        "_g_idx",
        "_g_k",
        "_g_mean",
        "_half",
        "_hi",
        "_inv_period",
        "_lo",
        "_n",
        "_period",
        "_t_a",
        "_t_b",
        "_t_c",
        "_t_centre",
        "_t_d",
        "_t_idx",
        "_t_inv_l",
        "_t_inv_r",
    )

    def __init__(self, var: FuzzyVariable) -> None:
        self._lo, self._hi = (float(v) for v in var.universe)
        self._period = None if var.period is None else float(var.period)
        self._half = 0.0 if self._period is None else self._period / 2.0
        self._inv_period = 0.0 if self._period is None else 1.0 / self._period
        self._n = len(var.sets)
        g = [(i, s) for i, s in enumerate(var.sets) if isinstance(s, GaussSet)]
        t = [(i, s) for i, s in enumerate(var.sets) if not isinstance(s, GaussSet)]
        self._all_gauss = not t
        self._g_idx = np.array([i for i, _ in g], dtype=np.intp)
        self._g_mean = np.array([s.mean for _, s in g], dtype=np.float64)
        self._g_k = np.array([-0.5 / s.sigma**2 for _, s in g], dtype=np.float64)
        # a tri set [a, b, c] is the trapezoid [a, b, b, c]
        pts = np.array(
            [
                (s.points[0], s.points[1], s.points[1], s.points[2])
                if isinstance(s, TriSet)
                else s.points
                for _, s in t
            ],
            dtype=np.float64,
        ).reshape(-1, 4)
        self._t_idx = np.array([i for i, _ in t], dtype=np.intp)
        self._t_a, self._t_b, self._t_c, self._t_d = pts.T.copy()
        self._t_centre = (self._t_b + self._t_c) / 2.0
        # vertical edges (a == b or c == d) get slope 0: np.where below picks 1 there first
        with np.errstate(divide="ignore"):
            self._t_inv_l = np.where(self._t_b > self._t_a, 1.0 / (self._t_b - self._t_a), 0.0)
            self._t_inv_r = np.where(self._t_d > self._t_c, 1.0 / (self._t_d - self._t_c), 0.0)

    def __call__(self, x: FloatArray) -> FloatArray:
        if self._period is None:
            # maximum/minimum: np.clip costs ~2 µs of Python overhead per call
            x = np.minimum(np.maximum(x, self._lo), self._hi)
        xc = x[:, None]
        if self._all_gauss:
            return self._gauss(xc)
        out = np.empty((x.shape[0], self._n), dtype=np.float64)
        if self._g_idx.size:
            out[:, self._g_idx] = self._gauss(xc)
        out[:, self._t_idx] = self._trap(xc)
        return out

    def _gauss(self, xc: FloatArray) -> FloatArray:
        dist = xc - self._g_mean
        if self._period is not None:
            # rint, not %: several times faster; ±P/2 stays ±P/2, the same |distance|
            dist = dist - self._period * np.rint(dist * self._inv_period)
        return np.exp(dist * dist * self._g_k)

    def _trap(self, xc: FloatArray) -> FloatArray:
        if self._period is not None:
            c = self._t_centre
            xc = (xc - c + self._half) % self._period - self._half + c
        left = np.where(xc >= self._t_b, 1.0, (xc - self._t_a) * self._t_inv_l)
        right = np.where(xc <= self._t_c, 1.0, (self._t_d - xc) * self._t_inv_r)
        return np.minimum(np.maximum(np.minimum(left, right), 0.0), 1.0)


class Controller:
    """A compiled two-input, one-output Mamdani controller (paper section 3.2).

    Build it with :meth:`from_spec`; evaluate with :meth:`evaluate`. The spec is kept (as
    ``spec``) for :meth:`to_dict` only: evaluation touches nothing but numpy arrays.
    """

    def __init__(self, spec: ControllerSpec, resolution: int) -> None:
        if resolution < 2:
            raise ValueError(f"resolution must be >= 2, got {resolution}")
        self.spec = spec
        self.resolution = int(resolution)
        self._mf = (_Memberships(spec.inputs[0]), _Memberships(spec.inputs[1]))
        self._mf_out = _Memberships(spec.output)
        self._n_out = len(spec.output.sets)
        lo, hi = (float(v) for v in spec.output.universe)
        self._mid = (lo + hi) / 2.0
        y = np.linspace(lo, hi, self.resolution)
        self._y = y
        mu_out = np.ascontiguousarray(self._mf_out(y).T)  # (m, N)

        # Rules grouped by output set: sort the flattened (n1*n2) table by output index so
        # one maximum.reduceat gives each used set's strength (max over its rules).
        table = np.asarray(spec.rule_indices(), dtype=np.intp).ravel()
        self._n_rules = table.size
        self._order = np.argsort(table, kind="stable")
        used, starts = np.unique(table[self._order], return_index=True)
        self._used = used
        self._starts = starts.astype(np.intp)
        # row / column of each rule in that order, so the firing strengths come out sorted
        n2 = len(spec.inputs[1].sets)
        self._rule_i = (self._order // n2).astype(np.intp)
        self._rule_j = (self._order % n2).astype(np.intp)
        self._mu_used = mu_out[used].copy()  # (u, N); unused sets never contribute
        self._mu_out = mu_out

        # exact centroid of the piecewise-linear interpolant: the same weights as the package's
        self._weights = Grid(lo, hi, self.resolution).weights  # (N, 2)
        self._cake = _LayerCake.build(self._mu_used, self._weights)
        dense_chunk = max(1, _DENSE_SAMPLES // self._mu_used.size)
        self._chunk = _CHUNK if self._cake is not None else dense_chunk

        _freeze(self, *self._mf, self._mf_out, self._cake)

    # ------------------------------------------------------------------ construction

    @classmethod
    def from_spec(cls, spec: ControllerSpec, resolution: int) -> Controller:
        """Compile ``spec``; the output universe is sampled at ``resolution`` points."""
        return cls(spec, resolution)

    # ------------------------------------------------------------------ evaluation

    def evaluate(self, x1: ArrayLike, x2: ArrayLike) -> FloatArray | np.float64:
        """Crisp output for inputs ``x1`` (first input, e.g. d) and ``x2`` (e.g. θ).

        Arrays of equal shape (or broadcastable) give an array of that shape; two scalars give
        a numpy float64 scalar.
        """
        a = np.asarray(x1, dtype=np.float64)
        b = np.asarray(x2, dtype=np.float64)
        if a.shape != b.shape:
            a, b = np.broadcast_arrays(a, b)
        shape = a.shape
        a = a.ravel()
        b = b.ravel()
        k = a.shape[0]
        step = self._chunk
        if k <= step:
            out = self._defuzz(self._strengths_used(a, b))
        else:
            out = np.empty(k, dtype=np.float64)
            for i in range(0, k, step):
                j = i + step
                out[i:j] = self._defuzz(self._strengths_used(a[i:j], b[i:j]))
        return out.reshape(shape) if shape else out[0]

    def _strengths_used(self, a: FloatArray, b: FloatArray) -> FloatArray:
        """(k, u) strength of each used output set: max over its rules of min(μ1, μ2)."""
        mu1 = self._mf[0](a)
        mu2 = self._mf[1](b)
        fire = np.minimum(mu1[:, self._rule_i], mu2[:, self._rule_j])  # (k, rules), grouped
        return np.maximum.reduceat(fire, self._starts, axis=1)

    def _defuzz(self, s: FloatArray) -> FloatArray:
        """Centroid of the aggregate max_s min(s, μ_s(y)) for (k, u) set strengths s."""
        if self._cake is not None and s.shape[0] >= _CAKE_MIN:
            area, moment = self._cake.area_moment(s)
        else:
            area, moment = self._area_moment_dense(s)
        if area.all():  # the usual case; NaN counts as true and propagates
            return moment / area
        # area == 0 only when no rule fires
        out = np.full(area.shape, self._mid)
        np.divide(moment, area, out=out, where=area != 0.0)
        return out

    def _area_moment_dense(self, s: FloatArray) -> FloatArray:
        """(2, k) area and moment by sampling the aggregate: O(u·N) per point."""
        agg = np.minimum(s[:, :, None], self._mu_used).max(axis=1)  # (k, N)
        return (agg @ self._weights).T

    def output_strengths(self, x1: ArrayLike, x2: ArrayLike) -> FloatArray:
        """Firing strength of each output set (max over its rules), shape (..., m)."""
        a, b = np.broadcast_arrays(np.asarray(x1, np.float64), np.asarray(x2, np.float64))
        shape = a.shape
        out = np.zeros((a.size, self._n_out), dtype=np.float64)
        out[:, self._used] = self._strengths_used(a.ravel(), b.ravel())
        return out.reshape((*shape, self._n_out))

    def rule_strengths(self, x1: ArrayLike, x2: ArrayLike) -> FloatArray:
        """Firing strength of every rule-table cell, shape (..., n1, n2)."""
        a, b = np.broadcast_arrays(np.asarray(x1, np.float64), np.asarray(x2, np.float64))
        shape = a.shape
        mu1 = self._mf[0](a.ravel())
        mu2 = self._mf[1](b.ravel())
        fire = np.minimum(mu1[:, :, None], mu2[:, None, :])
        return fire.reshape((*shape, *fire.shape[1:]))

    def membership(self, var_index: int, x: ArrayLike) -> FloatArray:
        """Memberships of input ``var_index`` (0 or 1) at x, shape (..., n_sets).

        Same clipping / wrapping as :meth:`evaluate`; for plots and ``fuzzy show``.
        """
        if var_index not in (0, 1):
            raise IndexError(f"var_index must be 0 or 1, got {var_index}")
        return self._apply(self._mf[var_index], x)

    def output_membership(self, y: ArrayLike) -> FloatArray:
        """Memberships of the output sets at y, shape (..., m)."""
        return self._apply(self._mf_out, y)

    @staticmethod
    def _apply(mf: _Memberships, x: ArrayLike) -> FloatArray:
        arr = np.asarray(x, dtype=np.float64)
        out = mf(arr.ravel())
        return out.reshape((*arr.shape, out.shape[1]))

    # ------------------------------------------------------------------ description

    @property
    def output_samples(self) -> FloatArray:
        """The sampled output universe (N points) the centroid is taken over."""
        return self._y

    @property
    def input_names(self) -> tuple[str, str]:
        return self.spec.inputs[0].name, self.spec.inputs[1].name

    @property
    def output_name(self) -> str:
        return self.spec.output.name

    def to_dict(self) -> dict[str, Any]:
        """Plain-data description (the public contract), enough to rebuild the controller.

        Set aliases are not part of the contract and are dropped; rule cells use the
        canonical set names.
        """
        names = [s.name for s in self.spec.output.sets]
        return {
            "inputs": [_var_dict(v) for v in self.spec.inputs],
            "output": _var_dict(self.spec.output),
            "rules": [[names[i] for i in row] for row in self.spec.rule_indices()],
            "and": "min",
            "implication": "min",
            "aggregation": "max",
            "defuzzification": "centroid",
            "resolution": self.resolution,
            # beyond the contract: what another library needs to reproduce the numbers
            "centroid_rule": "trapezoidal",  # exact centroid of the piecewise-linear samples
            "inputs_outside_universe": "clipped",  # periodic inputs wrap instead
            "no_rule_fires": "universe_midpoint",
        }

    def __repr__(self) -> str:
        (a, b), c = self.input_names, self.output_name
        return f"Controller(({a}, {b}) -> {c}, resolution={self.resolution})"


def _var_dict(var: FuzzyVariable) -> dict[str, Any]:
    sets: list[dict[str, Any]] = []
    for s in var.sets:
        if isinstance(s, GaussSet):
            sets.append(
                {"name": s.name, "mf": "gauss", "mean": float(s.mean), "sigma": float(s.sigma)}
            )
        else:
            sets.append({"name": s.name, "mf": s.mf, "points": [float(p) for p in s.points]})
    return {
        "name": var.name,
        "universe": [float(var.universe[0]), float(var.universe[1])],
        "period": None if var.period is None else float(var.period),
        "sets": sets,
    }


def _freeze(*objs: Any) -> None:
    """Make every array held by `objs` read-only: compiled controllers can then be shared."""
    for obj in objs:
        if obj is None:
            continue
        names = getattr(obj, "__slots__", ()) or vars(obj)
        for name in names:
            value = getattr(obj, name, None)
            if isinstance(value, np.ndarray):
                value.setflags(write=False)
