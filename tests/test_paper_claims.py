"""The paper's claims as tests: the Fig 6 stages on the logged trajectory of `fig6_stages`,
and the potential condition of section 3.1 (U_att > ΣU_rep).

Section 4.2 of the paper describes four stages of the fuzzy planner's run among moving
obstacles. Each test below reads the MCAP log of the fuzzy planner's run under one reading
and checks what the paper says of one stage. Where the model does not do what the paper
says, the test asserts what it does instead, with the measured values; docs/model.md ("The
paper's Fig 6 claims as tests") explains why. Obstacle-free paths are counterfactual runs of
the same scenario without the obstacle in question.
"""

from __future__ import annotations

import json
import math
from functools import cache
from pathlib import Path

import numpy as np
import pytest

from fuzzapf_cli.engine import Record, simulate, world_at
from fuzzapf_cli.log import read_log, write_run
from fuzzapf_cli.planners import World, make_planner
from fuzzapf_cli.scenario import Scenario, bundled_scenarios, load_scenario, with_reading

INTERCEPTOR, HEAD_ON, ESCORT = 0, 1, 2  # obstacles of fig6_stages, in file order
READINGS = ("paper", "robust")
PARALLEL_DEG = 10.0  # stage 4: "parallel" means within this angle


def _scenario(reading: str, name: str = "fig6_stages") -> Scenario:
    return with_reading(load_scenario(bundled_scenarios()[name]), reading)


def _log(tmp: pytest.TempPathFactory, name: str) -> dict[str, tuple[Record, int]]:
    """The fuzzy planner's run of `name` under each reading, written to MCAP and read back,
    with its heading-reversal count."""
    out = {}
    for reading in READINGS:
        path: Path = tmp.mktemp("stages") / f"{name}-{reading}.mcap"
        run = simulate(_scenario(reading, name), "fuzzy")
        assert run.metrics.outcome == "reached" and run.metrics.collisions == 0
        write_run(run, path)
        out[reading] = (read_log(path).record, run.metrics.oscillations)
    return out


@pytest.fixture(scope="module")
def logged(tmp_path_factory: pytest.TempPathFactory) -> dict[str, Record]:
    """fig6_stages: the fuzzy planner's logged record under each reading."""
    return {r: rec for r, (rec, _) in _log(tmp_path_factory, "fig6_stages").items()}


@pytest.fixture(scope="module")
def stage4(tmp_path_factory: pytest.TempPathFactory) -> dict[str, tuple[Record, int]]:
    """fig6_stage4 (the escort on the robot's path): logged record and reversals."""
    return _log(tmp_path_factory, "fig6_stage4")


@cache
def _without(reading: str, obstacle: int) -> Record:
    """The counterfactual: the same run with obstacle `obstacle` removed."""
    scn = _scenario(reading)
    rest = [o for i, o in enumerate(scn.obstacles) if i != obstacle]
    return simulate(scn.model_copy(update={"obstacles": rest}), "fuzzy").record


def _lateral(rec: Record, free: Record) -> np.ndarray:
    """|x − x_free| across the obstacle-free path's direction of motion, per common row."""
    n = min(len(rec), len(free))
    step = np.gradient(free.robot[:n], axis=0)
    u = step / np.hypot(step[:, 0], step[:, 1])[:, None]
    d = rec.robot[:n] - free.robot[:n]
    return np.abs(d[:, 0] * u[:, 1] - d[:, 1] * u[:, 0])


def _angle_deg(a: np.ndarray, b: np.ndarray) -> np.ndarray:
    cos = np.sum(a * b, axis=-1) / (np.hypot(a[..., 0], a[..., 1]) * np.hypot(b[..., 0], b[..., 1]))
    return np.degrees(np.arccos(np.clip(cos, -1.0, 1.0)))


def _influence(reading: str, obstacle: int) -> float:
    return _scenario(reading).obstacles[obstacle].influence


@pytest.mark.parametrize("reading", READINGS)
def test_stage1_robot_passes_behind_the_interceptor(logged, reading):
    """Stage 1: "the obstacle ... intercepts in the front of the robot, the robot can avoid a
    collision with anti-around to the rear of the obstacle". Holds under both readings: at
    the closest approach the robot is behind the interceptor with respect to its velocity
    (measured (x − x_o)·v_o = −0.75 robust, −1.61 paper; clearance 0.83 / 3.51 units)."""
    rec = logged[reading]
    clear = rec.clearance[:, INTERCEPTOR]
    i = int(clear.argmin())
    behind = (rec.robot[i] - rec.obstacles[i, INTERCEPTOR]) @ rec.obstacle_vel[i, INTERCEPTOR]
    assert behind < 0.0
    assert clear[i] > 0.0


@pytest.mark.parametrize("reading", READINGS)
def test_stage2_head_on_obstacle_is_not_avoided_in_advance(logged, reading):
    """Stage 2: "the robot can do obstacle avoidance in advance". NOT reproduced under either
    reading: until the closest approach the head-on obstacle moves the robot by less than
    0.01 units (measured 0.003 robust, 0.005 paper) — its distance repulsion is tiny at
    3.8 units of an influence of 5 (robust), it never comes within its influence (8.8 units,
    paper), and the velocity term of eq (10) is two orders below the attraction."""
    rec = logged[reading]
    free = _without(reading, HEAD_ON)
    i = int(rec.clearance[:, HEAD_ON].argmin())
    moved = np.hypot(*(rec.robot[: i + 1] - free.robot[: i + 1]).T)
    assert moved.max() < 0.01
    inside = rec.clearance[i, HEAD_ON] < _influence(reading, HEAD_ON)
    assert inside == (reading == "robust")  # measured: 3.77 robust, 8.77 paper


@pytest.mark.parametrize("reading", READINGS)
def test_stage3_escort_moving_with_the_target(logged, reading):
    """Stage 3: the obstacle tracking the target in the robot's direction of motion: the robot
    "regulates repulsion and does not avoid" it. Measured as the robot's lateral deviation
    from the escort-free path while the escort is within its influence, against the robot's
    diameter (1 unit). Holds under the robust reading (0.50 units). Under the paper reading
    the robot does avoid the escort (2.09 units): the raw goal factor multiplies its repulsion
    by (ρ_g/ℓ)² = 13–59 while it is within influence, and controller 1 keeps η at 23–60 (with
    the goal-referenced θ of the robust reading 24–60): the fuzzy gain does not offset it."""
    rec = logged[reading]
    lateral = _lateral(rec, _without(reading, ESCORT))
    inside = rec.clearance[: len(lateral), ESCORT] < _influence(reading, ESCORT)
    assert inside.sum() > 50  # the escort is within influence for a while (123 rows)
    deviation = float(lateral[inside].max())
    diameter = 2 * _scenario(reading).robot.radius  # the bound: 1 unit = 10 cm
    if reading == "robust":
        assert deviation < diameter
    else:
        assert 1.5 * diameter < deviation < 3 * diameter


@pytest.mark.parametrize("reading", READINGS)
def test_stage4_in_fig6_stages_has_no_collision_course(logged, reading):
    """Stage 4 in fig6_stages: the collision course the paper starts stage 4 with does not
    arise there: the escort-free path passes the escort 1.7 units clear (measured 1.70
    paper, 1.75 robust; `fig6_stage4` places the escort on the path). What follows holds
    under both readings: from the closest approach
    until the escort leaves its influence the robot moves within 10° of the escort's
    direction (measured max 4.6° paper, 2.4° robust) without contact, and after that within
    10° of the direction to the target (4.6°, 0.01°)."""
    rec = logged[reading]
    free = _without(reading, ESCORT)
    n = min(len(rec), len(free))
    scn = _scenario(reading)
    reach = scn.robot.radius + scn.obstacles[ESCORT].radius
    free_clear = np.hypot(*(free.robot[:n] - rec.obstacles[:n, ESCORT]).T) - reach
    assert free_clear.min() > 1.0  # no collision course to avoid
    clear = rec.clearance[:, ESCORT]
    closest = int(clear.argmin())
    inside = np.flatnonzero(clear < _influence(reading, ESCORT))
    after = inside[inside >= closest]
    assert after.size > 10
    assert (clear > 0).all()
    along = _angle_deg(rec.robot_vel[after], rec.obstacle_vel[after, ESCORT])
    assert along.max() < PARALLEL_DEG
    left = np.arange(inside[-1] + 1, len(rec) - 1)
    to_target = _angle_deg(rec.robot_vel[left], rec.goal[left] - rec.robot[left])
    assert left.size > 10 and to_target.max() < PARALLEL_DEG


# --------------------------------------------------------------------------- potentials


def _world_at(scn: Scenario, rec: Record, i: int, x: np.ndarray) -> World:
    """The world of record row `i` with the robot at `x` (scenario units), in force units."""
    return world_at(scn, rec, i, robot=x)


@pytest.mark.parametrize(("planner", "reading"), [("traditional", "paper"),
                                                  ("improved", "paper"),
                                                  ("improved", "robust")])
def test_logged_potentials_are_the_planners_own(planner, reading):
    """With the velocity terms off, the recorded force is −∇(U_att + ΣU_rep) of the logged
    potentials' laws: they are the planner's own (its law, goal factor and gains)."""
    scn = with_reading(load_scenario(bundled_scenarios()["fig4_goal_near_obstacle"]), reading)
    scn = scn.model_copy(update={"planner": scn.planner.model_copy(
        update={"k_v": 0.0, "k_v_rep": 0.0})})
    run = simulate(scn, planner)
    rec = run.record
    pl = make_planner(scn.planner, planner)
    m = scn.units.meters_per_unit / scn.planner.length_unit
    inside = np.flatnonzero(rec.clearance[:, 0] < scn.obstacles[0].influence)
    assert inside.size > 5
    for i in inside[:: max(1, inside.size // 8)]:
        def u(x: np.ndarray, i: int = i) -> float:
            w = _world_at(scn, rec, i, x)
            f = pl.forces(w)
            pot = pl.potentials(w, f)
            assert pot is not None
            return float(pot[0] + pot[1].sum())

        assert math.isclose(u(rec.robot[i]), rec.u_att[i] + rec.u_rep[i], rel_tol=1e-12)
        h = 1e-6
        grad = np.array([(u(rec.robot[i] + e) - u(rec.robot[i] - e)) / (2 * h * m)
                         for e in np.eye(2) * h])
        np.testing.assert_allclose(-grad, rec.f_total[i], rtol=1e-4,
                                   atol=1e-6 * np.abs(rec.f_total[i]).max())


@pytest.mark.parametrize("reading", READINGS)
def test_potential_condition_in_fig4(reading):
    """Section 3.1: the goal factor "maintains gravitational potential field is always greater
    than the repulsive potential field, until the robots reach the target". Holds for the
    improved and fuzzy planners under both readings in Fig 4 (att_dominance = 1); the
    traditional planner, stuck next to the goal, has ΣU_rep ≥ U_att at 19 % of its steps."""
    scn = with_reading(load_scenario(bundled_scenarios()["fig4_goal_near_obstacle"]), reading)
    for planner in ("improved", "fuzzy"):
        assert simulate(scn, planner).metrics.att_dominance == 1.0
    trad = simulate(scn, "traditional")
    assert trad.metrics.outcome == "stuck"
    assert trad.metrics.att_dominance == pytest.approx(0.814, abs=0.005)
    rec = trad.record
    assert trad.metrics.att_dominance == np.mean(rec.u_att > rec.u_rep)
    assert (rec.u_att[-20:] <= rec.u_rep[-20:]).any()  # where it is stuck


def test_att_dominance_in_json_report_and_log(cli, tmp_path):
    log = tmp_path / "fig4.mcap"
    result = cli("run", "fig4_goal_near_obstacle", "-p", "traditional", "--out", str(log),
                 "--json")
    assert result.exit_code == 0, result.stderr
    summary = json.loads(result.stdout)
    logged = read_log(log)
    want = float(np.mean(logged.record.u_att > logged.record.u_rep))
    assert summary["att_dominance"] == want == logged.metrics.att_dominance
    report = cli("run", "fig4_goal_near_obstacle", "-p", "traditional", "--no-log")
    assert "U_att > ΣU_rep" in report.stdout and f"{want:.4g}" in report.stdout


@pytest.mark.parametrize("reading", READINGS)
def test_stage4_avoids_then_runs_parallel_then_straight_to_the_target(stage4, reading):
    """Stage 4 (`fig6_stage4`): "the robot will hit the obstacle, at this time, the robot
    does obstacle avoidance reasonably; since then ... the robot walks parallel to the
    direction of the obstacle and does not collide ... along the shortest straight line to
    track target". Holds under both readings: the escort-free path runs through the escort
    (clearance −0.97); the robot turns away (up to 38° from the escort's direction, paper;
    175°, robust), then moves within 10° of it while beside it for 104 / 86 s at 3.3 / 1.3
    units or more, and after leaving its influence heads for the target (within 1°). How
    reasonably differs: under the paper reading the turn has no heading reversal, under the
    robust one the robot bounces once (2 reversals), as the traditional planner does."""
    rec, reversals = stage4[reading]
    scn = _scenario(reading, "fig6_stage4")
    reach = scn.robot.radius + scn.obstacles[0].radius
    free = simulate(scn.model_copy(update={"obstacles": []}), "fuzzy").record
    n = min(len(rec), len(free))
    assert (np.hypot(*(free.robot[:n] - rec.obstacles[:n, 0]).T) - reach).min() < 0.0
    clear = rec.clearance[:, 0]
    assert (clear > 0).all()
    inside = np.flatnonzero(clear < scn.obstacles[0].influence)
    along = _angle_deg(rec.robot_vel[inside], rec.obstacle_vel[inside, 0])
    turning = inside[along >= PARALLEL_DEG]
    assert turning.size > 0  # it does avoid
    beside = np.arange(turning[-1] + 1, inside[-1] + 1)  # from the end of the turn on
    assert beside.size > 50
    assert clear[beside].min() > 2 * scn.robot.radius
    assert reversals == (0 if reading == "paper" else 2)
    left = np.arange(inside[-1] + 1, len(rec) - 1)
    to_target = _angle_deg(rec.robot_vel[left], rec.goal[left] - rec.robot[left])
    assert left.size > 10 and to_target.max() < 1.0
