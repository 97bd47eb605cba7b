"""Membership functions: the registry of set shapes, each evaluated for many sets at once.

Every shape is MATLAB's (Fuzzy Logic Toolbox) function of the same name with the same
parameter order; ``docs/model.md`` gives the exact definitions. A shape is one
:class:`Shape` entry in :data:`SHAPES`: its parameter names, a check of the parameters, its
centre (where a periodic variable wraps the input around) and a vectorised function
``f(x, *params)`` with ``x`` of shape (k, 1) and each parameter an array of shape (n,),
returning (k, n) memberships of n sets of that shape.

The scenario's short forms are aliases: ``gauss`` (mean, sigma) is ``gaussmf`` [sigma, mean],
``tri`` [a, b, c] is ``trimf``, ``trap`` [a, b, c, d] is ``trapmf``.
"""

from __future__ import annotations

from collections.abc import Callable, Sequence
from dataclasses import dataclass
from itertools import pairwise

import numpy as np
from numpy.typing import NDArray

from ..registry import Registry

FloatArray = NDArray[np.float64]


@dataclass(frozen=True)
class Shape:
    """One kind of membership function (or Sugeno output term)."""

    name: str
    params: tuple[str, ...]  #: parameter names, in file order; empty = any number (linear)
    fn: Callable[..., FloatArray] | None  #: None for Sugeno terms (constant, linear)
    centre: Callable[[Sequence[float]], float]
    check: Callable[[Sequence[float]], str | None] = lambda p: None
    #: half-width of the support around the centre, None when unbounded (sigmoids, Gaussians)
    reach: Callable[[Sequence[float]], float] | None = None
    sugeno: bool = False  #: a Sugeno output term, not a membership function


SHAPES: Registry[Shape] = Registry("membership function")


def register(shape: Shape) -> Shape:
    return SHAPES.add(shape.name, shape)


def shape(name: str) -> Shape:
    return SHAPES[name]


def _ordered(*names: str) -> Callable[[Sequence[float]], str | None]:
    def check(p: Sequence[float]) -> str | None:
        if any(a > b for a, b in pairwise(p)) or p[0] == p[-1]:
            return f"needs {' <= '.join(names)} with {names[0]} < {names[-1]}"
        return None
    return check


def _positive(index: int, name: str) -> Callable[[Sequence[float]], str | None]:
    def check(p: Sequence[float]) -> str | None:
        return None if p[index] > 0 else f"{name} must be > 0, got {p[index]:g}"
    return check


# ------------------------------------------------------------------ piecewise linear


def trap(x: FloatArray, a: FloatArray, b: FloatArray, c: FloatArray,
         d: FloatArray) -> FloatArray:
    """Trapezoid [a, b, c, d]: 0 outside (a, d), 1 on [b, c], linear between; a == b or
    c == d is a vertical edge (a shoulder)."""
    with np.errstate(divide="ignore"):
        inv_l = np.where(b > a, 1.0 / (b - a), 0.0)
        inv_r = np.where(d > c, 1.0 / (d - c), 0.0)
    return _trap(x, a, b, c, d, inv_l, inv_r)


def _trap(x: FloatArray, a: FloatArray, b: FloatArray, c: FloatArray, d: FloatArray,
          inv_l: FloatArray, inv_r: FloatArray) -> FloatArray:
    # np.where picks 1 on the plateau first, so a vertical edge's slope 0 is never used there
    left = np.where(x >= b, 1.0, (x - a) * inv_l)
    right = np.where(x <= c, 1.0, (d - x) * inv_r)
    return np.minimum(np.maximum(np.minimum(left, right), 0.0), 1.0)


register(Shape("trimf", ("a", "b", "c"), lambda x, a, b, c: trap(x, a, b, b, c),
               centre=lambda p: p[1], check=_ordered("a", "b", "c"),
               reach=lambda p: max(p[1] - p[0], p[2] - p[1])))
register(Shape("trapmf", ("a", "b", "c", "d"), trap, centre=lambda p: (p[1] + p[2]) / 2.0,
               check=_ordered("a", "b", "c", "d"),
               reach=lambda p: max((p[1] + p[2]) / 2.0 - p[0], p[3] - (p[1] + p[2]) / 2.0)))

# ------------------------------------------------------------------ Gaussian family


def gaussmf(x: FloatArray, sigma: FloatArray, c: FloatArray) -> FloatArray:
    """exp(−(x − c)² / (2σ²))."""
    dist = x - c
    return np.exp(dist * dist * (-0.5 / sigma**2))


def gauss2mf(x: FloatArray, s1: FloatArray, c1: FloatArray, s2: FloatArray,
             c2: FloatArray) -> FloatArray:
    """Left flank gaussmf(σ1, c1) for x < c1, right flank gaussmf(σ2, c2) for x > c2, their
    product (1 between c1 and c2)."""
    left = np.where(x < c1, gaussmf(x, s1, c1), 1.0)
    right = np.where(x > c2, gaussmf(x, s2, c2), 1.0)
    return left * right


def gbellmf(x: FloatArray, a: FloatArray, b: FloatArray, c: FloatArray) -> FloatArray:
    """1 / (1 + |(x − c)/a|^(2b))."""
    return 1.0 / (1.0 + np.abs((x - c) / a) ** (2.0 * b))


register(Shape("gaussmf", ("sigma", "c"), gaussmf, centre=lambda p: p[1],
               check=_positive(0, "sigma")))
register(Shape("gauss2mf", ("sigma1", "c1", "sigma2", "c2"), gauss2mf,
               centre=lambda p: (p[1] + p[3]) / 2.0,
               check=lambda p: _positive(0, "sigma1")(p) or _positive(2, "sigma2")(p)))
register(Shape("gbellmf", ("a", "b", "c"), gbellmf, centre=lambda p: p[2],
               check=lambda p: None if p[0] != 0 else "a (the width) must not be 0"))

# ------------------------------------------------------------------ sigmoids


def sigmf(x: FloatArray, a: FloatArray, c: FloatArray) -> FloatArray:
    """1 / (1 + exp(−a(x − c)))."""
    with np.errstate(over="ignore"):
        return 1.0 / (1.0 + np.exp(-a * (x - c)))


register(Shape("sigmf", ("a", "c"), sigmf, centre=lambda p: p[1]))
register(Shape("dsigmf", ("a1", "c1", "a2", "c2"),
               lambda x, a1, c1, a2, c2: sigmf(x, a1, c1) - sigmf(x, a2, c2),
               centre=lambda p: (p[1] + p[3]) / 2.0))
register(Shape("psigmf", ("a1", "c1", "a2", "c2"),
               lambda x, a1, c1, a2, c2: sigmf(x, a1, c1) * sigmf(x, a2, c2),
               centre=lambda p: (p[1] + p[3]) / 2.0))

# ------------------------------------------------------------------ spline-based


def smf(x: FloatArray, a: FloatArray, b: FloatArray) -> FloatArray:
    """S curve: 0 up to a, 2((x−a)/(b−a))² to the midpoint, 1 − 2((x−b)/(b−a))² to b, then 1.
    a >= b is a step at (a + b)/2 (MATLAB's rule)."""
    m = (a + b) / 2.0
    with np.errstate(divide="ignore", invalid="ignore"):
        w = b - a
        lo = 2.0 * ((x - a) / w) ** 2
        hi = 1.0 - 2.0 * ((x - b) / w) ** 2
        y = np.where(x <= a, 0.0, np.where(x >= b, 1.0, np.where(x <= m, lo, hi)))
    return np.where(a < b, y, (x >= m).astype(np.float64))


def zmf(x: FloatArray, a: FloatArray, b: FloatArray) -> FloatArray:
    """Z curve, the mirror of smf: 1 up to a, down to 0 at b. a >= b is a step at (a + b)/2."""
    m = (a + b) / 2.0
    with np.errstate(divide="ignore", invalid="ignore"):
        w = b - a
        hi = 1.0 - 2.0 * ((x - a) / w) ** 2
        lo = 2.0 * ((x - b) / w) ** 2
        y = np.where(x <= a, 1.0, np.where(x >= b, 0.0, np.where(x <= m, hi, lo)))
    return np.where(a < b, y, (x <= m).astype(np.float64))


register(Shape("smf", ("a", "b"), smf, centre=lambda p: (p[0] + p[1]) / 2.0))
register(Shape("zmf", ("a", "b"), zmf, centre=lambda p: (p[0] + p[1]) / 2.0))
register(Shape("pimf", ("a", "b", "c", "d"),
               lambda x, a, b, c, d: smf(x, a, b) * zmf(x, c, d),
               centre=lambda p: (p[1] + p[2]) / 2.0, check=_ordered("a", "b", "c", "d"),
               reach=lambda p: max((p[1] + p[2]) / 2.0 - p[0], p[3] - (p[1] + p[2]) / 2.0)))

# ------------------------------------------------------------------ Sugeno output terms

register(Shape("constant", ("c",), None, centre=lambda p: p[0], sugeno=True))
#: linear: one coefficient per input (in input order), then the constant term
register(Shape("linear", (), None, centre=lambda p: p[-1], sugeno=True))

#: the scenario's short names
ALIASES = {"gauss": "gaussmf", "tri": "trimf", "trap": "trapmf"}


class Memberships:
    """All membership functions of one variable, compiled to parameter arrays.

    Calling it with a flat array x of k values returns the (k, n) memberships of its n sets,
    after clipping x to the universe, or for a periodic variable wrapping it once into
    [lo, lo + period] (values already inside are left exactly as they are). On a periodic
    variable each set sees x wrapped into the period centred on the set's centre (Gaussians:
    the wrapped distance to the mean), so it repeats every period.
    """

    __slots__ = ("_gauss", "_groups", "_half", "_hi", "_inv_period", "_lo", "_n", "_one",
                 "_period", "_top", "key")

    def __init__(self, universe: tuple[float, float], period: float | None,
                 sets: Sequence[tuple[str, Sequence[float]]]) -> None:
        self._lo, self._hi = (float(v) for v in universe)
        self._period = None if period is None else float(period)
        self._half = 0.0 if self._period is None else self._period / 2.0
        self._inv_period = 0.0 if self._period is None else 1.0 / self._period
        self._top = self._lo + (0.0 if self._period is None else self._period)
        self._n = len(sets)
        by_kind: dict[str, list[int]] = {}
        for i, (kind, _) in enumerate(sets):
            by_kind.setdefault(kind, []).append(i)
        groups = []
        gauss: dict[int, tuple[float, float]] = {}
        for kind, idx in by_kind.items():
            params = np.array([list(sets[i][1]) for i in idx], dtype=np.float64).T.copy()
            centre = np.array([SHAPES[kind].centre(sets[i][1]) for i in idx])
            groups.append(_group(kind, np.array(idx, dtype=np.intp), params, centre,
                                 self._period))
            if kind == "gaussmf":
                gauss.update(zip(idx, zip(params[1].tolist(), _gauss_coef(params[0]).tolist(),
                                          strict=True), strict=True))
        self._groups = tuple(groups)
        self._gauss = gauss
        #: equal for variables whose memberships are equal functions of the input
        self.key = (self._lo, self._hi, self._period,
                    tuple((k, tuple(map(float, p))) for k, p in sets))
        # one shape, sets in order: its function gives the whole table
        self._one = (groups[0][1] if len(groups) == 1
                     and bool((groups[0][0] == np.arange(self._n)).all()) else None)

    def prepared(self, x: FloatArray) -> FloatArray:
        """x clipped to the universe, or (periodic) wrapped once into [lo, lo + period]."""
        if self._period is None:
            # maximum/minimum: np.clip costs ~2 µs of Python overhead per call
            return np.minimum(np.maximum(x, self._lo), self._hi)
        if len(x) != 1 or not self._lo <= x.item() <= self._top:
            return self._wrap(x)
        return x

    @property
    def size(self) -> int:
        """The number of sets."""
        return self._n

    @property
    def bounds(self) -> tuple[float, float, float]:
        """(lo, hi, period): clipped to [lo, hi], or with period > 0 wrapped into
        [lo, hi = lo + period] (period 0: not periodic)."""
        if self._period is None:
            return self._lo, self._hi, 0.0
        return self._lo, self._top, self._period

    def gauss_sets(self) -> dict[int, tuple[float, float]]:
        """{set index: (mean, −1/2σ²)} of the Gaussian sets: membership exp((x − mean)²·coef)
        of the prepared x (periodic: the distance wrapped by rint, as `_group` does)."""
        return dict(self._gauss)

    def _wrap(self, x: FloatArray) -> FloatArray:
        """x reduced once into [lo, lo + period], so every set sees the same reduced input
        (reducing a huge x per set would round differently for each set). fmod is exact;
        values already in range are kept exactly as they are."""
        p = self._period
        assert p is not None
        if x.size and self._lo <= x.min() and x.max() <= self._top:  # all in range (no NaN)
            return x
        r = np.fmod(x, p)
        r = r + p * np.ceil((self._lo - r) * self._inv_period)
        return np.where((x >= self._lo) & (x <= self._top), x, r)

    def __call__(self, x: FloatArray) -> FloatArray:
        # prepared(x), inlined: a call's fixed cost matters on the planners' hot path
        if self._period is None:
            x = np.minimum(np.maximum(x, self._lo), self._hi)
        elif len(x) != 1 or not self._lo <= x.item() <= self._top:
            x = self._wrap(x)
        xc = x[:, None]
        if self._one is not None:
            return self._one(xc)
        out = np.empty((x.shape[0], self._n), dtype=np.float64)
        for idx, fn in self._groups:
            out[:, idx] = fn(xc)
        return out


def _gauss_coef(sigma: FloatArray) -> FloatArray:
    return -0.5 / sigma**2


def _group(kind: str, idx: NDArray[np.intp], params: FloatArray, centre: FloatArray,
           period: float | None) -> tuple[NDArray[np.intp], Callable[[FloatArray], FloatArray]]:
    """(set indices, f(xc) -> (k, len(idx))) for the sets of one shape."""
    for a in (params, centre):
        a.setflags(write=False)
    if kind == "gaussmf":
        mean = params[1].copy()
        k = _gauss_coef(params[0])
        # exp((x − c)² · (−1/2σ²)); in place: the same operations in the same order as the
        # expression, fewer temporaries (a lockstep batch is thousands of points)
        if period is None:
            def gauss(xc: FloatArray) -> FloatArray:
                dist = xc - mean
                dist *= dist
                dist *= k
                return np.exp(dist, out=dist)
            return idx, gauss
        inv = 1.0 / period

        def gauss_periodic(xc: FloatArray) -> FloatArray:
            dist = xc - mean
            # dist − P·rint(dist / P); rint, not %: several times faster; ±P/2 stays ±P/2,
            # the same |distance|
            turns = dist * inv
            np.rint(turns, out=turns)
            turns *= period
            dist -= turns
            dist *= dist
            dist *= k
            return np.exp(dist, out=dist)
        return idx, gauss_periodic
    if kind in ("trimf", "trapmf"):
        a, b, c, d = (params if kind == "trapmf" else params[[0, 1, 1, 2]]).copy()
        with np.errstate(divide="ignore"):
            inv_l = np.where(b > a, 1.0 / (b - a), 0.0)
            inv_r = np.where(d > c, 1.0 / (d - c), 0.0)
        def fn(xc: FloatArray) -> FloatArray:
            return _trap(xc, a, b, c, d, inv_l, inv_r)
    else:
        f = SHAPES[kind].fn
        assert f is not None
        rows = tuple(params)

        def fn(xc: FloatArray) -> FloatArray:
            return f(xc, *rows)
    if period is None:
        return idx, fn
    half = period / 2.0

    def wrapped(xc: FloatArray) -> FloatArray:
        return fn((xc - centre + half) % period - half + centre)
    return idx, wrapped
