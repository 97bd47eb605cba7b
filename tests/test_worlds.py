"""Walls, polygons and maps in scenarios: schema spellings, located errors, runs, logs, plots."""

from __future__ import annotations

import json
import math
import re
import shutil
from pathlib import Path

import jsonschema
import numpy as np
import pytest
from mcap.reader import make_reader

from fuzzapf_cli import log as fzlog
from fuzzapf_cli.engine import simulate
from fuzzapf_cli.scenario import ScenarioError, bundled_dir, parse_scenario

MAPS = bundled_dir() / "maps"

ROBOT_GOAL = "robot: {start: [0, 0], velocity: [0.5, 0]}\ngoal: {position: [20, 0]}\n"


def _scn(obstacles: str, extra: str = "", path: str = "s.yaml"):
    return parse_scenario(ROBOT_GOAL + extra + "obstacles:\n" + obstacles, path)


def test_every_spelling_has_a_body_and_a_reference_point() -> None:
    scn = _scn("  - segment: [[5, 3], [9, 3]]\n"
               "  - polyline: [[5, -3], [9, -3], [9, -6]]\n"
               "  - polygon: [[12, 2], [14, 2], [13, 4]]\n"
               "  - rectangle: {center: [12, -3], size: [2, 1], angle: 0.5}\n"
               "  - position: [3, 8]\n")
    kinds = [o.kind for o in scn.obstacles]
    assert kinds == ["polygon"] * 4 + ["disc"]
    assert scn.obstacles[0].position == (7.0, 3.0)
    assert scn.obstacles[3].position == pytest.approx((12.0, -3.0))
    # ρ of the wall seen from below its middle: 3 − robot radius
    body = scn.obstacles[0].shape()
    rho, n_hat = body.distance(np.array([[0.0, -3.0]]), 0.5)
    assert rho[0] == pytest.approx(2.5) and n_hat[0] == pytest.approx([0.0, -1.0])


@pytest.mark.parametrize(("obstacle", "where", "message"), [
    ("  - polygon: [[-1, -1], [1, -1], [1, 1], [-1, 1]]\n", (1, 16),
     "robot.start: robot starts inside obstacles[0]"),
    ("  - polygon: [[19, -1], [21, -1], [21, 1], [19, 1]]\n", (2, 18),
     "goal.position: goal lies inside the body of obstacles[0]"),
    ("  - segment: [[0.2, -2], [0.2, 2]]\n", (1, 16), "robot starts inside obstacles[0]"),
    ("  - polygon: [[5, 5], [6, 6], [7, 7]]\n", (4, 14), "obstacles[0].polygon: the polygon "
     "has no area"),
    ("  - segment: [[5, 5], [6, 6]]\n    radius: 1\n", (5, 13), "obstacles[0].radius: radius "
     "is for discs"),
    ("  - segment: [[5, 5], [6, 6]]\n    polygon: [[1, 1], [2, 1], [2, 2]]\n", (5, 14),
     "an obstacle has one body"),
    ("  - rectangle: {center: [5, 5], size: [0, 1]}\n", (4, 40), "must be > 0"),
])
def test_bad_shapes_are_located(obstacle: str, where: tuple[int, int], message: str) -> None:
    with pytest.raises(ScenarioError, match=re.escape(message)) as err:
        _scn(obstacle)
    assert (err.value.line, err.value.column) == where


def test_a_moving_wall_that_sweeps_through_the_robot_is_a_collision() -> None:
    # the wall moves 6 units per step: at no sample does it overlap the robot
    scn = _scn("  - segment: [[3, -2], [3, 2]]\n    velocity: [-6, 0]\n    influence: 0.5\n",
               "sim: {dt: 1.0, max_steps: 20}\n")
    m = simulate(scn, "traditional").metrics
    assert m.outcome == "collision"
    assert "between steps" in m.reason


def test_theta_is_measured_to_the_nearest_point_of_a_wall() -> None:
    scn = _scn("  - segment: [[4, 1], [40, 1]]\n    influence: 3.0\n",
               "planner: {theta_reference: goal}\n")
    rec = simulate(scn, "fuzzy").record
    # the wall runs beside the path: its nearest point is straight up from the robot, while
    # its reference point (the middle, far ahead) would read almost dead ahead
    i = int(np.flatnonzero(rec.robot[:, 0] > 6)[0])
    x, g = rec.robot[i], rec.goal[i]
    to_goal = math.atan2(g[1] - x[1], g[0] - x[0])
    assert rec.theta[i, 0] == pytest.approx(math.pi / 2 - to_goal, abs=1e-9)


def _map_scenario(tmp: Path, start: str = "[-18, -6]", yaml_text: str | None = None) -> Path:
    shutil.copytree(MAPS / "turtlebot3_world", tmp / "m")
    if yaml_text is not None:
        (tmp / "m" / "map.yaml").write_text(yaml_text)
    p = tmp / "s.yaml"
    p.write_text("units: {meters_per_unit: 0.1}\nsim: {dt: 0.5, max_steps: 400}\n"
                 f"robot: {{start: {start}, velocity: [0.5, 0], radius: 1.0}}\n"
                 "goal: {position: [18, 8]}\n"
                 "map: {yaml: m/map.yaml, influence: 3.0}\n")
    return p


def test_map_scenario_runs_logs_and_plots(cli, tmp_path: Path) -> None:
    from fuzzapf_cli.scenario import load_scenario

    scn = load_scenario(_map_scenario(tmp_path))
    assert scn.obstacles[-1].name == "map" and scn.obstacles[-1].kind == "map"
    run = simulate(scn, "fuzzy")
    assert run.metrics.outcome == "reached"
    out = fzlog.write_log(run, tmp_path / "r.mcap")
    with out.open("rb") as f:
        msgs = [(c.topic, s, m) for s, c, m in make_reader(f).iter_messages(topics=["/map"])]
    assert len(msgs) == 1
    _, schema, message = msgs[0]
    grid = json.loads(message.data)
    jsonschema.validate(grid, json.loads(schema.data))
    assert grid["column_count"] == 384 and grid["cell_size"]["x"] == pytest.approx(0.5)
    assert grid["pose"]["position"]["x"] == pytest.approx(-100.0)
    with out.open("rb") as f:
        (_, schema, message), = [(c.topic, s, m) for s, c, m in make_reader(f).iter_messages(
            topics=["/map/influence"])]
    scene = json.loads(message.data)
    jsonschema.validate(scene, json.loads(schema.data))
    assert schema.name == "foxglove.SceneUpdate" and message.log_time == 0
    (line,) = scene["entities"][0]["lines"]
    assert line["type"] == 2 and len(line["points"]) > 100  # a LINE_LIST round the walls
    back = fzlog.read_log(out)
    assert back.scenario.obstacles[-1].kind == "map"
    np.testing.assert_array_equal(back.record.robot, run.record.robot)
    result = cli("plot", out, "-o", tmp_path / "r.png")
    assert result.exit_code == 0, result.stdout
    assert (tmp_path / "r.png").stat().st_size > 10_000


def test_a_moved_log_still_has_its_map(cli, tmp_path: Path) -> None:
    """The log carries its map files: moved to another folder, with the scenario's map
    edited and then deleted, it still re-reads the map the run had, and plots."""
    from fuzzapf_cli.scenario import load_scenario

    (tmp_path / "a").mkdir()
    scn = load_scenario(_map_scenario(tmp_path / "a"))
    run = simulate(scn.model_copy(update={"sim": scn.sim.model_copy(
        update={"max_steps": 40})}), "fuzzy")
    out = fzlog.write_log(run, tmp_path / "a" / "r.mcap")
    moved = tmp_path / "elsewhere" / "r.mcap"
    moved.parent.mkdir()
    shutil.move(out, moved)
    (tmp_path / "a" / "m" / "map.pgm").write_bytes(b"P5\n3 3\n255\n" + bytes(9))  # edited
    back = fzlog.read_log(moved).scenario
    grid, want = back.obstacles[-1].shape(), scn.obstacles[-1].shape()
    np.testing.assert_array_equal(grid.cells, want.cells)
    assert grid.resolution == want.resolution
    np.testing.assert_array_equal(grid.origin, want.origin)
    shutil.rmtree(tmp_path / "a")  # deleted
    result = cli("plot", moved, "-o", tmp_path / "r.png")
    assert result.exit_code == 0, result.stdout
    assert fzlog.read_log(moved).scenario.obstacles[-1].shape().cells.shape == (384, 384)


def test_log_shows_each_wall_and_polygon_influence_boundary(tmp_path: Path) -> None:
    """/scene draws the boundary of a wall's or polygon's influence region (ρ = ρ0) as a
    LINE_LIST in the body's frame, beside its outline, valid against the schema."""
    from fuzzapf_cli.geometry import polygon as gp

    run = simulate(parse_scenario((bundled_dir() / "room_furniture.yaml").read_text(),
                                  "r.yaml"), "fuzzy")
    out = fzlog.write_log(run, tmp_path / "r.mcap")
    with out.open("rb") as f:
        schema, _, message = next(make_reader(f).iter_messages(topics=["/scene"]))
    scene = json.loads(message.data)
    jsonschema.validate(scene, json.loads(schema.data))
    ents = {e["id"]: e for e in scene["entities"]}
    drawn = 0
    for j, ob in enumerate(run.scenario.obstacles):
        if ob.kind in ("disc", "map"):
            continue
        lines = [ln for ln in ents[f"obstacle/{j}"]["lines"] if ln["type"] == 2]
        assert len(lines) == 1, ob.name
        pts = np.array([[p["x"], p["y"]] for p in lines[0]["points"]])
        body = ob.shape()
        rho, _ = body.clearance(pts[:, None, :])  # the points are in the body's frame
        assert np.abs(rho - ob.influence).max() < 1e-6, ob.name
        drawn += 1
    assert drawn >= 2
    assert gp.influence_outline(np.array([[0.0, 0.0], [1.0, 0.0]]), False, 0.0).size == 0


#: outlines whose edges cross one another (closed and open) and a concave one; "zig" has a
#: small cell whose stretch of ρ0-boundary the sampled outline (8 parts an edge) missed
CROSSING_OUTLINES = {
    "bowtie": ([[0, 0], [4, 4], [4, 0], [0, 4]], True),
    "star": ([[0, 3], [1.8, -2.4], [-2.9, 0.9], [2.9, 0.9], [-1.8, -2.4]], True),
    "zig": ([[0, 0], [6, 0], [6, 1], [1, 1], [1, -2], [3, -2], [3, 2]], True),
    "open_cross": ([[0, 0], [4, 4], [4, 0], [0, 4]], False),
    "L": ([[0, 0], [4, 0], [4, 1], [1, 1], [1, 3], [0, 3]], True),
}


@pytest.mark.parametrize("r", [0.3, 1.0, 2.5])
@pytest.mark.parametrize("name", list(CROSSING_OUTLINES))
def test_polygon_influence_outline_misses_no_stretch(name: str, r: float) -> None:
    """polygon.influence_outline against the exact boundary {ρ = ρ0}, sampled densely on
    every offset line and vertex circle (kept where ρ = ρ0): every one of those points
    lies within a chord's sagitta of the drawn outline, every drawn point is at ρ0, and
    every end meets another (closed), also where edges cross each other."""
    from fuzzapf_cli.geometry import polygon as gp

    v, closed = np.array(CROSSING_OUTLINES[name][0], dtype=float), CROSSING_OUTLINES[name][1]
    body = gp.Polygon.from_vertices(v, closed)
    seg = gp.influence_outline(v, closed, r)
    rho, _ = body.clearance(seg.reshape(-1, 1, 2))
    assert np.abs(rho - r).max() < 1e-7
    n = 1500
    a, b = gp.edges_of([v], [closed])
    t = np.linspace(0.0, 1.0, n)[:, None]
    cand = []
    for p, q in zip(a[0], b[0], strict=True):
        e = q - p
        nrm = np.array([-e[1], e[0]]) / np.hypot(*e) * r
        cand += [p + nrm + t * e, p - nrm + t * e]
    th = np.linspace(0.0, 2 * np.pi, n)
    cand += [c + r * np.stack([np.cos(th), np.sin(th)], axis=-1) for c in v]
    cand = np.concatenate(cand)
    on, _ = body.clearance(cand[:, None, :])
    truth = cand[np.abs(on[:, 0] - r) < 1e-9]
    p0, d = seg[:, 0], seg[:, 1] - seg[:, 0]
    s = np.clip(((truth[:, None] - p0) * d).sum(-1) / (d * d).sum(-1), 0.0, 1.0)
    gap = np.hypot(*(truth[:, None] - p0 - s[..., None] * d).transpose(2, 0, 1)).min(axis=1)
    assert gap.max() <= r * (1 - math.cos(math.pi / 24)) + 1e-9
    ends = seg.reshape(-1, 2)
    near = np.hypot(*(ends[:, None] - ends[None]).transpose(2, 0, 1)) < 1e-6
    assert ((near.sum(axis=1) % 2) == 0).all()


@pytest.mark.parametrize(("yaw", "level"), [(0.0, 1.13), (0.4, 1.13), (0.0, 1.1)])
def test_a_maps_influence_outline_lies_on_rho0_and_closes(yaw: float, level: float) -> None:
    """Grid.influence_outline: every end of every piece lies on ρ = ρ0 of the map's own
    (bilinear) field, and every end inside the grid is shared by exactly two pieces, so
    the outline is closed, with no stretch missing (a level through cell centres, 1.1 here,
    may join up to three pieces' ends there); the same map gives the same pieces."""
    from fuzzapf_cli.geometry import grid as gg

    cells = np.zeros((60, 80), dtype=np.int8)
    cells[20:30, 10:50] = 100  # a wall
    cells[35:55, 60:64] = 100  # a post
    yy, xx = np.mgrid[:60, :80]
    cells[(xx - 25) ** 2 + (yy - 45) ** 2 < 36] = 100  # a round pillar
    grid = gg.Grid.from_cells(cells, 0.2, (1.0, -2.0), yaw)
    seg = grid.influence_outline(level)
    assert len(seg) > 100 and np.all(np.any(seg[:, 0] != seg[:, 1], axis=-1))
    pts = seg.reshape(-1, 2)
    rho, _ = gg.grid_distance(pts, grid.sdf, grid.origin, grid.resolution, grid.yaw)
    np.testing.assert_allclose(rho, level, atol=1e-9)
    _, counts = np.unique(np.round(pts, 9), axis=0, return_counts=True)
    assert set(counts.tolist()) <= ({2} if level == 1.13 else {2, 4, 6})
    assert (counts == 2).mean() > 0.9
    np.testing.assert_array_equal(gg.Grid.from_cells(cells, 0.2, (1.0, -2.0), yaw)
                                  .influence_outline(level), seg)
    empty = gg.Grid.from_cells(np.zeros((5, 5), dtype=np.int8), 0.2, (0, 0), 0.0,
                               unknown_occupied=False)
    assert empty.influence_outline(1.0).shape == (0, 2, 2)


def test_map_errors_are_located(tmp_path: Path) -> None:
    from fuzzapf_cli.scenario import load_scenario

    p = _map_scenario(tmp_path / "a", start="[0, 0]")  # the central pillar
    with pytest.raises(ScenarioError, match="robot starts inside obstacles\\[0\\] \\('map'\\)"
                       ) as err:
        load_scenario(p)
    assert (err.value.path, err.value.line, err.value.column) == (str(p), 3, 16)

    p = _map_scenario(tmp_path / "b", yaml_text="image: map.pgm\nresolution: 0\n"
                      "origin: [0, 0, 0]\nnegate: 0\noccupied_thresh: 0.65\nfree_thresh: 0.2\n")
    with pytest.raises(ScenarioError, match="resolution: must be > 0") as err:
        load_scenario(p)
    assert err.value.path.endswith("map.yaml") and err.value.line == 2

    p = _map_scenario(tmp_path / "c", yaml_text="image: gone.pgm\nresolution: 0.05\n"
                      "origin: [0, 0, 0]\nnegate: 0\noccupied_thresh: 0.65\nfree_thresh: 0.2\n")
    with pytest.raises(ScenarioError, match="image: no such image file") as err:
        load_scenario(p)
    assert (err.value.line, err.value.column) == (1, 8)

    p = _map_scenario(tmp_path / "d")
    p.write_text(p.read_text().replace("m/map.yaml", "nowhere/map.yaml"))
    with pytest.raises(ScenarioError, match=r"map\.yaml: no such map file") as err:
        load_scenario(p)
    assert (err.value.path, err.value.line) == (str(p), 5)


def test_cli_validate_reports_a_start_inside_a_wall(cli, tmp_path: Path) -> None:
    p = _map_scenario(tmp_path, start="[0, 0]")
    result = cli("validate", p)
    assert result.exit_code == 2
    assert f"{p}:3:16: robot.start: robot starts inside" in result.stdout


def test_run_report_of_shapes_and_maps(cli) -> None:
    for name in ("room_furniture", "turtlebot3_world"):
        result = cli("run", name, "--no-log")
        assert result.exit_code == 0, result.stdout
        assert "polygon" in result.stdout or "map" in result.stdout


# --------------------------------------------------------------------------- escapes


def test_escape_variants_in_compare_and_the_scenario_key(cli) -> None:
    result = cli("compare", "fuzzy", "fuzzy+wall_follow", "fuzzy+virtual_goal",
                 "--scenario", "u_trap", "--json")
    assert result.exit_code == 0, result.stdout
    got = {r["planner"]: r["outcome"] for r in json.loads(result.stdout)["results"]}
    assert got == {"fuzzy": "stuck", "fuzzy+wall_follow": "reached",
                   "fuzzy+virtual_goal": "reached"}
    scn = parse_scenario((bundled_dir() / "u_trap.yaml").read_text()
                         .replace("planner: {kind: fuzzy}",
                                  "planner: {kind: fuzzy, escape: wall_follow}"), "u.yaml")
    by_key = simulate(scn, "fuzzy")
    by_name = simulate(parse_scenario((bundled_dir() / "u_trap.yaml").read_text(), "u.yaml"),
                       "fuzzy+wall_follow")
    assert by_key.metrics.outcome == "reached"
    np.testing.assert_array_equal(by_key.record.robot, by_name.record.robot)


def test_unknown_strategies_are_refused(cli) -> None:
    result = cli("run", "u_trap", "--planner", "fuzzy+teleport", "--no-log")
    assert result.exit_code == 2
    assert "unknown planner 'fuzzy+teleport'" in result.stdout + result.stderr
    with pytest.raises(ScenarioError, match=r"planner\.escape: must be one of none"):
        parse_scenario(ROBOT_GOAL + "planner: {escape: teleport}\n", "s.yaml")
    with pytest.raises(ScenarioError, match="unknown planner 'fuzzy\\+teleport'"):
        parse_scenario(ROBOT_GOAL + "expect: {fuzzy+teleport: reached}\n", "s.yaml")


def test_random_walk_repeats_bit_for_bit() -> None:
    scn = parse_scenario((bundled_dir() / "local_minimum.yaml").read_text(), "l.yaml")
    a, b = simulate(scn, "fuzzy+random_walk"), simulate(scn, "fuzzy+random_walk")
    np.testing.assert_array_equal(a.record.robot, b.record.robot)
    other = parse_scenario((bundled_dir() / "local_minimum.yaml").read_text()
                           .replace("max_steps: 1000}", "max_steps: 1000, seed: 5}"), "l.yaml")
    assert not np.array_equal(simulate(other, "fuzzy+random_walk").record.robot[:200],
                              a.record.robot[:200])


DIFF_DRIVE = "kinematics: {model: diff_drive, max_omega: 0.3, max_accel: 0.25}"


@pytest.mark.parametrize(("name", "robot", "want"), [
    ("u_trap", "robot: {start: [0, 0], velocity: [0.5, 0.0], radius: 0.5}",
     # virtual_goal reached it only while the guard checked the command, not the step:
     # 20 of its steps came closer to the U than the guard promised (by up to 0.07)
     {"fuzzy": "stuck", "fuzzy+wall_follow": "reached", "fuzzy+virtual_goal": "stuck"}),
    ("dead_end_map", "robot: {start: [15, 30], velocity: [0.5, 0.0], radius: 1.5}",
     {"fuzzy": "stuck", "fuzzy+wall_follow": "reached"}),
])
def test_escapes_steer_a_differential_drive_robot(name, robot, want) -> None:
    """The escapes choose a direction; on a differential-drive robot the heading controller
    follows it within the turning and acceleration limits, and the measured outcomes hold:
    the paper's method stuck, wall following out of the trap (a polygon U and a map's dead
    end)."""
    path = bundled_dir() / f"{name}.yaml"
    text = path.read_text()
    assert robot in text
    scn = parse_scenario(text.replace(robot, robot[:-1] + ", " + DIFF_DRIVE + "}"), str(path))
    for planner, outcome in want.items():
        run = simulate(scn, planner)
        assert run.metrics.outcome == outcome, planner
        turn = np.abs(np.diff(np.unwrap(run.record.heading))) / scn.sim.dt
        assert turn.max() <= 0.3 * (1 + 1e-9), planner
        speed = np.hypot(*run.record.robot_vel.T)
        assert np.all(np.diff(speed) <= 0.25 * scn.sim.dt * (1 + 1e-9) + 1e-12), planner


def test_sweeps_draw_walls_and_compare_escape_variants(tmp_path: Path) -> None:
    from fuzzapf_cli.sweep.spec import SweepSpec

    spec = SweepSpec.model_validate({"name": "w", "episodes": 2, "seed": 1,
                                     "planners": ["fuzzy", "fuzzy+wall_follow"],
                                     "kinds": ["random_walls"]})
    assert spec.planners == ["fuzzy", "fuzzy+wall_follow"]
    with pytest.raises(ValueError, match="unknown planner 'fuzzy\\+teleport'"):
        SweepSpec.model_validate({"name": "w", "episodes": 2, "planners": ["fuzzy+teleport"],
                                  "kinds": ["random_walls"]})
