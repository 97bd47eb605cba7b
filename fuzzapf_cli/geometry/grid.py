"""Occupancy grids as obstacles: a signed distance field sampled at cell centres, read
between them by bilinear interpolation (docs/model.md, "Maps").

`signed_distance(occupied, resolution)` is computed once per map (scipy's exact Euclidean
feature transform, the `maps` extra): at a free cell centre, D = (distance to the nearest
occupied cell centre) − res/2; at an occupied cell centre, D = −(distance to the nearest
occupied cell that has a free 4-neighbour + res/2). On the free side this is exact for the
cell centres (the nearest occupied cell of a free cell always has a free 4-neighbour, so
one transform to those boundary cells serves both sides); it is 0 halfway between a free and
an occupied centre, i.e. on the face between the two cells; inside obstacles it is negative
(the depth below the boundary layer), which is all a collision needs.

`grid_distance(points, ...)` gives ρ and ∂ρ/∂X at any point: D interpolated bilinearly
between the four surrounding cell centres, and the unit vector along the interpolant's
gradient (the zero vector where that gradient vanishes, e.g. on a ridge midway between two
walls).
"""

from __future__ import annotations

import numpy as np
from numpy.typing import ArrayLike, NDArray

from .base import FloatArray, Shape, _inflate, register_shape

BoolArray = NDArray[np.bool_]


def signed_distance(occupied: BoolArray, resolution: float) -> FloatArray:
    """The signed distance field D (H, W) of an occupancy grid (module docstring), in the
    length unit of `resolution`. A grid with no occupied cell gives +inf everywhere."""
    occ = np.asarray(occupied, dtype=bool)
    if not occ.any():
        return np.full(occ.shape, np.inf)
    try:
        from scipy import ndimage
    except ImportError:
        raise ImportError("occupancy-grid maps need scipy: pip install 'fuzzapf[maps]'") from None
    inner = np.zeros_like(occ)
    inner[1:-1, 1:-1] = (occ[1:-1, 1:-1] & occ[:-2, 1:-1] & occ[2:, 1:-1]
                         & occ[1:-1, :-2] & occ[1:-1, 2:])
    # cells on the grid's rim count as boundary: the grid ends there
    boundary = occ & ~inner
    # the feature transform alone (nearest boundary cell per cell) is several times faster
    # than scipy's distances, which it derives from the indices in float64 temporaries
    iy, ix = ndimage.distance_transform_edt(~boundary, return_distances=False,
                                            return_indices=True)
    h, w = occ.shape
    dy = (iy - np.arange(h, dtype=iy.dtype)[:, None]).astype(np.float64)
    dx = (ix - np.arange(w, dtype=ix.dtype)[None, :]).astype(np.float64)
    d = np.sqrt(dx * dx + dy * dy)
    d -= 0.5
    d *= resolution
    np.negative(d, out=d, where=occ)
    d -= occ * resolution  # occupied: −(d + res/2) = −(d − res/2) − res
    return d


def grid_distance(points: FloatArray, sdf: FloatArray, origin: FloatArray, resolution: float,
                  yaw: float = 0.0, inflate: float | FloatArray = 0.0
                  ) -> tuple[FloatArray, FloatArray]:
    """ρ (...,) and the unit ∂ρ/∂X (..., 2) at `points` (..., 2) of the field `sdf` (H, W)
    whose cell (0, 0) has its lower-left corner at `origin` (2,), rotated by `yaw`.

    Bilinear between cell centres; a point beyond the outermost centres reads the border
    centres' values (the field is continued constant outward along each axis), so the caller
    pads the grid with what lies beyond it. `inflate` (the robot radius) is subtracted.
    """
    p = np.asarray(points, dtype=np.float64) - origin
    if yaw:
        c, s = np.cos(yaw), np.sin(yaw)
        p = np.stack([c * p[..., 0] + s * p[..., 1], -s * p[..., 0] + c * p[..., 1]], axis=-1)
    h, w = sdf.shape
    u = p[..., 0] / resolution - 0.5
    v = p[..., 1] / resolution - 0.5
    # constant beyond the outer centres: clamp, then the fractions at the rim are 0 or 1
    u = np.clip(u, 0.0, w - 1.0)
    v = np.clip(v, 0.0, h - 1.0)
    i0 = np.minimum(u.astype(np.intp), max(w - 2, 0))
    j0 = np.minimum(v.astype(np.intp), max(h - 2, 0))
    fu, fv = u - i0, v - j0
    i1, j1 = np.minimum(i0 + 1, w - 1), np.minimum(j0 + 1, h - 1)
    d00, d10 = sdf[j0, i0], sdf[j0, i1]
    d01, d11 = sdf[j1, i0], sdf[j1, i1]
    a = d00 + fu * (d10 - d00)
    b = d01 + fu * (d11 - d01)
    rho = a + fv * (b - a)
    gu = (1.0 - fv) * (d10 - d00) + fv * (d11 - d01)
    gv = b - a
    norm = np.hypot(gu, gv)
    scale = 1.0 / np.where(norm > 0.0, norm, 1.0)
    gx, gy = gu * scale, gv * scale
    if yaw:
        gx, gy = c * gx - s * gy, s * gx + c * gy
    return rho - inflate, np.stack([gx, gy], axis=-1)


def point_distance(x: float, y: float, sdf: FloatArray, origin: tuple[float, float],
                   resolution: float, cs: tuple[float, float] | None
                   ) -> tuple[float, float, float]:
    """`grid_distance` at one point (x, y) in Python floats: ρ and the unit gradient, bit
    for bit the same numbers (the same IEEE operations in the same order; np.hypot, as
    math.hypot rounds differently), several times faster than numpy on one point. `cs`:
    (cos, sin) of the grid's yaw as `grid_distance` computes them, or None for no yaw."""
    px, py = x - origin[0], y - origin[1]
    if cs is not None:
        c, s = cs
        px, py = c * px + s * py, -s * px + c * py
    h, w = sdf.shape
    u = px / resolution - 0.5
    v = py / resolution - 0.5
    # np.clip's rule (max with the lower bound, then min with the upper; NaN stays NaN)
    if not u > 0.0 and u == u:
        u = 0.0
    if not u < w - 1.0 and u == u:
        u = w - 1.0
    if not v > 0.0 and v == v:
        v = 0.0
    if not v < h - 1.0 and v == v:
        v = h - 1.0
    i0 = min(int(u), max(w - 2, 0))
    j0 = min(int(v), max(h - 2, 0))
    fu, fv = u - i0, v - j0
    i1, j1 = min(i0 + 1, w - 1), min(j0 + 1, h - 1)
    d00, d10 = sdf.item(j0, i0), sdf.item(j0, i1)
    d01, d11 = sdf.item(j1, i0), sdf.item(j1, i1)
    a = d00 + fu * (d10 - d00)
    b = d01 + fu * (d11 - d01)
    rho = a + fv * (b - a)
    gu = (1.0 - fv) * (d10 - d00) + fv * (d11 - d01)
    gv = b - a
    norm = float(np.hypot(gu, gv))
    scale = 1.0 / (norm if norm > 0.0 else 1.0)
    gx, gy = gu * scale, gv * scale
    if cs is not None:
        gx, gy = c * gx - s * gy, s * gx + c * gy
    return rho, gx, gy


# marching squares: the case (corners below the level: 1 at (i, j), 2 at (i+1, j), 4 at
# (i+1, j+1), 8 at (i, j+1)) -> the pairs of cell edges the level crosses (0 bottom,
# 1 right, 2 top, 3 left); the saddles 5 and 10 by whether the cell's mean is below
_ISO_PAIRS: dict[tuple[int, bool | None], tuple[tuple[int, int], ...]] = {
    (1, None): ((3, 0),), (2, None): ((0, 1),), (3, None): ((3, 1),), (4, None): ((1, 2),),
    (6, None): ((0, 2),), (7, None): ((3, 2),), (8, None): ((2, 3),), (9, None): ((0, 2),),
    (11, None): ((1, 2),), (12, None): ((3, 1),), (13, None): ((0, 1),),
    (14, None): ((3, 0),),
    (5, True): ((0, 1), (2, 3)), (5, False): ((3, 0), (1, 2)),
    (10, True): ((3, 0), (1, 2)), (10, False): ((0, 1), (2, 3)),
}


def iso_segments(field: FloatArray, level: float) -> FloatArray:
    """The level set {field = level} of samples on a unit grid (field[j, i] at (i, j)) as
    line segments (M, 2, 2) in those sample coordinates: marching squares, each crossing
    linear along its cell edge (where the bilinear interpolant crosses the level there
    too), a saddle cell split by the sign of its mean. Sorted, so the same field gives the
    same segments in the same order."""
    f = np.asarray(field, dtype=np.float64) - level
    corners = (f[:-1, :-1], f[:-1, 1:], f[1:, 1:], f[1:, :-1])
    case = sum((c < 0.0).astype(np.int8) << k for k, c in enumerate(corners))
    jj, ii = np.nonzero((case != 0) & (case != 15))
    fa, fb, fc, fd = (c[jj, ii] for c in corners)
    cs = case[jj, ii]
    with np.errstate(invalid="ignore"):
        below = (fa + fb + fc + fd) < 0.0
    i, j = ii.astype(np.float64), jj.astype(np.float64)
    with np.errstate(divide="ignore", invalid="ignore"):
        # where the level crosses each edge (only used on edges whose ends differ in sign)
        ends = (np.stack([i + fa / (fa - fb), j], -1), np.stack([i + 1.0, j + fb / (fb - fc)], -1),
                np.stack([i + fd / (fd - fc), j + 1.0], -1), np.stack([i, j + fa / (fa - fd)], -1))
    out = [np.zeros((0, 2, 2))]
    for (k, centre), pairs in _ISO_PAIRS.items():
        sel = (cs == k) if centre is None else (cs == k) & (below == centre)
        for e0, e1 in pairs:
            out.append(np.stack([ends[e0][sel], ends[e1][sel]], axis=1))
    seg = np.concatenate(out)
    seg = seg[np.any(seg[:, 0] != seg[:, 1], axis=-1)]  # a level through a sample: no pieces
    return seg[np.lexsort((seg[:, 1, 1], seg[:, 1, 0], seg[:, 0, 1], seg[:, 0, 0]))]


@register_shape("map")
class Grid(Shape):
    """An occupancy-grid map as one obstacle whose reference point is the world origin: ρ
    and ∂ρ/∂X from its signed distance field (module docstring). `sdf` (H, W), `origin`,
    `resolution` in scenario units; `scale` (E,) or None: the force-law factor per episode
    (the field is kept once, the query scaled)."""

    # the bilinear interpolant's slope along each axis is at most 1 (neighbouring centres of
    # the distance field differ by at most a cell), so |∇ρ| ≤ √2 < 1.5
    lipschitz = 1.5
    backdrop = True  # the world the paths run in: drawn under them, the view follows them

    __slots__ = ("_cs", "_memo", "_one", "_origin", "cells", "origin", "resolution", "scale", "sdf",
                 "yaw")

    def __init__(self, sdf: FloatArray, origin: ArrayLike, resolution: float, yaw: float,
                 cells: NDArray[np.int8], scale: FloatArray | None = None) -> None:
        self.sdf, self.resolution, self.yaw, self.cells = sdf, resolution, yaw, cells
        self.origin = np.asarray(origin, dtype=np.float64)
        self.scale = scale
        # for one point in Python floats: the origin, (cos, sin) of the yaw as numpy has them
        self._origin = (float(self.origin[0]), float(self.origin[1]))
        self._cs = (float(np.cos(yaw)), float(np.sin(yaw))) if yaw else None
        # the factor as a Python float where there is one factor for all queries
        self._one = (1.0 if scale is None else float(np.reshape(scale, -1)[0])
                     if np.size(scale) == 1 else None)
        # the last query's ρ·factor and gradient: a planner asks for ρ and then for the
        # bearing at the same position (keyed by the query's bytes: a hit is the same answer)
        self._memo: tuple[bytes, tuple[int, ...], FloatArray, FloatArray] | None = None

    @classmethod
    def from_cells(cls, cells: NDArray[np.int8], resolution: float, origin: ArrayLike,
                   yaw: float = 0.0, unknown_occupied: bool = True) -> Grid:
        """A map from ROS OccupancyGrid values (rows bottom-up; 100 occupied, −1 unknown),
        lengths in scenario units. Cells of value 100, and unknown ones when
        `unknown_occupied`, are obstacles; the grid is padded with one ring of cells of the
        unknown kind, so what lies beyond the map is what an unknown cell is."""
        occ = cells == 100
        if unknown_occupied:
            occ = occ | (cells < 0)
        padded = np.pad(occ, 1, constant_values=unknown_occupied)
        c, s = np.cos(yaw), np.sin(yaw)
        shift = np.array([c * -resolution - s * -resolution, s * -resolution + c * -resolution])
        return cls(signed_distance(padded, resolution), np.asarray(origin, float) + shift,
                   resolution, yaw, cells)

    def _at(self, rel: FloatArray, inflate: ArrayLike) -> tuple[FloatArray, FloatArray]:
        """ρ (..., 1) and ∂ρ/∂X (..., 1, 2) at rel (..., 1, 2): the field is in scenario
        units, so the query is divided by the episode's factor and ρ multiplied by it."""
        key, memo = rel.tobytes(), self._memo
        if memo is not None and memo[0] == key and memo[1] == rel.shape:
            return memo[2] - _inflate(inflate), memo[3]
        sc = self.scale
        if rel.size == 2 and self._one is not None:
            # one robot (every `simulate`): Python floats, the same numbers (point_distance)
            f = self._one
            x, y = rel.item(0), rel.item(1)
            if sc is not None:
                x, y = x / f, y / f
            r, gx, gy = point_distance(x, y, self.sdf, self._origin, self.resolution,
                                       self._cs)
            rho_f = np.array([r * f])
            n_hat = np.array([[gx, gy]])
            if rel.ndim != 2:
                rho_f, n_hat = rho_f.reshape(rel.shape[:-1]), n_hat.reshape(rel.shape)
        else:
            if sc is None:
                pts, f = rel, 1.0
            elif np.ndim(sc) == 0:
                pts, f = rel / sc, sc
            else:
                pts, f = rel / sc[..., None, None], sc[..., None]
            rho, n_hat = grid_distance(pts, self.sdf, self.origin, self.resolution,
                                       self.yaw)
            rho_f = rho * f
        self._memo = (key, rel.shape, rho_f, n_hat)
        return rho_f - _inflate(inflate), n_hat

    def clearance(self, rel, inflate=0.0):  # type: ignore[no-untyped-def]
        rho, n_hat = self._at(rel, inflate)
        return rho, n_hat

    def gradient(self, rel, partial):  # type: ignore[no-untyped-def]
        return partial

    def bearing(self, rel: FloatArray) -> FloatArray:
        _, n_hat = self._at(rel, 0.0)
        return -n_hat

    def _breaks(self, rel: FloatArray, disp: FloatArray) -> FloatArray:
        """The fractions s (m, ...) of the step, sorted from 0 to 1, at which the path
        rel + s·disp crosses a row or column of the field's cell centres (or its clamped
        rim): between two of them ρ is one quadratic in s (bilinear in one cell, or linear
        beyond the rim)."""
        sc = self.scale
        f = 1.0 if sc is None else sc if np.ndim(sc) == 0 else sc[..., None, None]
        p0, d = rel / f - self.origin, disp / f
        if self._cs is not None:
            c, s = self._cs
            p0 = np.stack([c * p0[..., 0] + s * p0[..., 1], -s * p0[..., 0] + c * p0[..., 1]],
                          axis=-1)
            d = np.stack([c * d[..., 0] + s * d[..., 1], -s * d[..., 0] + c * d[..., 1]],
                         axis=-1)
        h, w = self.sdf.shape
        cuts = [np.zeros((1, *rel.shape[:-1])), np.ones((1, *rel.shape[:-1]))]
        for axis, size in ((0, w), (1, h)):
            u0 = p0[..., axis] / self.resolution - 0.5
            du = d[..., axis] / self.resolution
            lo, hi = np.minimum(u0, u0 + du), np.maximum(u0, u0 + du)
            first = np.maximum(np.floor(lo) + 1.0, 0.0)  # the integers strictly inside
            last = np.minimum(np.ceil(hi) - 1.0, size - 1.0)
            count = int(np.max(last - first + 1.0, initial=0.0)) if np.isfinite(
                last - first).all() else 0
            if count <= 0:
                continue
            k = first[None] + np.arange(count).reshape((-1,) + (1,) * first.ndim)
            with np.errstate(divide="ignore", invalid="ignore"):
                at = (k - u0[None]) / du[None]
            cuts.append(np.where((k <= last[None]) & (du[None] != 0.0), at, 1.0))
        return np.sort(np.clip(np.concatenate(cuts), 0.0, 1.0), axis=0)

    def _pieces(self, rel: FloatArray, disp: FloatArray, inflate: ArrayLike,
                coefficients: bool = False) -> tuple[FloatArray, ...]:
        """Per piece between breaks (m − 1, ...): its ends a, b, ρ there, and the smallest
        ρ inside it with where (the quadratic's vertex, from ρ at a, the middle and b,
        evaluated on the field; ρ at a where the minimum is at an end), and with
        `coefficients` the quadratic's lin and curv (ρ = ρ_a + lin·t + curv·t², t in [0, 1]
        across the piece)."""
        s = self._breaks(rel, disp)
        a, b = s[:-1], s[1:]

        def at(t: FloatArray) -> FloatArray:
            return self._at(rel[None] + t[..., None] * disp[None], inflate)[0]

        m = len(s)
        both = at(np.concatenate([s, 0.5 * (a + b)]))  # one lookup for ends and middles
        ra, rb, rm = both[: m - 1], both[1:m], both[m:]
        curv = 2.0 * (ra - 2.0 * rm + rb)  # ρ = ra + lin·t + curv·t², t in [0, 1]
        lin = rb - ra - curv
        with np.errstate(divide="ignore", invalid="ignore"):
            t = -lin / (2.0 * curv)
        inner = (curv > 0.0) & (t > 0.0) & (t < 1.0)
        sv = np.where(inner, a + np.where(inner, t, 0.0) * (b - a), a)
        rv = np.where(inner, at(sv), ra)
        return (a, b, ra, rb, sv, rv, lin, curv) if coefficients else (a, b, ra, rb, sv, rv)

    def swept_gap(self, rel, disp, inflate=0.0, ends=None):  # type: ignore[no-untyped-def]
        """The smallest ρ along the step and where: exact (to rounding) for the bilinear
        field, which is one quadratic in s between the cell-centre lines the path crosses
        (its minimum at a piece's end or vertex; the ends are in the one field lookup of
        every piece's ends and middles, so `ends` are not needed)."""
        a, b, ra, rb, sv, rv = self._pieces(rel, disp, inflate)
        cand = np.concatenate([ra, rv, rb[-1:]])
        where = np.concatenate([a, sv, b[-1:]])
        j = np.argmin(cand, axis=0)
        return (np.take_along_axis(cand, j[None], axis=0)[0],
                np.take_along_axis(where, j[None], axis=0)[0])

    def first_contact(self, rel, disp, inflate=0.0):  # type: ignore[no-untyped-def]
        """The first fraction of the step with ρ ≤ 0: in the first piece (`swept_gap`) that
        reaches 0, ρ falls monotonically from its start to its vertex or end, so it crosses
        0 once there: the quadratic's root, bracketed on the field within 1e-7 of the piece
        and bisected (the whole piece where that bracket fails); 0 if touching at the
        start, 1 if never."""
        a, b, ra, rb, sv, rv, lin, curv = self._pieces(rel, disp, inflate, coefficients=True)
        hit = (rv <= 0.0) | (rb <= 0.0)
        first = np.argmax(hit, axis=0)[None]

        def pick(x: FloatArray) -> FloatArray:
            return np.take_along_axis(x, first, axis=0)[0]

        a0, span, r0, c1, c2 = pick(a), pick(b) - pick(a), pick(ra), pick(lin), pick(curv)
        end = np.where(pick(rv) <= 0.0, pick(sv), pick(b))
        with np.errstate(divide="ignore", invalid="ignore", over="ignore"):
            # the smaller root of r0 + c1·t + c2·t² in [0, t_end] (stable form)
            root = np.sqrt(np.maximum(c1 * c1 - 4.0 * c2 * r0, 0.0))
            q = -0.5 * (c1 + np.copysign(root, c1))
            t_end = (end - a0) / span
            cands = np.stack([q / c2, r0 / q, -r0 / c1])
            cands = np.where((cands >= 0.0) & (cands <= t_end) & np.isfinite(cands), cands,
                             np.inf)
            guess = a0 + np.min(cands, axis=0) * span
        near = np.isfinite(guess)
        width = 1e-7 * span + 1e-300
        lo = np.where(near, np.maximum(guess - width, a0), a0)
        hi = np.where(near, np.minimum(guess + width, end), end)
        r, _ = self._at(rel[None] + np.stack([lo, hi])[..., None] * disp[None], inflate)
        bracketed = (r[0] > 0.0) & (r[1] <= 0.0)
        lo, hi = np.where(bracketed, lo, a0), np.where(bracketed, hi, end)
        for _ in range(30):
            mid = 0.5 * (lo + hi)
            r, _ = self._at(rel + mid[..., None] * disp, inflate)
            lo, hi = np.where(r > 0.0, mid, lo), np.where(r > 0.0, hi, mid)
        touching = ra[0] <= 0.0
        return np.where(touching, 0.0, np.where(hit.any(axis=0), hi, 1.0))

    def reach(self) -> FloatArray:
        h, w = self.sdf.shape
        corners = self.origin + np.array([[0, 0], [w, 0], [0, h], [w, h]]) * self.resolution
        return np.array([np.hypot(corners[:, 0], corners[:, 1]).max()])

    def take(self, index):  # type: ignore[no-untyped-def]
        picked = np.atleast_1d(index).tolist()
        if not picked:  # none of the obstacles (a planner's nearby subset): no bodies
            from .disc import Disc

            return Disc(np.zeros(0))
        if picked != [0] and picked != [True]:
            raise IndexError(index)
        return self

    def scaled(self, factor):  # type: ignore[no-untyped-def]
        f = np.asarray(factor, dtype=np.float64)
        scale = f if self.scale is None else self.scale * f
        return Grid(self.sdf, self.origin, self.resolution, self.yaw, self.cells, scale)

    def take_episodes(self, keep):  # type: ignore[no-untyped-def]
        # an integer `keep` drops the episode axis (one episode), as for the other shapes
        return Grid(self.sdf, self.origin, self.resolution, self.yaw, self.cells,
                    None if self.scale is None else self.scale[keep])

    @classmethod
    def stack_episodes(cls, shapes):  # type: ignore[no-untyped-def]
        first = shapes[0]
        if any(s.sdf is not first.sdf for s in shapes):
            raise ValueError("episodes advanced together must share their map")
        return first

    @classmethod
    def stack(cls, shapes):  # type: ignore[no-untyped-def]
        if len(shapes) != 1:
            raise ValueError("a scenario has at most one map")
        return shapes[0]

    def scene_primitives(self, i, at, influence, body_rgba, influence_rgba):  # type: ignore[no-untyped-def]
        return {}  # the log publishes the map once: a Grid on /map, `influence_outline`

    def influence_outline(self, influence: float) -> FloatArray:
        """The boundary of the map's influence region {ρ ≤ ρ0} (robot radius 0, as for the
        other shapes' outlines) as line segments (M, 2, 2) in world coordinates (scenario
        units): the ρ0 level set of the distance field (`iso_segments` on its cell
        centres), a Foxglove LINE_LIST. Nothing for a map without an occupied cell."""
        if not np.isfinite(self.sdf).all():
            return np.zeros((0, 2, 2))
        seg = (iso_segments(self.sdf, influence) + 0.5) * self.resolution
        if self._cs is not None:
            c, s = self._cs
            seg = np.stack([c * seg[..., 0] - s * seg[..., 1],
                            s * seg[..., 0] + c * seg[..., 1]], axis=-1)
        return seg + self.origin

    def draw(self, ax, i, centre, influence, colour, *, alpha=1.0, zorder=2.0):  # type: ignore[no-untyped-def]
        """The occupancy under everything: occupied dark, unknown light grey, free white."""
        from matplotlib.transforms import Affine2D

        h, w = self.cells.shape
        rgba = np.ones((h, w, 4))
        rgba[self.cells == 100, :3] = 0.25
        rgba[self.cells < 0, :3] = 0.82
        rgba[..., 3] = np.where(self.cells == 0, 0.0, alpha)
        x0, y0 = self.cells_origin()
        ext = (x0, x0 + w * self.resolution, y0, y0 + h * self.resolution)
        im = ax.imshow(rgba, origin="lower", extent=ext, interpolation="nearest", zorder=0.5)
        if self.yaw:
            im.set_transform(Affine2D().rotate_around(x0, y0, self.yaw) + ax.transData)
        return [im]

    def cells_origin(self) -> FloatArray:
        """The lower-left corner of cell (0, 0) of `cells` (the field has one more ring)."""
        c, s = np.cos(self.yaw), np.sin(self.yaw)
        r = self.resolution
        return self.origin + np.array([c * r - s * r, s * r + c * r])
