"""Accelerating obstacles and target: exact positions, prediction horizon, lockstep, goldens."""

from __future__ import annotations

import importlib.util
from pathlib import Path

import numpy as np
import pytest
from hypothesis import given, settings
from hypothesis import strategies as st

from fuzzapf_cli.engine import simulate, simulate_lockstep
from fuzzapf_cli.log.diff import ATOL, RTOL, compare_runs
from fuzzapf_cli.scenario import Scenario, bundled_scenarios, load_scenario

GOLDEN_DIR = Path(__file__).parent / "golden"
_spec = importlib.util.spec_from_file_location("golden_regenerate_acc",
                                               GOLDEN_DIR / "regenerate.py")
assert _spec and _spec.loader
golden = importlib.util.module_from_spec(_spec)
_spec.loader.exec_module(golden)


def _scn(h: float = 0.0, a: tuple[float, float] = (0.0, 0.3), ga=(0.0, 0.0),
         **over: object) -> Scenario:
    data: dict = {
        "robot": {"start": [0, 0], "velocity": [0.5, 0]},
        "goal": {"position": [30, 0], "velocity": [0.01, 0.0], "acceleration": list(ga)},
        "obstacles": [{"position": [6, -20], "velocity": [0.1, 0.0], "acceleration": list(a),
                       "radius": 1.0, "influence": 3.0}],
        "planner": {"kind": "improved", "k_v_rep": 400.0, "prediction_horizon": h},
        "sim": {"max_steps": 200},
    }
    data.update(over)
    return Scenario.model_validate(data)


@settings(max_examples=20, deadline=None)
@given(ax=st.floats(-0.5, 0.5), ay=st.floats(-0.5, 0.5), gx=st.floats(-0.01, 0.01),
       dt=st.sampled_from([0.1, 0.5, 1.0]))
def test_positions_follow_constant_acceleration(ax, ay, gx, dt):
    """x(t) = x0 + v0 t + ½ a t², v(t) = v0 + a t, for obstacles and the target (to rounding
    of the step-by-step sums)."""
    scn = _scn(a=(ax, ay), ga=(gx, 0.002), sim={"dt": dt, "max_steps": int(30 / dt)})
    rec = simulate(scn, "traditional").record
    t = rec.t[:, None]
    want = np.array([6.0, -20.0]) + np.array([0.1, 0.0]) * t + 0.5 * np.array([ax, ay]) * t**2
    np.testing.assert_allclose(rec.obstacles[:, 0], want, rtol=1e-9, atol=1e-9)
    np.testing.assert_allclose(rec.obstacle_vel[:, 0], [0.1, 0.0] + np.array([ax, ay]) * t,
                               rtol=1e-9, atol=1e-9)
    goal = np.array([30.0, 0.0]) + np.array([0.01, 0.0]) * t + 0.5 * np.array([gx, 0.002]) * t**2
    np.testing.assert_allclose(rec.goal, goal, rtol=1e-9, atol=1e-9)
    np.testing.assert_allclose(rec.goal_vel, [0.01, 0.0] + np.array([gx, 0.002]) * t,
                               rtol=1e-9, atol=1e-9)


def test_the_horizon_changes_only_the_velocity_terms():
    """With H > 0 the planner's velocity terms take v + a·H; its breakdown recomputed after
    the run sees the same (force balance), and without acceleration H changes nothing."""
    now, ahead = simulate(_scn(0.0), "improved"), simulate(_scn(6.0), "improved")
    assert not np.array_equal(now.record.f_total, ahead.record.f_total)
    # the first step: same positions, the obstacle's velocity seen 6 s ahead
    assert np.array_equal(now.record.robot[:1], ahead.record.robot[:1])
    assert not np.array_equal(now.record.f_rep[0], ahead.record.f_rep[0])
    for run in (now, ahead):
        rec = run.record
        np.testing.assert_allclose(rec.f_total, rec.f_att + rec.f_rep.sum(axis=1), rtol=1e-10,
                                   atol=1e-9)
    still = {h: simulate(_scn(h, a=(0.0, 0.0)), "improved").record for h in (0.0, 6.0)}
    for name, arr in still[0.0].arrays().items():
        assert np.array_equal(arr, getattr(still[6.0], name)), name


@pytest.mark.parametrize("planner", ["traditional", "improved"])
def test_lockstep_with_accelerating_bodies_equals_each_run(planner):
    scenarios = [_scn(0.0), _scn(4.0, a=(0.05, 0.2)), _scn(2.0, a=(0.0, 0.0), ga=(0.001, 0))]
    for scn, run in zip(scenarios, simulate_lockstep(scenarios, planner), strict=True):
        alone = simulate(scn, planner)
        got, want_m = run.metrics.to_dict(), alone.metrics.to_dict()
        assert (got.pop("outcome"), got.pop("reason")) == (want_m.pop("outcome"),
                                                           want_m.pop("reason"))
        rtol = 0.0 if planner == "traditional" else 1e-9  # as test_engine's lockstep test
        assert [k for k, v in got.items() if v is None] == [
            k for k, v in want_m.items() if v is None]
        got, want_m = ({k: v for k, v in d.items() if v is not None} for d in (got, want_m))
        assert got == pytest.approx(want_m, rel=rtol, abs=0.0)
        for name, want in alone.record.arrays().items():
            np.testing.assert_allclose(getattr(run.record, name), want, rtol=rtol, atol=0.0,
                                       err_msg=name)


STILL = [n for n, p in bundled_scenarios().items()
         if not any(o.acceleration != (0.0, 0.0) for o in load_scenario(p).obstacles)]


@pytest.mark.parametrize("name", STILL)
def test_horizon_zero_reproduces_the_goldens_exactly(name):
    """Without accelerating bodies the prediction horizon changes nothing, bit for bit, and
    the default (0, the paper) reproduces the traditional and improved goldens to rounding
    (`fuzzapf diff`'s tolerance, as test_log's golden test: |F| is numpy's hypot, the same
    bits alone and in lockstep, since the goldens were written with Python's, which differs
    in the last bit). The fuzzy goldens are only within rounding of today's runs since the
    fuzzy engine's sums were reordered."""
    scn = load_scenario(bundled_scenarios()[name])
    far = scn.model_copy(update={"planner": scn.planner.model_copy(
        update={"prediction_horizon": 7.0})})
    for planner in ("traditional", "improved", "fuzzy"):
        got = simulate(scn, planner).record.arrays()
        ahead = simulate(far, planner).record.arrays()
        for field, arr in got.items():
            assert np.array_equal(ahead[field], arr), f"{name}/{planner}: {field}"
        if planner == "fuzzy":
            continue
        _, want = golden.load(GOLDEN_DIR / f"{name}-{planner}.npz")
        same = compare_runs(want, {f: got[f] for f in want}, ("", ""), rtol=RTOL, atol=ATOL,
                            names=("golden", "now"))
        assert same.same, f"{name}/{planner}: {same.problems}"


def test_the_crossing_scenarios_differ_by_the_horizon_alone():
    a = load_scenario(bundled_scenarios()["accelerating_crossing"])
    b = load_scenario(bundled_scenarios()["accelerating_crossing_predicted"])
    assert a.planner.model_copy(update={"prediction_horizon": 6.0}) == b.planner
    assert (a.robot, a.goal, a.obstacles, a.sim) == (b.robot, b.goal, b.obstacles, b.sim)
    assert simulate(a, "improved").metrics.outcome == "collision"
    ahead = simulate(b, "improved").metrics
    assert ahead.outcome == "stuck" and ahead.min_clearance > 0.3
