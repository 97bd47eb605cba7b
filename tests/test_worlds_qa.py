"""Issue 14 inputs checked against independent references: ROS map_server's pixel rule as
image_loader.cpp spells it (per pixel, on the channels SDL_image hands it), the distance
field against brute force over the occupied squares, and validation of shapes and goals."""

from __future__ import annotations

import io
import json
import math
from pathlib import Path

import numpy as np
import pytest
from matplotlib.path import Path as MplPath
from PIL import Image

from fuzzapf_cli.geometry.grid import Grid, signed_distance
from fuzzapf_cli.scenario import ScenarioError, parse_scenario
from fuzzapf_cli.scenario.rosmap import MapYaml, _decode_image, classify, load_map, read_pgm

THRESH = dict(occupied_thresh=0.65, free_thresh=0.196)


def _map_server(channels: np.ndarray, has_amask: bool, mode: str, negate: bool,
                occ_th: float = 0.65, free_th: float = 0.196) -> list[list[int]]:
    """ROS 1 map_server's loadMapFromFile, pixel by pixel, on SDL_image's 8-bit channels
    (H, W, C), top row first; the result bottom row first, as in the OccupancyGrid. The one
    departure the project documents: without an alpha mask, alpha is 255 (not the last
    colour channel)."""
    h, w, n = channels.shape
    avg_n = n if (mode == "trinary" or not has_amask) else n - 1
    out = [[0] * w for _ in range(h)]
    for j in range(h):
        for i in range(w):
            p = [int(c) for c in channels[j, i]]
            avg = sum(p[:avg_n]) / avg_n
            alpha = p[n - 1] if has_amask else 255
            if negate:
                avg = 255 - avg
            if mode == "raw":
                value = int(avg)
                value = value if value <= 100 else -1
            else:
                occ = (255 - avg) / 255.0
                if occ > occ_th:
                    value = 100
                elif occ < free_th:
                    value = 0
                elif mode == "trinary" or alpha < 1.0:
                    value = -1
                else:
                    value = int(99 * (occ - free_th) / (occ_th - free_th))
            out[h - j - 1][i] = value
    return out


def _png(array: np.ndarray, mode: str | None) -> bytes:
    buf = io.BytesIO()
    img = Image.fromarray(array) if mode is None else Image.fromarray(array, mode=mode)
    img.save(buf, format="PNG")
    return buf.getvalue()


def _spec(mode: str = "trinary", negate: int = 0) -> MapYaml:
    return MapYaml(image="x", resolution=1.0, origin=(0, 0, 0), negate=negate, mode=mode,
                   **THRESH)


def _cells(data: bytes, mode: str = "trinary", negate: int = 0) -> list[list[int]]:
    px, alpha = _decode_image(data)
    return classify(px, alpha, _spec(mode, negate)).tolist()


@pytest.mark.parametrize("mode", ["trinary", "scale", "raw"])
@pytest.mark.parametrize("negate", [0, 1])
def test_grey_alpha_png_reads_as_sdl_expands_it(mode: str, negate: int) -> None:
    """SDL_image turns grey + alpha into RGBA (png_set_gray_to_rgb), so in trinary mode the
    grey weighs three times against the alpha: opaque black is occupied (it read as
    unknown, (0 + 255)/2 grey)."""
    rng = np.random.default_rng(3)
    la = rng.integers(0, 256, size=(5, 7, 2)).astype(np.uint8)
    la[0, 0], la[0, 1], la[0, 2] = (0, 255), (255, 0), (0, 0)
    rgba = np.concatenate([la[..., :1]] * 3 + [la[..., 1:]], axis=-1)
    want = _map_server(rgba, True, mode, bool(negate))
    assert _cells(_png(la, "LA"), mode, negate) == want
    if mode == "trinary" and not negate:
        assert want[-1][:3] == [100, -1, 100]


@pytest.mark.parametrize("mode", ["trinary", "scale", "raw"])
@pytest.mark.parametrize("image_mode", ["L", "RGB", "RGBA"])
def test_png_pixel_rule_matches_map_server(mode: str, image_mode: str) -> None:
    rng = np.random.default_rng(len(mode) + len(image_mode))
    n = {"L": 1, "RGB": 3, "RGBA": 4}[image_mode]
    px = rng.integers(0, 256, size=(6, 9, n)).astype(np.uint8)
    if image_mode == "RGBA":
        px[0, :3, 3] = 0  # transparent: unknown in scale mode
    for negate in (0, 1):
        want = _map_server(px, image_mode == "RGBA", mode, bool(negate))
        arr = px[..., 0] if n == 1 else px
        assert _cells(_png(arr, image_mode), mode, negate) == want


def test_sixteen_bit_png_keeps_the_high_byte() -> None:
    """libpng's png_set_strip_16 (SDL_image's): 52735 = 205·256 + 255 reads as 205, occ
    50/255 = 0.19608, not below free_thresh 0.196: unknown (v/257 = 205.19 read it free)."""
    a = np.array([[52735, 52736, 0, 65535]], dtype=np.uint16)
    px, alpha = _decode_image(_png(a, None))
    assert px[..., 0].tolist() == [[205.0, 206.0, 0.0, 255.0]] and not alpha
    assert classify(px, alpha, _spec()).tolist() == [[-1, 0, 100, 0]]


def test_pgm_maxval_below_255_scales_in_integers_as_sdl_image() -> None:
    """SDL_image scales row[i]·255/maxval in C integers: 35 of 100 is 89 (occ 0.651:
    occupied), not 89.25 (occ 0.65: not above the threshold, unknown)."""
    px = read_pgm(b"P2\n3 1\n100\n35 0 100\n")
    assert px.tolist() == [[89.0, 0.0, 255.0]]
    assert classify(px[..., None], False, _spec()).tolist() == [[100, 100, 0]]
    # the same in binary P5, and a maxval of 255 or above is untouched / exact
    assert read_pgm(b"P5 3 1 100\n" + bytes([35, 0, 100])).tolist() == [[89.0, 0.0, 255.0]]
    assert read_pgm(b"P5 1 1 255\n\x23").tolist() == [[35.0]]
    assert read_pgm(b"P5 1 1 1023\n" + np.array([1023], ">u2").tobytes()).tolist() == [[255.0]]


def _write(tmp: Path, yaml_text: str, pixels: np.ndarray | None = None) -> Path:
    if pixels is not None:
        h, w = pixels.shape
        (tmp / "m.pgm").write_bytes(b"P5\n%d %d\n255\n" % (w, h)
                                    + pixels.astype(np.uint8).tobytes())
    y = tmp / "m.yaml"
    y.write_text(yaml_text)
    return y


BASE = ("image: m.pgm\nresolution: 0.5\norigin: [0.0, 0.0, 0.0]\nnegate: 0\n"
        "occupied_thresh: 0.65\nfree_thresh: 0.196\n")


@pytest.mark.parametrize("negate", ["2", "-1", "'yes'", "0.5", "[0]"])
def test_a_bad_negate_is_one_located_problem(tmp_path: Path, negate: str) -> None:
    y = _write(tmp_path, BASE.replace("negate: 0", f"negate: {negate}"), np.zeros((2, 2)))
    with pytest.raises(ScenarioError) as err:
        load_map(y)
    assert len(err.value.problems) == 1
    assert err.value.problems[0].format().startswith(f"{y}:4:9: negate: must be 0 or 1")


@pytest.mark.parametrize("negate", ["0", "1", "true", "false"])
def test_negate_spellings(tmp_path: Path, negate: str) -> None:
    y = _write(tmp_path, BASE.replace("negate: 0", f"negate: {negate}"),
               np.array([[0, 255]]))
    flip = negate in ("1", "true")
    assert load_map(y).cells.tolist() == [[0, 100] if flip else [100, 0]]


# ------------------------------------------------------------------ the distance field


def _exact(points: np.ndarray, occ: np.ndarray, res: float) -> np.ndarray:
    """Distance from each point (map frame) to the union of the occupied squares, 0 inside."""
    jj, ii = np.nonzero(occ)
    lo = np.stack([ii * res, jj * res], axis=-1)
    d = np.maximum(np.maximum(lo[None] - points[:, None], points[:, None] - lo[None] - res),
                   0.0)
    return np.hypot(d[..., 0], d[..., 1]).min(axis=1)


def test_field_at_cell_centres_is_brute_force_exact() -> None:
    """At every free cell centre D is the distance to the nearest occupied centre − res/2,
    at every occupied one −(distance to the nearest occupied cell with a free 4-neighbour
    + res/2): brute force over all cells."""
    rng = np.random.default_rng(5)
    for _ in range(20):
        h, w = rng.integers(2, 12, 2)
        occ = rng.random((h, w)) < rng.uniform(0.05, 0.6)
        if not occ.any():
            continue
        res = float(rng.uniform(0.05, 2.0))
        sdf = signed_distance(occ, res)
        pad = np.pad(occ, 1, constant_values=False)
        rim = occ & ~(pad[:-2, 1:-1] & pad[2:, 1:-1] & pad[1:-1, :-2] & pad[1:-1, 2:])
        rim[0, :] |= occ[0, :]
        rim[-1, :] |= occ[-1, :]
        rim[:, 0] |= occ[:, 0]
        rim[:, -1] |= occ[:, -1]
        jj, ii = np.mgrid[0:h, 0:w]
        for j in range(h):
            for i in range(w):
                src = rim if occ[j, i] else occ
                d = np.hypot(ii[src] - i, jj[src] - j).min()
                want = -(d + 0.5) * res if occ[j, i] else (d - 0.5) * res
                assert sdf[j, i] == pytest.approx(want, abs=1e-12)


def test_field_between_centres_is_within_its_documented_error() -> None:
    """ρ between centres (bilinear) against the exact distance to the occupied squares on
    random maps: never more than √2/4 ≈ 0.354 cells long (off a convex corner, where the
    field reads (−1/2 + 1/2 + 1/2 + √2 − 1/2)/4 at the corner itself) and never more than
    half a cell short (on the ridge midway between two walls two cells apart, where the
    true distance has a kink the interpolant cannot follow). docs/model.md "Maps"."""
    rng = np.random.default_rng(11)
    lo_err, hi_err = 0.0, 0.0
    for trial in range(30):
        h, w = rng.integers(3, 12, 2)
        occ = rng.random((h, w)) < 0.3
        occ[rng.integers(h), rng.integers(w)] = True
        res = float(rng.uniform(0.1, 2.0))
        yaw = float(rng.uniform(-math.pi, math.pi)) if trial % 2 else 0.0
        origin = rng.uniform(-5, 5, 2)
        cells = np.where(occ, 100, 0).astype(np.int8)
        grid = Grid.from_cells(cells, res, origin, yaw, unknown_occupied=False)
        pm = rng.uniform([0, 0], [w * res, h * res], size=(1500, 2))
        c, s = math.cos(yaw), math.sin(yaw)
        world = origin + np.stack([c * pm[:, 0] - s * pm[:, 1], s * pm[:, 0] + c * pm[:, 1]],
                                  axis=-1)
        rho = grid.clearance(world[:, None, :])[0][:, 0]
        exact = _exact(pm, occ, res)
        free = exact > 0
        err = (rho[free] - exact[free]) / res
        lo_err, hi_err = min(lo_err, err.min()), max(hi_err, err.max())
    assert -0.5 - 1e-9 <= lo_err < -0.4  # both bounds are approached
    assert 0.3 < hi_err <= math.sqrt(2) / 4 + 1e-9
    # the two worst cases, exactly
    one = np.zeros((5, 5), np.int8)
    one[2, 2] = 100
    g = Grid.from_cells(one, 1.0, (0.0, 0.0), unknown_occupied=False)
    assert g.clearance(np.array([[[2.0, 2.0]]]))[0].item() == pytest.approx(math.sqrt(2) / 4)
    walls = np.zeros((3, 6), np.int8)
    walls[:, 1] = walls[:, 4] = 100  # free columns 2 and 3 between them
    g = Grid.from_cells(walls, 1.0, (0.0, 0.0), unknown_occupied=False)
    assert g.clearance(np.array([[[3.0, 1.5]]]))[0].item() == pytest.approx(0.5)  # exact: 1


def test_field_matches_scipy_distances_where_scipy_computes_them() -> None:
    """The free side equals scipy's own Euclidean distance to the occupied centres − res/2
    (`distance_transform_edt` of the free mask), which the field derives from indices."""
    ndimage = pytest.importorskip("scipy.ndimage")
    rng = np.random.default_rng(2)
    occ = rng.random((40, 55)) < 0.2
    sdf = signed_distance(occ, 0.3)
    ref = ndimage.distance_transform_edt(~occ, sampling=0.3) - 0.15
    assert np.allclose(sdf[~occ], ref[~occ], rtol=0, atol=1e-12)
    assert (sdf[occ] < 0).all()


# ------------------------------------------------------------- shapes and validation


HEAD = "robot: {start: [0, 0], radius: 0.5}\ngoal: {position: [20, 0]}\nobstacles:\n"


def _parse(text: str, path: str = "s.yaml"):  # type: ignore[no-untyped-def]
    return parse_scenario(text, path)


@pytest.mark.parametrize("outline", [
    "[[5, -2], [7, 2], [7, -2], [5, 2]]",  # a bowtie: its lobes' signed areas cancel
    "[[4, -2], [8, -2], [6, 0], [8, 2], [4, 2], [6, 0]]",  # touching itself at (6, 0)
    "[[5, -2], [6, -2], [7, -2], [7, 2], [5, 2]]",  # a collinear vertex
    "[[5, -2], [7, -2], [7, -2], [7, 2], [5, 2], [5, -2]]",  # repeated vertices
    "[[10, 0], [10.000001, 0], [10, 1e-7]]",  # small, but a triangle
])
def test_outlines_with_an_inside_are_polygons(outline: str) -> None:
    scn = _parse(HEAD + f"  - {{polygon: {outline}}}\n")
    body = scn.obstacles[0].shape()
    v = np.array(json.loads(outline), dtype=float)
    c = np.asarray(scn.obstacles[0].position)
    rng = np.random.default_rng(0)
    pts = rng.uniform(v.min(axis=0), v.max(axis=0), size=(400, 2))
    inside = MplPath(np.vstack([v, v[:1]])).contains_points(pts)  # both rules agree here
    rho = body.clearance((pts - c)[:, None, :])[0].reshape(-1)
    far = np.abs(rho) > 1e-9 * np.ptp(v)
    assert np.array_equal((rho < 0)[far], inside[far])


@pytest.mark.parametrize("outline", ["[[5, -2], [6, -2], [7, -2]]",
                                     "[[5, 0], [6, 0], [5, 1e-13]]",
                                     "[[1, 1], [1, 1], [1, 1]]"])
def test_outlines_on_one_line_are_refused(outline: str) -> None:
    with pytest.raises(ScenarioError, match=r"s\.yaml:4:15: obstacles\[0\]\.polygon: the "
                       "polygon has no area"):
        _parse(HEAD + f"  - {{polygon: {outline}}}\n")


@pytest.mark.parametrize("body", ["{segment: [[20, -3], [20, 3]]}",
                                  "{polyline: [[19, -3], [20, 0], [19, 3]]}",
                                  "{polygon: [[20, -3], [23, -3], [23, 3], [20, 3]]}",
                                  "{rectangle: {center: [21.5, 0], size: [3, 6]}}"])
def test_a_goal_on_a_wall_with_tolerance_equal_radius_is_refused(body: str) -> None:
    """Reached is distance ≤ tolerance and contact ρ ≤ 0: a goal on a body with tolerance =
    radius (both 0.5, the defaults) is reached only touching. It was accepted (the check
    was gap < radius − tolerance = 0)."""
    with pytest.raises(ScenarioError, match=r"s\.yaml:2:18: goal\.position: goal is 0 units "
                       r"from the body of obstacles\[0\]: the robot \(radius 0\.5\) cannot "
                       "get within the tolerance 0.5"):
        _parse(HEAD + f"  - {body}\n")
    # a larger tolerance reaches it from the robot's side
    _parse(HEAD.replace("[20, 0]}", "[20, 0], tolerance: 0.6}") + f"  - {body}\n")


@pytest.mark.parametrize(("start", "unknown", "ok"), [
    ("[1.25, 1.25]", "occupied", False),  # the centre of an occupied cell
    ("[3.75, 1.25]", "occupied", False),  # an unknown cell, unknown occupied
    ("[3.75, 1.25]", "free", True),  # the same cell, unknown free
    ("[2.25, 3.0]", "occupied", True),  # a free cell well clear
])
def test_start_in_occupied_or_unknown_cells(tmp_path: Path, start: str, unknown: str,
                                            ok: bool) -> None:
    px = np.full((8, 12), 254)
    px[-3:, :3] = 0  # occupied: bottom-left 3 × 3 cells (image rows are top-down)
    px[-3:, 6:9] = 205  # unknown (occ 0.196 is not below free_thresh)
    y = _write(tmp_path, BASE.replace("resolution: 0.5", "resolution: 0.05"), px)
    scn_text = (f"robot: {{start: {start}, radius: 0.2}}\ngoal: {{position: [5, 3]}}\n"
                f"map: {{yaml: {y.name}, unknown: {unknown}}}\n")
    path = str(tmp_path / "s.yaml")
    if ok:
        parse_scenario(scn_text, path)
        return
    with pytest.raises(ScenarioError, match=r"s\.yaml:1:16: robot\.start: robot starts "
                       r"inside obstacles\[0\] \('map'\)"):
        parse_scenario(scn_text, path)


# ---------------------------------------------------------------------- map obstacles


DEAD_END = Path(__file__).resolve().parents[1] / "scenarios" / "maps" / "dead_end" / "map.yaml"
MAP_HEAD = "robot: {start: [15, 30], radius: 0.5}\ngoal: {position: [20, 30]}\n"


@pytest.mark.parametrize(("body", "where", "message"), [
    # two maps were an internal error (exit 1) when the run stacked their bodies
    (f"map: {{yaml: {DEAD_END}}}\nobstacles:\n  - {{map: {{yaml: {DEAD_END}}}}}\n", (3, 6),
     r"map: a scenario has at most one map; obstacles\[0\]\.map is one already"),
    (f"obstacles:\n  - {{map: {{yaml: {DEAD_END}}}}}\n  - {{map: {{yaml: {DEAD_END}}}}}\n",
     (5, 11), r"obstacles\[1\]\.map: a scenario has at most one map; obstacles\[0\]\.map"),
    # a velocity or a position moved the map (its field is fixed), silently
    (f"obstacles:\n  - {{map: {{yaml: {DEAD_END}}}, velocity: [1, 0]}}\n", None,
     r"obstacles\[0\]\.velocity: a map is static"),
    (f"obstacles:\n  - {{map: {{yaml: {DEAD_END}}}, velocity_schedule: [{{t: 1, "
     "velocity: [1, 0]}]}\n", None, r"obstacles\[0\]\.velocity_schedule: a map is static"),
    (f"obstacles:\n  - {{map: {{yaml: {DEAD_END}}}, acceleration: [0, 1]}}\n", None,
     r"obstacles\[0\]\.acceleration: a map is static"),
    (f"obstacles:\n  - {{map: {{yaml: {DEAD_END}}}, position: [3, 3]}}\n", None,
     r"obstacles\[0\]\.position: a map is placed by its map\.yaml's origin"),
    (f"obstacles:\n  - {{map: {{yaml: {DEAD_END}, influence: 2}}, influence: 3}}\n", None,
     r"obstacles\[0\]\.influence: is 3 here and 2 in map\.influence; give it once"),
])
def test_map_obstacles_are_one_static_body(body: str, where: tuple[int, int] | None,
                                           message: str) -> None:
    with pytest.raises(ScenarioError, match=message) as err:
        _parse(MAP_HEAD + body)
    assert err.value.path == "s.yaml" and err.value.line is not None
    if where is not None:
        assert (err.value.line, err.value.column) == where


def test_an_obstacle_maps_influence_is_the_one_the_planners_read(tmp_path: Path) -> None:
    """`obstacles: [{map: {yaml, influence: 1.5}}]` ran with the obstacle's default 5."""
    scn = _parse(MAP_HEAD + f"obstacles:\n  - {{map: {{yaml: {DEAD_END}, influence: 1.5}}}}\n")
    assert scn.obstacles[0].influence == 1.5
    scn = _parse(MAP_HEAD + f"obstacles:\n  - {{map: {{yaml: {DEAD_END}}}, influence: 2.5}}\n")
    assert scn.obstacles[0].influence == 2.5
    # a loaded scenario (its map an obstacle at the origin, both influences written out)
    # reads back from the YAML a log stores
    from fuzzapf_cli.log.serializer import yaml_text

    top = _parse(MAP_HEAD + f"map: {{yaml: {DEAD_END}, influence: 1.5}}\n")
    again = parse_scenario(yaml_text(top.model_dump(mode="json")), "again.yaml")
    assert again.obstacles[-1].influence == 1.5 and again.obstacles[-1].position == (0, 0)


@pytest.mark.parametrize(("ref", "message"), [
    ("''", r"s\.yaml:3:13: map\.yaml: must name a map\.yaml file"),
    ("'.'", r"s\.yaml:3:13: map\.yaml: '.*' is a folder, not a map\.yaml file"),
])
def test_a_map_path_that_names_no_file(tmp_path: Path, ref: str, message: str) -> None:
    with pytest.raises(ScenarioError, match=message):
        parse_scenario(MAP_HEAD + f"map: {{yaml: {ref}}}\n", str(tmp_path / "s.yaml"))


def test_a_segment_of_three_points_says_points() -> None:
    with pytest.raises(ScenarioError, match=r"obstacles\[0\]\.segment: must have exactly 2 "
                       r"points, got 3"):
        _parse(HEAD + "  - {segment: [[0, 3], [1, 3], [2, 3]]}\n")
    with pytest.raises(ScenarioError, match=r"obstacles\[0\]\.segment\[1\]: must have "
                       r"exactly 2 numbers, got 3"):
        _parse(HEAD + "  - {segment: [[0, 3], [1, 3, 4]]}\n")


def test_image_paths_absolute_and_relative(tmp_path: Path) -> None:
    """map_server's rule: an absolute image path as is, else relative to the map.yaml's
    folder (not the working directory, no `~`)."""
    sub = tmp_path / "a"
    sub.mkdir()
    (sub / "m.pgm").write_bytes(b"P5 2 1 255\n\x00\xff")
    y = tmp_path / "m.yaml"
    y.write_text(BASE.replace("image: m.pgm", f"image: {sub / 'm.pgm'}"))
    assert load_map(y).cells.tolist() == [[100, 0]]
    y.write_text(BASE.replace("image: m.pgm", "image: a/m.pgm"))
    assert load_map(y).cells.tolist() == [[100, 0]]
    y.write_text(BASE.replace("image: m.pgm", "image: a"))
    with pytest.raises(ScenarioError, match=r"m\.yaml:1:8: image: a: "):
        load_map(y)


# ----------------------------------------------------------------- sweeps keep the map


@pytest.mark.parametrize("draws", [
    "random:\n  obstacles: {count: [1, 2], radius: [0.3, 1.0], speed: [0.0, 0.2], "
    "region: [[30, 10], [70, 50]], influence: [2, 3]}\n",
    "kinds: [random_walls]\nrandom:\n  robot.start: [[12, 25], [18, 35]]\n",
])
def test_a_sweep_over_a_map_base_keeps_the_map(tmp_path: Path, draws: str) -> None:
    """The map is the world the obstacles are drawn into: a base with a map lost it
    whenever a sweep drew the obstacles (`random.obstacles` replaced the base's, `kinds:`
    put a generator's in their place), so dead_end_map's trap was gone from every world."""
    from fuzzapf_cli.sweep.draw import Plan

    base = Path(__file__).resolve().parents[1] / "scenarios" / "dead_end_map.yaml"
    f = tmp_path / "s.yaml"
    f.write_text(f"name: m\nbase: {base}\nepisodes: 2\nseed: 3\nplanners: [fuzzy]\n{draws}")
    plan = Plan.load(f)
    for i in range(2):
        scn = plan.scenario(plan.episode(i), 0)
        maps = [ob for ob in scn.obstacles if ob.map is not None]
        assert len(maps) == 1 and scn.obstacles[-1] is maps[0]
        assert maps[0].map.yaml == str(base.parent / "maps" / "dead_end" / "map.yaml")
        assert len(scn.obstacles) > 1  # and the drawn ones beside it


def test_a_map_with_nothing_to_avoid_is_a_located_error(tmp_path: Path) -> None:
    """No occupied cell and unknown cells free: ρ is +∞ everywhere, which every planner
    turned into an internal error (NaN to integer) or a 'not finite' record; now refused
    at load, in the scenario, with what to do."""
    _write(tmp_path, BASE, np.full((6, 6), 254))
    text = ("robot: {start: [10, 10]}\ngoal: {position: [20, 20]}\n"
            "map: {yaml: m.yaml, unknown: free}\n")
    with pytest.raises(ScenarioError, match=r"s\.yaml:3:13: map\.yaml: the map m\.yaml has "
                       "no cell to avoid"):
        parse_scenario(text, str(tmp_path / "s.yaml"))
    parse_scenario(text.replace("free", "occupied"), str(tmp_path / "s.yaml"))  # its rim


def test_map_gradient_is_the_interpolants_slope() -> None:
    """∂ρ/∂X is the unit slope of ρ itself (central differences), off the cell-centre lines
    where the bilinear interpolant is smooth, on a random yawed map."""
    rng = np.random.default_rng(8)
    occ = rng.random((12, 14)) < 0.2
    cells = np.where(occ, 100, 0).astype(np.int8)
    res, yaw, origin = 0.4, 0.7, np.array([1.0, -2.0])
    g = Grid.from_cells(cells, res, origin, yaw, unknown_occupied=False)
    pm = rng.uniform([0.0, 0.0], [14 * res, 12 * res], size=(400, 2))
    frac = (pm / res - 0.5) % 1.0
    pm = pm[((frac > 1e-3) & (frac < 1 - 1e-3)).all(axis=1)]  # off the centre lines
    c, s = math.cos(yaw), math.sin(yaw)
    world = origin + pm @ np.array([[c, s], [-s, c]])
    _, part = g.clearance(world[:, None, :])
    n_hat = g.gradient(world[:, None, :], part)[:, 0]
    h = 1e-7
    num = np.stack([(g.clearance((world + dx)[:, None, :])[0][:, 0]
                     - g.clearance((world - dx)[:, None, :])[0][:, 0]) / (2 * h)
                    for dx in (np.array([h, 0.0]), np.array([0.0, h]))], axis=-1)
    norm = np.hypot(num[:, 0], num[:, 1])
    ok = norm > 1e-3
    assert ok.mean() > 0.95
    assert np.allclose(n_hat[ok], num[ok] / norm[ok, None], atol=1e-5)
    assert np.allclose(np.hypot(n_hat[ok, 0], n_hat[ok, 1]), 1.0)
