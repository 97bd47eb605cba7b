"""Tests of the Mamdani controllers of section 3.2 (Tables 1 and 2), `fuzzapf_cli.fuzzy`."""

from __future__ import annotations

import json
import math
from typing import Any

import numpy as np
import pytest
from hypothesis import given, settings
from hypothesis import strategies as st
from skfuzzy_reference import skfuzzy_simulation

from fuzzapf_cli.fuzzy import Controller, FuzzySystem, controllers_from_config, paper_controllers
from fuzzapf_cli.scenario import FuzzyConfig

TWO_PI = 2.0 * math.pi

# Tables 1 and 2 as printed in the paper (rows: d / ΔV sets, columns: θ NH..PB), kept here
# independently of data/paper_fuzzy.yaml so a mistyped default table fails the tests.
TABLE_1 = [
    "NA SA SA MA LA NA SA SA",
    "NA NA NA SA LA MA SA NA",
    "NA NA NA SA MA SA NA NA",
    "NA NA SA SA SA SA NA NA",
]
TABLE_2 = [
    "LA MA SA NA NA NA SA MA",
    "MA SA NA NA NA NA SA SA",
    "SA NA NA NA NA NA NA NA",
    "NA NA NA NA NA NA NA NA",
    "NA NA NA SA SA SA NA NA",
    "NA NA NA SA MA SA NA NA",
    "NA NA NA MA LA MA NA NA",
]
TABLES = {"eta": [r.split() for r in TABLE_1], "k_v_rep": [r.split() for r in TABLE_2]}
THETA_CENTRES = [-math.pi, -3 * math.pi / 4, -math.pi / 2, -math.pi / 4, 0.0,
                 math.pi / 4, math.pi / 2, 3 * math.pi / 4]

#: This module's example budget (over the session profile that tests/conftest.py loads).
EXAMPLES = settings(max_examples=60)


#: Shared by the hypothesis tests (controllers are read-only after construction).
PAPER = paper_controllers()


@pytest.fixture(scope="module")
def ctls() -> dict[str, Controller]:
    return paper_controllers()


def _centres(spec: FuzzySystem, k: int) -> list[float]:
    return [s.mean for s in spec.inputs[k].sets]  # type: ignore[union-attr]


def _pure_centroids(spec: FuzzySystem) -> np.ndarray:
    """Centroid of each output set alone on the universe: what one fully firing rule gives.

    NA and LA sit on the universe ends, so theirs are pulled inward (≈ 12.2 and ≈ 88.8);
    classifying a crisp output by the nearest of these is the region criterion used below.
    """
    lo, hi = spec.output.universe
    y = np.linspace(lo, hi, 200_001)
    out = []
    for s in spec.output.sets:
        mu = np.exp(-0.5 * ((y - s.mean) / s.sigma) ** 2)  # type: ignore[union-attr]
        out.append(np.trapezoid(y * mu, y) / np.trapezoid(mu, y))
    return np.array(out)


def _classify(spec: FuzzySystem, y: np.ndarray | float) -> np.ndarray:
    """Output-set name whose pure centroid is nearest to each crisp output."""
    names = np.array([s.name for s in spec.output.sets])
    c = _pure_centroids(spec)
    return names[np.argmin(np.abs(np.asarray(y)[..., None] - c), axis=-1)]


# --------------------------------------------------------------------------- the tables


def test_paper_controllers_keys_and_inputs(ctls: dict[str, Controller]) -> None:
    assert set(ctls) == {"eta", "k_v_rep"}
    assert ctls["eta"].input_names == ("d", "theta")
    assert ctls["k_v_rep"].input_names == ("dv", "theta")
    for c in ctls.values():
        assert c.spec.output.universe == (1.0, 100.0)
        assert [s.name for s in c.spec.inputs[1].sets] == [
            "NH", "NB", "NM", "NS", "Z", "PS", "PM", "PB"]
        assert np.allclose(_centres(c.spec, 1), THETA_CENTRES)
    assert [s.name for s in ctls["eta"].spec.inputs[0].sets] == ["ZD", "SD", "MD", "FD"]
    assert [s.name for s in ctls["k_v_rep"].spec.inputs[0].sets] == [
        "NBV", "NMV", "NSV", "ZV", "PSV", "PMV", "PBV"]


@pytest.mark.parametrize("key", ["eta", "k_v_rep"])
def test_default_tables_are_the_papers(ctls: dict[str, Controller], key: str) -> None:
    assert ctls[key].to_dict()["rules"] == TABLES[key]


@pytest.mark.parametrize("key", ["eta", "k_v_rep"])
def test_every_rule_cell(ctls: dict[str, Controller], key: str) -> None:
    """At the centre pair of each cell's input sets, the crisp output lies in the region of
    the cell's output set (nearest pure centroid). Crisp outputs span only ≈ 12–79 because
    neighbours bleed in, so the raw argmax of output memberships would misfile LA as MA."""
    c = ctls[key]
    x1, x2 = np.meshgrid(_centres(c.spec, 0), _centres(c.spec, 1), indexing="ij")
    got = _classify(c.spec, c.evaluate(x1, x2))
    assert got.tolist() == TABLES[key]


@pytest.mark.parametrize("key", ["eta", "k_v_rep"])
def test_cell_criterion_catches_any_changed_cell(ctls: dict[str, Controller], key: str) -> None:
    """The per-cell criterion is strict: relabelling any one cell (as a swap of two cells or
    a typo would) moves that cell's output into the new label's region."""
    base = ctls[key].spec
    labels = [s.name for s in base.output.sets]
    c1, c2 = _centres(base, 0), _centres(base, 1)
    for i, row in enumerate(TABLES[key]):
        for j, old in enumerate(row):
            for new in labels:
                if new == old:
                    continue
                rules = [list(r) for r in TABLES[key]]
                rules[i][j] = new
                mutated = Controller.from_spec(base.model_copy(update={"rules": rules}), 1001)
                got = _classify(base, mutated.evaluate(c1[i], c2[j]))
                assert got == new, (i, j, old, new)


def test_rows_are_input_1_and_columns_input_2() -> None:
    """A transposed reading of the table (rules[j][i]) would fail: square, asymmetric table."""
    var = {"universe": [0.0, 2.0], "sets": [
        {"name": n, "mf": "gauss", "mean": float(m), "sigma": 0.4} for m, n in enumerate("LMH")]}
    spec = FuzzySystem.model_validate({
        "inputs": [{**var, "name": "a"}, {**var, "name": "b"}],
        "output": {"name": "out", "universe": [0.0, 1.0], "sets": [
            {"name": "lo", "mf": "gauss", "mean": 0.0, "sigma": 0.2},
            {"name": "hi", "mf": "gauss", "mean": 1.0, "sigma": 0.2}]},
        "rules": [["lo", "lo", "hi"], ["lo", "lo", "lo"], ["lo", "lo", "lo"]],
    })
    c = Controller.from_spec(spec, 501)
    assert c.evaluate(0.0, 2.0) > 0.6  # row L (a = 0), column H (b = 2): hi
    assert c.evaluate(2.0, 0.0) < 0.4  # the transposed cell: lo
    # and on the paper's Table 2: row PBV column Z is LA, column PBV does not exist; the
    # cell (NBV, NH) is LA while (PBV, NH) is NA
    k = paper_controllers()["k_v_rep"]
    assert _classify(k.spec, k.evaluate([1.0, -1.0, -1.0, 1.0], [0.0, math.pi, 0.0, math.pi])
                     ).tolist() == ["LA", "LA", "NA", "NA"]


def test_aliases_bd_and_ba_accepted() -> None:
    rules = [list(r) for r in TABLES["eta"]]
    rules[0][4] = "BA"
    cfg = FuzzyConfig.model_validate({"eta": {"rules": rules}})
    c = controllers_from_config(cfg)["eta"]
    assert c.to_dict()["rules"] == TABLES["eta"]  # canonical names
    assert c.evaluate(0.0, 0.0) == pytest.approx(paper_controllers()["eta"].evaluate(0.0, 0.0))


# --------------------------------------------------------------------------- properties

finite = st.floats(allow_nan=False, allow_infinity=False, width=64)


@EXAMPLES
@given(st.sampled_from(["eta", "k_v_rep"]), finite.filter(lambda v: abs(v) < 1e6),
       finite.filter(lambda v: abs(v) < 1e6))
def test_output_inside_universe(key: str, x1: float, x2: float) -> None:
    c = PAPER[key]
    out = c.evaluate(x1, x2)
    assert 1.0 <= out <= 100.0
    # with these tables the outputs stay within the pure centroids of NA and LA
    lo, hi = _pure_centroids(c.spec)[[0, -1]]
    assert lo - 1e-3 <= out <= hi


@EXAMPLES
@given(st.sampled_from(["eta", "k_v_rep"]), st.floats(-1.5, 2.5),
       st.floats(-math.pi, math.pi), st.integers(-3, 3))
def test_theta_periodic(key: str, x1: float, theta: float, turns: int) -> None:
    c = PAPER[key]
    assert c.evaluate(x1, theta + turns * TWO_PI) == pytest.approx(
        c.evaluate(x1, theta), abs=1e-9)


@pytest.mark.parametrize("key", ["eta", "k_v_rep"])
def test_nh_at_minus_and_plus_pi_agree(ctls: dict[str, Controller], key: str) -> None:
    c = ctls[key]
    x1 = np.linspace(*c.spec.inputs[0].universe, 101)
    np.testing.assert_allclose(c.evaluate(x1, -math.pi), c.evaluate(x1, math.pi), atol=1e-12)
    mu = c.membership(1, [-math.pi, math.pi])
    np.testing.assert_allclose(mu[0], mu[1], atol=1e-15)
    assert mu[0, 0] == pytest.approx(1.0)  # NH peaks at both ends


@EXAMPLES
@given(st.sampled_from(["eta", "k_v_rep"]), st.floats(-50, 50), st.floats(-7, 7))
def test_clipping_outside_universe(key: str, x1: float, theta: float) -> None:
    c = PAPER[key]
    lo, hi = c.spec.inputs[0].universe
    assert c.evaluate(x1, theta) == c.evaluate(min(max(x1, lo), hi), theta)


def test_zv_row_all_na(ctls: dict[str, Controller]) -> None:
    """Table 2 row ZV is all NA: at ΔV = 0, for every θ, NA is the strongest set by far and
    the crisp output is in the NA region. (Not the global minimum 12.18: the SA cells of rows
    PSV/NSV fire at 0.0625 there and lift it to 13.8–20.2.)"""
    c = ctls["k_v_rep"]
    theta = np.linspace(-math.pi, math.pi, 721)
    s = c.output_strengths(0.0, theta)
    assert np.all(s[:, 0] >= 0.5) and np.all(s[:, 1:] <= 0.0625 + 1e-12)
    out = c.evaluate(np.zeros_like(theta), theta)
    assert set(_classify(c.spec, out)) == {"NA"}
    assert out.max() < 0.5 * sum(_pure_centroids(c.spec)[:2])


def test_monotonic_where_tables_are(ctls: dict[str, Controller]) -> None:
    """Where a table column changes strictly, the output follows monotonically.

    Table 1 column Z, d from ZD to FD: LA LA MA SA. Table 2 column Z, ΔV from ZV to PBV:
    NA SA MA LA; column NH, ΔV from NBV to ZV: LA MA SA NA. Between two cells with the same
    label (ZD, SD → LA, LA) each fires only 0.5 at the midpoint and the output dips (to ≈ 74.4),
    so there the check is only at the set centres.
    """
    eta, kv = ctls["eta"], ctls["k_v_rep"]
    centres = eta.evaluate(np.array(_centres(eta.spec, 0)), 0.0)
    assert np.all(np.diff(centres) <= 1e-9)
    d = np.linspace(2 / 3, 2.0, 801)
    assert np.all(np.diff(eta.evaluate(d, 0.0)) <= 1e-9)
    dv = np.linspace(0.0, 1.0, 801)
    assert np.all(np.diff(kv.evaluate(dv, 0.0)) >= -1e-9)
    dv = np.linspace(-1.0, 0.0, 801)
    assert np.all(np.diff(kv.evaluate(dv, math.pi)) <= 1e-9)


# --------------------------------------------------------------------------- array handling


@pytest.mark.parametrize("shape", [(), (1,), (7,), (3, 4), (2, 0), (2, 1, 3)])
def test_shapes_preserved(ctls: dict[str, Controller], shape: tuple[int, ...]) -> None:
    rng = np.random.default_rng(len(shape))
    a, b = rng.uniform(0, 2, shape), rng.uniform(-4, 4, shape)
    out = ctls["eta"].evaluate(a, b)
    assert np.shape(out) == shape
    if shape == ():
        assert isinstance(out, float)
    flat = [ctls["eta"].evaluate(x, y) for x, y in zip(a.ravel(), b.ravel(), strict=True)]
    np.testing.assert_allclose(np.ravel(out), flat, rtol=0, atol=1e-9)


def test_large_batch_matches_single_points(ctls: dict[str, Controller]) -> None:
    """Chunked batches (several chunks, layer-cake aggregation) agree with single-point calls
    (dense aggregation), including across chunk boundaries."""
    rng = np.random.default_rng(3)
    a, b = rng.uniform(-1.2, 1.2, 9000), rng.uniform(-4, 4, 9000)
    out = ctls["k_v_rep"].evaluate(a, b)
    idx = np.r_[0:3, 4094:4099, 8190:8194, 8997:9000, rng.integers(0, 9000, 30)]
    single = [ctls["k_v_rep"].evaluate(a[i], b[i]) for i in idx]
    np.testing.assert_allclose(out[idx], single, rtol=0, atol=1e-9)


def test_broadcast_and_nan(ctls: dict[str, Controller]) -> None:
    c = ctls["eta"]
    d = np.linspace(0, 2, 5)
    np.testing.assert_allclose(c.evaluate(d, 0.3), c.evaluate(d, np.full(5, 0.3)))
    assert math.isnan(c.evaluate(math.nan, 0.0))
    assert np.isnan(c.evaluate(np.full(9, math.nan), np.zeros(9))).all()


# --------------------------------------------------------------------------- centroid


@pytest.mark.parametrize("key", ["eta", "k_v_rep"])
def test_trapezoidal_centroid_close_to_exact(ctls: dict[str, Controller], key: str) -> None:
    """At N = 1001 the trapezoidal centroid is within 1e-4 of the exact one (here the same rule
    at N = 200,001, itself within ~1e-9); the plain sum Σyμ/Σμ is off by up to ~0.045."""
    c = ctls[key]
    rng = np.random.default_rng(5)
    x1 = rng.uniform(*c.spec.inputs[0].universe, 60)
    x2 = rng.uniform(-math.pi, math.pi, 60)
    exact = Controller.from_spec(c.spec, 200_001).evaluate(x1, x2)
    assert np.abs(c.evaluate(x1, x2) - exact).max() < 1e-4
    y = c.output_samples
    agg = np.minimum(c.output_strengths(x1, x2)[:, None, :], c.output_membership(y)).max(axis=2)
    plain = agg @ y / agg.sum(axis=1)
    assert np.abs(plain - exact).max() > 0.01  # why the plain sum is not used


# --------------------------------------------------------------------------- tri / trap


def _tri_trap_spec() -> FuzzySystem:
    return FuzzySystem.model_validate({
        "inputs": [
            {"name": "a", "universe": [0.0, 10.0], "sets": [
                {"name": "L", "mf": "trap", "points": [0.0, 0.0, 2.0, 4.0]},
                {"name": "M", "mf": "tri", "points": [2.0, 5.0, 8.0]},
                {"name": "H", "mf": "trap", "points": [6.0, 8.0, 10.0, 10.0]}]},
            {"name": "b", "universe": [-1.0, 1.0], "sets": [
                {"name": "N", "mf": "tri", "points": [-1.0, -1.0, 0.0]},
                {"name": "Z", "mf": "tri", "points": [-1.0, 0.0, 1.0]},
                {"name": "P", "mf": "tri", "points": [0.0, 1.0, 1.0]}]}],
        "output": {"name": "out", "universe": [0.0, 1.0], "sets": [
            {"name": "lo", "mf": "tri", "points": [0.0, 0.0, 0.5]},
            {"name": "mid", "mf": "trap", "points": [0.1, 0.4, 0.6, 0.9]},
            {"name": "hi", "mf": "tri", "points": [0.5, 1.0, 1.0]}]},
        "rules": [["lo", "lo", "mid"], ["lo", "mid", "hi"], ["mid", "hi", "hi"]],
    })


def test_tri_trap_memberships() -> None:
    c = Controller.from_spec(_tri_trap_spec(), 1001)
    np.testing.assert_allclose(
        c.membership(0, [0.0, 1.0, 3.0, 5.0, 6.5, 9.0, 12.0, -3.0]),
        [[1, 0, 0], [1, 0, 0], [0.5, 1 / 3, 0], [0, 1, 0], [0, 0.5, 0.25], [0, 0, 1],
         [0, 0, 1], [1, 0, 0]],  # 12 and -3 are clipped to the universe ends
        atol=1e-12,
    )
    np.testing.assert_allclose(c.output_membership([0.0, 0.25, 0.5, 0.75, 1.0]),
                               [[1, 0, 0], [0.5, 0.5, 0], [0, 1, 0], [0, 0.5, 0.5], [0, 0, 1]],
                               atol=1e-12)


def test_periodic_tri_wraps_around_its_peak() -> None:
    spec = FuzzySystem.model_validate({
        "inputs": [
            {"name": "a", "universe": [0.0, 1.0], "sets": [
                {"name": "A", "mf": "tri", "points": [-1.0, 0.5, 2.0]}]},
            {"name": "theta", "universe": [-math.pi, math.pi], "period": TWO_PI, "sets": [
                {"name": "back", "mf": "tri", "points": [math.pi - 1, math.pi, math.pi + 1]},
                {"name": "front", "mf": "trap", "points": [-1.0, -0.5, 0.5, 1.0]}]}],
        "output": {"name": "out", "universe": [0.0, 1.0], "sets": [
            {"name": "lo", "mf": "tri", "points": [0.0, 0.0, 1.0]},
            {"name": "hi", "mf": "tri", "points": [0.0, 1.0, 1.0]}]},
        "rules": [["hi", "lo"]],
    })
    c = Controller.from_spec(spec, 1001)
    mu = c.membership(1, [math.pi, -math.pi, -math.pi + 0.5, math.pi - 0.5, 0.0, 0.75 + TWO_PI])
    np.testing.assert_allclose(mu, [[1, 0], [1, 0], [0.5, 0], [0.5, 0], [0, 1], [0, 0.5]],
                               atol=1e-12)


def test_no_rule_fires_gives_midpoint() -> None:
    spec = _tri_trap_spec().model_dump()
    spec["inputs"][0]["sets"] = [
        {"name": "L", "mf": "tri", "points": [0.0, 1.0, 2.0]},
        {"name": "M", "mf": "tri", "points": [3.0, 4.0, 5.0]},
        {"name": "H", "mf": "tri", "points": [6.0, 8.0, 10.0]},
    ]
    c = Controller.from_spec(FuzzySystem.model_validate(spec), 1001)
    # a = 2.5 is in the gap between L and M: every strength is 0
    assert c.output_strengths(2.5, 0.3).max() == 0.0
    assert c.evaluate(2.5, 0.3) == 0.5
    out = c.evaluate(np.array([2.5] * 10 + [1.0]), np.full(11, 0.3))  # batch path too
    assert np.all(out[:10] == 0.5) and out[10] != 0.5


# --------------------------------------------------------------------------- to_dict


def test_to_dict_contract_shape(ctls: dict[str, Controller]) -> None:
    d = ctls["eta"].to_dict()
    assert set(d) >= {"inputs", "output", "rules", "and", "implication", "aggregation",
                      "defuzzification", "resolution"}
    assert (d["centroid_rule"], d["inputs_outside_universe"], d["no_rule_fires"]) == (
        "trapezoidal", "clipped", "universe_midpoint")
    assert (d["and"], d["implication"], d["aggregation"], d["defuzzification"]) == (
        "min", "min", "max", "centroid")
    assert d["resolution"] == 1001
    for var in [*d["inputs"], d["output"]]:
        assert set(var) == {"name", "universe", "period", "sets"}
        assert isinstance(var["universe"], list) and len(var["universe"]) == 2
        for s in var["sets"]:
            assert set(s) == {"name", "mf", "mean", "sigma"} and s["mf"] == "gauss"
    assert [v["period"] for v in d["inputs"]] == [None, TWO_PI]
    assert d["output"]["period"] is None
    json.dumps(d)  # plain data
    tri = Controller.from_spec(_tri_trap_spec(), 101).to_dict()
    assert tri["inputs"][0]["sets"][1] == {"name": "M", "mf": "tri", "points": [2.0, 5.0, 8.0]}
    assert tri["inputs"][0]["sets"][0]["mf"] == "trap"


@pytest.mark.parametrize("which", ["eta", "k_v_rep", "tri_trap"])
def test_to_dict_round_trip(ctls: dict[str, Controller], which: str) -> None:
    c = Controller.from_spec(_tri_trap_spec(), 1001) if which == "tri_trap" else ctls[which]
    d = json.loads(json.dumps(c.to_dict()))
    rebuilt = Controller.from_spec(
        FuzzySystem.model_validate({k: d[k] for k in ("inputs", "output", "rules")}),
        d["resolution"],
    )
    assert rebuilt.to_dict() == d
    rng = np.random.default_rng(11)
    lo1, hi1 = c.spec.inputs[0].universe
    lo2, hi2 = c.spec.inputs[1].universe
    x1, x2 = rng.uniform(lo1 - 0.5, hi1 + 0.5, 500), rng.uniform(lo2 - 1, hi2 + 1, 500)
    np.testing.assert_array_equal(rebuilt.evaluate(x1, x2), c.evaluate(x1, x2))


# --------------------------------------------------------------------------- scikit-fuzzy


def _skfuzzy_eval(sim: Any, spec: FuzzySystem, x1: np.ndarray, x2: np.ndarray) -> np.ndarray:
    n1, n2, no = spec.inputs[0].name, spec.inputs[1].name, spec.output.name
    out = []
    for a, b in zip(x1, x2, strict=True):
        sim.input[n1] = float(a)
        sim.input[n2] = float(b)
        sim.compute()
        out.append(sim.output[no])
    return np.array(out)


@pytest.mark.filterwarnings("ignore:Passing more than 2 positional:DeprecationWarning")
@pytest.mark.parametrize("which", ["eta", "k_v_rep", "tri_trap"])
def test_matches_scikit_fuzzy(ctls: dict[str, Controller], which: str) -> None:
    pytest.importorskip("skfuzzy", reason="scikit-fuzzy (test extra) is not installed")
    c = Controller.from_spec(_tri_trap_spec(), 1001) if which == "tri_trap" else ctls[which]
    spec = c.spec
    sim = skfuzzy_simulation(spec, c.resolution)
    rng = np.random.default_rng(2024)
    n = 50 if which == "tri_trap" else 100  # ~25–50 ms per point in skfuzzy
    x1 = rng.uniform(*spec.inputs[0].universe, n)
    x2 = rng.uniform(*spec.inputs[1].universe, n)
    ref = _skfuzzy_eval(sim, spec, x1, x2)
    lo, hi = spec.output.universe
    err = np.abs(c.evaluate(x1, x2) - ref).max()
    assert err <= 1e-3 * (hi - lo)
    # skfuzzy inserts the clip points into the universe (exact piecewise-linear centroid);
    # ours differs only by the trapezoidal rule's corner cutting (≈ 7e-5 here), so a much
    # tighter bound holds, and it catches a plain Σyμ/Σμ centroid (off by ≈ 0.045)
    assert err <= 1e-5 * (hi - lo)


@pytest.mark.parametrize("key", ["eta", "k_v_rep"])
def test_layer_cake_equals_dense_aggregation_with_ties(ctls: dict[str, Controller],
                                                       key: str) -> None:
    """The layer-cake area and moment equal the dense sums over the sampled aggregate, also
    when strengths tie (either tie order is exact) or are 0 or 1."""
    c = ctls[key]
    o = c._outputs[0]
    u = len(o.used)
    rng = np.random.default_rng(11)
    s = rng.uniform(0, 1, (3000, u))
    s[::3, 1] = s[::3, 0]  # two equal
    s[::4] = s[::4, :1]  # all equal
    s[::5, -1] = 0.0
    s[::7, 0] = 1.0
    s[::11] = 0.0  # nothing fires: area 0
    cake = o.cake
    assert cake is not None
    dense = (np.minimum(s[:, :, None], o.mu_used).max(axis=1) @ o.grid.weights).T
    np.testing.assert_allclose(cake.area_moment(s), dense, rtol=0, atol=1e-11)
    assert (cake.area_moment(s[::11]) == 0.0).all()


@pytest.mark.parametrize("key", ["eta", "k_v_rep"])
def test_layer_cake_union_ranks_give_the_bucket_ranks_bits(ctls: dict[str, Controller],
                                                           key: str) -> None:
    """Below 256 points the layer cake ranks its queries through the union of the envelope
    values, from 256 on through `SortedRows`' buckets: the same area and moment, bit for bit
    (with ties, zeros, ones, subnormals and NaN)."""
    cake = ctls[key]._outputs[0].cake
    assert cake is not None and cake._at is not None
    u = len(ctls[key]._outputs[0].used)
    rng = np.random.default_rng(17)
    s = rng.uniform(0, 1, (2000, u))
    s[::3, 1] = s[::3, 0]
    s[::4] = s[::4, :1]
    s[::5, -1] = 0.0
    s[::7, 0] = 1.0
    s[::9, 1] = 5e-324
    s[::13, 0] = np.nan
    s[::17] = cake._union[rng.integers(0, cake._union.size, (s[::17].shape))]  # on a value
    big = cake.area_moment(s)
    small = np.concatenate([cake.area_moment(s[i:i + 200]) for i in range(0, 2000, 200)],
                           axis=1)
    assert big.tobytes() == small.tobytes()


#: values just below 1 (a Gaussian's flat top) and around 1/2, where the buckets switch
#: from c's bit pattern to 1 − c's
_NEAR = [0.5, np.nextafter(0.5, 0.0), np.nextafter(0.5, 1.0), np.nextafter(1.0, 0.0),
         1.0 - 1e-12, 1.0 - 2.5e-5]


@settings(max_examples=80)
@given(st.lists(st.lists(st.one_of(st.floats(0.0, 1.0), st.sampled_from([0.0, 0.5, 1.0]),
                                   st.floats(0.0, 1e-300), st.floats(0.99999, 1.0),
                                   st.sampled_from(_NEAR)), min_size=1, max_size=60),
                min_size=1, max_size=4).filter(lambda rows: len({len(r) for r in rows}) == 1),
       st.lists(st.one_of(st.floats(0.0, 1.0), st.floats(0.0, 1e-300), st.floats(0.99999, 1.0),
                          st.sampled_from([0.0, -0.0, 0.5, 1.0, 5e-324, -0.25, 1.5, *_NEAR])),
                min_size=1, max_size=50), st.integers(0, 2**31))
def test_sorted_rows_rank_is_searchsorted(rows: list[list[float]], queries: list[float],
                                          seed: int) -> None:
    """The layer cake's bucketed rank is np.searchsorted (side left) exactly, with ties,
    zeros, subnormals, values crowding 1 and 1/2, queries equal to a value and queries
    beyond [0, 1]."""
    from fuzzapf_cli.fuzzy.layer_cake import SortedRows

    table = np.sort(np.array(rows), axis=1)
    q = np.array(queries + table.ravel().tolist())
    which = np.random.default_rng(seed).integers(0, len(rows), q.size)
    got = SortedRows(table).rank(which, q)
    want = [np.searchsorted(table[r], v) for r, v in zip(which, q, strict=True)]
    np.testing.assert_array_equal(got, want)


# --------------------------------------------------------------------------- lookup tables

#: The measured error of the default 513 × 513 tables (docs/model.md, "Lookup tables"),
#: with a little room for other random points.
TABLE_ERROR = 0.16


@pytest.fixture(scope="module")
def tables() -> dict[str, Any]:
    from fuzzapf_cli.fuzzy import shared_evaluators

    cfg = FuzzyConfig.model_validate({"evaluation": "table"})
    assert cfg.table_size == (513, 513)
    return shared_evaluators(cfg)


def test_table_equals_the_controller_at_its_nodes_and_within_its_bound(
        tables: dict[str, Any]) -> None:
    from fuzzapf_cli.fuzzy.table import table_error

    for key, tab in tables.items():
        ctl = PAPER[key]
        (lo, hi), (tlo, _) = ctl.spec.inputs[0].universe, ctl.spec.inputs[1].universe
        x = np.linspace(lo, hi, 513)[::37]
        th = tlo + np.linspace(0.0, TWO_PI, 513)[::41]
        xx, tt = np.meshgrid(x, th)
        np.testing.assert_allclose(tab.evaluate(xx, tt), ctl.evaluate(xx, tt), rtol=0,
                                   atol=1e-12)
        err = table_error(tab, points=20_000, seed=3)
        assert 0.01 < err <= TABLE_ERROR, (key, err)  # an approximation, and a small one
        # inputs outside the universe are clipped or wrapped as the controller does
        assert tab.evaluate(7.0, 0.3 + 3 * TWO_PI) == pytest.approx(
            tab.evaluate(hi, 0.3), abs=1e-9)
        assert abs(tab.evaluate(-3.0, -0.4) - ctl.evaluate(-3.0, -0.4)) <= TABLE_ERROR
        assert math.isnan(tab.evaluate(math.nan, 0.0))


@given(st.sampled_from(["eta", "k_v_rep"]), st.floats(-1.5, 2.5), st.floats(-7.0, 7.0),
       st.integers(1, 3000), st.integers(0, 2**31))
def test_tables_are_batch_invariant(tables: dict[str, Any], key: str, x: float,
                                    theta: float, n: int, seed: int) -> None:
    rng = np.random.default_rng(seed)
    batch = rng.uniform(-4, 4, (2, n))
    at = int(rng.integers(n))
    batch[:, at] = x, theta
    assert tables[key].evaluate(*batch)[at] == tables[key].evaluate(x, theta)


def test_run_honours_evaluation_table() -> None:
    """`planner.fuzzy.evaluation: table` reaches the planner of `run` (simulate): the first
    step's gains come from the tables, within their error of the exact ones."""
    from fuzzapf_cli.engine import simulate
    from fuzzapf_cli.scenario import bundled_scenarios, load_scenario

    scn = load_scenario(bundled_scenarios()["head_on"])
    tab = scn.model_copy(update={"planner": scn.planner.model_copy(update={
        "fuzzy": FuzzyConfig.model_validate({"evaluation": "table"})})})
    exact, approx = simulate(scn, "fuzzy").record, simulate(tab, "fuzzy").record
    first = np.abs(approx.eta[0] - exact.eta[0]).max()
    assert 0.0 < first <= TABLE_ERROR


@pytest.mark.parametrize(("block", "message"), [
    ("{evaluation: lookup}", "s.yaml:3:44: planner.fuzzy.evaluation: must be one of 'exact' or "
                             "'table', got 'lookup'"),
    ("{evaluation: table, table_size: [513]}", "s.yaml:3:63: planner.fuzzy.table_size: must "
                                               "have exactly 2 numbers, got 1: [513]"),
    ("{table_size: [513, 1]}", "s.yaml:3:50: planner.fuzzy.table_size[1]: must be >= 2, got 1"),
])
def test_table_settings_are_located(block: str, message: str) -> None:
    from fuzzapf_cli.scenario import ScenarioError, parse_scenario

    text = ("robot: {start: [0, 0]}\ngoal: {position: [9, 0]}\n"
            f"planner: {{kind: fuzzy, fuzzy: {block}}}\n")
    with pytest.raises(ScenarioError) as info:
        parse_scenario(text, "s.yaml")
    assert message in str(info.value)


@pytest.mark.parametrize("evaluation", ["exact", "table"])
def test_fuzzy_planner_in_lockstep_is_its_own_runs_bit_for_bit(evaluation: str) -> None:
    """Episodes of one structure advanced together (their obstacles evaluated in one call per
    controller and step) give each episode exactly its own run: record and metrics equal to
    the last bit (the controllers, and their tables, are batch-invariant)."""
    from fuzzapf_cli.engine import simulate, simulate_lockstep
    from fuzzapf_cli.randomized import PAPER_KINDS, random_scenario

    cfg = FuzzyConfig.model_validate({"evaluation": evaluation})
    by_count: dict[int, list[Any]] = {}
    for i, kind in enumerate(PAPER_KINDS * 3):
        scn = random_scenario(kind, 100 + i)
        scn = scn.model_copy(update={"planner": scn.planner.model_copy(update={"fuzzy": cfg})})
        by_count.setdefault((len(scn.obstacles), scn.sim.dt), []).append(scn)
    groups = [g for g in by_count.values() if len(g) > 1]
    assert sum(len(g) for g in groups) >= 8
    steps = set()
    for scenarios in groups:
        for scn, run in zip(scenarios, simulate_lockstep(scenarios, "fuzzy"), strict=True):
            alone = simulate(scn, "fuzzy")
            assert json.dumps(run.metrics.to_dict()) == json.dumps(alone.metrics.to_dict())
            for name, want in alone.record.arrays().items():
                assert np.array_equal(getattr(run.record, name), want, equal_nan=True), name
            steps.add(run.metrics.steps)
    assert len(steps) > 4  # episodes ended at different steps, the others went on
