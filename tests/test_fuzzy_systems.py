"""General fuzzy systems (`fuzzapf_cli.fuzzy`): membership functions, operators, rule forms,
defuzzifiers, Sugeno, periodic universes — against scikit-fuzzy where it has the feature and
against an independent brute-force reference (dense sampling, written here) where it has not.
"""

from __future__ import annotations

import math
from typing import Any

import numpy as np
import pytest
from hypothesis import given, settings
from hypothesis import strategies as st

from fuzzapf_cli.fuzzy import Controller, FuzzySystem, paper_controllers

#: This module's example budget (over the session profile that tests/conftest.py loads).
EXAMPLES = settings(max_examples=40)

# --------------------------------------------------------------------------- reference

# MATLAB's definitions, written out independently of fuzzapf_cli.fuzzy.membership


def _sig(x: np.ndarray, a: float, c: float) -> np.ndarray:
    return 1.0 / (1.0 + np.exp(-a * (x - c)))


def _s(x: np.ndarray, a: float, b: float) -> np.ndarray:
    y = np.zeros_like(x)
    m = (a + b) / 2
    left = (x > a) & (x <= m)
    right = (x > m) & (x < b)
    y[left] = 2 * ((x[left] - a) / (b - a)) ** 2
    y[right] = 1 - 2 * ((x[right] - b) / (b - a)) ** 2
    y[x >= b] = 1.0
    return y


REF_MF = {
    "trimf": lambda x, p: np.maximum(np.minimum(
        (x - p[0]) / (p[1] - p[0]) if p[1] > p[0] else (x >= p[0]) * 1.0,
        (p[2] - x) / (p[2] - p[1]) if p[2] > p[1] else (x <= p[2]) * 1.0), 0.0),
    "trapmf": lambda x, p: np.clip(np.minimum(
        (x - p[0]) / (p[1] - p[0]) if p[1] > p[0] else (x >= p[0]) * 1.0,
        (p[3] - x) / (p[3] - p[2]) if p[3] > p[2] else (x <= p[3]) * 1.0), 0.0, 1.0),
    "gaussmf": lambda x, p: np.exp(-((x - p[1]) ** 2) / (2 * p[0] ** 2)),
    "gauss2mf": lambda x, p: (np.where(x < p[1], np.exp(-((x - p[1]) ** 2) / (2 * p[0] ** 2)), 1)
                              * np.where(x > p[3], np.exp(-((x - p[3]) ** 2) / (2 * p[2] ** 2)),
                                         1)),
    "gbellmf": lambda x, p: 1 / (1 + np.abs((x - p[2]) / p[0]) ** (2 * p[1])),
    "sigmf": lambda x, p: _sig(x, p[0], p[1]),
    "dsigmf": lambda x, p: _sig(x, p[0], p[1]) - _sig(x, p[2], p[3]),
    "psigmf": lambda x, p: _sig(x, p[0], p[1]) * _sig(x, p[2], p[3]),
    "smf": lambda x, p: _s(x, p[0], p[1]),
    "zmf": lambda x, p: 1 - _s(x, p[0], p[1]),
    "pimf": lambda x, p: _s(x, p[0], p[1]) * (1 - _s(x, p[2], p[3])),
}


def brute_force(data: dict[str, Any], x: dict[str, float], n: int = 40_001) -> dict[str, float]:
    """One point of a system given as plain data, by the textbook definitions: every rule's
    implied set sampled at n points, aggregated, defuzzified on the dense samples (plain
    Riemann sums; no layer cake, no grouping of rules by set)."""
    ins = {v["name"]: v for v in data["inputs"]}
    outs = [data["output"]] if "output" in data else data["outputs"]

    def mu(var: dict[str, Any], name: str, value: float) -> float:
        s = next(s for s in var["sets"] if s["name"] == name)
        lo, hi = var["universe"]
        if var.get("period"):
            p = var["period"]
            value = lo + ((value - lo) % p)
            centre = {"trimf": lambda q: q[1], "gaussmf": lambda q: q[1],
                      "trapmf": lambda q: (q[1] + q[2]) / 2}[s["mf"]](s["params"])
            value = (value - centre + p / 2) % p - p / 2 + centre
        else:
            value = min(max(value, lo), hi)
        return float(REF_MF[s["mf"]](np.array([value]), s["params"])[0])

    and_ = {"min": min, "prod": lambda a, b: a * b}[data.get("and", "min")]
    or_ = {"max": max, "probor": lambda a, b: a + b - a * b}[data.get("or", "max")]
    fired = []
    for r in data["rules"]:
        vals = []
        for name, label in r["if"].items():
            neg = isinstance(label, dict)
            m = mu(ins[name], label["not"] if neg else label, x[name])
            vals.append(1 - m if neg else m)
        op = or_ if r.get("connective") == "or" else and_
        w = vals[0]
        for v in vals[1:]:
            w = op(w, v)
        fired.append(w * r.get("weight", 1.0))
    result = {}
    for var in outs:
        lo, hi = var["universe"]
        rules = [(w, r["then"][var["name"]]) for w, r in zip(fired, data["rules"], strict=True)
                 if var["name"] in r["then"]]
        if data.get("type") == "sugeno":
            num = den = 0.0
            for w, t in rules:
                s = next(s for s in var["sets"] if s["name"] == t)
                z = s["params"][0] if s["mf"] == "constant" else (
                    sum(c * min(max(x[v["name"]], v["universe"][0]), v["universe"][1])
                        for c, v in zip(s["params"][:-1], data["inputs"], strict=True))
                    + s["params"][-1])
                num += w * z
                den += w
            result[var["name"]] = num / den if data["defuzzification"] == "wtaver" else num
            continue
        y = np.linspace(lo, hi, n)
        agg = np.zeros(n)
        for w, t in rules:
            s = next(s for s in var["sets"] if s["name"] == t)
            m = REF_MF[s["mf"]](y, s["params"])
            imp = np.minimum(w, m) if data.get("implication", "min") == "min" else w * m
            a = data.get("aggregation", "max")
            agg = (np.maximum(agg, imp) if a == "max" else agg + imp if a == "sum"
                   else agg + imp - agg * imp)
        d = data.get("defuzzification", "centroid")
        if not agg.any():
            result[var["name"]] = math.nan
        elif d == "centroid":
            result[var["name"]] = float((agg * y).sum() / agg.sum())
        elif d == "bisector":
            c = np.cumsum(agg)
            result[var["name"]] = float(y[np.searchsorted(c, c[-1] / 2)])
        else:
            at = y[agg >= agg.max() - 1e-12]
            result[var["name"]] = float({"mom": at.mean(), "som": at.min(),
                                         "lom": at.max()}[d])
    return result


def _var(name: str, lo: float, hi: float, sets: list[tuple[str, str, list[float]]],
         period: float | None = None) -> dict[str, Any]:
    v: dict[str, Any] = {"name": name, "universe": [lo, hi],
                         "sets": [{"name": n, "mf": mf, "params": p} for n, mf, p in sets]}
    if period is not None:
        v["period"] = period
    return v


def three_input_system(**ops: Any) -> dict[str, Any]:
    """3 inputs, 2 outputs; AND and OR rules, NOT, inputs left out, weights, rules with two
    outputs; negative universes."""
    return {
        "inputs": [
            _var("a", -5.0, 5.0, [("lo", "trapmf", [-5, -5, -3, 0]), ("mid", "trimf", [-3, 0, 3]),
                                  ("hi", "gaussmf", [1.5, 5])]),
            _var("b", 0.0, 10.0, [("s", "gbellmf", [2, 3, 0]), ("m", "pimf", [2, 4, 6, 8]),
                                  ("l", "sigmf", [2, 7])]),
            _var("c", -1.0, 1.0, [("n", "zmf", [-1, 0.2]), ("p", "smf", [-0.2, 1])]),
        ],
        "outputs": [
            _var("u", -10.0, 10.0, [("neg", "trimf", [-10, -10, 0]),
                                    ("zero", "gauss2mf", [1.5, -1, 2, 1]),
                                    ("pos", "trapmf", [0, 5, 10, 10])]),
            _var("v", 0.0, 1.0, [("small", "trimf", [0, 0, 0.6]), ("big", "trimf", [0.4, 1, 1])]),
        ],
        "rules": [
            {"if": {"a": "lo", "b": "s"}, "then": {"u": "neg", "v": "big"}},
            {"if": {"a": "mid", "c": {"not": "p"}}, "then": {"u": "zero"}, "weight": 0.7},
            {"if": {"a": "hi", "b": "l"}, "then": {"u": "pos"}, "connective": "or"},
            {"if": {"b": "m", "c": "p"}, "then": {"v": "small"}, "weight": 0.5},
            {"if": {"a": {"not": "lo"}, "b": "m", "c": "n"}, "then": {"u": "pos", "v": "big"}},
            {"if": {"c": "p"}, "then": {"u": "zero", "v": "small"}},
        ],
        **ops,
    }


POINTS = np.random.default_rng(7).uniform([-6, -1, -1.2], [6, 11, 1.2], (25, 3))


# --------------------------------------------------------------------------- membership


@pytest.mark.parametrize("shape,params", [
    ("trimf", [1, 3, 6]), ("trimf", [1, 1, 6]), ("trapmf", [1, 2, 4, 6]),
    ("trapmf", [0, 0, 3, 3]), ("gaussmf", [1.2, 3]), ("gauss2mf", [1, 2, 0.5, 4]),
    ("gbellmf", [2, 4, 5]), ("sigmf", [3, 5]), ("sigmf", [-2, 4]), ("dsigmf", [5, 2, 5, 7]),
    ("psigmf", [2, 3, -5, 8]), ("smf", [1, 8]), ("zmf", [1, 8]), ("pimf", [1, 4, 5, 10]),
])
def test_membership_functions_match_scikit_fuzzy(shape: str, params: list[float]) -> None:
    fuzz = pytest.importorskip("skfuzzy")
    x = np.linspace(-1, 11, 2401)
    p = params
    ref = {
        "trimf": lambda: fuzz.trimf(x, p), "trapmf": lambda: fuzz.trapmf(x, p),
        "gaussmf": lambda: fuzz.gaussmf(x, p[1], p[0]),
        "gauss2mf": lambda: fuzz.gauss2mf(x, p[1], p[0], p[3], p[2]),
        "gbellmf": lambda: fuzz.gbellmf(x, *p), "sigmf": lambda: fuzz.sigmf(x, p[1], p[0]),
        "dsigmf": lambda: fuzz.dsigmf(x, p[1], p[0], p[3], p[2]),
        "psigmf": lambda: fuzz.psigmf(x, p[1], p[0], p[3], p[2]),
        "smf": lambda: fuzz.smf(x, *p), "zmf": lambda: fuzz.zmf(x, *p),
        "pimf": lambda: fuzz.pimf(x, *p),
    }[shape]()
    var = FuzzySystem.model_validate({
        "inputs": [_var("x", -1, 11, [("s", shape, params)])],
        "output": _var("y", 0, 1, [("o", "trimf", [0, 0.5, 1])]),
        "rules": [{"if": {"x": "s"}, "then": {"y": "o"}}]})
    got = Controller(var).membership(0, x)[:, 0]
    np.testing.assert_allclose(got, ref, rtol=0, atol=1e-12)
    np.testing.assert_allclose(got, REF_MF[shape](x, params), rtol=0, atol=1e-12)


def test_unknown_or_bad_membership_function_is_located() -> None:
    from pydantic import ValidationError

    base = {"output": _var("y", 0, 1, [("o", "trimf", [0, 0.5, 1])]),
            "rules": [{"if": {"x": "s"}, "then": {"y": "o"}}]}
    with pytest.raises(ValidationError, match="trapmf takes 4 parameters"):
        FuzzySystem.model_validate({**base, "inputs": [_var("x", 0, 1, [("s", "trapmf", [1])])]})
    with pytest.raises(ValidationError, match="a <= b <= c"):
        FuzzySystem.model_validate({**base, "inputs": [_var("x", 0, 1, [("s", "trimf",
                                                                         [3, 1, 2])])]})
    with pytest.raises(ValidationError, match="does not match any of the expected tags"):
        FuzzySystem.model_validate({**base, "inputs": [_var("x", 0, 1, [("s", "bellmf",
                                                                         [1, 2, 3])])]})


# --------------------------------------------------------------------------- vs scikit-fuzzy


def _skfuzzy_sim(data: dict[str, Any], resolution: int, method: str) -> Any:
    import skfuzzy as fuzz
    from skfuzzy import control as ctrl

    def mf(u: np.ndarray, s: dict[str, Any]) -> np.ndarray:
        return REF_MF[s["mf"]](u, s["params"])

    ants = {}
    for v in data["inputs"]:
        ant = ctrl.Antecedent(np.linspace(*v["universe"], 20_001), v["name"])
        for s in v["sets"]:
            ant[s["name"]] = mf(ant.universe, s)
        ants[v["name"]] = ant
    cons = {}
    for v in data["outputs"]:
        con = ctrl.Consequent(np.linspace(*v["universe"], resolution), v["name"],
                              defuzzify_method=method)
        for s in v["sets"]:
            con[s["name"]] = mf(con.universe, s)
        cons[v["name"]] = con
    and_f = {"min": np.fmin, "prod": np.multiply}[data.get("and", "min")]
    or_f = {"max": np.fmax, "probor": lambda a, b: a + b - a * b}[data.get("or", "max")]
    rules = []
    for r in data["rules"]:
        terms = [~ants[k][v["not"]] if isinstance(v, dict) else ants[k][v]
                 for k, v in r["if"].items()]
        expr = terms[0]
        for t in terms[1:]:
            expr = (expr | t) if r.get("connective") == "or" else (expr & t)
        then = [cons[k][v] % r.get("weight", 1.0) for k, v in r["then"].items()]
        rules.append(ctrl.Rule(expr, then, and_func=and_f, or_func=or_f))
    del fuzz
    return ctrl.ControlSystemSimulation(ctrl.ControlSystem(rules), cache=False)


@pytest.mark.filterwarnings("ignore::DeprecationWarning")
@pytest.mark.parametrize("ops", [
    {"and": "min", "or": "max", "defuzzification": "centroid"},
    {"and": "prod", "or": "probor", "defuzzification": "centroid"},
    {"and": "min", "or": "max", "defuzzification": "bisector"},
    {"and": "prod", "or": "max", "defuzzification": "mom"},
    {"and": "min", "or": "probor", "defuzzification": "som"},
    {"and": "min", "or": "max", "defuzzification": "lom"},
], ids=lambda o: "-".join(o.values()))
def test_general_mamdani_matches_scikit_fuzzy(ops: dict[str, str]) -> None:
    """AND/OR operators, NOT, inputs left out, weights, two outputs per rule, negative
    universes, and the five Mamdani defuzzifiers, through scikit-fuzzy's control system."""
    pytest.importorskip("skfuzzy")
    data = three_input_system(**ops, resolution=2001)
    c = Controller(FuzzySystem.model_validate(data))
    sim = _skfuzzy_sim(data, 2001, ops["defuzzification"])
    got = np.asarray(c.evaluate(POINTS[:, 0], POINTS[:, 1], POINTS[:, 2]))
    for k, (a, b, cc) in enumerate(POINTS):
        sim.input["a"], sim.input["b"], sim.input["c"] = float(a), float(b), float(cc)
        sim.compute()
        for o, var in enumerate(data["outputs"]):
            lo, hi = var["universe"]
            h = (hi - lo) / 2000
            # skfuzzy inserts the clip points into its universe: exact plateaus and areas;
            # ours samples N points, so som/lom/mom/bisector may differ by a sample spacing
            tol = 1e-4 * (hi - lo) if ops["defuzzification"] == "centroid" else 1.01 * h
            if c.output_strengths(a, b, cc, output=o).max() == 0:  # nothing fired here
                assert got[k, o] == (lo + hi) / 2  # the default setting
                continue
            assert abs(got[k, o] - sim.output[var["name"]]) <= tol, (k, var["name"])


# --------------------------------------------------------------------------- brute force


@pytest.mark.parametrize("ops", [
    {"implication": "prod", "aggregation": "max"},
    {"implication": "prod", "aggregation": "sum"},
    {"implication": "min", "aggregation": "sum"},
    {"implication": "min", "aggregation": "probor"},
    {"implication": "prod", "aggregation": "probor", "defuzzification": "bisector"},
    {"implication": "prod", "aggregation": "sum", "defuzzification": "mom"},
], ids=lambda o: "-".join(o.values()))
def test_implication_and_aggregation_match_brute_force(ops: dict[str, str]) -> None:
    data = three_input_system(**ops, resolution=4001)
    c = Controller(FuzzySystem.model_validate(data))
    got = np.asarray(c.evaluate(POINTS[:, 0], POINTS[:, 1], POINTS[:, 2]))
    single = [c.evaluate(*p) for p in POINTS[:4]]  # the dense single-point path agrees
    np.testing.assert_allclose(single, got[:4], rtol=0, atol=1e-9)
    for k, (a, b, cc) in enumerate(POINTS):
        ref = brute_force(data, {"a": a, "b": b, "c": cc})
        for o, var in enumerate(data["outputs"]):
            lo, hi = var["universe"]
            if math.isnan(ref[var["name"]]):  # no rule fired: the default setting
                assert got[k, o] == (lo + hi) / 2
                continue
            assert abs(got[k, o] - ref[var["name"]]) <= 2e-3 * (hi - lo), (k, var["name"])


def sugeno_system(defuzz: str) -> dict[str, Any]:
    return {
        "type": "sugeno", "defuzzification": defuzz, "implication": "prod",
        "aggregation": "sum",
        "inputs": [_var("x", -2.0, 2.0, [("n", "gaussmf", [0.8, -2]), ("z", "gaussmf", [0.8, 0]),
                                         ("p", "gaussmf", [0.8, 2])]),
                   _var("y", 0.0, 1.0, [("lo", "trimf", [0, 0, 1]), ("hi", "trimf", [0, 1, 1])])],
        "output": {"name": "z", "universe": [-10.0, 10.0], "sets": [
            {"name": "k", "mf": "constant", "params": [-3.0]},
            {"name": "lin", "mf": "linear", "params": [2.0, -1.0, 0.5]},
            {"name": "big", "mf": "constant", "params": [7.0]}]},
        "rules": [
            {"if": {"x": "n"}, "then": {"z": "k"}},
            {"if": {"x": "z", "y": "lo"}, "then": {"z": "lin"}, "weight": 0.6},
            {"if": {"x": "p", "y": {"not": "lo"}}, "then": {"z": "big"}, "connective": "or"},
            {"if": {"y": "hi"}, "then": {"z": "lin"}},
        ],
    }


@pytest.mark.parametrize("defuzz", ["wtaver", "wtsum"])
def test_sugeno_zero_and_first_order_match_brute_force(defuzz: str) -> None:
    data = sugeno_system(defuzz)
    c = Controller(FuzzySystem.model_validate(data))
    rng = np.random.default_rng(3)
    x, y = rng.uniform(-3, 3, 40), rng.uniform(-0.2, 1.2, 40)
    got = c.evaluate(x, y)
    ref = [brute_force(data, {"x": a, "y": b})["z"] for a, b in zip(x, y, strict=True)]
    np.testing.assert_allclose(got, ref, rtol=1e-12, atol=1e-12)


def test_periodic_inputs_match_brute_force_and_repeat() -> None:
    """Tri, trap and Gaussian sets on a periodic universe wrap around: a set at the seam
    covers both ends, and θ + 2πk gives the same output for any k."""
    tau = 2 * math.pi
    data = {
        "inputs": [_var("theta", -math.pi, math.pi, [
            ("back", "trimf", [math.pi - 1.5, math.pi, math.pi + 1.5]),
            ("front", "trapmf", [-1.2, -0.4, 0.4, 1.2]),
            ("left", "gaussmf", [0.5, math.pi / 2])], period=tau)],
        "output": _var("y", 0.0, 1.0, [("a", "trimf", [0, 0, 0.5]), ("b", "trimf", [0, 0.5, 1]),
                                       ("c", "trimf", [0.5, 1, 1])]),
        "rules": [{"if": {"theta": "back"}, "then": {"y": "a"}},
                  {"if": {"theta": "front"}, "then": {"y": "c"}},
                  {"if": {"theta": "left"}, "then": {"y": "b"}}],
    }
    c = Controller(FuzzySystem.model_validate(data))
    th = np.linspace(-math.pi, math.pi, 37)
    got = c.evaluate(th)
    for t, g in zip(th, got, strict=True):
        assert abs(g - brute_force(data, {"theta": t})["y"]) <= 1e-3
    for k in (-5, 1, 3, 1e6):
        np.testing.assert_allclose(c.evaluate(th + k * tau), got, rtol=0, atol=1e-6)


@EXAMPLES
@given(st.floats(-1e300, 1e300, allow_nan=False), st.floats(-1e300, 1e300, allow_nan=False))
def test_any_finite_theta_stays_in_the_attainable_range(d: float, theta: float) -> None:
    """A huge θ is wrapped once into the period, so every set sees the same reduced angle
    (reducing per set gave 84.6 at θ = 3e15, outside the attainable 12.18–78.64)."""
    c = PAPER["eta"]
    assert 12.17 <= c.evaluate(d, theta) <= 78.65
    assert 12.17 <= c.evaluate(np.array([d, 0.0]), np.array([theta, theta]))[0] <= 78.65


PAPER = paper_controllers()


def test_in_range_theta_is_not_changed_by_the_wrap() -> None:
    c = PAPER["eta"]
    th = np.r_[np.linspace(-math.pi, math.pi, 1001), -math.pi, math.pi]
    mu = c.membership(1, th)
    centres = np.array([s.mean for s in c.spec.inputs[1].sets])  # type: ignore[union-attr]
    dist = th[:, None] - centres
    dist = dist - 2 * math.pi * np.rint(dist / (2 * math.pi))
    sig = c.spec.inputs[1].sets[0].sigma  # type: ignore[union-attr]
    np.testing.assert_array_equal(mu, np.exp(dist * dist * (-0.5 / sig**2)))


# --------------------------------------------------------------------------- no rule fires


@pytest.mark.parametrize("setting,expected", [("universe_midpoint", 0.5), ("nan", math.nan),
                                              (0.25, 0.25)])
@pytest.mark.parametrize("defuzz", ["centroid", "bisector", "mom", "som", "lom"])
def test_no_rule_fires_setting(setting: Any, expected: float, defuzz: str) -> None:
    data = {"inputs": [_var("x", 0.0, 10.0, [("l", "trimf", [0, 1, 2]),
                                             ("h", "trimf", [6, 8, 10])])],
            "output": _var("y", 0.0, 1.0, [("a", "trimf", [0, 0, 0.6]),
                                           ("b", "trimf", [0.4, 1, 1])]),
            "rules": [{"if": {"x": "l"}, "then": {"y": "a"}},
                      {"if": {"x": "h"}, "then": {"y": "b"}}],
            "no_rule_fires": setting, "defuzzification": defuzz}
    c = Controller(FuzzySystem.model_validate(data))
    out = c.evaluate(np.array([4.0] * 5 + [1.0]))  # 4 is between the sets: nothing fires
    single = c.evaluate(4.0)
    for v in (*out[:5], single):
        assert (math.isnan(v) and math.isnan(expected)) or v == expected
    assert not math.isnan(out[5]) and out[5] != expected


def test_sugeno_no_rule_fires() -> None:
    data = sugeno_system("wtaver")
    data["inputs"][0]["sets"] = [{"name": n, "mf": "trimf", "params": p} for n, p in
                                 (("n", [-2, -2, -1.5]), ("z", [-0.5, 0, 0.5]), ("p", [1.5, 2, 2]))]
    data["rules"] = [r for r in data["rules"] if set(r["if"]) == {"x"}]
    data["no_rule_fires"] = "nan"
    c = Controller(FuzzySystem.model_validate(data))
    assert math.isnan(c.evaluate(1.0, 0.5)) and c.evaluate(-2.0, 0.5) == -3.0


# --------------------------------------------------------------------------- the spec


def test_spec_data_round_trips_and_rules_are_validated() -> None:
    data = three_input_system(resolution=501)
    spec = FuzzySystem.model_validate(data)
    again = FuzzySystem.model_validate(spec.to_data())
    assert again == spec and again.to_data() == spec.to_data()
    bad = three_input_system()
    bad["rules"][0]["if"]["a"] = "lowest"
    from pydantic import ValidationError

    with pytest.raises(ValidationError, match="'lowest' is not a set of 'a'"):
        FuzzySystem.model_validate(bad)
    bad = three_input_system()
    bad["rules"][1]["then"] = {"w": "zero"}
    with pytest.raises(ValidationError, match="no output called 'w'"):
        FuzzySystem.model_validate(bad)
    with pytest.raises(ValidationError, match="a mamdani system takes centroid"):
        FuzzySystem.model_validate(three_input_system(defuzzification="wtaver"))


def test_paper_show_json_loads_back_as_spec() -> None:
    """`fuzzy show --json` (to_dict) is accepted back as a system, all keys included."""
    for c in PAPER.values():
        d = c.to_dict()
        rebuilt = Controller(FuzzySystem.model_validate(d))
        assert rebuilt.to_dict() == d
        x = np.linspace(-0.5, 2.5, 50)
        np.testing.assert_array_equal(rebuilt.evaluate(x, x * 3), c.evaluate(x, x * 3))


@st.composite
def random_systems(draw: Any) -> dict[str, Any]:
    """Mamdani systems of 1–3 inputs with 2–4 triangular sets each, 1–2 outputs and 1–12
    rules with NOT, inputs left out, OR and weights; every operator combination."""
    n_in = draw(st.integers(1, 3))

    def var(name: str, n: int) -> dict[str, Any]:
        cs = sorted(draw(st.lists(st.floats(-5, 5), min_size=n, max_size=n, unique=True)))
        w = draw(st.floats(0.5, 4))
        return _var(name, -5.0, 5.0, [(f"s{i}", "trimf", [c - w, c, c + w])
                                      for i, c in enumerate(cs)])

    ins = [var(f"x{i}", draw(st.integers(2, 4))) for i in range(n_in)]
    outs = [var(f"y{i}", draw(st.integers(2, 4))) for i in range(draw(st.integers(1, 2)))]
    rules = []
    for _ in range(draw(st.integers(1, 12))):
        used = draw(st.lists(st.sampled_from(range(n_in)), min_size=1, unique=True))
        cond: dict[str, Any] = {}
        for i in used:
            s = draw(st.sampled_from([s["name"] for s in ins[i]["sets"]]))
            cond[ins[i]["name"]] = {"not": s} if draw(st.booleans()) else s
        then = {o["name"]: draw(st.sampled_from([s["name"] for s in o["sets"]]))
                for o in draw(st.lists(st.sampled_from(outs), min_size=1, unique_by=lambda o:
                                       o["name"]))}
        rules.append({"if": cond, "then": then, "weight": draw(st.sampled_from([1.0, 0.5])),
                      "connective": draw(st.sampled_from(["and", "or"]))})
    return {"inputs": ins, "outputs": outs, "rules": rules, "resolution": 501,
            "and": draw(st.sampled_from(["min", "prod"])),
            "or": draw(st.sampled_from(["max", "probor"])),
            "implication": draw(st.sampled_from(["min", "prod"])),
            "aggregation": draw(st.sampled_from(["max", "sum", "probor"])),
            "defuzzification": draw(st.sampled_from(["centroid", "bisector", "mom", "som",
                                                     "lom"]))}


@settings(max_examples=25)
@given(random_systems(), st.integers(0, 2**31))
def test_any_system_batches_equal_single_points_and_stay_in_range(data: dict[str, Any],
                                                                  seed: int) -> None:
    """Batched evaluation equals point-by-point evaluation bit for bit (the same algorithm
    whatever the batch); outputs lie in their universes; the centroid of every system agrees
    with the brute-force reference."""
    c = Controller(FuzzySystem.model_validate(data))
    rng = np.random.default_rng(seed)
    pts = rng.uniform(-6, 6, (len(data["inputs"]), 40))
    batch = np.asarray(c.evaluate(*pts)).reshape(40, -1)
    single = np.array([np.ravel(c.evaluate(*p)) for p in pts.T])
    np.testing.assert_array_equal(batch, single)
    assert ((batch >= -5.0) & (batch <= 5.0)).all()
    if data["defuzzification"] == "centroid":
        for k in range(0, 40, 8):
            ref = brute_force(data, {v["name"]: pts[i, k]
                                     for i, v in enumerate(data["inputs"])}, n=20_001)
            for o, var in enumerate(data["outputs"]):
                if not math.isnan(ref[var["name"]]):
                    assert abs(batch[k, o] - ref[var["name"]]) <= 0.02


# --------------------------------------------------------------------------- batch invariance


def _wide_sum_system() -> dict[str, Any]:
    """Gaussian sets, ten rules on one output set, prod–sum centroid (the closed set-area
    path) and more than eight terms per sum (where numpy's own sums change their order)."""
    sets = [(f"g{i}", "gaussmf", [0.4, -2 + 0.4 * i]) for i in range(11)]
    rules = [{"if": {"x": f"g{i}", "y": "lo" if i % 2 else "hi"}, "then": {"z": "a"}}
             for i in range(10)] + [{"if": {"x": "g10"}, "then": {"z": "b"}}]
    return {"inputs": [_var("x", -2.0, 2.0, sets),
                       _var("y", 0.0, 1.0, [("lo", "trimf", [0, 0, 1]),
                                            ("hi", "trimf", [0, 1, 1])])],
            "output": _var("z", 0.0, 10.0, [("a", "gaussmf", [1.5, 3.0]),
                                            ("b", "trapmf", [5, 6, 8, 9])]),
            "rules": rules, "implication": "prod", "aggregation": "sum",
            "defuzzification": "centroid", "resolution": 301}


BATCH_SIZES = st.one_of(st.sampled_from([1, 2, 3, 4, 9, 4096, 4097]), st.integers(1, 600))


def _assert_point_alone_equals_point_in_batch(c: Controller, point: np.ndarray, n: int,
                                              seed: int, spread: float) -> None:
    rng = np.random.default_rng(seed)
    batch = rng.uniform(-spread, spread, (point.size, n))
    at = int(rng.integers(n))
    batch[:, at] = point
    alone = np.asarray(c.evaluate(*point))
    inside = np.asarray(c.evaluate(*batch))[at]
    assert np.array_equal(alone, inside, equal_nan=True), (alone, inside, n, at)


@settings(max_examples=60)
@given(st.one_of(random_systems(), st.sampled_from([sugeno_system("wtaver"),
                                                    sugeno_system("wtsum"),
                                                    _wide_sum_system()])),
       st.lists(st.floats(-6, 6), min_size=3, max_size=3), BATCH_SIZES,
       st.integers(0, 2**31))
def test_a_point_alone_and_inside_any_batch_give_the_same_bits(
        data: dict[str, Any], point: list[float], n: int, seed: int) -> None:
    """Batch invariance: a point's outputs do not depend on how many points are evaluated
    with it, nor on which, nor where in the batch it is — bit for bit, for every path of the
    engine (layer cake, dense aggregates, rule aggregates, Sugeno, chunks of 4096)."""
    c = Controller(FuzzySystem.model_validate(data))
    p = np.array(point[:len(data["inputs"])])
    _assert_point_alone_equals_point_in_batch(c, p, n, seed, 6.0)


@settings(max_examples=100)
@given(st.sampled_from(["eta", "k_v_rep"]), st.floats(-1.5, 2.5), st.floats(-7.0, 7.0),
       st.one_of(BATCH_SIZES, st.integers(4000, 9000)), st.integers(0, 2**31))
def test_paper_controllers_are_batch_invariant(key: str, x: float, theta: float, n: int,
                                               seed: int) -> None:
    """The planners evaluate every obstacle of a step (of every episode, in lockstep) in one
    call: each obstacle's η and K'_v are those of a call with that obstacle alone."""
    c = PAPER[key]
    _assert_point_alone_equals_point_in_batch(c, np.array([x, theta]), n, seed, 4.0)
