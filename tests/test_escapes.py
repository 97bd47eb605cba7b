"""Local-minimum escapes (fuzzapf_cli/escapes.py): the guard that keeps every escape step out
of every body within its influence, in corners of walls, concave polygons and maps."""

from __future__ import annotations

import itertools
import math

import numpy as np
from hypothesis import given, settings
from hypothesis import strategies as st

from fuzzapf_cli import escapes
from fuzzapf_cli.engine import motion_of, simulate, simulate_lockstep
from fuzzapf_cli.geometry import base as gb
from fuzzapf_cli.geometry import grid as gg
from fuzzapf_cli.geometry import polygon as gp
from fuzzapf_cli.kinematics import MODELS, DiffDriveConfig, DriveInputs, PointConfig
from fuzzapf_cli.scenario import bundled_scenarios, load_scenario, parse_scenario

RADIUS = 0.3  # the robot's


def _corner(kind: str, opening: float, turn: float) -> gb.Shape:
    """Two 6-unit walls meeting at the origin, `opening` rad apart, the wedge's axis at
    angle `turn`: two segments (two bodies), one polyline (one body with a concave
    corner), or an occupancy grid of that polyline (a map: one ρ for both walls)."""
    a1, a2 = turn - opening / 2, turn + opening / 2
    p1 = 6.0 * np.array([math.cos(a1), math.sin(a1)])
    p2 = 6.0 * np.array([math.cos(a2), math.sin(a2)])
    o = np.zeros(2)
    if kind == "segments":
        return gb.stack([gp.Polygon.from_vertices(np.array([o, p1]), False),
                         gp.Polygon.from_vertices(np.array([o, p2]), False)])
    if kind == "polyline":
        return gp.Polygon.from_vertices(np.array([p1, o, p2]), False)
    res = 0.1
    xs = (np.arange(160) + 0.5) * res - 8.0
    cx, cy = np.meshgrid(xs, xs)
    pts = np.stack([cx, cy], axis=-1)[..., None, :]
    rho, _ = gp.Polygon.from_vertices(np.array([p1, o, p2]), False).clearance(pts)
    cells = np.where(rho[..., 0] <= res * 0.75, 100, 0).astype(np.int8)
    return gg.Grid.from_cells(cells, res, (-8.0, -8.0), unknown_occupied=False)


def _inside(shape: gb.Shape, opening: float, turn: float, depth: float, across: float
            ) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
    """A point in the wedge of `_corner` (depth 0..1 from 0.5 to 4 units out, across −1..1
    from one wall to the other): the robot's position relative to each body, ρ, n̂."""
    r = 0.5 + 3.5 * depth
    a = turn + across * opening / 2
    x = r * np.array([math.cos(a), math.sin(a)])
    k = len(shape)
    rel = np.broadcast_to(x, (k, 2)) - np.zeros((k, 2))
    rho, n_hat = shape.distance(rel, RADIUS)
    return rel, rho, n_hat


def _sweep(shape: gb.Shape, rel: np.ndarray) -> escapes.Sweep:
    def sweep(disp: np.ndarray) -> np.ndarray:
        m = len(disp)
        gap, _ = shape.swept_gap(np.broadcast_to(rel, (m, *rel.shape)),
                                 np.broadcast_to(disp[:, None, :], (m, *rel.shape)), RADIUS)
        return gap
    return sweep


@settings(max_examples=150, deadline=None)
@given(kind=st.sampled_from(["segments", "polyline", "map"]),
       opening=st.floats(0.35, 2.8), turn=st.floats(-math.pi, math.pi),
       depth=st.floats(0.0, 1.0), across=st.floats(-1.0, 1.0),
       want=st.floats(-math.pi, math.pi), rho0=st.floats(0.5, 4.0),
       step=st.floats(0.05, 0.6), floor=st.one_of(st.none(), st.floats(0.0, 2.0)))
def test_an_escape_step_never_moves_into_a_body_within_its_influence(
        kind, opening, turn, depth, across, want, rho0, step, floor) -> None:
    """In a random corner (two walls, one concave polyline, or a map of it), from a random
    point inside it with clearance, whatever direction a strategy wants: the guard's
    direction keeps every body within ρ0 at least min(its clearance, the floor) away all
    along the step (checked on 65 samples of the step, not by the swept gap the guard
    used), so it never reaches the contact margin ρ = 0."""
    shape = _corner(kind, opening, turn)
    rel, rho, n_hat = _inside(shape, opening, turn, depth, across)
    if not rho.min() > 0.05:
        return  # not a free position
    k = len(shape)
    r0 = np.full(k, rho0)
    u = escapes.safe_direction(np.array([math.cos(want), math.sin(want)]), rho, n_hat, r0,
                               _sweep(shape, rel), step, floor)
    if u is None:
        return
    assert math.isclose(math.hypot(*u), 1.0)
    t = np.linspace(0.0, 1.0, 65)[:, None, None]
    along, _ = shape.clearance(rel[None] + t * step * u, RADIUS)
    keep = rho if floor is None else np.minimum(rho, floor)
    tol = 1e-6
    near = rho < r0
    assert (along[:, near] >= keep[near] - tol).all()
    assert (along > 0.0).all()


def _drive(robot: str, v0: np.ndarray, speed: float, accel: float, heading: float,
           omega: float, max_omega: float):  # type: ignore[no-untyped-def]
    """One episode's kinematic model (force-law units = scenario units here): a point robot
    with max_accel, or a differential drive with its turn rate already `omega`."""
    if robot == "diff_drive":
        cfg: PointConfig | DiffDriveConfig = DiffDriveConfig(
            model="diff_drive", max_omega=max_omega, max_accel=accel, max_alpha=2 * accel,
            heading=heading)
    else:
        cfg = PointConfig()
    drive = MODELS[robot](DriveInputs(
        cfgs=[cfg], m=np.ones(1), speed=np.array([speed]), cap=np.array([math.inf]),
        accel=None if robot == "diff_drive" else np.array([accel]), v0=v0[None],
        toward_goal=np.zeros(1), window_s=np.array([10.0])))
    if robot == "diff_drive":
        drive.omega = np.array([omega])
    return drive


@settings(max_examples=150, deadline=None)
@given(kind=st.sampled_from(["segments", "polyline", "map"]),
       robot=st.sampled_from(["diff_drive", "point"]),
       opening=st.floats(0.35, 2.8), turn=st.floats(-math.pi, math.pi),
       depth=st.floats(0.0, 1.0), across=st.floats(-1.0, 1.0),
       want=st.floats(-math.pi, math.pi), rho0=st.floats(0.5, 4.0),
       speed=st.floats(0.1, 0.6), dt=st.floats(0.2, 1.0), accel=st.floats(0.02, 0.5),
       v_dir=st.floats(-math.pi, math.pi), v_frac=st.floats(0.0, 1.0),
       omega=st.floats(-0.5, 0.5), max_omega=st.floats(0.2, 2.0),
       floor=st.one_of(st.none(), st.floats(0.0, 2.0)))
def test_an_escape_step_of_a_lagging_robot_keeps_the_guards_promise(
        kind, robot, opening, turn, depth, across, want, rho0, speed, dt, accel, v_dir,
        v_frac, omega, max_omega, floor) -> None:
    """With an acceleration limit, or on a differential drive, the robot's step is not
    the commanded direction times its length: the guard checks the step the kinematic
    model makes of each direction (`Drive.displacement`). In a random corner, from a
    random state (velocity, heading, turn rate): the step the model then takes for the
    guard's direction is the one the guard checked, bit for bit, and all along it (65
    samples) every body within ρ0 stays at least min(its clearance, the floor) away."""
    shape = _corner(kind, opening, turn)
    rel, rho, n_hat = _inside(shape, opening, turn, depth, across)
    if not rho.min() > 0.05:
        return  # not a free position
    k = len(shape)
    v0 = v_frac * speed * np.array([math.cos(v_dir), math.sin(v_dir)])
    drive = _drive(robot, v0, speed, accel, v_dir, omega, max_omega)
    v = drive.v0.copy()

    def move(d: np.ndarray) -> np.ndarray:
        return drive.displacement(0, d, v, dt)  # type: ignore[no-any-return]

    r0 = np.full(k, rho0)
    u = escapes.safe_direction(np.array([math.cos(want), math.sin(want)]), rho, n_hat, r0,
                               _sweep(shape, rel), move, floor)
    if u is None:
        return  # hands back to the planner
    # the engine's step: the direction as one episode's resultant, |u| its magnitude
    step = drive.command(u.copy(), float(np.hypot(*u.tolist())), v, dt)[0] * dt
    np.testing.assert_array_equal(step, move(u[None])[0])
    t = np.linspace(0.0, 1.0, 65)[:, None, None]
    along, _ = shape.clearance(rel[None] + t * step, RADIUS)
    keep = rho if floor is None else np.minimum(rho, floor)
    near = rho < r0
    assert (along[:, near] >= keep[near] - 1e-6).all()
    assert (along > 0.0).all()


def test_a_lagging_robot_is_guarded_by_its_step_not_by_its_command() -> None:
    """An acceleration-limited robot running at a wall: along the wall is safe for a robot
    that goes where it is pointed, but this one's step (its velocity changes by at most
    max_accel·dt) still closes in. The guard on the command (a length) let that through;
    on the step it refuses every direction, and the strategy hands back."""
    wall = gp.Polygon.from_vertices(np.array([[-5.0, 0.0], [5.0, 0.0]]), False)
    rel = np.array([[0.0, 1.0]])  # 1 unit above the wall, running straight down at it
    rho, n_hat = wall.distance(rel, RADIUS)
    drive = _drive("point", np.array([0.0, -0.5]), 0.5, 0.05, 0.0, 0.0, 1.0)
    v, dt = drive.v0.copy(), 1.0
    along_wall = np.array([1.0, 0.0])
    sweep = _sweep(wall, rel)
    u = escapes.safe_direction(along_wall, rho, n_hat, np.full(1, 3.0), sweep, 0.5 * dt)
    assert u is not None and np.allclose(u, along_wall)  # the command looks safe
    step = drive.command(u.copy(), 1.0, v, dt)[0] * dt
    assert wall.distance(rel + step, RADIUS)[0][0] < rho[0] - 0.3  # the step is not
    assert escapes.safe_direction(along_wall, rho, n_hat, np.full(1, 3.0), sweep,
                                  lambda d: drive.displacement(0, d, v, dt)) is None


def test_the_nearest_normal_alone_ratchets_into_a_corner() -> None:
    """The flaw the guard fixes: in a 90° corner, projecting out only the nearest wall's
    normal leaves motion along it into the other wall; the guard's direction does not
    come closer to either."""
    shape = _corner("segments", math.pi / 2, 0.0)
    x = np.array([1.0, 0.25])  # near the lower wall (direction −45°), the upper one in reach
    rel = np.broadcast_to(x, (2, 2)).copy()
    rho, n_hat = shape.distance(rel, RADIUS)
    want = -x / math.hypot(*x)  # straight into the corner
    j = int(np.argmin(rho))
    old = want - min(float(want @ n_hat[j]), 0.0) * n_hat[j]
    old /= math.hypot(*old)
    after_old, _ = shape.clearance(rel + 0.5 * old, RADIUS)
    assert after_old[1 - j] < rho[1 - j]  # into the other wall
    u = escapes.safe_direction(want, rho, n_hat, np.full(2, 3.0), _sweep(shape, rel), 0.5)
    assert u is not None
    after, _ = shape.clearance(rel + 0.5 * u, RADIUS)
    assert (after >= rho - 1e-9).all()


def test_no_safe_direction_hands_back() -> None:
    """Between two walls closing in on both sides and behind, every step comes closer to
    some body: the guard gives None and the strategy hands back to the planner."""
    shape = gb.stack([gp.Polygon.from_vertices(np.array(v, dtype=float), False) for v in (
        [[-2, -1], [2, -1]], [[-2, 1], [2, 1]], [[-1, -2], [-1, 2]], [[1, -2], [1, 2]])])
    rel = np.zeros((4, 2))
    rho, n_hat = shape.distance(rel, RADIUS)
    # a box of four walls round the robot: no way out without coming closer to one
    assert escapes.safe_direction(np.array([1.0, 0.0]), rho, n_hat, np.full(4, 3.0),
                                  _sweep(shape, rel), 0.3) is None


def test_random_walk_no_longer_collides_in_the_dead_end_map() -> None:
    """In the map dead_end_map (one ρ for all its walls) the nearest-normal rule drove the
    robot into the alcove's wall (seed 0: collision at step 459, min clearance −0.15);
    guarded, no seed collides and the clearance stays above the robot's own radius."""
    base = load_scenario(bundled_scenarios()["dead_end_map"])
    for seed in range(6):
        scn = base.model_copy(update={"sim": base.sim.model_copy(update={"seed": seed})})
        m = simulate(scn, "fuzzy+random_walk").metrics
        assert m.outcome != "collision" and m.min_clearance > scn.robot.radius, (seed, m)


DEEP_U = """
units: {meters_per_unit: 0.1}
sim: {dt: 1.0, max_steps: 2000}
robot: {start: [0, 0], velocity: [0.5, 0.0], radius: 0.5}
goal: {position: [40, 0], tolerance: 0.5}
obstacles:
  - {name: U, polyline: [[-12, 5], [18, 5], [18, -5], [-12, -5]], influence: 3.0}
planner: {kind: fuzzy}
"""


def test_wall_follow_keeps_its_side_out_of_a_deep_trap(monkeypatch) -> None:
    """A U 30 units deep around the start: following its wall out takes longer than the
    no-progress window, so the detector fires again mid-follow. A fresh side each time
    turned the robot back into the U, to and fro, until its 5 engagements were spent
    (stuck at step 390); resumed, the side is one for the whole follow, the direction of
    motion never reverses, and the robot gets out and round to the goal."""
    sides: list[tuple[int, float]] = []
    steered: list[tuple[int, np.ndarray]] = []
    start, steer = escapes.Escape.start, escapes.Escape.steer

    def spy_start(self, *a, **kw):  # type: ignore[no-untyped-def]
        start(self, *a, **kw)
        sides.append((self.engagement, self.side))

    def spy_steer(self, *a, **kw):  # type: ignore[no-untyped-def]
        d = steer(self, *a, **kw)
        if d is not None:
            steered.append((id(self), d))
        return d

    monkeypatch.setattr(escapes.Escape, "start", spy_start)
    monkeypatch.setattr(escapes.Escape, "steer", spy_steer)
    run = simulate(parse_scenario(DEEP_U, "u.yaml"), "fuzzy+wall_follow")
    assert run.metrics.outcome == "reached"
    assert len(sides) >= 2 and len({s for _, s in sides}) == 1, sides
    turns = [float(a @ b) for (_, a), (_, b) in itertools.pairwise(steered)]
    assert min(turns) > -0.5  # no step reverses the one before


U_ROBOT = "robot: {start: [0, 0], velocity: [0.5, 0.0], radius: 0.5}"


def test_the_engine_moves_an_escaping_robot_by_the_step_the_guard_checked(monkeypatch) -> None:
    """In the engine (alone and in lockstep), on a differential-drive and on an
    acceleration-limited robot in the U: every escape step the robot takes is the
    displacement the guard checked for the direction it chose (the guard is handed the
    model's step for that episode's row and its velocity now)."""
    from fuzzapf_cli.engine import escape as engine_escape

    checked: list[tuple[int, np.ndarray, np.ndarray]] = []
    at_step = [0]
    steer, phase = escapes.Escape.steer, engine_escape._EscapeState.steer

    def spy_phase(self, planner, eps, s, live, total):  # type: ignore[no-untyped-def]
        at_step[0] = s.step
        return phase(self, planner, eps, s, live, total)

    def spy(self, x, goal, rho, n_hat, rho0, toward, sweep, step):  # type: ignore[no-untyped-def]
        d = steer(self, x, goal, rho, n_hat, rho0, toward, sweep, step)
        if d is not None:
            assert callable(step)
            checked.append((at_step[0], x.copy(), step(d[None])[0]))
        return d

    monkeypatch.setattr(escapes.Escape, "steer", spy)
    monkeypatch.setattr(engine_escape._EscapeState, "steer", spy_phase)
    text = (bundled_scenarios()["u_trap"]).read_text()
    robots = [U_ROBOT[:-1] + ", kinematics: {model: diff_drive, max_omega: 0.3, max_accel: 0.25}}",
              U_ROBOT[:-1] + ", max_accel: 0.1}"]
    for robot in robots:
        scn = parse_scenario(text.replace(U_ROBOT, robot), "u.yaml")
        other = parse_scenario(text.replace(U_ROBOT, robot.replace("[0, 0]", "[0, 1]")), "u.yaml")
        for together in (False, True):
            checked.clear()
            runs = (simulate_lockstep([scn, other], "fuzzy+wall_follow") if together
                    else [simulate(scn, "fuzzy+wall_follow")])
            m = motion_of(scn).m
            assert len(checked) > 20
            for step, x, disp in checked:
                (run,) = [r for r in runs if len(r.record.robot) > step + 1
                          and np.allclose(r.record.robot[step] * m, x, rtol=0, atol=1e-9)]
                moved = (run.record.robot[step + 1] - run.record.robot[step]) * m
                np.testing.assert_allclose(moved, disp, rtol=0, atol=1e-9)
