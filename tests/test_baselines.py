"""The baseline planners: DWA (our numpy implementation) and ORCA (RVO2 through pyrvo)."""

from __future__ import annotations

import math
import sys
from collections.abc import Callable
from pathlib import Path

import numpy as np
import pytest
from hypothesis import given, settings
from hypothesis import strategies as st

from fuzzapf_cli.engine import motion_of, simulate, simulate_lockstep
from fuzzapf_cli.errors import FuzzapfError
from fuzzapf_cli.geometry import Disc
from fuzzapf_cli.kinematics import wrap_angle
from fuzzapf_cli.planners import World, make_planner
from fuzzapf_cli.planners.dwa import choose, dynamic_window, unit_disc_grid
from fuzzapf_cli.scenario import Scenario, bundled_scenarios, load_scenario

pytest.importorskip("pyrvo")  # in the test extra: CI tests ORCA

BASELINES = ("orca", "dwa")
finite = st.floats(-5.0, 5.0, allow_nan=False)


def _scn(obstacles: list[dict] | None = None, **robot: object) -> Scenario:
    return Scenario.model_validate({
        "robot": {"start": [0, 0], "velocity": [0.5, 0], **robot},
        "goal": {"position": [30, 0]}, "sim": {"max_steps": 400},
        "obstacles": obstacles or []})


#: an obstacle that crosses the straight line to the goal when the robot gets there
CROSSING = [{"position": [15, -15], "velocity": [0, 0.5], "radius": 0.5}]


# ---------------------------------------------------------------- DWA's window, exactly


@settings(max_examples=200, deadline=None)
@given(vx=finite, vy=finite, v_max=st.floats(0.05, 3.0), reach=st.floats(1e-3, 2.0))
def test_window_keeps_speed_and_acceleration_limits(vx, vy, v_max, reach):
    v = np.array([vx, vy])
    speed = math.hypot(vx, vy)
    if speed > v_max:  # the engine never hands DWA a velocity above its limit
        v *= v_max / speed
    cand = dynamic_window(v, np.float64(v_max), np.float64(reach), unit_disc_grid(3, 8))
    assert (np.hypot(cand[:, 0], cand[:, 1]) <= v_max * (1 + 1e-12)).all()
    dv = cand - v
    assert (np.hypot(dv[:, 0], dv[:, 1]) <= reach * (1 + 1e-9) + 1e-12).all()


def test_window_without_acceleration_limit_is_the_speed_disc():
    grid = unit_disc_grid(2, 6)
    cand = dynamic_window(np.array([0.3, 0.0]), np.float64(2.0), None, grid)
    speeds = np.hypot(cand[:, 0], cand[:, 1])
    assert speeds.max() == pytest.approx(2.0) and speeds.min() == 0.0
    assert len(grid) == 1 + 2 * 6  # standing still, then rings x headings


def test_dwa_broadcasts_over_episodes():
    """A leading episode dimension gives each episode the decision it gets alone."""
    rng = np.random.default_rng(3)
    e, k = 4, 3
    x = rng.uniform(-1, 1, (e, 2))
    world = World(x, rng.uniform(-0.2, 0.2, (e, 2)), rng.uniform(5, 10, (e, 2)),
                  np.zeros((e, 2)), x[:, None, :] + rng.uniform(-3, 3, (e, k, 2)),
                  rng.uniform(-0.3, 0.3, (e, k, 2)), Disc(np.full((e, k), 0.5)),
                  np.full((e, k), 2.0), np.full(e, 0.5))
    from fuzzapf_cli.planners import Motion

    kw = dict(alpha=1.0, beta=1.0, gamma=0.3, clearance_range=1.0, horizon=5.0, rings=4,
              headings=24)
    world.motion = Motion(1.0, np.full(e, 0.5), np.full(e, math.inf), np.full(e, 0.2),
                          np.ones(e))
    both = choose(world, **kw)
    for i in range(e):
        one = World(world.x[i], world.v[i], world.goal[i], world.v_goal[i], world.obs_pos[i],
                    world.obs_vel[i], Disc(np.full(k, 0.5)), world.rho0[i], 0.5,
                    motion=Motion(1.0, 0.5, math.inf, 0.2, 1.0))
        d = choose(one, **kw)
        np.testing.assert_array_equal(both.velocity[i], d.velocity)
        np.testing.assert_allclose(both.gap[i], d.gap, rtol=1e-12)


@settings(max_examples=200, deadline=None)
@given(seed=st.integers(0, 2**32 - 1), k=st.integers(1, 6), accel=st.booleans(),
       episodes=st.integers(1, 4))
def test_dwa_leaves_out_only_obstacles_that_change_nothing(seed, k, accel, episodes):
    """The obstacles DWA culls (too far to matter within the horizon) change no decision:
    the same bits as with every obstacle kept, alone and in a batch."""
    import dataclasses

    from fuzzapf_cli.planners import Motion
    from fuzzapf_cli.planners.dwa import predict, setting_of

    rng = np.random.default_rng(seed)
    e = episodes
    x = rng.uniform(-1, 1, (e, 2))
    world = World(x, rng.uniform(-0.3, 0.3, (e, 2)), rng.uniform(3, 10, (e, 2)),
                  np.zeros((e, 2)), x[:, None, :] + rng.uniform(-6, 6, (e, k, 2)),
                  rng.uniform(-0.5, 0.5, (e, k, 2)), Disc(rng.uniform(0.2, 1.0, (e, k))),
                  np.full((e, k), 2.0), np.full(e, 0.5),
                  motion=Motion(0.1, np.full(e, 0.5), np.full(e, math.inf),
                                np.full(e, 0.3) if accel else None, np.ones(e)))
    grid = unit_disc_grid(4, 24)
    st_ = setting_of(world, 1.0, 2.0, grid)
    every = dataclasses.replace(st_, near_b=np.full_like(st_.near_b, np.inf))
    cand = dynamic_window(world.v, st_.v_max, st_.reach, grid)
    rel = x[:, None, :] - world.obs_pos
    rho = world.shape.clearance(rel, world.robot_radius)[0]
    culled = predict(cand, rel, rho, world.obs_vel, world.shape, st_, 2.0, world.robot_radius)
    kept = predict(cand, rel, rho, world.obs_vel, world.shape, every, 2.0, world.robot_radius)
    np.testing.assert_array_equal(culled[0], kept[0])
    first = [np.full(cand.shape[:2], np.inf) if f is None else f for f in (culled[1], kept[1])]
    np.testing.assert_array_equal(*first)


@settings(max_examples=60, deadline=None)
@given(seed=st.integers(0, 2**32 - 1), k=st.integers(1, 4), episodes=st.integers(1, 4))
def test_dwa_culls_other_bodies_exactly_alone_and_in_a_batch(seed, k, episodes):
    """Segments DWA leaves out (no episode can reach them within the horizon) change no
    decision, and each episode of a batch gets the same bits as alone, whichever segments
    the other episodes keep."""
    import dataclasses

    from fuzzapf_cli.geometry import Polygon, stack, stack_episodes
    from fuzzapf_cli.planners import Motion
    from fuzzapf_cli.planners.dwa import predict, setting_of

    rng = np.random.default_rng(seed)
    e = episodes
    shapes = [stack([Polygon.from_vertices(rng.uniform(-1, 1, (2, 2)), False)
                     for _ in range(k)]) for _ in range(e)]
    x = rng.uniform(-1, 1, (e, 2))
    obs = x[:, None, :] + rng.uniform(-6, 6, (e, k, 2))
    obs_vel = rng.uniform(-0.5, 0.5, (e, k, 2))

    def world(rows: slice) -> World:
        n = len(x[rows])
        return World(x[rows], np.zeros((n, 2)), np.full((n, 2), 5.0), np.zeros((n, 2)),
                     obs[rows], obs_vel[rows], stack_episodes(shapes[rows]),
                     np.full((n, k), 2.0), np.full(n, 0.5),
                     motion=Motion(0.1, np.full(n, 0.5), np.full(n, math.inf), None,
                                   np.ones(n)))

    grid = unit_disc_grid(4, 24)

    def run(w: World, keep_all: bool = False) -> tuple[np.ndarray, np.ndarray]:
        st_ = setting_of(w, 1.0, 2.0, grid)
        if keep_all:
            st_ = dataclasses.replace(st_, near_b=np.full_like(st_.near_b, np.inf))
        cand = dynamic_window(w.v, st_.v_max, st_.reach, grid)
        rel = w.x[:, None, :] - w.obs_pos
        rho = w.shape.clearance(rel, w.robot_radius)[0]
        clear, first = predict(cand, rel, rho, w.obs_vel, w.shape, st_, 2.0, w.robot_radius)
        return clear, np.full(clear.shape, np.inf) if first is None else first

    together = run(world(slice(None)))
    for got, want in zip(together, run(world(slice(None)), keep_all=True), strict=True):
        np.testing.assert_array_equal(got, want)
    for i in range(e):
        for got, want in zip(together, run(world(slice(i, i + 1))), strict=True):
            np.testing.assert_array_equal(got[:, i:i + 1], want)


# ---------------------------------------------------------------- both, in the engine


@pytest.mark.parametrize("planner", BASELINES)
def test_reaches_the_goal_in_open_space(planner):
    run = simulate(_scn(), planner)
    assert run.metrics.outcome == "reached", run.metrics.reason
    assert run.metrics.path_length == pytest.approx(30.0, abs=0.6)  # the straight line


@pytest.mark.parametrize("planner", BASELINES)
def test_avoids_a_crossing_obstacle(planner):
    t = np.arange(0.0, 60.0, 0.01)  # straight on at its speed it would hit the crosser
    assert (np.hypot(0.5 * t - 15, 0.5 * t - 15) - 1.0).min() < 0
    run = simulate(_scn(CROSSING), planner)
    assert run.metrics.outcome == "reached", run.metrics.reason
    assert run.metrics.min_clearance > 0.05


@pytest.mark.parametrize("planner", BASELINES)
def test_respects_speed_and_acceleration_limits(planner):
    scn = _scn(CROSSING, max_speed=0.4, max_accel=0.05)
    run = simulate(scn, planner)
    assert run.metrics.outcome == "reached", run.metrics.reason
    v = run.record.robot_vel
    assert (np.hypot(v[:, 0], v[:, 1]) <= 0.4 * (1 + 1e-9)).all()
    dv = np.diff(v, axis=0)
    assert (np.hypot(dv[:, 0], dv[:, 1]) <= 0.05 * scn.sim.dt * (1 + 1e-9) + 1e-12).all()


@pytest.mark.parametrize("planner", BASELINES)
def test_commands_are_applied_and_recorded_as_decided(planner):
    """The robot moves with the velocity the planner chose (no acceleration limit here),
    and the record's channels are those decisions, recomputed after the run."""
    run = simulate(_scn(CROSSING), planner)
    rec, scn = run.record, run.scenario
    m = motion_of(scn).m
    np.testing.assert_array_equal(rec.robot_vel[1:] * m, rec.f_total[:-1])
    lu = scn.planner.length_unit
    np.testing.assert_allclose(rec.channels["velocity"] / lu, rec.f_total, rtol=1e-12,
                               atol=1e-15)
    assert rec.f_att is None and rec.eta is None  # no forces or gains to show


def test_orca_obstacles_follow_their_scripts_and_runs_repeat():
    scn = _scn(CROSSING)
    a, b = simulate(scn, "orca"), simulate(scn, "orca")
    for name, arr in a.record.arrays().items():
        np.testing.assert_array_equal(arr, b.record.arrays()[name], err_msg=name)
    t = a.record.t
    np.testing.assert_allclose(a.record.obstacles[:, 0, 1], -15 + 0.5 * t, atol=1e-12)
    lines, neighbours = a.record.channels["orca_lines"], a.record.channels["neighbour"]
    assert lines.max() >= 1 and set(np.unique(neighbours)) <= {0.0, 1.0}


def test_lockstep_equals_each_episode_alone():
    scns = [_scn(CROSSING), _scn([{"position": [12, 1], "velocity": [-0.2, 0.0]}])]
    for planner in BASELINES:
        together = simulate_lockstep(scns, make_planner(scns[0].planner, planner))
        for scn, run in zip(scns, together, strict=True):
            alone = simulate(scn, planner)
            assert run.metrics == alone.metrics, planner
            np.testing.assert_array_equal(run.record.robot, alone.record.robot)


@pytest.mark.parametrize("planner", BASELINES)
def test_baselines_are_batch_invariant_bit_for_bit(planner):
    """Both say they are batch-invariant (sweeps then run them in lockstep): 60 random
    episodes (discs, and for DWA polygons) advanced together in groups of one structure
    give every episode its own run, every array and channel bit for bit."""
    from fuzzapf_cli.randomized import random_scenario

    kinds = ("crossing", "head_on", "static_clutter", "moving_target", "random_polygons")
    groups: dict[tuple[str, int], list[Scenario]] = {}
    for kind in kinds:
        for seed in range(12):
            s = random_scenario(kind, seed)
            groups.setdefault((kind, len(s.obstacles)), []).append(s)
    scns = [s for g in groups.values() for s in g]
    p = make_planner(scns[0].planner, planner)
    assert p.batch_invariant
    for group in groups.values():
        for scn, run in zip(group, simulate_lockstep(group, p), strict=True):
            alone = simulate(scn, p)
            assert run.metrics == alone.metrics
            for name, want in alone.record.arrays().items():
                np.testing.assert_array_equal(getattr(run.record, name), want, err_msg=name)
            for name, want in alone.record.channels.items():
                np.testing.assert_array_equal(run.record.channels[name], want, err_msg=name)


@pytest.mark.parametrize("planner", ["orca+wall_follow", "dwa+wall_follow"])
def test_baselines_with_an_escape_in_lockstep_equal_each_episode_alone(planner):
    """One episode of the batch is stuck in a box and escapes (its strategy's direction is
    no velocity command) while the other passes a wall below it: the other still takes its
    planner's velocity as commanded. The engine used to treat every row's resultant as a
    force as soon as any row escaped, rescaling the second one's velocity."""
    def scn(goal: list[float], wall: list[list[float]]) -> Scenario:
        return Scenario.model_validate({
            "robot": {"start": [0, 0], "velocity": [0.5, 0]}, "goal": {"position": goal},
            "sim": {"max_steps": 400},
            "obstacles": [{"polyline": wall},
                          {"position": [40, 1], "velocity": [-0.3, 0], "radius": 0.5}]})

    scns = [scn([30, 0], [[12, -6], [16, -6], [16, 6], [12, 6]]),
            scn([90, 0], [[12, -26], [16, -26], [16, -20], [12, -20]])]
    p = make_planner(scns[0].planner, planner)
    for one, run in zip(scns, simulate_lockstep(scns, p), strict=True):
        alone = simulate(one, p)
        assert run.metrics == alone.metrics
        np.testing.assert_array_equal(run.record.robot, alone.record.robot)
    assert simulate(scns[0], p).metrics.steps > 100  # it escaped while the other drove


def test_metrics_only_runs_keep_nothing_for_a_record():
    """`lockstep_metrics` makes no record (World.recorded False): the baselines keep no
    decisions for one (a sweep batch would otherwise hold every step of every episode), and
    the metrics are those of the recorded runs."""
    from fuzzapf_cli.engine import lockstep_metrics

    cases = {"orca": [_scn(CROSSING), _scn([{"position": [12, 1], "velocity": [-0.2, 0.0]}])],
             "dwa": [_dd(CROSSING_DD), _dd([{"position": [12, 1], "velocity": [-0.2, 0.0]}])]}
    for name, scns in cases.items():
        planner = make_planner(scns[0].planner, name)
        metrics = lockstep_metrics(scns, planner)
        kept = planner._memo if name == "orca" else planner._decided  # type: ignore[attr-defined]
        assert not kept, name
        for scn, m in zip(scns, metrics, strict=True):
            want = simulate(scn, planner).metrics
            assert (m.outcome, m.steps, m.min_clearance) == (want.outcome, want.steps,
                                                             want.min_clearance), name


def test_orca_in_lockstep_gives_each_episode_its_own_walls():
    """RVO2's polygons come from the outlines, which a batch's stacked shapes keep for its
    first episode only: each episode gets its own back from its edges (a wall and a disc,
    whose state RVO2 is given whole at every step since there are walls; walls of different
    lengths and vertex counts)."""
    walls = [Scenario.model_validate({
        "robot": {"start": [0, y0], "velocity": [0.5, 0]}, "goal": {"position": [30, 0]},
        "sim": {"max_steps": 400},
        "obstacles": [{"polyline": line}, {"position": [9, y], "velocity": [0, -0.2]}]})
        for y0, y, line in ((0.0, 2.5, [[10, -8], [20, 4]]),
                            (0.5, 4.0, [[12, -6], [16, 0], [18, 5]]))]
    planner = make_planner(walls[0].planner, "orca")
    for scn, run in zip(walls, simulate_lockstep(walls, planner), strict=True):
        alone = simulate(scn, planner)
        assert run.metrics == alone.metrics
        for name, want in alone.record.channels.items():
            np.testing.assert_array_equal(run.record.channels[name], want, err_msg=name)
        np.testing.assert_array_equal(run.record.robot, alone.record.robot)


def test_orca_without_pyrvo_says_what_to_install(monkeypatch):
    monkeypatch.setitem(sys.modules, "pyrvo", None)  # import pyrvo raises ImportError
    with pytest.raises(FuzzapfError, match=r"fuzzapf\[baselines\]"):
        make_planner(_scn().planner, "orca")


def test_orca_refuses_shapes_it_cannot_represent():
    from fuzzapf_cli.geometry import Shape

    class Wall(Shape):
        kind = "wall"

    p = make_planner(_scn().planner, "orca")
    w = World(np.zeros(2), np.zeros(2), np.ones(2), np.zeros(2), np.ones((1, 2)) * 3,
              np.zeros((1, 2)), Disc(np.array([0.5])), np.array([2.0]), 0.5,
              motion=motion_of(_scn()))
    assert p.resultant(w)[0].shape == (2,)
    w.shape = Wall()
    with pytest.raises(FuzzapfError, match=r"discs and straight-edged obstacles and maps.*wall"):
        p.resultant(w)


def test_orca_sees_a_map_as_rectangles_tiling_its_occupied_cells():
    """Each occupied cell of the map's (padded) grid lies in exactly one rectangle, and the
    rectangles cover nothing else: their areas add up to the occupied cells'."""
    from fuzzapf_cli import geometry
    from fuzzapf_cli.geometry import Grid
    from fuzzapf_cli.planners.orca import map_rectangles

    scn = load_scenario(bundled_scenarios()["turtlebot3_world"])
    shape = geometry.stack([o.shape() for o in scn.obstacles])
    grid = next(p for p, _ in shape.groups if isinstance(p, Grid))
    rects = map_rectangles(grid)
    occ = grid.sdf < 0.0
    res = grid.resolution
    assert grid.yaw == 0.0  # so the rectangles are axis-aligned boxes here
    lo = np.array([r.min(axis=0) for r in rects])
    hi = np.array([r.max(axis=0) for r in rects])
    area = ((hi - lo).prod(axis=1)).sum()
    assert area == pytest.approx(occ.sum() * res * res, rel=1e-12)
    j, i = np.nonzero(occ)
    centres = grid.origin + (np.stack([i, j], axis=1) + 0.5) * res
    inside = ((centres[:, None, :] > lo) & (centres[:, None, :] < hi)).all(axis=-1)
    assert (inside.sum(axis=1) == 1).all()
    for r in rects:  # counter-clockwise, as RVO2 wants
        x, y = r[:, 0], r[:, 1]
        assert np.dot(x, np.roll(y, -1)) - np.dot(y, np.roll(x, -1)) > 0


def test_orca_finds_its_way_on_a_map():
    run = simulate(load_scenario(bundled_scenarios()["turtlebot3_world"]), "orca")
    assert run.metrics.outcome == "reached", run.metrics.reason
    assert run.metrics.min_clearance > 0.05  # the safety margin, against the map's field


def _wall_scn(velocity: tuple[float, float] = (0.0, 0.0),
              wall: tuple[tuple[float, float], ...] = ((10, -8), (20, 4))) -> Scenario:
    """A wall across the straight line (slanted by default), open at its ends."""
    return Scenario.model_validate({
        "robot": {"start": [0, 0], "velocity": [0.5, 0]}, "goal": {"position": [30, 0]},
        "sim": {"max_steps": 400},
        "obstacles": [{"segment": [list(p) for p in wall], "velocity": list(velocity)}]})


@pytest.mark.parametrize("planner", BASELINES)
def test_goes_round_a_static_wall(planner):
    run = simulate(_wall_scn(), planner)
    assert run.metrics.outcome == "reached", run.metrics.reason
    assert run.metrics.min_clearance > 0.05
    assert run.record.robot[:, 1].max() > 4.0  # round its upper end, not through


def test_orca_stops_clear_of_a_square_wall():
    """Square across the line, the wall is a trap for ORCA (no global planning): it stays in
    front, clear of it, and the run ends stuck."""
    run = simulate(_wall_scn(wall=((15, -4), (15, 4))), "orca")
    assert run.metrics.outcome == "stuck", run.metrics.reason
    assert run.metrics.min_clearance > 0.05


def test_orca_refuses_a_moving_wall():
    with pytest.raises(FuzzapfError, match=r"obstacles\[0\] moves"):
        simulate(_wall_scn((0.0, 0.1)), "orca")


def _recording_rvo2(monkeypatch) -> tuple[list, dict]:  # type: ignore[no-untyped-def]
    """Make the orca planner's RVO2 simulators note, at every doStep, the obstacle agents'
    positions and velocities: the state the robot's half-planes are built from."""
    import pyrvo

    import fuzzapf_cli.planners.orca as orca

    seen: list[tuple[np.ndarray, np.ndarray]] = []
    made: dict[str, np.ndarray] = {}

    class Recording(pyrvo.RVOSimulator):  # type: ignore[misc]
        def do_step(self) -> None:
            agents = range(1, self.get_num_agents())
            seen.append((np.array([self.get_agent_position(i).to_tuple() for i in agents]),
                         np.array([self.get_agent_velocity(i).to_tuple() for i in agents])))
            super().do_step()

    init = orca.OrcaSolver.__init__

    def note_discs(self, discs, *args, **kwargs):  # type: ignore[no-untyped-def]
        made["discs"] = discs
        init(self, discs, *args, **kwargs)

    monkeypatch.setattr(orca, "load_pyrvo", lambda: type("rvo", (), {"RVOSimulator": Recording}))
    monkeypatch.setattr(orca.OrcaSolver, "__init__", note_discs)
    return seen, made


def test_orca_gives_rvo2_a_self_crossing_outline_as_its_edges():
    """RVO2 takes simple polygons only: a bowtie (inside by the even-odd rule, as the
    planners' body) given as one polygon let the robot into it (collision at step 18);
    as its four edges, the robot cannot cross them. Touching outlines too."""
    from fuzzapf_cli.planners.orca import _crosses_itself, outline_for_rvo2

    bowtie = np.array([[5, -2], [7, 2], [7, -2], [5, 2]], dtype=float)
    touching = np.array([[5, -2], [7, -2], [6, 0], [7, 2], [5, 2], [6, 0]], dtype=float)
    square = np.array([[5, -2], [7, -2], [7, 2], [5, 2]], dtype=float)
    assert _crosses_itself(bowtie) and _crosses_itself(touching)
    assert not _crosses_itself(square) and not _crosses_itself(square[:3])
    pieces = outline_for_rvo2(np.zeros(2), bowtie, True, 1.0)
    assert len(pieces) == 4 and all(len(p) == 2 for p in pieces)
    run = simulate(_wall_scn(), "orca")  # a wall across the way, as a reference
    scn = Scenario.model_validate({**run.scenario.model_dump(mode="json", exclude_none=True),
                                   "obstacles": [{"polygon": bowtie.tolist()}]})
    m = simulate(scn, "orca").metrics
    assert m.outcome != "collision" and m.min_clearance > 0.05, m


@pytest.mark.parametrize("wall", [{"segment": [[18, -4], [22, -4]]},
                                  {"rectangle": {"center": [9, 3], "size": [2, 2]}}])
def test_orca_sees_the_obstacles_scripted_motion_past_walls(monkeypatch, wall):
    """RVO2 bends every agent's new velocity round the static obstacles near it: a disc
    scripted straight through a wall (and one standing against a box, and one passing by)
    must still be, in RVO2's state at every step, where and as fast as its script says
    (float32, RVO2's precision). The code before wrote a disc's velocity only when its
    script changed, so the robot planned against the bent one."""
    seen, made = _recording_rvo2(monkeypatch)

    def scene(through: list[float]) -> Scenario:
        return _scn([wall, {"position": [20, -10], "velocity": through, "radius": 0.5},
                     {"position": [9, 1.7], "radius": 0.5},
                     {"position": [4, 6], "velocity": [0.3, -0.3], "radius": 0.5}])

    scn = scene([0, 0.5])
    run = simulate(scn, "orca")
    m, rec, discs = motion_of(scn).m, run.record, made["discs"]
    assert len(seen) == len(rec.t)  # one decision per recorded state
    for j, (pos, vel) in enumerate(seen):
        np.testing.assert_allclose(pos, rec.obstacles[j, discs] * m, rtol=1e-6, atol=1e-6)
        np.testing.assert_allclose(vel, rec.obstacle_vel[j, discs] * m, rtol=1e-6,
                                   atol=1e-6, err_msg=f"step {j}")
    # and still batch-invariant: with another episode beside it, each its own run bit for bit
    other = scene([0.1, 0.45])
    planner = make_planner(scn.planner, "orca")
    for one, run in zip((scn, other), simulate_lockstep([scn, other], planner), strict=True):
        alone = simulate(one, planner)
        for name, want in alone.record.arrays().items():
            np.testing.assert_array_equal(getattr(run.record, name), want, err_msg=name)


@settings(max_examples=200, deadline=None)
@given(n=st.integers(3, 9), seed=st.integers(0, 2**32 - 1), clockwise=st.booleans(),
       at=st.tuples(st.floats(-1e4, 1e4), st.floats(-1e4, 1e4)), m=st.floats(1e-3, 100.0))
def test_orca_gives_rvo2_closed_outlines_counter_clockwise(n, seed, clockwise, at, m):
    """Star-shaped outlines (simple) of either orientation, anywhere: RVO2 gets each as
    one polygon, counter-clockwise, as it requires (the sign of geometry's signed area of
    the outline)."""
    from fuzzapf_cli.geometry.polygon import signed_area
    from fuzzapf_cli.planners.orca import outline_for_rvo2

    rng = np.random.default_rng(seed)
    ang = 2 * np.pi * (np.arange(n) + rng.uniform(0.0, 0.8, n)) / n  # round the origin
    pts = rng.uniform(0.5, 3.0, n)[:, None] * np.stack([np.cos(ang), np.sin(ang)], -1)
    pts = pts[::-1] if clockwise else pts
    (got,) = outline_for_rvo2(np.array(at), pts, True, m)
    assert signed_area((got - np.array(at)) / m) > 0


# ---------------------------------------------------------------- log, plot, compare


@pytest.mark.parametrize("planner", BASELINES)
def test_log_round_trip_keeps_the_decisions(planner, tmp_path: Path):
    from fuzzapf_cli.log import read_log, write_log

    run = simulate(_scn(CROSSING), planner)
    back = read_log(write_log(run, tmp_path / "run.mcap")).record
    assert back.f_att is None and back.eta is None
    assert set(back.channels) == set(run.record.channels)
    for name, a in run.record.channels.items():
        np.testing.assert_array_equal(back.channels[name], a, err_msg=name)
    for name, a in run.record.arrays().items():
        np.testing.assert_array_equal(back.arrays()[name], a, err_msg=name)


def test_plot_shows_what_the_planner_declares(tmp_path: Path):
    from fuzzapf_cli.plot import path_figure
    from fuzzapf_cli.plot.panels import panel_channels

    runs = [simulate(_scn(CROSSING), p) for p in BASELINES]
    assert [c.name for c in panel_channels(runs[1:])] == ["predicted_gap", "heading_term"]
    assert [c.name for c in panel_channels(runs[:1])] == ["neighbour", "orca_lines"]
    fig = path_figure(runs[1:])
    titles = {a.get_title(loc="left") for a in fig.axes}
    assert "speed the planner commands" in titles
    assert any(t.startswith("predicted gap per obstacle") for t in titles)


def test_compare_runs_the_baselines_beside_the_apf_planners(cli: Callable):
    import json

    result = cli("compare", "traditional", "vs", "fuzzy", "vs", "orca", "vs", "dwa",
                 "--scenario", "head_on", "--json")
    assert result.exit_code == 0, result.stderr
    got = {r["planner"]: r["outcome"] for r in json.loads(result.stdout)["results"]}
    assert got == {"traditional": "reached", "fuzzy": "reached", "orca": "reached",
                   "dwa": "reached"}


# ---------------------------------------------------------------- DWA's (v, ω) on diff drive

DIFF = {"model": "diff_drive", "max_omega": 0.6, "max_accel": 0.2, "max_alpha": 0.8}
#: crossing the line to the goal at 0.3 units/s (the robot's top speed is 0.5) when the
#: robot gets there; one as fast as the robot traps DWA's held arcs beside it (docs/model.md)
CROSSING_DD = [{"position": [15, -9], "velocity": [0, 0.3], "radius": 0.5}]


def _dd(obstacles: list[dict] | None = None, **kinematics: object) -> Scenario:
    return _scn(obstacles, kinematics={**DIFF, **kinematics})


def _twists(run) -> tuple[np.ndarray, np.ndarray]:  # type: ignore[no-untyped-def]
    """The forward speed and turn rate of every step of a diff-drive run (scenario units)."""
    from fuzzapf_cli.kinematics import wrap_angle

    v = run.record.robot_vel[1:]
    dt = run.scenario.sim.dt
    return np.hypot(v[:, 0], v[:, 1]), wrap_angle(np.diff(run.record.heading)) / dt


@settings(max_examples=100, deadline=None)
@given(heading=st.floats(-math.pi, math.pi), v=st.floats(0.0, 2.0), w=st.floats(-1.5, 1.5),
       dt=st.sampled_from([0.1, 0.25, 0.5, 1.0]), steps=st.integers(1, 50))
def test_dwa_rollout_is_the_engines_unicycle_step_held(heading, v, w, dt, steps):
    """DWA predicts a (v, ω) sample by `kinematics.unicycle_step` (`dwa.arcs`), the one
    unicycle step the engine takes: its first step is the engine's step for that command
    bit for bit, and its N steps are where the engine would take the robot holding the
    command (the heading turned in closed form, φ + ω·j·dt: within rounding of turning
    step by step)."""
    from fuzzapf_cli.kinematics import MODELS, DiffDriveConfig, DriveInputs
    from fuzzapf_cli.planners.dwa import arcs

    cfg = DiffDriveConfig(model="diff_drive", max_v=2.0, max_omega=1.5, heading=heading)
    drive = MODELS["diff_drive"](DriveInputs(
        cfgs=[cfg], m=np.ones(1), speed=np.ones(1), cap=np.array([math.inf]), accel=None,
        v0=np.zeros((1, 2)), toward_goal=np.zeros(1), window_s=np.ones(1)))
    h, step, before = arcs(drive.heading, np.array([[v]]), np.array([[w]]), dt, steps)
    x = np.zeros(2)
    for j in range(steps):
        drive.request_twist(np.array([v]), np.array([w]))
        disp = drive.command(np.zeros((1, 2)), 0.0, np.zeros((1, 2)), dt, True)[0] * dt
        drive.advance()
        if j == 0:
            np.testing.assert_array_equal(disp, step[0, 0, 0])
            assert drive.heading[0] == h[0, 0, 0]
        np.testing.assert_allclose(before[0, 0, j], x, rtol=0, atol=1e-12)
        np.testing.assert_allclose(step[0, 0, j], disp, rtol=0, atol=1e-12)
        assert abs(wrap_angle(h[0, 0, j] - drive.heading[0])) < 1e-12
        x = x + disp


def test_dwa_searches_v_omega_within_the_diff_drive_limits():
    run = simulate(_dd(CROSSING_DD, max_v=0.4), "dwa")
    assert run.metrics.outcome == "reached", run.metrics.reason
    lin, omega = _twists(run)
    dt = run.scenario.sim.dt
    tol = 1e-9
    assert (lin >= 0).all() and (lin <= 0.4 * (1 + tol)).all() and lin.max() > 0.39
    assert (np.abs(omega) <= DIFF["max_omega"] * (1 + tol)).all()
    assert (np.abs(np.diff(lin)) <= DIFF["max_accel"] * dt * (1 + 1e-6) + 1e-12).all()
    assert (np.abs(np.diff(omega)) <= DIFF["max_alpha"] * dt * (1 + 1e-6) + 1e-9).all()


def test_dwa_on_diff_drive_reaches_the_goal_in_open_space():
    run = simulate(_dd(), "dwa")
    assert run.metrics.outcome == "reached", run.metrics.reason
    assert run.metrics.path_length == pytest.approx(30.0, abs=0.6)


def test_dwa_on_diff_drive_avoids_a_crossing_obstacle():
    t = np.arange(0.0, 60.0, 0.01)  # straight on at its speed it would hit the crosser
    assert (np.hypot(0.5 * t - 15, 0.3 * t - 9) - 1.0).min() < 0
    run = simulate(_dd(CROSSING_DD), "dwa")
    assert run.metrics.outcome == "reached", run.metrics.reason
    assert run.metrics.min_clearance > 0.05


def test_dwa_commands_v_omega_directly_and_records_its_decisions():
    """The robot turns by exactly the ω DWA chose (no heading controller in between), and
    the record's channels are the decisions made during the run."""
    from fuzzapf_cli.kinematics import wrap_angle
    from fuzzapf_cli.planners.dwa import DwaPlanner

    scn = _dd(CROSSING_DD, k_heading=0.01)  # a heading controller this weak would not turn
    planner = make_planner(scn.planner, "dwa")
    assert isinstance(planner, DwaPlanner)
    chosen: list[np.ndarray] = []
    original = planner.decide

    def spy(w, details=True):  # type: ignore[no-untyped-def]
        d = original(w, details)
        if w.drive is not None:
            chosen.append(d.twist.copy())
        return d

    planner.decide = spy  # type: ignore[method-assign]
    run = simulate(scn, planner)
    assert run.metrics.outcome == "reached", run.metrics.reason
    twist = np.array(chosen[:len(run.record) - 1])
    heading = run.record.heading
    dt = scn.sim.dt
    np.testing.assert_allclose(wrap_angle(heading[:-1] + twist[:, 1] * dt), heading[1:],
                               atol=1e-12)
    m = motion_of(scn).m
    v = run.record.robot_vel[1:] * m
    np.testing.assert_allclose(np.hypot(v[:, 0], v[:, 1]), twist[:, 0], rtol=1e-12,
                               atol=1e-15)
    np.testing.assert_array_equal(run.record.channels["velocity"] / scn.planner.length_unit,
                                  run.record.f_total)


def test_dwa_on_diff_drive_in_lockstep_equals_each_episode_alone():
    scns = [_dd(CROSSING_DD), _dd([{"position": [12, 1], "velocity": [-0.2, 0.0]}]),
            _dd([{"position": [8, -0.5]}])]
    planner = make_planner(scns[0].planner, "dwa")
    for scn, run in zip(scns, simulate_lockstep(scns, planner), strict=True):
        alone = simulate(scn, planner)
        assert run.metrics == alone.metrics
        for name, want in alone.record.arrays().items():
            np.testing.assert_array_equal(getattr(run.record, name), want, err_msg=name)
        for name, want in alone.record.channels.items():
            np.testing.assert_array_equal(run.record.channels[name], want, err_msg=name)


def test_dwa_keeps_each_episodes_own_decisions_when_states_repeat():
    """Two episodes of one batch in the same state step after step (at rest, turning on
    the spot at different rates: only the heading, which the record's worlds do not carry,
    differs) get each its own decisions in the record, not the other's."""

    def turning(max_omega: float) -> Scenario:
        return Scenario.model_validate({
            "robot": {"start": [0, 0], "velocity": [0, 0], "kinematics": {
                **DIFF, "max_omega": max_omega, "heading": math.pi / 2}},
            "goal": {"position": [30, 0]}, "sim": {"max_steps": 12},
            # no speed term: facing away, standing still while turning scores best
            "planner": {"kind": "dwa", "dwa": {"velocity": 0.0}},
            "obstacles": [{"position": [15, 15]}]})

    scns = [turning(0.6), turning(0.3)]
    planner = make_planner(scns[0].planner, "dwa")
    for scn, run in zip(scns, simulate_lockstep(scns, planner), strict=True):
        assert (run.record.robot[:4] == 0.0).all()  # the shared states: at rest
        alone = simulate(scn, planner)
        for name, want in alone.record.channels.items():
            np.testing.assert_array_equal(run.record.channels[name], want, err_msg=name)


@pytest.mark.parametrize("planner", BASELINES)
def test_baselines_take_current_velocities_whatever_the_prediction_horizon(planner):
    """planner.prediction_horizon is the APF planners' option: ORCA and DWA predict from the
    obstacles' current velocities, so H changes nothing for them, bit for bit (with v + a·H
    as its current velocity, ORCA collided in accelerating_crossing_predicted)."""
    scns = bundled_scenarios()
    now = simulate(load_scenario(scns["accelerating_crossing_predicted"]), planner)
    base = load_scenario(scns["accelerating_crossing_predicted"])
    h0 = simulate(base.model_copy(update={"planner": base.planner.model_copy(
        update={"prediction_horizon": 0.0})}), planner)
    assert now.metrics.outcome == "reached", now.metrics.reason
    for name, want in h0.record.arrays().items():
        np.testing.assert_array_equal(now.record.arrays()[name], want, err_msg=name)
    for name, want in h0.record.channels.items():
        np.testing.assert_array_equal(now.record.channels[name], want, err_msg=name)
