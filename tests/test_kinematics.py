"""Kinematic models: the differential-drive robot's limits, its step, lockstep and the log."""

from __future__ import annotations

import math

import numpy as np
import pytest
from hypothesis import given, settings
from hypothesis import strategies as st
from lockstep_check import assert_lockstep_equals_own_runs

from fuzzapf_cli.engine import simulate, simulate_lockstep
from fuzzapf_cli.kinematics import MODELS, heading_control, unicycle_step, wrap_angle
from fuzzapf_cli.scenario import Scenario, ScenarioError, parse_scenario


def _dd(kin: dict, **over: object) -> Scenario:
    data: dict = {
        "robot": {"start": [0, 0], "velocity": [0, 0.5],
                  "kinematics": {"model": "diff_drive", **kin}},
        "goal": {"position": [20, 3]},
        "obstacles": [{"position": [10, 1.5], "radius": 1.0, "influence": 4.0}],
        "sim": {"max_steps": 300},
    }
    data.update(over)
    return Scenario.model_validate(data)


def _commands(rec, dt: float) -> tuple[np.ndarray, np.ndarray]:
    """Forward speed and turn rate of each step, from the record (row 0: the initial ones)."""
    lin = np.hypot(rec.robot_vel[:, 0], rec.robot_vel[:, 1])
    omega = np.concatenate([[0.0], wrap_angle(np.diff(rec.heading)) / dt])
    return lin, omega


def test_registry_names_the_models():
    assert set(MODELS) == {"point", "diff_drive"}
    assert _dd({}).robot.kinematics.model == "diff_drive"
    assert Scenario.model_validate({"robot": {"start": [0, 0]}, "goal": {"position": [1, 1]}}
                                   ).robot.kinematics.model == "point"


@settings(max_examples=25, deadline=None)
@given(max_v=st.floats(0.2, 1.5), max_omega=st.floats(0.05, 2.0),
       max_accel=st.floats(0.02, 1.0), max_alpha=st.floats(0.02, 2.0),
       k=st.floats(0.1, 2.0), dt=st.sampled_from([0.25, 0.5, 1.0]),
       planner=st.sampled_from(["traditional", "improved", "fuzzy"]))
def test_limits_hold_at_every_step(max_v, max_omega, max_accel, max_alpha, k, dt, planner):
    scn = _dd({"max_v": max_v, "max_omega": max_omega, "max_accel": max_accel,
               "max_alpha": max_alpha, "k_heading": k},
              sim={"dt": dt, "max_steps": int(120 / dt)})
    run = simulate(scn, planner)
    lin, omega = _commands(run.record, dt)
    tol = 1e-9
    assert (lin <= max_v + tol).all()
    assert (np.abs(omega) <= max_omega + tol).all()
    assert (np.abs(np.diff(lin)) / dt <= max_accel + tol).all()
    assert (np.abs(np.diff(omega)) / dt <= max_alpha + tol).all()
    # the robot only moves along its heading, forward
    u = np.stack([np.cos(run.record.heading), np.sin(run.record.heading)], axis=-1)
    np.testing.assert_allclose(run.record.robot_vel, lin[:, None] * u, atol=1e-12)


def test_a_hand_computed_step():
    # heading 0, at rest; attraction alone points along (1, 1): heading error π/4.
    # k = 1: ω* = π/4, clipped to max_omega 0.5, rate-limited to max_alpha·dt = 0.2;
    # v* = 1·cos(π/4) = 0.707, rate-limited to max_accel·dt = 0.5. Then turn, then drive.
    scn = Scenario.model_validate({
        "robot": {"start": [0, 0], "speed": 1.0, "kinematics": {
            "model": "diff_drive", "heading": 0.0, "max_omega": 0.5, "max_accel": 0.5,
            "max_alpha": 0.2}},
        "goal": {"position": [10, 10]}, "sim": {"max_steps": 1}})
    rec = simulate(scn, "fuzzy").record
    assert rec.heading[0] == 0.0 and rec.heading[1] == pytest.approx(0.2, abs=1e-15)
    np.testing.assert_allclose(rec.robot[1], [0.5 * math.cos(0.2), 0.5 * math.sin(0.2)],
                               rtol=1e-15)
    np.testing.assert_allclose(rec.robot_vel[1], rec.robot[1], rtol=1e-15)  # dt = 1


def test_controller_and_step_laws():
    v, w = heading_control(np.array([[-1.0, -0.5]]), np.array([0.0]), np.array([2.0]),
                           np.array([5.0]), np.array([1.5]))
    assert w[0] == -5.0 and v[0] == 0.0  # facing away: turn at the limit, no speed
    v, w = heading_control(np.array([[1.0, 0.0]]), np.array([0.3]), np.array([1.0]),
                           np.array([5.0]), np.array([2.0]))
    assert w[0] == pytest.approx(-0.3) and v[0] == pytest.approx(2 * math.cos(0.3))
    h, vel = unicycle_step(np.array([math.pi - 0.1]), np.array([2.0]), np.array([0.4]), 0.5)
    assert h[0, 0] == pytest.approx(-math.pi + 0.1)  # turned first, wrapped
    np.testing.assert_allclose(vel[0, 0] * 0.5, [-math.cos(0.1), -math.sin(0.1)])
    # held for three steps: the heading turns by ω·dt each step
    h, vel = unicycle_step(np.array([0.0]), np.array([2.0]), np.array([0.4]), 0.5, steps=3)
    np.testing.assert_allclose(h[0], [0.2, 0.4, 0.6], rtol=1e-15)
    np.testing.assert_allclose(vel[0], 2.0 * np.stack([np.cos(h[0]), np.sin(h[0])], axis=-1))


def test_the_default_heading_is_along_the_velocity_else_toward_the_goal():
    moving = simulate(_dd({}, sim={"max_steps": 1}), "fuzzy").record
    assert moving.heading[0] == pytest.approx(math.pi / 2)
    rest = simulate(_dd({}, sim={"max_steps": 1}, robot={
        "start": [0, 0], "kinematics": {"model": "diff_drive"}}), "fuzzy").record
    assert rest.heading[0] == pytest.approx(math.atan2(3, 20))
    assert (rest.robot_vel[0] == 0).all()


@pytest.mark.parametrize("planner", ["traditional", "fuzzy"])
def test_lockstep_equals_each_episodes_own_run(planner):
    scenarios = [_dd({"max_omega": w, "max_accel": 0.3, "max_alpha": 0.4},
                     goal={"position": [20, gy]})
                 for w, gy in ((0.2, 3.0), (0.6, -4.0), (1.5, 8.0))]
    # the fuzzy inference sums in a different order over a batch (test_engine's
    # lockstep test: 1e-9); the traditional planner is bit for bit
    rtol = 0.0 if planner == "traditional" else 1e-9
    steps = assert_lockstep_equals_own_runs(scenarios, planner, rtol=rtol, atol=0.0)
    assert len(steps) > 1


def test_lockstep_refuses_mixed_models():
    point = Scenario.model_validate({"robot": {"start": [0, 0]}, "goal": {"position": [5, 0]},
                                     "obstacles": [{"position": [10, 1.5]}]})
    with pytest.raises(ValueError, match="kinematic model"):
        simulate_lockstep([point, _dd({})], "fuzzy")


def test_log_publishes_the_heading(tmp_path):
    from fuzzapf_cli.log import read_log, write_log

    run = simulate(_dd({"max_omega": 0.4}), "fuzzy")
    a, b = tmp_path / "a.mcap", tmp_path / "b.mcap"
    write_log(run, a)
    write_log(simulate(_dd({"max_omega": 0.4}), "fuzzy"), b)
    assert a.read_bytes() == b.read_bytes()  # deterministic
    logged = read_log(a)
    np.testing.assert_array_equal(logged.record.heading, run.record.heading)
    assert logged.source.missing_fields == ()


@pytest.mark.parametrize(("kin", "field", "fragment"), [
    ("{model: diff_drive, max_omega: -1}", "robot.kinematics.max_omega", "must be > 0"),
    ("{model: tank}", "robot.kinematics.model", "unknown kind 'tank'"),
    ("{model: diff_drive, max_vel: 1}", "robot.kinematics.max_vel", ""),
])
def test_bad_kinematics_are_located(kin, field, fragment):
    text = f"robot:\n  start: [0, 0]\n  kinematics: {kin}\ngoal: {{position: [5, 5]}}\n"
    with pytest.raises(ScenarioError) as info:
        parse_scenario(text, "k.yaml")
    msg = str(info.value)
    assert "k.yaml:3:" in msg and f"{field}:" in msg and fragment in msg, msg


def test_point_max_accel_with_diff_drive_is_located():
    text = ("robot:\n  start: [0, 0]\n  max_accel: 1\n  kinematics: {model: diff_drive}\n"
            "goal: {position: [5, 5]}\n")
    with pytest.raises(ScenarioError, match=r"robot\.max_accel: .*kinematics\.max_accel"):
        parse_scenario(text, "k.yaml")


def test_pose_and_tf_carry_the_heading(tmp_path):
    import json

    from mcap.reader import make_reader

    from fuzzapf_cli.log import write_log

    run = simulate(_dd({"max_omega": 0.4}), "fuzzy")
    path = write_log(run, tmp_path / "p.mcap")
    yaw: dict[str, list[float]] = {"/robot/pose": [], "/tf": []}
    with open(path, "rb") as f:
        for _, ch, msg in make_reader(f).iter_messages(topics=list(yaw)):
            d = json.loads(msg.data)
            q = d["pose"]["orientation"] if ch.topic == "/robot/pose" else d["rotation"]
            yaw[ch.topic].append(2 * math.atan2(q["z"], q["w"]))
    for topic, got in yaw.items():
        err = wrap_angle(np.array(got) - run.record.heading)
        assert np.abs(err).max() < 1e-5, (topic, np.abs(err).max())  # logged to 6 digits
