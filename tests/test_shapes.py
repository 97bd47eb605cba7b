"""Straight-edged shapes and occupancy-grid distance fields: distances, gradients, swept
contact, against brute force."""

from __future__ import annotations

import itertools
import math

import numpy as np
import pytest
from hypothesis import example, given, settings
from hypothesis import strategies as st

from fuzzapf_cli.geometry import grid as gg
from fuzzapf_cli.geometry import polygon as gp

# a concave "L" and a triangle, plus an open polyline and a segment
L_SHAPE = np.array([[0, 0], [4, 0], [4, 1], [1, 1], [1, 3], [0, 3]], dtype=float)
TRIANGLE = np.array([[5, 5], [8, 5], [6, 7]], dtype=float)
POLYLINE = np.array([[-3, -3], [-1, -2], [-2, 0]], dtype=float)
SEGMENT = np.array([[2, -2], [6, -1]], dtype=float)
SHAPES = [L_SHAPE, TRIANGLE, POLYLINE, SEGMENT]
CLOSED = [True, True, False, False]
A, B = gp.edges_of(SHAPES, CLOSED)
BODY = gp.Polygon(A, B, CLOSED, SHAPES)

coord = st.floats(-5, 10, allow_nan=False)


def _boundary_samples(v: np.ndarray, closed: bool, n: int = 4000) -> np.ndarray:
    pts = np.vstack([v, v[:1]]) if closed else v
    seg = [np.linspace(p, q, n) for p, q in itertools.pairwise(pts)]
    return np.vstack(seg)


def _inside_brute(p: np.ndarray, v: np.ndarray) -> bool:
    from matplotlib.path import Path

    return bool(Path(v).contains_point(p))


def _reference(rel: np.ndarray, a: np.ndarray, b: np.ndarray, closed: np.ndarray
               ) -> tuple[np.ndarray, np.ndarray, np.ndarray, np.ndarray]:
    """Per-edge squared distances (..., k, E), the signed distance (..., k), the offset
    rel − nearest point (..., k, 2) and whether inside (..., k), written the plain way,
    coordinate by coordinate: w = p − a, the projection t = w·(e/|e|²) clamped to the
    edge, d = w − t·e, |d|² (the first of equal ones is the nearest), the even-odd
    crossing count."""
    px, py = rel[..., None, 0], rel[..., None, 1]
    ax, ay, ex, ey = a[..., 0], a[..., 1], b[..., 0] - a[..., 0], b[..., 1] - a[..., 1]
    ee = np.maximum(ex * ex + ey * ey, np.finfo(float).tiny)
    wx, wy = px - ax, py - ay
    t = np.clip(wx * (ex / ee) + wy * (ey / ee), 0.0, 1.0)
    dx, dy = wx - t * ex, wy - t * ey
    d2 = dx * dx + dy * dy
    j = d2.argmin(-1)[..., None]
    near = np.sqrt(np.take_along_axis(d2, j, -1)[..., 0])
    off = np.stack([np.take_along_axis(dx, j, -1)[..., 0],
                    np.take_along_axis(dy, j, -1)[..., 0]], -1)
    straddle = (ay > py) != (b[..., 1] > py)
    x_at = ax + (py - ay) * ex / np.where(straddle, ey, 1.0)
    inside = (np.count_nonzero(straddle & (px < x_at), -1) % 2 == 1) & closed
    return d2, np.where(inside, -near, near), off, inside


def _own_reference(rel: np.ndarray, outlines: list[np.ndarray], closed: list[bool],
                   scales: list[float] | None = None
                   ) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
    """`_reference` for each obstacle on its own edges alone (`edges_of` of that outline,
    no padding), for one robot (k, 2) or a leading batch of episodes (n, k, 2), episode i's
    outlines times scales[i]: the signed distance, the offset and whether inside, as the
    group's padded pass must give them bit for bit."""
    batch = rel.ndim == 3
    rows = rel if batch else rel[None]
    want, off, inside = (np.empty(rows.shape[:-1]), np.empty(rows.shape),
                         np.empty(rows.shape[:-1], dtype=bool))
    for i, row in enumerate(rows):
        f = 1.0 if scales is None else scales[i]
        for j, (v, c) in enumerate(zip(outlines, closed, strict=True)):
            a, b = gp.edges_of([v], [c])
            _, w, o, ins = _reference(row[j:j + 1], a * f, b * f, np.array([c]))
            want[i, j], off[i, j], inside[i, j] = w[0], o[0], ins[0]
    return (want, off, inside) if batch else (want[0], off[0], inside[0])


@settings(max_examples=60, deadline=None)
@given(coord, coord)
def test_distance_matches_dense_boundary_sampling(x: float, y: float) -> None:
    p = np.array([x, y])
    rho, n_hat = BODY.distance(np.broadcast_to(p, (4, 2)))
    for i, (v, c) in enumerate(zip(SHAPES, CLOSED, strict=True)):
        dense = _boundary_samples(v, c)
        d = np.hypot(*(dense - p).T).min()
        assert abs(abs(rho[i]) - d) < 2e-3
        if c and abs(rho[i]) > 1e-6:
            assert (rho[i] < 0) == _inside_brute(p, v)
        if not c:
            assert rho[i] >= 0
        # the gradient: a small step along it raises ρ by the step length
        two = np.sort(np.sqrt(_reference(np.broadcast_to(p, (4, 2)), A, B, np.array(CLOSED))[0][i]))
        tie = len(two) > 1 and two[1] - two[0] < 1e-3 and not np.allclose(A[i][0], A[i][-1])
        if abs(rho[i]) > 1e-2 and not tie:
            h = 1e-4
            up, _ = BODY.distance(np.broadcast_to(p + h * n_hat[i], (4, 2)))
            assert up[i] - rho[i] == pytest.approx(h, rel=1e-3, abs=1e-9)
            assert math.hypot(*n_hat[i]) == pytest.approx(1.0)


@settings(max_examples=60, deadline=None)
@given(coord, coord, st.floats(-6, 6), st.floats(-6, 6), st.floats(0.0, 0.8))
# on the L's top edge but for 4e-143, whose projection rounds to the vertex: contact at the
# start by the capsule test, as by the distance (the two once disagreed: no contact at all)
@example(x=4.328390423517998e-143, y=3.0, dx=1.0, dy=-1.0, r=5e-324)
@example(x=4.328390423517998e-143, y=3.0, dx=1.0, dy=-1.0, r=1e-300)
def test_swept_gap_and_first_contact_match_a_dense_path(x, y, dx, dy, r) -> None:
    p = np.broadcast_to(np.array([x, y]), (4, 2))
    d = np.broadcast_to(np.array([dx, dy]), (4, 2))
    gap, frac = BODY.swept_gap(p, d, r)
    s = np.linspace(0, 1, 3001)
    path = p[None] + s[:, None, None] * d[None]
    rho_path, _ = BODY.clearance(path, r)
    ends_out = (rho_path[0] > 0) & (rho_path[-1] > 0)
    step = math.hypot(dx, dy) / 3000
    # exact while the path stays outside: the dense minimum is within a sample spacing
    low = rho_path.min(axis=0)
    assert np.all(np.where(low > step, np.abs(gap - low) <= step + 1e-9, gap <= step + 1e-9))
    # never above the true minimum; contact (≤ 0) whenever the path touches
    assert np.all(np.where(low > 0, gap <= low + 1e-9, gap <= 1e-12))
    assert np.all((frac >= 0) & (frac <= 1))
    # given ρ at both ends (as the metrics give them), the same numbers
    given = BODY.swept_gap(p, d, r, ends=(rho_path[0], rho_path[-1]))
    assert _bits(given[0]) == _bits(gap) and _bits(given[1]) == _bits(frac)
    s0 = BODY.first_contact(p, d, r)
    tol = 1e-6 * (1.0 + math.hypot(dx, dy))  # a grazing (double) root keeps half the digits
    for i in range(4):
        touched = np.flatnonzero(rho_path[:, i] < -tol)  # inside by more than rounding
        if touched.size == 0:
            assert gap[i] > -step - 1e-9 or not ends_out[i]  # a touch between samples
            continue
        # contact at s0 and none before it; a zero-width edge crossed between samples is
        # touched by no sample, so the samples may only see a later touch
        assert s0[i] <= s[touched[0]] + 2 / 3000 + 1e-9
    at, _ = BODY.clearance(p + s0[:, None] * d, r)
    hit = s0 < 1.0
    assert np.all(np.where(hit, at <= tol, True))
    assert np.all(np.where(hit & (s0 > 0), at >= -tol, True))  # entered, not jumped inside
    before = s[:, None] < s0[None] - 2 / 3000
    assert np.all(np.where(before, rho_path > -tol, True))


def test_inside_is_negative_and_gradient_points_out() -> None:
    rho, n_hat = BODY.distance(np.array([[0.5, 2.0], [0, 0], [0, 0], [0, 0]]))
    assert rho[0] == pytest.approx(-0.5)
    assert n_hat[0] == pytest.approx([-1.0, 0.0]) or n_hat[0] == pytest.approx([1.0, 0.0])


def test_rectangle_vertices_and_triangulation() -> None:
    v = gp.rectangle_vertices((1.0, 2.0), (4.0, 2.0), math.pi / 2)
    assert v.min(axis=0) == pytest.approx([0.0, 0.0])
    assert v.max(axis=0) == pytest.approx([2.0, 4.0])
    tris = gp.triangulate(L_SHAPE)
    assert len(tris) == len(L_SHAPE) - 2
    area = sum(abs(gp._cross(L_SHAPE[j] - L_SHAPE[i], L_SHAPE[k] - L_SHAPE[i])) / 2
               for i, j, k in tris)
    assert area == pytest.approx(4 + 2)  # 4×1 plus 1×2


def _box_distance(p: np.ndarray, occ: np.ndarray, res: float) -> float:
    """Exact distance from p to the union of occupied squares (brute force)."""
    j, i = np.nonzero(occ)
    lo_x, lo_y = i * res, j * res
    dx = np.maximum(np.maximum(lo_x - p[0], p[0] - lo_x - res), 0.0)
    dy = np.maximum(np.maximum(lo_y - p[1], p[1] - lo_y - res), 0.0)
    return float(np.hypot(dx, dy).min())


def test_grid_distance_is_exact_on_straight_walls_and_close_elsewhere() -> None:
    res = 0.1
    occ = np.zeros((60, 80), dtype=bool)
    occ[20:30, 30:50] = True  # a 2 × 1 block
    occ[45:50, 10] = True  # a thin post
    sdf = gg.signed_distance(occ, res)
    # facing a wall squarely: exact
    rho, n_hat = gg.grid_distance(np.array([[4.0, 1.6], [4.0, 3.4], [2.7, 2.5]]), sdf,
                                  np.zeros(2), res)
    assert rho == pytest.approx([0.4, 0.4, 0.3], abs=1e-12)
    assert n_hat[0] == pytest.approx([0, -1]) and n_hat[2] == pytest.approx([-1, 0])
    # anywhere: within a quarter cell of the exact distance to the occupied squares (the
    # centre-based field is (√2 − 1)/2 ≈ 0.21 cells long diagonally off a corner)
    rng = np.random.default_rng(1)
    pts = rng.uniform([0.5, 0.5], [7.5, 5.5], size=(300, 2))
    rho, _ = gg.grid_distance(pts, sdf, np.zeros(2), res)
    exact = np.array([_box_distance(p, occ, res) for p in pts])
    free = exact > 0
    assert np.abs(rho[free] - exact[free]).max() < 0.25 * res
    inside = rho < 0
    assert np.all(exact[inside] == 0.0)


def test_grid_distance_yaw_and_inflate() -> None:
    occ = np.zeros((20, 20), dtype=bool)
    occ[:, :5] = True
    sdf = gg.signed_distance(occ, 1.0)
    yaw = math.pi / 2  # the map's x axis points along world +y
    p = np.array([[-8.0, 9.0]])  # map frame (9, 8): 4 cells right of the wall face at x=5
    rho, n_hat = gg.grid_distance(p, sdf, np.zeros(2), 1.0, yaw=yaw, inflate=0.5)
    assert rho[0] == pytest.approx(4.0 - 0.5)
    assert n_hat[0] == pytest.approx([0.0, 1.0])


def test_empty_grid_is_infinitely_far() -> None:
    sdf = gg.signed_distance(np.zeros((3, 3), dtype=bool), 1.0)
    assert np.isinf(sdf).all()


# ------------------------------------------------------- fast paths equal the reference


def _bits(a: np.ndarray) -> bytes:
    """An array's exact content (shape and bits, the sign of zero included)."""
    return repr(a.shape).encode() + np.ascontiguousarray(a).tobytes()


outline = st.lists(st.tuples(st.integers(-6, 6), st.integers(-6, 6)), min_size=2, max_size=8)


@settings(max_examples=150, deadline=None)
@given(st.lists(st.tuples(outline, st.booleans()), min_size=1, max_size=4),
       st.lists(st.tuples(st.floats(-8, 8), st.floats(-8, 8)), min_size=1, max_size=4),
       st.sampled_from([1, 0.5, 0.25]), st.booleans())
def test_polygon_distance_is_bit_for_bit_the_plain_reference(shapes, points, step,
                                                             batch) -> None:
    """Polygon.clearance/gradient/bearing (one batched pass over prepared edges in planes,
    outlines of different lengths padded to one, the inside test only where a point can be
    inside) give exactly the bits of the plain per-coordinate formulas on each outline's
    own edges, on grid points (vertices, edges, ties) and off them, for one robot and for a
    leading batch of episodes: the same IEEE operations, so ties between equally near edges
    (symmetric scenes) break the same way, and the padding changes no bit."""
    vs = [np.array(v, dtype=float) * step for v, _ in shapes]
    closed = [c and len(v) >= 3 for (_, c), v in zip(shapes, vs, strict=True)]
    a, b = gp.edges_of(vs, closed)
    k = len(vs)
    rel = np.array([points[i % len(points)] for i in range(k)], dtype=float)
    rel = np.round(rel / step) * step if step == 1 else rel
    if batch:  # episodes along a leading axis, each its own edges
        rel = np.stack([rel, rel * 0.5, np.round(rel)])
        a, b = np.stack([a, a * 0.5, a]), np.stack([b, b * 0.5, b])
    shape = gp.Polygon(a, b, closed, vs)
    rho, part = shape.clearance(rel, 0.25)
    want, off, inside = _own_reference(rel, vs, closed, [1.0, 0.5, 1.0] if batch else None)
    assert _bits(rho) == _bits(want - 0.25)
    n_hat = off / np.maximum(np.abs(want), np.finfo(float).tiny)[..., None]
    n_hat = np.where(inside[..., None], -n_hat, n_hat)
    assert _bits(np.ascontiguousarray(shape.gradient(rel, part))) == _bits(n_hat)
    assert _bits(shape.bearing(rel.copy())) == _bits(-off)  # the memo's hit
    shape._memo = None
    assert _bits(shape.bearing(rel)) == _bits(-off)
    # and beside the exact bits, the meaning: ∂ρ/∂X a unit vector off the boundary
    norm = np.hypot(n_hat[..., 0], n_hat[..., 1])
    assert np.all(np.where(want != 0, np.abs(norm - 1.0) <= 1e-12, norm == 0.0))


@settings(max_examples=100, deadline=None)
@given(st.lists(st.tuples(outline, st.booleans()), min_size=2, max_size=5),
       st.lists(st.tuples(st.integers(-16, 16), st.integers(-16, 16)), min_size=1, max_size=5),
       st.tuples(st.integers(-16, 16), st.integers(-16, 16)), st.sampled_from([0.0, 0.5]),
       st.sampled_from([0.5, 0.1, 0.37]))
def test_a_group_of_outlines_gives_each_outline_its_own_bits(shapes, points, move, r,
                                                             unit) -> None:
    """Outlines of different vertex counts (segments, polylines, concave and self-touching
    polygons, repeated vertices) stacked into one group, the shorter ones padded: every
    obstacle's ρ, ∂ρ/∂X, bearing, swept gap and first contact are bit for bit those of the
    same obstacle as a group of its own (no padding), on grids where ties between equally
    near edges and vertices are the rule (unit 0.5: exact arithmetic; 0.1, 0.37: rounded,
    where zero-length padding edges at the last vertex differed from the outline's own last
    edge in the last bits half the time)."""
    vs = [np.array(v, dtype=float) * unit for v, _ in shapes]
    closed = [c and len(v) >= 3 for (_, c), v in zip(shapes, vs, strict=True)]
    group = gp.Polygon(*gp.edges_of(vs, closed), closed, vs)
    k = len(vs)
    rel = np.array([points[i % len(points)] for i in range(k)], dtype=float) * (unit / 2)
    disp = np.broadcast_to(np.array(move, dtype=float) * (unit / 2), rel.shape)
    rho, part = group.clearance(rel, r)
    n_hat = group.gradient(rel, part)
    bearing = group.bearing(rel)
    gap, frac = group.swept_gap(rel, disp, r)
    when = group.first_contact(rel, disp, r)
    for j, (v, c) in enumerate(zip(vs, closed, strict=True)):
        alone = gp.Polygon.from_vertices(v, c)
        one, disp1 = rel[j:j + 1], disp[j:j + 1]
        rho1, part1 = alone.clearance(one, r)
        assert _bits(rho[j:j + 1]) == _bits(rho1)
        assert _bits(np.ascontiguousarray(n_hat[j:j + 1])) == _bits(
            np.ascontiguousarray(alone.gradient(one, part1)))
        assert _bits(np.ascontiguousarray(bearing[j:j + 1])) == _bits(
            np.ascontiguousarray(alone.bearing(one)))
        gap1, frac1 = alone.swept_gap(one, disp1, r)
        assert _bits(gap[j:j + 1]) == _bits(gap1) and _bits(frac[j:j + 1]) == _bits(frac1)
        assert _bits(when[j:j + 1]) == _bits(alone.first_contact(one, disp1, r))


@settings(max_examples=80, deadline=None)
@given(st.floats(-2, 12), st.floats(-2, 10), st.sampled_from([0.0, 0.7]),
       st.sampled_from([None, 0.1, "batch"]))
def test_map_one_point_path_is_bit_for_bit_the_vectorized_one(x, y, yaw, scale) -> None:
    """The map's one-robot path (Python floats) gives the bits of grid_distance."""
    occ = np.zeros((40, 50), dtype=np.int8)
    occ[10:20, 15:30] = 100
    occ[30:, 40] = -1
    grid = gg.Grid.from_cells(occ, 0.2, (0.3, -0.4), yaw)
    rel = np.array([[x, y]])
    if scale == "batch":
        grid, rel, f = grid.scaled(np.array([10.0])), rel[None] * 10.0, np.array([[10.0]])
    elif scale is not None:
        grid, rel, f = grid.scaled(np.array([0.1])).take_episodes(0), rel * 0.1, 0.1
    else:
        f = 1.0
    rho, part = grid.clearance(rel, 0.05)
    fdiv = f if np.ndim(f) == 0 else f[..., None]
    want, n_hat = gg.grid_distance(rel / fdiv, grid.sdf, grid.origin, grid.resolution, yaw)
    assert _bits(rho) == _bits(want * f - 0.05)
    assert _bits(grid.gradient(rel, part)) == _bits(n_hat)
    assert _bits(grid.bearing(rel)) == _bits(-n_hat)


@settings(max_examples=40, deadline=None)
@given(st.integers(0, 2**32 - 1), st.sampled_from(["polygon", "map"]))
def test_min_swept_gap_equals_the_full_minimum(seed, kind) -> None:
    """min_swept_gap skips steps that cannot go below the sampled minimum: the same
    number as min(below, swept_gap over every step)."""
    from fuzzapf_cli.geometry import Polygon, min_swept_gap, stack

    rng = np.random.default_rng(seed)
    n = 200
    if kind == "polygon":
        shape = stack([Polygon.from_vertices(L_SHAPE, True),
                       Polygon.from_vertices(SEGMENT, False)])
        obs = np.zeros((n, 2, 2))
    else:
        occ = np.zeros((30, 30), dtype=np.int8)
        occ[12:18, 5:25] = 100
        shape = gg.Grid.from_cells(occ, 0.2, (0.0, 0.0))
        obs = np.zeros((n, 1, 2))
    walk = np.cumsum(rng.normal(0, 0.08, (n, 2)), axis=0) + rng.uniform(-1, 5, 2)
    rel = walk[:, None, :] - obs
    rho, _ = shape.clearance(rel, 0.1)
    below = float(rho.min())
    disp = np.diff(rel, axis=0)
    full, _ = shape.swept_gap(rel[:-1], disp, 0.1)
    got = min_swept_gap(shape, rel[:-1], disp, 0.1, rho[:-1], rho[1:], below)
    assert got == min(below, float(full.min()))


@pytest.mark.parametrize(("v", "closed", "perimeter"), [
    (SEGMENT, False, 2 * math.hypot(4, 1) + 2 * math.pi * 1.5),
    (np.array([[0, 0], [2, 0], [2, 2], [0, 2]], dtype=float), True, 8 + 2 * math.pi * 1.5),
    (L_SHAPE, True, None), (POLYLINE, False, None),
])
def test_influence_outline_lies_on_rho0_and_closes(v, closed, perimeter) -> None:
    """The log's influence boundary: every point at distance ρ0 from the outline (outside
    it), every segment's middle within the chord's sagitta of it, each point an end of two
    segments (the outline is closed: no gaps where offset pieces meet), and for convex
    bodies the exact perimeter of the offset curve up to the chords."""
    r = 1.5
    seg = gp.influence_outline(v, closed, r)
    body = gp.Polygon.from_vertices(v, closed)
    rho, _ = body.clearance(seg.reshape(-1, 1, 2))
    assert np.abs(rho - r).max() < 1e-7
    mid, _ = body.clearance(seg.mean(axis=1)[:, None, :])
    sagitta = r * (1 - math.cos(math.pi / 24))
    assert mid.min() >= r - sagitta - 1e-9 and mid.max() <= r + 1e-9
    ends = np.round(seg.reshape(-1, 2), 6)
    _, counts = np.unique(ends, axis=0, return_counts=True)
    assert (counts % 2 == 0).all()
    if perimeter is not None:
        length = np.hypot(*(seg[:, 1] - seg[:, 0]).T).sum()
        assert perimeter * (1 - 3e-3) < length <= perimeter + 1e-9


@pytest.mark.parametrize(("yaw", "scale"), [(0.0, None), (0.7, 0.1)])
def test_map_swept_gap_is_the_exact_minimum_along_the_step(yaw, scale) -> None:
    """The map's swept gap is the minimum of the bilinear field along the step (one
    quadratic between the cell-centre lines crossed): never above any of 20001 samples of
    the path, attained where it says, and below their minimum by no more than the field can
    dip between two samples; first contact is where the samples first touch, ρ = 0 there."""
    occ = np.zeros((40, 50), dtype=np.int8)
    occ[10:20, 15:30] = 100
    occ[30:, 40] = -1
    grid = gg.Grid.from_cells(occ, 0.2, (0.3, -0.4), yaw)
    f = 1.0
    if scale is not None:
        grid, f = grid.scaled(np.array([scale])).take_episodes(0), scale
    rng = np.random.default_rng(7)
    rel = rng.uniform(-2, 12, (150, 1, 2)) * f
    disp = rng.normal(0, 0.6, (150, 1, 2)) * f
    gap, frac = grid.swept_gap(rel, disp, 0.05 * f)
    s = np.linspace(0, 1, 20001)
    rho, _ = grid._at(rel[None] + s[:, None, None, None] * disp[None], 0.05 * f)
    dense = rho.min(axis=0)
    assert np.all(gap <= dense + 1e-15)
    # between samples 1/20000 of a step (≤ 0.2 cells) apart the field dips < 1e-4 cells
    assert np.all(dense - gap < 1e-4 * 0.2 * f)
    at, _ = grid._at(rel + frac[..., None] * disp, 0.05 * f)
    np.testing.assert_allclose(at, gap, rtol=0, atol=1e-12)
    when = grid.first_contact(rel, disp, 0.05 * f)
    r_when, _ = grid._at(rel + when[..., None] * disp, 0.05 * f)
    touched = rho <= 0.0
    for q in range(len(rel)):
        if touched[0, q, 0]:
            assert when[q, 0] == 0.0
        elif touched[:, q, 0].any():
            first = s[np.argmax(touched[:, q, 0])]
            assert first - 1 / 20000 - 1e-12 <= when[q, 0] <= first + 1e-12
            assert -1e-9 <= r_when[q, 0] <= 0.0
        elif gap[q, 0] > 0.0:
            assert when[q, 0] == 1.0


@pytest.mark.parametrize("index", [[3, 0], [1], [2, 4, 1], [True, False, True, True, False]])
def test_mixed_take_keeps_episode_parameters_aligned(index) -> None:
    """Mixed.take over obstacles of several kinds with a leading episode dimension (per
    episode lengths, as `scaled` makes them): the taken shape's ρ, gradient, swept gap and
    first contact are the full shape's at the taken columns, episode by episode."""
    from fuzzapf_cli.geometry import Disc, Polygon, stack, stack_episodes

    def scene(grow: float) -> list:
        return [Disc(np.array(0.5 * grow)), Polygon.from_vertices(L_SHAPE * grow, True),
                Disc(np.array(0.2 + grow)), Polygon.from_vertices(SEGMENT, False),
                Disc(np.array(1.0))]

    per = [stack(scene(g)) for g in (1.0, 1.5, 2.0)]
    full = stack_episodes(per).scaled(np.array([1.0, 0.5, 2.0]))
    cols = np.flatnonzero(index) if np.asarray(index).dtype == bool else np.array(index)
    part = full.take(index)
    assert len(part) == len(cols)
    rng = np.random.default_rng(3)
    rel = rng.uniform(-4, 8, (3, 5, 2))  # (episodes, obstacles, 2)
    disp = rng.uniform(-3, 3, (3, 5, 2))
    r = np.array([0.1, 0.2, 0.3])
    rho, n_hat = full.distance(rel, r)
    got_rho, got_n = part.distance(rel[:, cols], r)
    assert np.array_equal(got_rho, rho[:, cols]) and np.array_equal(got_n, n_hat[:, cols])
    gap, frac = full.swept_gap(rel, disp, r)
    got_gap, got_frac = part.swept_gap(rel[:, cols], disp[:, cols], r)
    assert np.array_equal(got_gap, gap[:, cols]) and np.array_equal(got_frac, frac[:, cols])
    assert np.array_equal(part.first_contact(rel[:, cols], disp[:, cols], r),
                          full.first_contact(rel, disp, r)[:, cols])
    assert np.array_equal(part.reach(), full.reach()[..., cols])


@pytest.mark.parametrize("block", [7, 100, 10**9])
def test_polygon_batches_in_blocks_give_the_same_bits(monkeypatch, block) -> None:
    """A large batch of positions (a record's rows) goes through `closest` in blocks of
    rows: ρ, ∂ρ/∂X, the bearing and the inside flags are bit for bit the plain reference's,
    however the rows are cut (inside points among them)."""
    monkeypatch.setattr(gp, "BLOCK", block)
    rng = np.random.default_rng(11)
    rel = rng.uniform(-4, 9, (300, 4, 2))
    rel[::7] = np.round(rel[::7])  # on vertices and edges too
    shape = gp.Polygon(A, B, CLOSED, SHAPES)
    rho, part = shape.clearance(rel, 0.1)
    want, off, inside = _own_reference(rel, SHAPES, CLOSED, [1.0] * len(rel))
    assert inside.any()
    assert _bits(rho) == _bits(want - 0.1)
    n_hat = off / np.maximum(np.abs(want), np.finfo(float).tiny)[..., None]
    n_hat = np.where(inside[..., None], -n_hat, n_hat)
    assert _bits(np.ascontiguousarray(shape.gradient(rel, part))) == _bits(n_hat)
    assert _bits(np.ascontiguousarray(shape.bearing(rel))) == _bits(-off)


@settings(max_examples=25, deadline=None)
@given(st.integers(0, 2**32 - 1), st.sampled_from([7, 300, 10**9]), st.booleans())
def test_swept_contact_of_a_broadcast_start_and_in_blocks_gives_the_same_bits(
        seed, block, mixed) -> None:
    """DWA's batches: every sample starts where the robot is (`np.broadcast_to`), which the
    shapes compute once; a large batch goes in blocks of rows. Swept gap, its fraction and
    first contact are bit for bit those of the same start written out, in one pass, for
    straight-edged bodies alone and beside discs and a map (`Mixed`)."""
    from fuzzapf_cli.geometry import Disc, Polygon, stack

    rng = np.random.default_rng(seed)
    bodies = [Polygon.from_vertices(L_SHAPE, True), Polygon.from_vertices(SEGMENT, False),
              Polygon.from_vertices(TRIANGLE, True)]
    if mixed:  # beside a disc (takes the start once) and a map (takes it written out)
        occ = np.zeros((30, 30), dtype=np.int8)
        occ[12:18, 5:25] = 100
        bodies[1:1] = [Disc(np.array([0.6])), gg.Grid.from_cells(occ, 0.2, (0.0, 0.0))]
    shape = stack(bodies)
    k = len(bodies)
    rel = rng.uniform(-4, 9, (2, k, 2))  # two episodes' robots
    disp = rng.normal(0, 4.0, (60, 2, k, 2))  # 60 samples each, many through a body
    disp[::5] = np.round(disp[::5])
    start = np.broadcast_to(rel, disp.shape)
    radius = np.array([0.3, 0.45])
    want_gap, want_frac = shape.swept_gap(np.ascontiguousarray(start), disp, radius)
    want_when = shape.first_contact(np.ascontiguousarray(start), disp, radius)
    import fuzzapf_cli.geometry.polygon as poly

    old = poly.BLOCK
    try:
        poly.BLOCK = block
        gap, frac = shape.swept_gap(start, disp, radius)
        when = shape.first_contact(start, disp, radius)
    finally:
        poly.BLOCK = old
    assert _bits(gap) == _bits(want_gap) and _bits(frac) == _bits(want_frac)
    assert _bits(when) == _bits(want_when)
