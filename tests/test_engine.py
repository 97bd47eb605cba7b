"""Engine and planners: paper outcomes, force balance, kinematics, detectors, determinism."""

from __future__ import annotations

import math

import numpy as np
import pytest

from fuzzapf_cli import fields
from fuzzapf_cli.engine import cruise_speed, simulate
from fuzzapf_cli.errors import FuzzapfError
from fuzzapf_cli.geometry import Disc
from fuzzapf_cli.planners import planner_names
from fuzzapf_cli.randomized import KINDS, PAPER_KINDS, random_scenario
from fuzzapf_cli.scenario import Scenario, bundled_scenarios, load_scenario, with_reading

BUNDLED = {name: load_scenario(path) for name, path in bundled_scenarios().items()}
CASES = [
    (name, planner, outcome)
    for name, scn in BUNDLED.items()
    for planner, outcome in scn.expect.model_dump().items()
    if outcome is not None
]


def _scn(**over: object) -> Scenario:
    data: dict = {"robot": {"start": [0, 0], "velocity": [0.5, 0]},
                  "goal": {"position": [20, 0]}, "sim": {"max_steps": 400}}
    data.update(over)
    return Scenario.model_validate(data)


@pytest.mark.parametrize(("name", "planner", "outcome"), CASES,
                         ids=[f"{n}-{p}" for n, p, _ in CASES])
def test_bundled_scenario_outcome_matches_expect(name, planner, outcome):
    run = simulate(BUNDLED[name], planner)
    assert run.metrics.outcome == outcome, run.metrics.reason


def test_every_bundled_scenario_states_all_planners():
    """Every planner's outcome is stated; null only where the planner refuses the scenario
    (none today), and then it must refuse it as a user error."""
    for scn in BUNDLED.values():
        for planner, outcome in scn.expect.outcomes().items():
            if outcome is None:
                with pytest.raises(FuzzapfError):
                    simulate(scn, planner)


def test_paper_fig4_traditional_fails_fuzzy_reaches():
    scn = BUNDLED["fig4_goal_near_obstacle"]
    trad, fuzzy = simulate(scn, "traditional"), simulate(scn, "fuzzy")
    assert trad.metrics.outcome == "stuck" and trad.metrics.oscillations > 10
    assert fuzzy.metrics.outcome == "reached" and fuzzy.metrics.collisions == 0
    goal = np.array(scn.goal.position)
    assert np.linalg.norm(fuzzy.record.robot[-1] - goal) <= scn.goal.tolerance


@pytest.mark.parametrize("planner", ["traditional", "improved", "fuzzy"])
def test_force_balance_every_step(planner):
    rec = simulate(BUNDLED["fig6_moving"], planner).record
    np.testing.assert_allclose(rec.f_total, rec.f_att + rec.f_rep.sum(axis=1), rtol=1e-12,
                               atol=1e-9)
    assert np.isfinite(rec.f_total).all()


def test_first_step_forces_match_hand_computation():
    """Traditional planner at t=0: attraction −ξ(X − X_g) and classic repulsion, by hand."""
    scn = _scn(obstacles=[{"position": [1.6, 0.0], "radius": 0.5, "influence": 5.0}],
               planner={"kind": "traditional", "xi": 100, "eta": 50, "length_unit": 0.25})
    rec = simulate(scn, "traditional").record
    ell = 0.1 / 0.25  # scenario units -> force-law units
    # attraction: xi * 20 units * ell = 100 * 8 = 800 along +x
    np.testing.assert_allclose(rec.f_att[0], [800.0, 0.0])
    rho = (1.6 - 0.5 - 0.5) * ell  # 0.24
    rho0 = 5.0 * ell  # 2.0
    mag = 50 * (1 / rho - 1 / rho0) / rho**2
    np.testing.assert_allclose(rec.f_rep[0, 0], [-mag, 0.0])
    np.testing.assert_allclose(rec.clearance[0, 0], 0.6)


def test_runs_are_deterministic():
    a = simulate(BUNDLED["fig6_moving"], "fuzzy").record.arrays()
    b = simulate(BUNDLED["fig6_moving"], "fuzzy").record.arrays()
    for key in a:
        assert np.array_equal(a[key], b[key]), key


def test_constant_speed_along_the_resultant():
    scn = _scn(robot={"start": [0, 0], "velocity": [0.3, 0.4]})
    run = simulate(scn, "fuzzy")
    step = np.linalg.norm(np.diff(run.record.robot, axis=0), axis=1)
    np.testing.assert_allclose(step, 0.5)  # |velocity| = 0.5 units/s, dt = 1
    assert run.metrics.outcome == "reached"
    assert run.metrics.time_to_goal == run.metrics.sim_time


def test_max_speed_caps_and_max_accel_limits_turning():
    scn = _scn(robot={"start": [0, 0], "velocity": [0, 2.0], "max_speed": 1.0,
                      "max_accel": 0.2})
    assert cruise_speed(scn) == 1.0
    rec = simulate(scn, "traditional").record
    dv = np.linalg.norm(np.diff(rec.robot_vel, axis=0), axis=1)
    assert dv.max() <= 0.2 + 1e-12
    assert np.linalg.norm(rec.robot_vel, axis=1)[1:].max() <= 1.0 + 1e-12


def test_velocity_schedule_moves_obstacle_piecewise():
    scn = _scn(obstacles=[{"position": [10, 30], "velocity": [0, 1],
                           "velocity_schedule": [{"t": 3, "velocity": [1, 0]},
                                                 {"t": 5, "velocity": [0, 0]}]}])
    rec = simulate(scn, "traditional").record
    np.testing.assert_allclose(rec.obstacles[:8, 0], [[10, 30], [10, 31], [10, 32], [10, 33],
                                                      [11, 33], [12, 33], [12, 33], [12, 33]])


def test_moving_target_is_tracked():
    scn = _scn(goal={"position": [20, 0], "velocity": [0, 0.2]})
    run = simulate(scn, "fuzzy")
    assert run.metrics.outcome == "reached"
    np.testing.assert_allclose(run.record.goal[-1], [20, 0.2 * run.metrics.sim_time])


def test_symmetric_local_minimum_is_detected_as_stuck():
    """An obstacle dead on the line to the goal: forces cancel, the detector says stuck."""
    scn = _scn(obstacles=[{"position": [10, 0], "radius": 1.0}],
               planner={"kind": "traditional"}, sim={"max_steps": 2000})
    m = simulate(scn, "traditional").metrics
    assert m.outcome == "stuck"
    assert m.steps < 2000 and ("progress" in m.reason or "cancel" in m.reason)
    assert m.oscillations > 0


def test_collision_ends_the_run():
    scn = _scn(robot={"start": [0, 0], "velocity": [0.5, 0], "max_accel": 0.01},
               obstacles=[{"position": [12, 0.2], "velocity": [-1.5, 0], "influence": 1.0}])
    m = simulate(scn, "traditional").metrics
    assert m.outcome == "collision" and m.collisions == 1
    assert m.min_clearance <= 0


def test_metrics_are_consistent_with_the_record():
    run = simulate(BUNDLED["fig5_narrow_channel"], "fuzzy")
    rec, m = run.record, run.metrics
    assert m.steps == len(rec) - 1
    assert math.isclose(m.sim_time, rec.t[-1])
    seg = np.diff(rec.robot, axis=0)
    assert math.isclose(m.path_length, np.linalg.norm(seg, axis=1).sum())
    # min_clearance also covers the closest approach between samples, within one step
    step = np.linalg.norm(seg, axis=1).max()
    assert rec.clearance.min() - step <= m.min_clearance <= rec.clearance.min()
    assert m.heading_smoothness >= 0 and m.mean_force > 0


def test_fuzzy_gains_vary_and_stay_in_universe():
    rec = simulate(BUNDLED["fig5_narrow_channel"], "fuzzy").record
    assert rec.eta.min() >= 1 and rec.eta.max() <= 100
    assert rec.eta.std() > 1  # adapted per obstacle and step, not constant
    assert np.all(np.abs(rec.theta) <= math.pi) and np.all(np.abs(rec.dv) <= 1)


def test_fuzzy_d_input_is_surface_distance_in_metres():
    rec = simulate(BUNDLED["fig4_goal_near_obstacle"], "fuzzy").record
    np.testing.assert_allclose(rec.d, rec.clearance * 0.1)


def test_planner_registry_has_the_three():
    assert set(planner_names()) >= {"traditional", "improved", "fuzzy"}


def test_saturated_goal_factor_is_classic_far_from_goal():
    x, goal = np.array([0.0, 0.0]), np.array([10.0, 0.0])
    rho, n_hat = np.array([0.5]), np.array([[-1.0, 0.0]])
    r1, r2 = fields.saturated_repulsive_force(rho, n_hat, 2.0, 50.0, x, goal, 2.0)
    np.testing.assert_allclose(r1, fields.classic_repulsive_force(rho, n_hat, 2.0, 50.0))
    np.testing.assert_allclose(r2, 0.0)


@pytest.mark.parametrize("seed", range(3))
def test_saturated_law_is_negative_gradient(seed):
    rng = np.random.default_rng(seed)
    goal, obs = np.array([0.3, 0.2]), np.array([[0.9, 0.1]])
    for _ in range(20):
        x = goal + rng.uniform(-0.6, 0.6, 2)
        rho, n_hat = Disc(np.array([0.1])).distance(x[None] - obs, 0.05)
        if not 0.05 < rho[0] < 0.9:
            continue

        def u(p):
            r, _ = Disc(np.array([0.1])).distance(p[None] - obs, 0.05)
            return fields.saturated_repulsive_potential(r, 1.0, 7.0, np.linalg.norm(p - goal),
                                                        2.0)[0]

        h = 1e-6
        grad = np.array([(u(x + e) - u(x - e)) / (2 * h) for e in np.eye(2) * h])
        f1, f2 = fields.saturated_repulsive_force(rho, n_hat, 1.0, 7.0, x, goal, 2.0)
        np.testing.assert_allclose((f1 + f2)[0], -grad, rtol=1e-5, atol=1e-6)


# Seeds 0-7 chose planner.length_unit and 100-115 the robust reading's theta_reference
# (docs/model.md); test on seeds used for no choice.
SEEDS = range(200, 205)


def _clean_successes(planner: str, reading: str) -> int:
    ok = 0
    for kind in PAPER_KINDS:
        for seed in SEEDS:
            m = simulate(with_reading(random_scenario(kind, seed), reading), planner).metrics
            ok += m.outcome == "reached" and m.collisions == 0
    return ok


@pytest.mark.parametrize(("reading", "at_least"), [("paper", 35), ("robust", 39)])
def test_random_scenarios_fuzzy_clean_successes(reading: str, at_least: int):
    """Cases of the paper's kinds not used for any choice (40): measured 35 clean successes
    under the paper reading (4 static-clutter and 1 offset-channel case stuck) and 39 under
    the robust one (docs/model.md, "Readings"); fewer is a regression."""
    n = _clean_successes("fuzzy", reading)
    assert n >= at_least, f"fuzzy@{reading}: {n} of {len(PAPER_KINDS) * len(SEEDS)} clean"


def test_random_scenarios_are_reproducible_and_valid():
    for kind in KINDS:
        a, b = random_scenario(kind, 7), random_scenario(kind, 7)
        assert a == b
        assert a != random_scenario(kind, 8)


@pytest.mark.parametrize("mode", ["closing", "literal", "oriented"])
def test_hot_path_forces_equal_full_forces(mode):
    """The engine's lean step (controllers evaluated only where they act) moves the robot
    exactly as the full breakdown says: recorded totals match att + Σ rep recomputed."""
    scn = BUNDLED["fig5_narrow_channel"]
    scn = scn.model_copy(update={"planner": scn.planner.model_copy(
        update={"velocity_repulsion": mode})})
    rec = simulate(scn, "fuzzy").record
    np.testing.assert_allclose(rec.f_total, rec.f_att + rec.f_rep.sum(axis=1), rtol=1e-10,
                               atol=1e-9)


def test_collision_between_samples_is_caught():
    """A large dt steps the robot from one side of an obstacle to the other: the sampled
    clearance never goes negative, the swept check still reports the collision."""
    scn = _scn(robot={"start": [0, 0], "velocity": [1.0, 0]}, sim={"dt": 8.0, "max_steps": 50},
               obstacles=[{"position": [12, 0.3], "radius": 1.0, "influence": 0.5}],
               planner={"kind": "traditional", "eta": 1})
    run = simulate(scn, "traditional")
    assert (run.record.clearance > 0).all()
    assert run.metrics.outcome == "collision" and run.metrics.collisions == 1
    assert run.metrics.min_clearance <= 0
    assert "between steps" in run.metrics.reason


def test_swept_gap_closed_form():
    rel = np.array([[-4.0, 1.0], [3.0, 0.0]])
    disp = np.array([[8.0, 0.0], [1.0, 0.0]])
    gap, frac = Disc(np.array([0.25, 0.25])).swept_gap(rel, disp, 0.25)
    np.testing.assert_allclose(gap, [0.5, 2.5])  # passes at distance 1; moves away from 3
    np.testing.assert_allclose(frac, [0.5, 0.0])


def test_theta_is_measured_from_the_heading_by_default_and_from_the_goal_when_robust():
    """The paper reading measures θ from the robot's direction of movement; the robust one
    from the direction to the goal (an obstacle between robot and goal has θ = 0 there)."""
    scn = _scn(robot={"start": [0, 0], "velocity": [0, 0.5]},
               obstacles=[{"position": [4, 0]}], sim={"max_steps": 1})
    assert scn.planner.reading == "paper"
    rec_h = simulate(scn, "fuzzy").record
    assert rec_h.theta[0, 0] == pytest.approx(-math.pi / 2)  # obstacle to the right of +y
    rec = simulate(with_reading(scn, "robust"), "fuzzy").record
    assert rec.theta[0, 0] == pytest.approx(0.0)
    explicit = _scn(robot={"start": [0, 0], "velocity": [0, 0.5]},
                    obstacles=[{"position": [4, 0]}], sim={"max_steps": 1},
                    planner={"theta_reference": "goal"})  # a key wins over its reading
    assert simulate(explicit, "fuzzy").record.theta[0, 0] == pytest.approx(0.0)


def test_touching_at_a_sample_is_reported_as_touching():
    """A slow robot that touches an obstacle at a sample: the sampled check reports it."""
    scn = _scn(robot={"start": [0, 0], "velocity": [0.5, 0]}, sim={"dt": 0.1, "max_steps": 500},
               obstacles=[{"position": [5, 0.0], "radius": 0.5, "influence": 0.01}],
               planner={"kind": "traditional", "eta": 1e-9})
    m = simulate(scn, "traditional").metrics
    assert m.outcome == "collision" and "touched obstacles[0]" in m.reason


def test_first_contact_time_is_the_entry_point():
    # from x = -4 to +4 past a disc of reach 1 at distance 0: enters at x = -1, s = 3/8
    s = Disc(0.5).first_contact(np.array([-4.0, 0.0]), np.array([8.0, 0.0]), 0.5)
    assert s == pytest.approx(3 / 8)


@pytest.mark.parametrize("planner", ["traditional", "fuzzy"])
def test_a_step_ending_in_the_goal_and_in_an_obstacle_is_a_collision(planner):
    """Contact is checked before the goal: landing inside the tolerance while overlapping an
    obstacle is not a success."""
    scn = _scn(robot={"start": [0, 0], "speed": 8.3, "radius": 0.5},
               goal={"position": [10, 0], "tolerance": 2},
               obstacles=[{"position": [8.6, 0], "radius": 0.5, "influence": 5}],
               sim={"dt": 1.0, "max_steps": 10})
    run = simulate(scn, planner)
    assert run.record.clearance[-1].min() < 0
    assert run.metrics.outcome == "collision", run.metrics.reason


def test_crossing_the_goal_between_samples_is_reached():
    """A step of 0.5 over a tolerance of 0.1: no sample lies within it, but the path does."""
    scn = _scn(goal={"position": [10.25, 0], "tolerance": 0.1},
               sim={"dt": 1.0, "max_steps": 100}, planner={"kind": "traditional"})
    run = simulate(scn, "traditional")
    dist = np.hypot(*(run.record.robot - run.record.goal).T)
    assert (dist > 0.1).all()
    assert run.metrics.outcome == "reached", run.metrics.reason
    assert "between steps" in run.metrics.reason
    # entered the tolerance 0.15 past x = 10 at 0.5 units/s: 0.3 s into step 20
    assert run.metrics.time_to_goal == pytest.approx(20.3)
    assert run.metrics.steps == 21


def test_slow_acceleration_is_not_mistaken_for_stuck():
    """At max_accel 1e-4 the robot needs minutes to build up speed; the no-progress window
    grows with the time it needs to turn around (4·speed/max_accel)."""
    scn = _scn(robot={"start": [0, 0], "velocity": [-0.5, 0], "max_accel": 0.005},
               goal={"position": [20, 0]}, sim={"dt": 1.0, "max_steps": 2000})
    run = simulate(scn, "traditional")
    assert run.metrics.outcome == "reached", run.metrics.reason


@pytest.mark.filterwarnings("ignore::RuntimeWarning")
def test_overflowing_metric_is_a_simulation_error():
    """Positions stay finite but the path length overflows — and with it U_att = ½ξρ_g²,
    checked first with the record: a user error naming the quantity, not exit 1."""
    from fuzzapf_cli.engine import SimulationError

    scn = _scn(robot={"start": [-8e307, 0], "speed": 1e308},
               goal={"position": [8e307, 0], "tolerance": 1},
               planner={"xi": 1e-300, "k_v": 0}, sim={"max_steps": 5})
    with pytest.raises(SimulationError, match="u_att is not finite in the record"):
        simulate(scn, "traditional")


def test_a_planner_that_overrides_only_gains_moves_as_its_record_says():
    """The hot path uses scalar fixed gains only where the class defining `gains` also
    defines `fixed_gains`; a subclass changing `gains` alone is evaluated through it."""
    from fuzzapf_cli.planners import ImprovedPlanner

    class DoubleEta(ImprovedPlanner):
        def gains(self, d, theta, dv):  # type: ignore[no-untyped-def]
            return np.full_like(d, 2 * self.cfg.eta), np.full_like(d, self.cfg.k_v_rep)

    scn = BUNDLED["fig4_goal_near_obstacle"]
    rec = simulate(scn, DoubleEta(scn.planner)).record
    assert rec.eta.max() == 2 * scn.planner.eta
    np.testing.assert_allclose(rec.f_total, rec.f_att + rec.f_rep.sum(axis=1), rtol=1e-10,
                               atol=1e-9)


@pytest.mark.parametrize("planner", ["traditional", "fuzzy"])
def test_lockstep_episodes_equal_their_own_runs(planner):
    """Three episodes advanced together through the same phases (state arrays with a leading
    episode axis; each drops out when it ends) give each episode's own run."""
    from lockstep_check import assert_lockstep_equals_own_runs

    scenarios = [random_scenario("crossing", 3), random_scenario("head_on", 5),
                 random_scenario("moving_target", 2).model_copy(update={"obstacles": [
                     random_scenario("crossing", 4).obstacles[0]]})]
    steps = assert_lockstep_equals_own_runs(scenarios, planner, rtol=1e-9, atol=1e-12)
    assert len(steps) > 1  # they ended at different steps: the others went on without them


@pytest.mark.parametrize("moving", [False, True])
def test_lockstep_metrics_of_static_and_moving_clutter_are_each_runs_bit_for_bit(moving):
    """Clutter of static obstacles (none ever moves: the tally's swept check takes the
    obstacles as they stand) or moving ones, goals reached, stuck runs and timeouts mixed:
    every metric `lockstep_metrics` tallies equals the episode's own `simulate`, bit for bit
    (att_dominance needs the potentials: None)."""
    from fuzzapf_cli.engine import lockstep_metrics

    rng = np.random.default_rng(7 + moving)
    scns = [_scn(obstacles=[
        {"position": rng.uniform([3, -4], [15, 4]).tolist(), "radius": float(rng.uniform(0.3, 1)),
         "influence": float(rng.uniform(2, 5)),
         "velocity": (rng.uniform(-0.3, 0.3, 2) if moving else np.zeros(2)).tolist()}
        for _ in range(4)], sim={"max_steps": int(rng.integers(30, 120))},
        goal={"position": rng.uniform([18, -3], [22, 3]).tolist()}) for _ in range(40)]
    tallied = lockstep_metrics(scns, "traditional")
    for scn, got in zip(scns, tallied, strict=True):
        want = simulate(scn, "traditional").metrics.to_dict()
        want["att_dominance"] = None
        assert got.to_dict() == want
    assert len({m.outcome for m in tallied}) > 1


def test_lockstep_refuses_episodes_of_different_structure():
    from fuzzapf_cli.engine import simulate_lockstep

    with pytest.raises(ValueError, match="share dt"):
        simulate_lockstep([_scn(), _scn(sim={"dt": 0.5, "max_steps": 10})], "traditional")


def test_lockstep_refuses_episodes_whose_obstacle_kinds_differ_in_order():
    """A disc then a segment beside a segment then a disc: their bodies stack obstacle by
    obstacle, so advanced together the second episode met the first one's kinds (it ended
    at step 66, alone at 71). They do not share a lockstep_key and are refused."""
    from fuzzapf_cli.engine import lockstep_key, lockstep_metrics, simulate_lockstep

    disc, wall = {"position": [4, 1]}, {"segment": [[6, -1], [6, -3]]}
    a, b = _scn(obstacles=[disc, wall]), _scn(obstacles=[wall, disc])
    assert lockstep_key(a) != lockstep_key(b)
    assert lockstep_key(a) == lockstep_key(_scn(obstacles=[{"position": [9, 2]}, wall]))
    for run in (simulate_lockstep, lockstep_metrics):
        with pytest.raises(ValueError, match="kinds in order"):
            run([a, b], "traditional")
