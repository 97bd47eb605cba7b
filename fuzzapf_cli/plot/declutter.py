"""Keep legends and labels off the data and off each other, measured on the rendered figure.

Placement works in display pixels after a layout pass: every line, marker and patch outline
of an axes is rasterised into a coverage mask (1 px steps along each path), so the cost of
a box is the length of data it would hide, read from a summed-area table in O(1).
Legends are placed first (one may leave its axes, which moves the layout), then the layout
is frozen and the labels are placed greedily, each at the cheapest of its candidate spots:
off the data, inside its axes, clear of every legend, inset and label already placed. A
label that only fits on top of another box is dropped when it may be (time stamps: the
marker dot stays), otherwise kept at its cheapest spot.
"""

from __future__ import annotations

from collections.abc import Iterable, Sequence
from dataclasses import dataclass, field
from typing import TYPE_CHECKING, Any
from weakref import WeakKeyDictionary

import numpy as np
from numpy.typing import NDArray

if TYPE_CHECKING:  # matplotlib is optional: only the type checker imports it up front
    from matplotlib.axes import Axes
    from matplotlib.figure import Figure
    from matplotlib.text import Annotation

PxBox = tuple[float, float, float, float]  # x0, y0, x1, y1 in display pixels
COLLIDE = 1e6  # cost of touching another label, a legend, an inset or leaving the axes
WEAK = 0.25  # patch outlines (influence circles, bodies) weigh less than paths and series
LEGEND_SLACK = 4.0  # px of data a legend may hide before another spot is tried
LABEL_SLACK = 2.0  # px of paths a label may hide
REFERENCE = "reference"  # gid of a threshold line: not data a legend must keep off


@dataclass
class Spot:
    """A candidate position: the anchor (data coordinates), the text offset (points) and
    its alignment."""

    xy: tuple[float, float]
    offset: tuple[float, float]
    ha: str
    va: str


@dataclass
class Label:
    """An annotation the placer may move among `spots` (the first is preferred) and, if
    `droppable`, hide when no spot is free."""

    artist: Annotation
    spots: list[Spot]
    droppable: bool = True
    fixed: bool = False  # drawn where it is (an index on its body); others avoid it


@dataclass
class LegendPlan:
    """A legend to keep off the data of `ax`: the in-axes spots to try, and the keyword
    arguments of the outside fallback."""

    ax: Axes
    kwargs: dict[str, Any]
    locs: Sequence[str] = ("upper right", "upper left", "lower left", "lower right",
                           "center right", "center left", "upper center", "lower center")
    outside: dict[str, Any] = field(default_factory=dict)


def time_stamp_spots(xy: Sequence[float], first: str) -> list[Spot]:
    """Spots around a time marker, the side `first` ("left" or "right" of it) first."""
    p = (float(xy[0]), float(xy[1]))
    right = [Spot(p, (3, 3), "left", "bottom"), Spot(p, (3, -3), "left", "top")]
    left = [Spot(p, (-3, -3), "right", "top"), Spot(p, (-3, 3), "right", "bottom")]
    around = [Spot(p, (0, 5), "center", "bottom"), Spot(p, (0, -5), "center", "top"),
              Spot(p, (6, 0), "left", "center"), Spot(p, (-6, 0), "right", "center")]
    return (right + left if first == "right" else left + right) + around


def box_spots(centre: Sequence[float], bounds: Sequence[float]) -> list[Spot]:
    """Spots just outside a box `bounds` (x0, y0, x1, y1 around `centre`, data units):
    below it first (where the paper writes obstacle names), then above, beside, at its
    corners, and a little farther below and above."""
    cx, cy = float(centre[0]), float(centre[1])
    x0, y0, x1, y1 = (cx + bounds[0], cy + bounds[1], cx + bounds[2], cy + bounds[3])
    mx, my = (x0 + x1) / 2, (y0 + y1) / 2
    return [
        Spot((mx, y0), (0, -2), "center", "top"),
        Spot((mx, y1), (0, 2), "center", "bottom"),
        Spot((x1, my), (2, 0), "left", "center"),
        Spot((x0, my), (-2, 0), "right", "center"),
        Spot((x1, y0), (0, -2), "left", "top"),
        Spot((x0, y0), (0, -2), "right", "top"),
        Spot((x1, y1), (0, 2), "left", "bottom"),
        Spot((x0, y1), (0, 2), "right", "bottom"),
        Spot((mx, y0), (0, -12), "center", "top"),
        Spot((mx, y1), (0, 12), "center", "bottom"),
    ]


class Coverage:
    """How many pixels of drawn data fall inside a display box (a summed-area table)."""

    def __init__(self, width: int, height: int) -> None:
        self.w, self.h = width, height
        self.strong = np.zeros((height + 1, width + 1))
        self.weak = np.zeros((height + 1, width + 1))
        self._sat: tuple[NDArray[np.float64], NDArray[np.float64]] | None = None

    def add(self, pts: NDArray[np.float64], weak: bool = False) -> None:
        if not len(pts):
            return
        ok = np.isfinite(pts).all(axis=1)
        x = np.clip(pts[ok, 0].astype(int), 0, self.w - 1)
        y = np.clip(pts[ok, 1].astype(int), 0, self.h - 1)
        target = self.weak if weak else self.strong
        target[y + 1, x + 1] = 1.0  # a pixel counts once, however many samples hit it
        self._sat = None

    def _tables(self) -> tuple[NDArray[np.float64], NDArray[np.float64]]:
        if self._sat is None:
            self._sat = (self.strong.cumsum(0).cumsum(1), self.weak.cumsum(0).cumsum(1))
        return self._sat

    def covered(self, box: PxBox, weak_weight: float = WEAK) -> float:
        s, w = self._tables()
        x0 = int(np.clip(np.floor(box[0]), 0, self.w))
        y0 = int(np.clip(np.floor(box[1]), 0, self.h))
        x1 = int(np.clip(np.ceil(box[2]), 0, self.w))
        y1 = int(np.clip(np.ceil(box[3]), 0, self.h))
        if x1 <= x0 or y1 <= y0:
            return 0.0

        def area(t: NDArray[np.float64]) -> float:
            return float(t[y1, x1] - t[y0, x1] - t[y1, x0] + t[y0, x0])

        return area(s) + weak_weight * area(w)


def _densify(xy: NDArray[np.float64], step: float = 1.0) -> NDArray[np.float64]:
    """Points every `step` px along a polyline (NaN breaks it), vertices included."""
    xy = xy[np.isfinite(xy).all(axis=1)] if len(xy) else xy
    if len(xy) < 2:
        return xy
    seg = np.diff(xy, axis=0)
    n = np.maximum(np.ceil(np.hypot(seg[:, 0], seg[:, 1]) / step), 1).astype(int)
    n = np.minimum(n, 4000)  # a segment across the whole figure is still only a few k px
    idx = np.repeat(np.arange(len(seg)), n)
    frac = (np.arange(n.sum()) - np.repeat(np.cumsum(n) - n, n)) / np.repeat(n, n)
    return np.vstack([xy[idx] + seg[idx] * frac[:, None], xy[-1:]])


def _marker_disc(centres: NDArray[np.float64], radius_px: float) -> NDArray[np.float64]:
    r = max(radius_px, 0.5)
    g = np.arange(-np.ceil(r), np.ceil(r) + 1)
    gx, gy = np.meshgrid(g, g)
    keep = gx * gx + gy * gy <= r * r
    offs = np.stack([gx[keep], gy[keep]], axis=1)
    return (centres[:, None, :] + offs[None]).reshape(-1, 2)


def data_artists_coverage(ax: Axes, cov: Coverage) -> None:
    """Rasterise what `ax` draws as data: lines (with their markers), patch outlines and
    scatter points; clipped to the axes."""
    from matplotlib.collections import LineCollection, PathCollection
    from matplotlib.lines import Line2D
    from matplotlib.patches import Patch

    bb = ax.bbox
    dpi = ax.figure.dpi

    def clip(p: NDArray[np.float64]) -> NDArray[np.float64]:
        inside = ((p[:, 0] >= bb.x0) & (p[:, 0] <= bb.x1)
                  & (p[:, 1] >= bb.y0) & (p[:, 1] <= bb.y1))
        return p[inside]

    for a in ax.get_children():
        if not a.get_visible():
            continue
        if isinstance(a, Line2D):
            xy = a.get_transform().transform(a.get_xydata())
            # a reference line (a threshold across a panel) may pass under a legend: a
            # constant, readable on either side
            if a.get_linestyle() not in ("None", "none", "", " ") and a.get_gid() != REFERENCE:
                cov.add(clip(_densify(xy)))
            if a.get_marker() not in ("None", "none", "", " ", None):
                cov.add(clip(_marker_disc(xy[np.isfinite(xy).all(axis=1)],
                                          a.get_markersize() / 2 * dpi / 72)))
        elif isinstance(a, Patch) and a is not ax.patch:
            path = a.get_path().transformed(a.get_transform())
            for poly in path.to_polygons(closed_only=False):
                cov.add(clip(_densify(np.asarray(poly))), weak=True)
        elif isinstance(a, LineCollection):
            for path in a.get_paths():
                xy = a.get_transform().transform(path.vertices)
                cov.add(clip(_densify(xy)), weak=True)
        elif isinstance(a, PathCollection):
            offs = a.get_offset_transform().transform(a.get_offsets())
            cov.add(clip(np.asarray(offs, dtype=float)), weak=True)


def _box(bb: Any) -> PxBox:
    return (float(bb.x0), float(bb.y0), float(bb.x1), float(bb.y1))


def intersects(a: PxBox, b: PxBox, margin: float = 0.0) -> bool:
    return (a[0] < b[2] + margin and b[0] < a[2] + margin
            and a[1] < b[3] + margin and b[1] < a[3] + margin)


def _inside(inner: PxBox, outer: PxBox) -> bool:
    return (inner[0] >= outer[0] - 0.5 and inner[1] >= outer[1] - 0.5
            and inner[2] <= outer[2] + 0.5 and inner[3] <= outer[3] + 0.5)


def coverage_of(fig: Figure, axes: Iterable[Axes]) -> dict[int, Coverage]:
    w, h = int(np.ceil(fig.bbox.width)), int(np.ceil(fig.bbox.height))
    out = {}
    for ax in axes:
        cov = Coverage(w, h)
        data_artists_coverage(ax, cov)
        out[id(ax)] = cov
    return out


def _all_axes(fig: Figure) -> list[Axes]:
    out = []
    for ax in fig.axes:
        out.append(ax)
        out += list(ax.child_axes)
    return out


_PLANS: WeakKeyDictionary[Any, LegendPlan] = WeakKeyDictionary()


def planned_legend(ax: Axes, locs: Sequence[str] | None = None,
                   outside: dict[str, Any] | None = None, **kwargs: Any) -> None:
    """A legend on `ax` that `place_legends` moves off the data: tried at `locs` (default:
    every corner and edge centre), else placed with `outside` (default: right of the axes)."""
    if outside is None:
        outside = {"loc": "upper left", "bbox_to_anchor": (1.01, 1.0), "borderaxespad": 0.0,
                   "ncol": 1}
    plan = LegendPlan(ax, kwargs, outside=outside)
    if locs is not None:
        plan.locs = tuple(locs)
    _PLANS[ax] = plan
    ax.legend(**kwargs, **({"loc": plan.locs[0]} if plan.locs else outside))


def declutter(fig: Figure, labels: Sequence[Label]) -> None:
    """Lay `fig` out, place its planned legends, freeze the layout, then place `labels`."""
    fig.draw_without_rendering()
    if place_legends(fig):
        fig.draw_without_rendering()  # a legend left its axes: the layout moved
    fig.set_layout_engine("none")  # labels are placed against these positions: keep them
    place_labels(fig, labels)


def place_legends(fig: Figure) -> bool:
    """Give each planned legend the in-axes spot hiding the least data (its own axes'
    insets avoided); none hiding at most LEGEND_SLACK px: the outside fallback. Call on a
    laid-out figure; returns True when a legend went outside (the layout must be redone)."""
    plans = [_PLANS[ax] for ax in _all_axes(fig) if ax in _PLANS]
    if not plans:
        return False
    renderer = fig.canvas.get_renderer()
    covs = coverage_of(fig, [p.ax for p in plans])
    moved_out = False
    for plan in plans:
        ax = plan.ax
        insets = [_box(c.get_window_extent(renderer)) for c in ax.child_axes]
        axes_box = _box(ax.bbox)
        best: tuple[float, dict[str, Any]] | None = None
        ncol = int(plan.kwargs.get("ncol", 1))
        # a wide legend may fit between the data as a taller one: fewer columns next
        for n in sorted({ncol, min(ncol, 2), 1}, reverse=True):
            for loc in plan.locs:
                kw = {**plan.kwargs, "ncol": n, "loc": loc}
                b = _box(ax.legend(**kw).get_window_extent(renderer))
                cost = covs[id(ax)].covered(b)
                if any(intersects(b, o) for o in insets) or not _inside(b, axes_box):
                    cost += COLLIDE
                if best is None or cost < best[0]:
                    best = (cost, kw)
                if cost <= 0:
                    break
            if best is not None and best[0] <= 0:
                break
        if best is not None and (best[0] <= LEGEND_SLACK or not plan.outside):
            ax.legend(**best[1])
        else:
            ax.legend(**{**plan.kwargs, **plan.outside})
            moved_out = True
    return moved_out


def place_labels(fig: Figure, labels: Sequence[Label]) -> None:
    """Move each label to its cheapest spot (module docstring); call on a figure whose
    layout is final."""
    if not labels:
        return
    renderer = fig.canvas.get_renderer()
    by_axes: dict[int, Axes] = {id(lb.artist.axes): lb.artist.axes for lb in labels}
    covs = coverage_of(fig, by_axes.values())
    taken: list[PxBox] = []
    for ax in _all_axes(fig):  # every legend and inset is in the way of every label
        leg = ax.get_legend()
        if leg is not None and leg.get_visible():
            taken.append(_box(leg.get_window_extent(renderer)))
    child_boxes = {id(ax): [_box(c.get_window_extent(renderer)) for c in ax.child_axes]
                   for ax in by_axes.values()}
    for lb in labels:  # the fixed ones first: the others keep off them
        if lb.fixed:
            taken.append(_box(lb.artist.get_window_extent(renderer)))
    for lb in labels:
        if lb.fixed:
            continue
        art, ax = lb.artist, lb.artist.axes
        axes_box = _box(ax.bbox)
        blocked = [*taken, *child_boxes[id(ax)]]
        best: tuple[float, Spot, PxBox] | None = None
        for spot in lb.spots:
            _apply(art, spot)
            b = _box(art.get_window_extent(renderer))
            cost = covs[id(ax)].covered(b)
            if any(intersects(b, o, 1.0) for o in blocked) or not _inside(b, axes_box):
                cost += COLLIDE
            if best is None or cost < best[0]:
                best = (cost, spot, b)
            if cost <= 0:
                break
        assert best is not None
        cost, spot, b = best
        _apply(art, spot)
        if lb.droppable and cost > LABEL_SLACK:
            art.set_visible(False)
        elif cost >= COLLIDE and any(intersects(b, o) for o in blocked):
            art.set_visible(False)  # a name that fits nowhere: its colour still names it
        else:
            taken.append(b)


def _apply(art: Annotation, spot: Spot) -> None:
    art.xy = spot.xy
    art.set_position(spot.offset)
    art.set_horizontalalignment(spot.ha)
    art.set_verticalalignment(spot.va)
