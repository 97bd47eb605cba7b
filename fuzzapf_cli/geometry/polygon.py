"""Straight-edged obstacles: segments (walls), polylines and polygons (convex or concave,
rectangles among them), as pure vectorized functions of their edges (docs/model.md,
"Shapes").

k obstacles are given as edge arrays in their own frame (relative to each obstacle's
reference point): `a`, `b` (k, E, 2) the end points of each edge, shorter lists padded
with zero-length edges at the outline's last vertex (they change no minimum and cross no
ray), and `closed` (k,) whether the edges bound an interior (polygons) or not (segments,
polylines). The computations run on them prepared once (`Edges`) in planes: an x and a y
array (..., k, E) side by side along a leading axis of 2, so that one numpy call handles
both coordinates of every edge of every obstacle (the cost of a step is the number of
calls, not their size) — each value still computed by the same IEEE operations as the
plain per-coordinate formulas (no fused multiply-add), so results do not depend on how.

* ρ: the distance to the nearest boundary point, negative inside a closed polygon (even-odd
  rule, so concave and even self-crossing outlines have a definite inside);
* ∂ρ/∂X: the unit vector from that nearest point toward the robot (outward inside too,
  where it points to the boundary): the direction in which ρ grows;
* swept contact: the robot centre moves from `rel` to `rel + disp` in a straight line (the
  obstacle only translates); the closest approach to the edges is the segment–segment
  distance, and first contact the entry into the edges' capsules of radius R (closed form).
"""

from __future__ import annotations

import math
from collections.abc import Sequence
from typing import Any

import numpy as np
from numpy.typing import ArrayLike, NDArray

from .base import FloatArray, Shape, _collapse, _inflate, register_shape

BoolArray = NDArray[np.bool_]

_TINY = float(np.finfo(np.float64).tiny)

# np.clip's ufunc without the Python wrapper around it (a third of its cost here)
_clip = getattr(getattr(np, "_core", None), "umath", np).clip


def edges_of(vertices: list[FloatArray], closed: list[bool]) -> tuple[FloatArray, FloatArray]:
    """Edge arrays (k, E, 2) for k vertex lists (each (n, 2), n ≥ 2): consecutive vertices,
    plus last → first for a closed outline; padded with zero-length edges at the last
    edge's end, so that the start points and the last end are every vertex (`Edges` computes
    with copies of the last edge in their place, `_repeat_pads`)."""
    starts, ends = [], []
    for v, c in zip(vertices, closed, strict=True):
        v = np.asarray(v, dtype=np.float64)
        nxt = np.roll(v, -1, axis=0) if c else v[1:]
        starts.append(v if c else v[:-1])
        ends.append(nxt)
    e = max(len(s) for s in starts)
    a = np.empty((len(starts), e, 2))
    b = np.empty((len(starts), e, 2))
    for i, (s, t) in enumerate(zip(starts, ends, strict=True)):
        a[i, : len(s)], b[i, : len(t)] = s, t
        a[i, len(s):], b[i, len(t):] = t[-1], t[-1]  # zero length: never crosses a ray
    return a, b


def _dot(p: FloatArray, q: FloatArray) -> FloatArray:
    return p[..., 0] * q[..., 0] + p[..., 1] * q[..., 1]


def _cross(p: FloatArray, q: FloatArray) -> FloatArray:
    return p[..., 0] * q[..., 1] - p[..., 1] * q[..., 0]


def _front(x: NDArray[Any]) -> NDArray[Any]:
    """The last axis moved to the front (a view; np.moveaxis, without its checks)."""
    return x.transpose((x.ndim - 1, *range(x.ndim - 1)))


def _back(x: NDArray[Any]) -> NDArray[Any]:
    """The first axis moved to the end (a view)."""
    return x.transpose((*range(1, x.ndim), 0))


def _planes(p: FloatArray, ed: Edges) -> FloatArray:
    """Points (..., 2) as planes (2, ..., 1) (a view, one more axis for the edges), with as
    many axes as `ed`'s planes broadcast against (see `Edges.like`)."""
    out = _front(p)[..., None]
    extra = ed.a.ndim - out.ndim
    return out.reshape((2,) + (1,) * extra + out.shape[1:]) if extra > 0 else out


class Edges:
    """Edge data of k outlines prepared once, in planes (2, ..., k, E) (x then y): start
    points `a`, edge vectors `e`, `ee` = |e|² floored at the smallest normal float (so a
    zero-length edge projects to its start), `ce` = e/|e|² (p's projection parameter on an
    edge is (p − a)·ce, 0 at a, 1 at b, for `first_contact`), `n` the unit normals (NaN for
    zero-length edges, which have no line), the vertices `v` (2, ..., k, E + 1) (the start
    points and the last end point), `by` for the even-odd test, `closed`, per outline a
    bound `inner` on how far inside a point can be from the edges, and `real` (..., k, E):
    the edges that are not copies padding a shorter outline (`_repeat_pads`)."""

    __slots__ = ("a", "a4", "any_closed", "by", "c4", "ce", "closed", "e", "ee", "es", "inner",
                 "lead", "n", "real", "rows", "spread", "v")

    def like(self, p: FloatArray, *planes: FloatArray) -> tuple[FloatArray, ...]:
        """`planes` (each (2, ..., E')) with as many axes as points `p` (2, ..., 1) from
        `_planes`: the plane axis stays first, so ones go in after it."""
        extra = p.ndim - self.a.ndim
        if extra <= 0:
            return planes
        return tuple(x.reshape(x.shape[:1] + (1,) * extra + x.shape[1:]) for x in planes)

    def __init__(self, a: FloatArray, b: FloatArray, closed: BoolArray) -> None:
        a = np.asarray(a, dtype=np.float64)
        b = np.asarray(b, dtype=np.float64)
        a, b, self.real = _repeat_pads(a, b)
        e = b - a
        self.a = np.ascontiguousarray(np.moveaxis(a, -1, 0))
        self.e = np.ascontiguousarray(np.moveaxis(e, -1, 0))
        ex, ey = self.e
        raw = ex * ex + ey * ey
        self.ee = np.maximum(raw, _TINY)
        self.ce = self.e / self.ee
        self.es = np.ascontiguousarray(self.e[::-1])  # (ey, ex): cross products in planes
        with np.errstate(divide="ignore", invalid="ignore"):
            length = np.where(raw > 0.0, np.sqrt(raw), np.nan)
            self.n = np.stack([-ey / length, ex / length])
        # `closest` in four planes (x, x, y, y): the start points and e/|e|², so that one
        # product and one sum of halves give t in both planes of t·e, and [1:3] is (x, y)
        self.a4 = np.ascontiguousarray(self.a[[0, 0, 1, 1]])
        self.c4 = np.ascontiguousarray(self.ce[[0, 0, 1, 1]])
        self.v = np.concatenate([self.a, np.moveaxis(b[..., -1:, :], -1, 0)], axis=-1)
        self.by = np.ascontiguousarray(b[..., 1])
        self.closed = np.asarray(closed, dtype=bool)
        self.any_closed = bool(self.closed.any())
        # for `closest` with one point per outline: where each plane entry of every edge
        # finds its coordinate in the points' flat array, and each row's first flat index
        self.lead = a.shape[:-2]  # (..., k)
        count, width = int(np.prod(self.lead)), a.shape[-2]
        point = np.repeat(np.arange(count, dtype=np.intp) * 2, width).reshape(a.shape[:-1])
        self.spread = np.stack([point, point, point + 1, point + 1])
        self.rows = _row_starts(self.lead, width)
        # A point inside an outline (even-odd) at distance d from its edges is the centre of
        # a disc of radius d inside it, so 2d <= the bounding box's smaller side; the margin
        # covers the even-odd test's rounding (relative to the coordinates).
        ends = np.concatenate([a, b], axis=-2)
        lo, hi = ends.min(axis=-2), ends.max(axis=-2)
        size = np.minimum(hi[..., 0] - lo[..., 0], hi[..., 1] - lo[..., 1])
        scale = np.abs(ends).max(axis=(-2, -1))
        self.inner = np.where(self.closed, 0.5 * size + 1e-9 * (1.0 + scale), -np.inf)


def _repeat_pads(a: FloatArray, b: FloatArray) -> tuple[FloatArray, FloatArray, BoolArray]:
    """The edges (..., k, E, 2) with the zero-length edges that pad a shorter outline (those
    after its last edge of nonzero length) replaced by copies of that edge, and the mask
    (..., k, E) of the edges that are not such copies. A copy computes the same bits as its
    original and comes after it, so every minimum over the edges (the first of equal ones)
    is the outline's own, padded or not; the even-odd test counts the originals only."""
    zero = (a == b).all(axis=-1)
    width = a.shape[-2]
    if not width or not zero[..., -1].any():
        return a, b, np.ones(zero.shape, dtype=bool)
    last = width - 1 - np.argmin(zero[..., ::-1], axis=-1)  # all zero-length: none padded
    src = np.minimum(np.arange(width), last[..., None])
    pick = np.broadcast_to(src[..., None], a.shape)
    return (np.take_along_axis(a, pick, axis=-2), np.take_along_axis(b, pick, axis=-2),
            np.arange(width) <= last[..., None])


_ROWS: dict[tuple[tuple[int, ...], int], NDArray[np.intp]] = {}


def _row_starts(shape: tuple[int, ...], e: int) -> NDArray[np.intp]:
    """The flat index of each row's first element, rows of e elements in an array of
    `shape` + (e,) (cached per shape)."""
    got = _ROWS.get((shape, e))
    if got is None:
        if len(_ROWS) > 64:  # batches of many sizes: keep the cache small
            _ROWS.clear()
        got = _ROWS[(shape, e)] = (np.arange(int(np.prod(shape)), dtype=np.intp)
                                   * e).reshape(shape)
    return got


def _argmin(values: FloatArray) -> NDArray[np.intp]:
    """The flat index of each row's smallest value (the first of equal ones) in `values`
    (..., E)."""
    flat = values.argmin(axis=-1)
    flat += _row_starts(flat.shape, values.shape[-1])
    return flat


class Nearest:
    """What `closest` found: `dist` (..., k) to the nearest boundary point, `inside` (..., k)
    or None when no point can be inside, and `off()` = rel − that point (..., k, 2)
    (`off_planes()` the same as planes (2, ..., k))."""

    __slots__ = ("_off", "dist", "inside")

    def __init__(self, dist: FloatArray, inside: BoolArray | None, off: FloatArray) -> None:
        self.dist, self.inside, self._off = dist, inside, off

    def off_planes(self) -> FloatArray:
        return self._off

    def off(self) -> FloatArray:
        return _back(self._off)

    def signed(self) -> FloatArray:
        """ρ before the robot's radius: the distance, negative inside."""
        return self.dist if self.inside is None else np.where(self.inside, -self.dist,
                                                              self.dist)


#: edge entries (points × edges) per block of a large batch: its temporaries stay in cache
#: (2,000 robot positions × 80 edges: about 3× faster than in one pass, measured)
BLOCK = 20_000
#: one point per outline goes to its edges by a gather: up to this many edge entries in four
#: planes (fewest calls: one robot, 80 edges 5.6 µs against 6.3 in two planes and 7.5
#: broadcast), up to 2 × BLOCK in two (10 episodes × 80 edges 12.3 µs against 14.6 and
#: 14.0), beyond that broadcast in blocks (measured)
SPREAD = 512


def closest(rel: FloatArray, ed: Edges) -> Nearest:
    """The nearest boundary point of each outline to rel (..., k, 2): every edge of every
    obstacle in one batch (w = p − a, the projection t = w·e/|e|² clamped to [0, 1], the
    offset d = w − t·e), the nearest (smallest |d|², the first of equal ones) picked by
    flat index, and the even-odd inside test only where a point can be inside
    (`Edges.inner`, exact). A large batch goes in blocks of rows along its first axis (the
    same numbers: every element sees the same operations whatever the path)."""
    size = rel.size // 2 * ed.a.shape[-1]
    if rel.shape[:-1] != ed.lead or size > 2 * BLOCK:
        sel = _blocks(rel, ed, size)
    elif size <= SPREAD:  # one point per outline: a gather
        sel = _spread(rel.take(ed.spread), ed)  # (4, ..., k, E): x, x, y, y
    else:
        sel = _two(rel.take(ed.spread[::2]), ed.a, ed.ce, ed.e, ed.rows)  # x, y
    dist = np.sqrt(sel[2])
    ins = None
    if ed.any_closed:
        maybe = dist <= ed.inner
        if np.count_nonzero(maybe):
            ins = _even_odd(rel[..., 0:1], rel[..., 1:2], ed) & maybe
    return Nearest(dist, ins, sel[:2])


def _blocks(rel: FloatArray, ed: Edges, size: int) -> FloatArray:
    """`_broadcast` over blocks of rel's first axis when the batch is large: the edges'
    own first axis goes with it when they have one (episodes in lockstep), else they are
    broadcast (a record's rows against one set of edges)."""
    lead = ed.lead
    own = rel.ndim - 1 == len(lead) and lead[:1] == rel.shape[:1] and lead[:1] != (1,)
    rows = rel.shape[0] if own or rel.ndim - 1 > len(lead) or lead[:1] == (1,) else 1
    if rows < 2 or size <= 2 * BLOCK:
        return _broadcast(rel, ed.a, ed.ce, ed.e)
    step = max(1, BLOCK * rows // size)
    return np.concatenate([
        _broadcast(rel[i:i + step], *((x[:, i:i + step] for x in (ed.a, ed.ce, ed.e)) if own
                                      else (ed.a, ed.ce, ed.e)))
        for i in range(0, rows, step)], axis=1)


def _broadcast(rel: FloatArray, a: FloatArray, ce: FloatArray, e: FloatArray) -> FloatArray:
    """(dx, dy, |d|²) of each outline's nearest edge (3, ..., k) for points rel (..., k, 2)
    in two planes against edge planes (2, ..., k, E) broadcast with them (the same
    operations on every element as `_spread`'s four planes, so the same bits)."""
    p = _front(rel)[..., None]  # (2, ..., k, 1)
    extra = p.ndim - a.ndim
    if extra > 0:  # the points have axes of their own: ones after the edges' plane axis
        a, ce, e = (x.reshape(x.shape[:1] + (1,) * extra + x.shape[1:]) for x in (a, ce, e))
    elif extra < 0:
        p = p.reshape((2,) + (1,) * -extra + p.shape[1:])
    return _two(p, a, ce, e, None)


def _two(p: FloatArray, a: FloatArray, ce: FloatArray, e: FloatArray,
         rows: NDArray[np.intp] | None) -> FloatArray:
    """(dx, dy, |d|²) of the nearest edges (3, ..., k) for points p in two planes (2, ...,
    k, 1 or E) against edge planes broadcast with them; `rows` the flat index of each row's
    first edge when p has the edges' shape (a gather), else None."""
    w = p - a
    m = w * ce
    t = m[0] + m[1]  # w·e/|e|²
    _clip(t, 0.0, 1.0, out=t)
    out = np.empty((3, *w.shape[1:]))  # dx, dy, |d|²
    d = np.subtract(w, np.multiply(t, e, out=m), out=out[:2])  # w − t·e
    sq = np.multiply(d, d, out=m)
    d2 = np.add(sq[0], sq[1], out=out[2])
    if rows is None:
        flat = _argmin(d2)
    else:
        flat = d2.argmin(axis=-1)
        flat += rows
    return out.reshape(3, -1).take(flat, axis=1)


def _spread(p: FloatArray, ed: Edges) -> FloatArray:
    """(dx, dy, |d|²) of each outline's nearest edge (3, ..., k) for one point per outline
    spread to its edges in four planes (x, x, y, y) against `Edges.a4`, `Edges.c4`: one
    product and one sum of halves give t in both planes of t·e, with no broadcast (which
    costs a small batch a third more per call), and one gather takes all three."""
    w = p - ed.a4  # wx, wx, wy, wy
    m = w * ed.c4
    t = m[:2] + m[2:]  # t = w·e/|e|² in both planes
    _clip(t, 0.0, 1.0, out=t)
    t *= ed.e  # t·e
    d = np.subtract(w[1:3], t, out=m[:2])  # (wx, wy) − t·e
    sq = np.multiply(d, d, out=t)
    d2 = np.add(sq[0], sq[1], out=m[2])  # m[:3] is dx, dy, |d|²
    flat = d2.argmin(axis=-1)
    flat += ed.rows
    return m[:3].reshape(3, -1).take(flat, axis=1)


def _even_odd(px: FloatArray, py: FloatArray, ed: Edges) -> BoolArray:
    """The even-odd crossing test of points (px, py) (..., k, 1) against the outlines,
    ignoring `closed` (the caller masks open outlines)."""
    ax, ay = ed.a
    ex, ey = ed.e
    straddle = ((ay > py) != (ed.by > py)) & ed.real  # a padding copy is not counted
    # x of the edge at the point's height; the division is safe where the edge straddles
    dy = np.where(straddle, ey, 1.0)  # ey = by − ay
    x_at = ax + (py - ay) * ex / dy
    return np.count_nonzero(straddle & (px < x_at), axis=-1) % 2 == 1


def _edge_axis(r: FloatArray | float) -> FloatArray | float:
    """A radius broadcast against (..., k) with one more axis for the edges."""
    return np.asarray(r, dtype=np.float64)[..., None] if np.ndim(r) else r


def swept_gap(rel: FloatArray, disp: FloatArray, ed: Edges, inflate: float | FloatArray = 0.0,
              ends: tuple[FloatArray, FloatArray] | None = None
              ) -> tuple[FloatArray, FloatArray]:
    """Smallest ρ (..., k) while rel moves to rel + disp, and when (fraction of the step).

    The segment–segment distance between the path and the edges, minimised over edges, is
    the least of: the distances of the path's two ends to the edges (ρ at both ends,
    `ends` = (ρ(rel), ρ(rel + disp)) minus `inflate` when the caller has them), the
    distances of the vertices to the path, and 0 where the path crosses an edge. Exact
    while the path stays outside (it cannot enter an outline without crossing an edge); a
    path that crosses an edge gets −inflate, one with an end inside a closed outline that
    end's (negative) ρ: then the sign (contact) is right and the depth an upper bound."""
    rel = _collapse(rel)  # DWA's samples all start where the robot is
    if ends is None:
        ends = (closest(rel, ed).signed() - inflate,
                closest(rel + disp, ed).signed() - inflate)
    blocks = _row_blocks(rel, disp, ed)
    if blocks is not None:  # a large batch: in blocks of rows whose temporaries stay in cache
        n = disp.ndim - 1  # the rank of (..., k)
        parts = [_swept(_rows(rel, sl, n + 1), _rows(disp, sl, n + 1), ed,
                        _rows(inflate, sl, n), (_rows(ends[0], sl, n), _rows(ends[1], sl, n)))
                 for sl in blocks]
        return (np.concatenate([g for g, _ in parts]),
                np.concatenate([f for _, f in parts]))
    return _swept(rel, disp, ed, inflate, ends)


def _row_blocks(rel: FloatArray, disp: FloatArray, ed: Edges) -> list[slice] | None:
    """Slices of the first axis of a large batch of steps (rel, disp broadcast to
    (n, ..., k, 2)) for `swept_gap` and `first_contact`, or None: a small batch, or edges
    with that axis of their own (episodes in lockstep: they would be cut too)."""
    size = max(rel.size, disp.size) // 2 * (ed.a.shape[-1] + 1)
    if size <= 2 * BLOCK:  # (the one-step case: nothing more to look at)
        return None
    shape = np.broadcast_shapes(rel.shape, disp.shape)
    size = math.prod(shape[:-1]) * (ed.a.shape[-1] + 1)
    if len(shape) - 1 <= len(ed.lead) and ed.lead[:1] != (1,):
        return None
    n = shape[0]
    step = max(1, BLOCK * n // size)
    return [slice(i, i + step) for i in range(0, n, step)]


def _rows(x: Any, sl: slice, rank: int) -> Any:
    """Rows `sl` of x when it has the batch's first axis (`rank` axes, the first longer than
    1), else x itself (it broadcasts along that axis)."""
    return x[sl] if np.ndim(x) == rank and np.shape(x)[0] > 1 else x


def _swept(rel: FloatArray, disp: FloatArray, ed: Edges, inflate: float | FloatArray,
           ends: tuple[FloatArray, FloatArray]) -> tuple[FloatArray, FloatArray]:
    """`swept_gap` of one batch, its ends given. Dot and cross products of two points are
    one product of their planes and one sum (or difference) of its halves: the same IEEE
    operations as the per-coordinate formulas, in fewer numpy calls."""
    p0, d = _planes(rel, ed), _planes(disp, ed)
    v, a, e_sw = ed.like(p0, ed.v, ed.a, ed.es)
    dd2 = d * d
    dd = np.maximum(dd2[0] + dd2[1], _TINY)
    # each vertex against the path: the nearest path parameter, clamped, and the distance
    u = v - p0
    ud = u * d
    s = ud[0] + ud[1]
    s /= dd
    _clip(s, 0.0, 1.0, out=s)
    u = u - s * d  # (not in place: a start computed once is smaller than the batch)
    sq = u * u
    d2 = sq[0] + sq[1]
    flat = _argmin(d2)
    vert = np.sqrt(d2.reshape(-1)[flat]) - inflate
    s_vert = s.reshape(-1)[flat]
    # each edge against the path: where they cross (the first crossing)
    w = a - p0
    m = d * e_sw
    denom = m[0] - m[1]  # d × e
    # parallel: NaN, so that neither parameter passes the range tests below
    safe = np.where(np.abs(denom) <= 1e-300, np.nan, denom)
    m = w * e_sw
    s_x = np.divide(m[0] - m[1], safe)  # (a − p0) × e / (d × e); w may be a start's alone
    m = w * d[::-1]
    t_x = np.divide(m[0] - m[1], safe)  # (a − p0) × d / (d × e)
    crosses = (s_x == _clip(s_x, 0.0, 1.0)) & (t_x == _clip(t_x, 0.0, 1.0))
    first = np.where(crosses, s_x, np.inf).min(axis=-1)
    rho0, rho1 = ends
    gap, frac = rho0, np.zeros(np.shape(rho0))
    for cand, at in ((rho1, 1.0), (vert.reshape(np.shape(first)), s_vert.reshape(np.shape(first))),
                     (np.where(first <= 1.0, -inflate, np.inf), first)):
        lower = cand < gap
        gap, frac = np.where(lower, cand, gap), np.where(lower, at, frac)
    return gap, frac


def first_contact(rel: FloatArray, disp: FloatArray, ed: Edges,
                  inflate: float | FloatArray = 0.0) -> FloatArray:
    """The first fraction of the step (..., k) at which ρ = 0: where the moving point enters
    the union of the edges' capsules of radius `inflate` (end circles round the vertices
    and side strips, closed form); 0 if it starts in one — by the same quantities as the
    entry (within `inflate` of an edge's line and its projection on the edge, or of a
    vertex) — or inside a closed outline, 1 if it never touches. `inflate` is a scalar or
    broadcasts against (..., k)."""
    rel = _collapse(rel)
    blocks = _row_blocks(rel, disp, ed)
    if blocks is not None:  # a large batch: in blocks of rows whose temporaries stay in cache
        n = disp.ndim - 1
        return np.concatenate([_contact(_rows(rel, sl, n + 1), _rows(disp, sl, n + 1), ed,
                                        _rows(inflate, sl, n)) for sl in blocks])
    return _contact(rel, disp, ed, inflate)


def _contact(rel: FloatArray, disp: FloatArray, ed: Edges, inflate: float | FloatArray
             ) -> FloatArray:
    """`first_contact` of one batch."""
    r = _edge_axis(inflate)
    p0, d = _planes(rel, ed), _planes(disp, ed)
    v, a = ed.like(p0, ed.v, ed.a)
    dx, dy = d
    wx, wy = p0 - a
    (cx, cy), (nx, ny) = ed.ce, ed.n
    t0, td = wx * cx + wy * cy, dx * cx + dy * cy  # position along each edge, its rate
    h0, hd = wx * nx + wy * ny, dx * nx + dy * ny  # signed distance from its line, its rate
    ah = np.abs(h0)
    # through the long side the start is beyond (|h0| > r): where h = ±r, within the edge
    with np.errstate(divide="ignore", invalid="ignore", over="ignore"):
        s_side = (np.copysign(r, h0) - h0) / hd
        t_at = t0 + s_side * td
    side = (ah > r) & (s_side >= 0.0) & (t_at >= 0.0) & (t_at <= 1.0)
    hits = np.where(side, s_side, np.inf).min(axis=-1)
    # through a vertex's circle: the smaller root of |u + s·d|² = r², u = p0 − vertex
    ux, uy = p0 - v
    dd = dx * dx + dy * dy
    ud = ux * dx + uy * dy
    cc = ux * ux + uy * uy - r * r
    disc = ud * ud - dd * cc
    s_c = (-ud - np.sqrt(np.maximum(disc, 0.0))) / np.maximum(dd, _TINY)
    circle = (disc >= 0.0) & (dd > 0.0) & (s_c >= 0.0)
    hits = np.minimum(hits, np.where(circle, s_c, np.inf).min(axis=-1))
    start = (((ah <= r) & (t0 >= 0.0) & (t0 <= 1.0)).any(axis=-1) | (cc <= 0.0).any(axis=-1)
             | (_even_odd(rel[..., 0:1], rel[..., 1:2], ed) & ed.closed))
    return np.where(start, 0.0, np.minimum(hits, 1.0))


def influence_outline(v: FloatArray, closed: bool, influence: float,
                      arc_step: float = np.pi / 24) -> FloatArray:
    """The boundary of an outline's influence region {ρ ≤ ρ0} outside it, as line segments
    (M, 2, 2) in the outline's frame (a Foxglove LINE_LIST).

    That boundary is made of pieces of the edges' offsets at distance ρ0 (each edge's two
    parallel lines, a circle round each vertex). Along one offset curve a point stops or
    starts being on the boundary only where another edge comes nearer than ρ0, i.e. where
    the curve meets another edge's offset curve (or, on a vertex circle, at the normals of
    its own edges, where it enters their band). So each curve is cut at all of those
    points — every intersection of the lines and circles with each other, in closed form —
    and a piece between two cuts is kept when its middle is at distance ρ0 of the outline
    (`Polygon.clearance`, so inside a closed outline is never kept). Exact whatever the
    outline, also self-crossing ones, whose little cells have boundary stretches shorter
    than any fixed sampling; arcs are drawn as chords of at most `arc_step`."""
    v = np.asarray(v, dtype=np.float64)
    r = float(influence)
    if not (r > 0.0 and np.isfinite(r)):
        return np.zeros((0, 2, 2))
    a, b = edges_of([v], [closed])
    e = b[0] - a[0]
    length = np.hypot(e[:, 0], e[:, 1])
    real = length > 0.0
    nrm = np.stack([-e[real, 1], e[real, 0]], axis=-1) / length[real, None] * r
    p0 = np.concatenate([a[0][real] + nrm, a[0][real] - nrm])  # the offset lines
    d = np.concatenate([e[real], e[real]])
    centres = np.unique(v, axis=0)  # the vertex circles
    body = Polygon.from_vertices(v, closed)
    tol = 1e-9 * (1.0 + r + float(np.abs(v).max()))

    def on(points: FloatArray) -> BoolArray:
        """Where points (n, 2) lie on the boundary: ρ = ρ0 (to rounding)."""
        rho, _ = body.clearance(points[:, None, :])
        return np.abs(rho[:, 0] - r) <= tol

    with np.errstate(divide="ignore", invalid="ignore"):
        # line i meets line j at t_i = ((p0_j − p0_i) × d_j) / (d_i × d_j), s_j likewise
        w = p0[None, :, :] - p0[:, None, :]
        den = _cross(d[:, None, :], d[None, :, :])
        t_ll = _cross(w, d[None, :, :]) / den
        s_ll = _cross(w, d[:, None, :]) / den
        t_ll = np.where((s_ll >= 0.0) & (s_ll <= 1.0), t_ll, np.nan)
        # line i meets circle c where |p0_i + t·d_i − c|² = r²
        wc = p0[:, None, :] - centres[None, :, :]
        dd = _dot(d, d)[:, None]
        half_b = _dot(wc, d[:, None, :])
        disc = half_b * half_b - dd * (_dot(wc, wc) - r * r)
        root = np.sqrt(np.where(disc >= 0.0, disc, np.nan))
        t_lc = np.stack([(-half_b - root) / dd, (-half_b + root) / dd], axis=-1)  # (L, V, 2)
    t_lc_ok = np.where((t_lc >= 0.0) & (t_lc <= 1.0), t_lc, np.nan)
    segments = [np.zeros((0, 2, 2))]
    # lines: cut at every crossing, keep the pieces whose middle is on the boundary, one
    # segment per run of kept pieces (they are collinear)
    for i in range(len(p0)):
        cuts = np.concatenate([[0.0, 1.0], t_ll[i], t_lc[i].ravel()])
        cuts = np.unique(cuts[(cuts >= 0.0) & (cuts <= 1.0)])  # NaN: no crossing
        lo, hi = cuts[:-1], cuts[1:]
        keep = on(p0[i] + (0.5 * (lo + hi))[:, None] * d[i]) & (hi > lo)
        run = np.diff(np.concatenate([[0], keep.astype(np.int8), [0]]))
        for k0, k1 in zip(np.flatnonzero(run == 1), np.flatnonzero(run == -1), strict=True):
            segments.append(np.stack([p0[i] + lo[k0] * d[i], p0[i] + hi[k1 - 1] * d[i]])[None])
    # circles: cut where the lines and the other circles meet them and at the normals of
    # the edges (where a vertex's own edges' bands begin)
    normal = np.arctan2(nrm[:, 1], nrm[:, 0])
    normal = np.concatenate([normal, normal + np.pi])
    for c_i, c in enumerate(centres):
        pts = p0[:, None, :] + t_lc_ok[:, c_i, :, None] * d[:, None, :]
        ang = [np.arctan2(pts[..., 1] - c[1], pts[..., 0] - c[0]).ravel(), normal]
        off = centres - c
        dist = np.hypot(off[:, 0], off[:, 1])
        near = (dist > 0.0) & (dist <= 2.0 * r)
        base = np.arctan2(off[near, 1], off[near, 0])
        spread = np.arccos(np.minimum(dist[near] / (2.0 * r), 1.0))
        ang += [base - spread, base + spread]
        ang = np.concatenate(ang)
        cuts = np.unique(np.concatenate([[0.0, 2 * np.pi],
                                         np.mod(ang[np.isfinite(ang)], 2 * np.pi)]))
        lo, hi = cuts[:-1], cuts[1:]
        mid = 0.5 * (lo + hi)
        keep = on(c + r * np.stack([np.cos(mid), np.sin(mid)], axis=-1)) & (hi > lo)
        for t0, t1 in zip(lo[keep], hi[keep], strict=True):
            t = np.linspace(t0, t1, max(int(np.ceil((t1 - t0) / arc_step)), 1) + 1)
            q = c + r * np.stack([np.cos(t), np.sin(t)], axis=-1)
            segments.append(np.stack([q[:-1], q[1:]], axis=1))
    out = np.concatenate(segments)
    return out[np.any(out[:, 0] != out[:, 1], axis=-1)]  # no zero-length pieces


def signed_area(v: FloatArray) -> float:
    """Signed area of a polygon (n, 2) by the shoelace formula (> 0 counter-clockwise)."""
    pts = np.asarray(v, dtype=np.float64)
    return 0.5 * float(np.sum(pts[:, 0] * np.roll(pts[:, 1], -1)
                              - np.roll(pts[:, 0], -1) * pts[:, 1]))


def triangulate(v: FloatArray) -> list[tuple[int, int, int]]:
    """Ear-clipping triangulation of a simple polygon (n, 2), either orientation: n − 2
    triangles as vertex indices (for the log's filled body)."""
    pts = np.asarray(v, dtype=np.float64)
    idx = list(range(len(pts)))
    if signed_area(pts) < 0:
        idx.reverse()
    out: list[tuple[int, int, int]] = []
    guard = 0
    while len(idx) > 3 and guard < 10 * len(pts) ** 2:
        guard += 1
        n = len(idx)
        for m in range(n):
            i, j, k = idx[m - 1], idx[m], idx[(m + 1) % n]
            pa, pb, pc = pts[i], pts[j], pts[k]
            if _cross(pb - pa, pc - pb) <= 0.0:
                continue  # reflex (or flat) corner: not an ear
            others = [q for q in idx if q not in (i, j, k)]
            if others:
                q = pts[others]
                c1 = _cross(pb - pa, q - pa)
                c2 = _cross(pc - pb, q - pb)
                c3 = _cross(pa - pc, q - pc)
                if np.any((c1 >= 0) & (c2 >= 0) & (c3 >= 0)):
                    continue
            out.append((i, j, k))
            del idx[m]
            break
        else:  # degenerate outline: fan the rest
            break
    for m in range(1, len(idx) - 1):
        out.append((idx[0], idx[m], idx[m + 1]))
    return out


def rectangle_vertices(center: tuple[float, float], size: tuple[float, float],
                       angle: float) -> FloatArray:
    """The four corners (4, 2), counter-clockwise, of a w × h rectangle rotated by `angle`
    (radians, counter-clockwise) about its centre."""
    w, h = size[0] / 2.0, size[1] / 2.0
    c, s = np.cos(angle), np.sin(angle)
    local = np.array([[-w, -h], [w, -h], [w, h], [-w, h]])
    rot = np.array([[c, -s], [s, c]])
    return local @ rot.T + np.asarray(center, dtype=np.float64)


def _pad_edges(a: FloatArray, b: FloatArray, e: int) -> tuple[FloatArray, FloatArray]:
    """Edge arrays (..., k, E0, 2) padded to E edges with zero-length edges at a vertex."""
    if a.shape[-2] == e:
        return a, b
    extra = e - a.shape[-2]
    fill = np.repeat(b[..., -1:, :], extra, axis=-2)  # at the last vertex, as `edges_of`
    return np.concatenate([a, fill], axis=-2), np.concatenate([b, fill], axis=-2)


@register_shape("polygon")
class Polygon(Shape):
    """Straight-edged bodies: segments and polylines (open), polygons and rectangles (closed),
    by their edges around the reference point (module docstring). ρ is the distance to the
    nearest boundary point (negative inside a closed outline), ∂ρ/∂X the unit vector from
    that point toward the robot."""

    __slots__ = ("_edges", "_memo", "a", "b", "closed", "outlines")
    broadcasts = True

    def __init__(self, a: FloatArray, b: FloatArray, closed: ArrayLike,
                 outlines: Sequence[FloatArray]) -> None:
        self.a, self.b = a, b
        self.closed = np.asarray(closed, dtype=bool)
        self.outlines = list(outlines)  # per obstacle: vertices (n, 2), reference frame
        self._edges: Edges | None = None
        # the last query's nearest points: a planner asks for ρ and then for the bearing
        # at the same position (keyed by the query's bytes, so a hit is the same answer)
        self._memo: tuple[bytes, tuple[int, ...], Nearest] | None = None

    @classmethod
    def from_vertices(cls, vertices: FloatArray, closed: bool) -> Polygon:
        """One obstacle from its vertices (n, 2) in its reference frame."""
        v = np.asarray(vertices, dtype=np.float64)
        a, b = edges_of([v], [closed])
        return cls(a, b, [closed], [v])

    def edges(self) -> Edges:
        """The edges prepared for the computations (once per shape)."""
        if self._edges is None:
            self._edges = Edges(self.a, self.b, self.closed)
        return self._edges

    def _nearest(self, rel: FloatArray) -> Nearest:
        key = rel.tobytes()
        memo = self._memo
        if memo is not None and memo[0] == key and memo[1] == rel.shape:
            return memo[2]
        found = closest(rel, self.edges())
        self._memo = (key, rel.shape, found)
        return found

    def clearance(self, rel, inflate=0.0):  # type: ignore[no-untyped-def]
        found = self._nearest(rel)
        return found.signed() - _inflate(inflate), found

    def gradient(self, rel, partial):  # type: ignore[no-untyped-def]
        n_hat = partial.off_planes() / np.maximum(partial.dist, _TINY)  # (2, ..., k)
        if partial.inside is not None:
            n_hat = np.where(partial.inside, -n_hat, n_hat)
        return _back(n_hat)

    def bearing(self, rel: FloatArray) -> FloatArray:
        """From the robot to the nearest boundary point (what θ is measured to): −off."""
        return -self._nearest(rel).off()

    def swept_gap(self, rel, disp, inflate=0.0, ends=None):  # type: ignore[no-untyped-def]
        r = _inflate(inflate)
        if ends is None:  # the start is often where the step's ρ was just computed
            one = _collapse(rel)
            ends = (self._nearest(one).signed() - r,
                    closest(one + disp, self.edges()).signed() - r)
        return swept_gap(rel, disp, self.edges(), r, ends)

    def first_contact(self, rel, disp, inflate=0.0):  # type: ignore[no-untyped-def]
        return first_contact(rel, disp, self.edges(), _inflate(inflate))

    def reach(self) -> FloatArray:
        ends = np.concatenate([self.a, self.b], axis=-2)
        return np.sqrt((ends * ends).sum(axis=-1).max(axis=-1))

    def bounds(self, i: int) -> FloatArray:
        v = self.outlines[i]
        return np.concatenate([v.min(axis=0), v.max(axis=0)])

    def vertices(self, i: int) -> FloatArray:
        """Obstacle i's outline (n, 2) in its reference frame (scenario units); for the ORCA
        baseline's obstacles and for drawing."""
        return self.outlines[i]

    def take(self, index):  # type: ignore[no-untyped-def]
        idx = np.atleast_1d(index)
        return Polygon(self.a[..., idx, :, :], self.b[..., idx, :, :], self.closed[idx],
                       [self.outlines[int(i)] for i in idx])

    def scaled(self, factor):  # type: ignore[no-untyped-def]
        f = np.asarray(factor, dtype=np.float64)[:, None, None, None]
        return Polygon(self.a * f, self.b * f, self.closed, self.outlines)

    def take_episodes(self, keep):  # type: ignore[no-untyped-def]
        return Polygon(self.a[keep], self.b[keep], self.closed, self.outlines)

    @classmethod
    def stack_episodes(cls, shapes):  # type: ignore[no-untyped-def]
        e = max(s.a.shape[-2] for s in shapes)
        padded = [_pad_edges(s.a, s.b, e) for s in shapes]
        return Polygon(np.stack([p[0] for p in padded]), np.stack([p[1] for p in padded]),
                       shapes[0].closed, shapes[0].outlines)

    @classmethod
    def stack(cls, shapes):  # type: ignore[no-untyped-def]
        e = max(s.a.shape[-2] for s in shapes)
        padded = [_pad_edges(s.a, s.b, e) for s in shapes]
        return Polygon(np.concatenate([p[0] for p in padded], axis=-3),
                       np.concatenate([p[1] for p in padded], axis=-3),
                       np.concatenate([s.closed for s in shapes]),
                       [o for s in shapes for o in s.outlines])

    def scene_primitives(self, i, at, influence, body_rgba, influence_rgba):  # type: ignore[no-untyped-def]
        """The outline as a line (loop for closed outlines) and, closed, the body filled by
        an ear-clipping triangulation, and the boundary of its influence region (ρ = ρ0,
        `influence_outline`) as a LINE_LIST; points in the body's frame, the pose at `at`."""
        v = self.outlines[i]
        closed = bool(self.closed[i])
        colour = dict(zip("rgba", body_rgba, strict=True))
        pose = {"position": {"x": at["x"], "y": at["y"], "z": 0.0},
                "orientation": {"x": 0.0, "y": 0.0, "z": 0.0, "w": 1.0}}

        def pts(p: FloatArray, z: float) -> list[dict[str, float]]:
            return [{"x": float(px), "y": float(py), "z": z} for px, py in p]

        out: dict[str, list[dict[str, Any]]] = {"lines": [{
            "type": 1 if closed else 0, "pose": pose, "thickness": 0.05,
            "scale_invariant": False, "points": pts(v, 0.02), "color": colour,
            "colors": [], "indices": []}]}
        if closed:
            tri = [k for t in triangulate(v) for k in t]
            out["triangles"] = [{"pose": pose, "points": pts(v[tri], 0.01), "color": colour,
                                 "colors": [], "indices": []}]
        ring = influence_outline(v, closed, influence).reshape(-1, 2)
        if len(ring):  # the influence boundary (a disc shows a translucent cylinder)
            # a thin line needs more opacity than a filled region to be seen
            rgba = (*influence_rgba[:3], max(float(influence_rgba[3]), 0.5))
            out["lines"].append({
                "type": 2, "pose": pose, "thickness": 0.03, "scale_invariant": False,
                "points": pts(ring, 0.01), "color": dict(zip("rgba", rgba, strict=True)),
                "colors": [], "indices": []})
        return out

    def draw(self, ax, i, centre, influence, colour, *, alpha=1.0, zorder=2.0):  # type: ignore[no-untyped-def]
        v = self.outlines[i] + np.asarray(centre, dtype=np.float64)
        closed = bool(self.closed[i])
        out: list[Any] = []
        if closed:
            from matplotlib.patches import Polygon as Patch

            out.append(ax.add_patch(Patch(v, closed=True, facecolor=colour, edgecolor="none",
                                          alpha=0.3 * alpha, zorder=zorder)))
        line = np.vstack([v, v[:1]]) if closed else v
        out += ax.plot(line[:, 0], line[:, 1], color=colour, alpha=alpha,
                       lw=1.6 if closed else 2.2, solid_capstyle="round", zorder=zorder)
        # the influence boundary ρ = ρ0: a contour of the exact distance on a local grid
        lo, hi = v.min(axis=0) - influence * 1.1, v.max(axis=0) + influence * 1.1
        gx, gy = np.meshgrid(np.linspace(lo[0], hi[0], 160), np.linspace(lo[1], hi[1], 160))
        pts = np.stack([gx, gy], axis=-1)[..., None, :] - np.asarray(centre)
        rho, _ = self.take(i).clearance(pts)
        out.append(ax.contour(gx, gy, rho[..., 0], levels=[influence], colors=[colour],
                              alpha=0.55 * alpha, linewidths=0.9, linestyles="--",
                              zorder=zorder))
        return out
