"""Defuzzifiers by name: Mamdani ones act on the aggregated output set sampled at N points,
Sugeno ones on the rules' weighted outputs.

The aggregate is treated as piecewise linear between its samples; ``centroid`` and
``bisector`` are exact for that interpolant (the trapezoidal centroid; the bisector solves the
quadratic inside the sample interval that halves the area, as scikit-fuzzy does). ``mom``,
``som`` and ``lom`` are the mean, smallest and largest sample at which the aggregate takes its
maximum (exact equality, as MATLAB's ``defuzz`` and scikit-fuzzy do; a clipped plateau is
exactly equal). Each returns (values, empty): ``empty`` marks the points whose aggregate is 0
everywhere (no rule fired), where the value is undefined.
"""

from __future__ import annotations

from collections.abc import Callable
from dataclasses import dataclass

import numpy as np
from numpy.typing import NDArray

from ..registry import Registry

FloatArray = NDArray[np.float64]
BoolArray = NDArray[np.bool_]


class Grid:
    """The sampled output universe and the trapezoidal area/moment weights over it."""

    __slots__ = ("h", "w_area", "w_moment", "weights", "y")

    def __init__(self, lo: float, hi: float, n: int) -> None:
        y = np.linspace(lo, hi, n)
        self.y = y
        self.h = np.diff(y)
        h = self.h
        # ∫μ = Σ h(μ_i + μ_{i+1})/2 and ∫yμ = Σ h(μ_i(2y_i + y_{i+1}) + μ_{i+1}(y_i + 2y_{i+1}))/6
        # as linear functionals of the samples
        w_area = np.zeros_like(y)
        w_area[:-1] += h / 2.0
        w_area[1:] += h / 2.0
        w_moment = np.zeros_like(y)
        w_moment[:-1] += h * (2.0 * y[:-1] + y[1:]) / 6.0
        w_moment[1:] += h * (y[:-1] + 2.0 * y[1:]) / 6.0
        self.weights = np.stack([w_area, w_moment], axis=1)  # (N, 2)
        self.w_area, self.w_moment = w_area, w_moment
        for a in (self.y, self.h, self.weights, w_area, w_moment):
            a.setflags(write=False)


def area_moment(agg: FloatArray, grid: Grid) -> tuple[FloatArray, FloatArray]:
    """∫A and ∫yA of the piecewise-linear (k, N) aggregate, row by row: numpy's pairwise sum
    along each contiguous row rounds the same whatever k is (a matmul does not: BLAS picks
    its kernel by the matrix shape), so a point's value does not depend on its batch."""
    agg = np.ascontiguousarray(agg)
    return (agg * grid.w_area).sum(axis=1), (agg * grid.w_moment).sum(axis=1)


def centroid(agg: FloatArray, grid: Grid) -> tuple[FloatArray, BoolArray]:
    area, moment = area_moment(agg, grid)
    return _ratio(moment, area)


def _ratio(moment: FloatArray, area: FloatArray) -> tuple[FloatArray, BoolArray]:
    if area.all():  # the usual case; NaN counts as true and propagates
        return moment / area, np.zeros(area.shape, dtype=bool)
    empty = area == 0.0
    out = np.zeros(area.shape)
    np.divide(moment, area, out=out, where=~empty)
    return out, empty


def bisector(agg: FloatArray, grid: Grid) -> tuple[FloatArray, BoolArray]:
    """The y that splits the area of the piecewise-linear aggregate in two equal halves."""
    h = grid.h
    seg = h * (agg[:, :-1] + agg[:, 1:]) / 2.0  # (k, N-1) trapezoid areas
    cum = np.cumsum(seg, axis=1)
    total = cum[:, -1]
    half = total / 2.0
    # first segment whose cumulative area reaches half (scikit-fuzzy's rule)
    j = np.minimum((cum < half[:, None]).sum(axis=1), seg.shape[1] - 1)
    rows = np.arange(agg.shape[0])
    before = np.where(j > 0, cum[rows, np.maximum(j - 1, 0)], 0.0)
    need = half - before
    a, b, w = agg[rows, j], agg[rows, j + 1], h[j]
    slope = (b - a) / w
    with np.errstate(divide="ignore", invalid="ignore"):
        # a t + slope t²/2 = need, 0 <= t <= w
        t_lin = need / a
        t_quad = (np.sqrt(np.maximum(a * a + 2.0 * slope * need, 0.0)) - a) / slope
    t = np.where(slope == 0.0, t_lin, t_quad)
    empty = ~(total > 0.0) & ~np.isnan(total)
    out = np.where(empty, 0.0, grid.y[j] + t)
    return out, empty


def _of_maximum(agg: FloatArray, grid: Grid, how: str) -> tuple[FloatArray, BoolArray]:
    peak = agg.max(axis=1)
    at = agg == peak[:, None]
    y = grid.y
    if how == "mom":
        out = (at * y).sum(axis=1) / np.maximum(at.sum(axis=1), 1)
    elif how == "som":
        out = np.where(at, y, np.inf).min(axis=1)
    else:
        out = np.where(at, y, -np.inf).max(axis=1)
    empty = peak == 0.0
    out = np.where(np.isnan(peak), np.nan, out)
    return out, empty


@dataclass(frozen=True)
class Defuzzifier:
    name: str
    kind: str  #: "mamdani" or "sugeno"
    #: Mamdani: f(aggregate (k, N), grid) -> (values, empty); Sugeno: None (inline)
    fn: Callable[[FloatArray, Grid], tuple[FloatArray, BoolArray]] | None


DEFUZZIFIERS: Registry[Defuzzifier] = Registry("defuzzification method")
DEFUZZIFIERS.update({d.name: d for d in (
    Defuzzifier("centroid", "mamdani", centroid),
    Defuzzifier("bisector", "mamdani", bisector),
    Defuzzifier("mom", "mamdani", lambda a, g: _of_maximum(a, g, "mom")),
    Defuzzifier("som", "mamdani", lambda a, g: _of_maximum(a, g, "som")),
    Defuzzifier("lom", "mamdani", lambda a, g: _of_maximum(a, g, "lom")),
    # Σ w_r z_r / Σ w_r and Σ w_r z_r over the rules (firing strength w_r, output z_r)
    Defuzzifier("wtaver", "sugeno", None),
    Defuzzifier("wtsum", "sugeno", None),
)})
