"""The compiled kernel (`fuzzapf_cli.fuzzy.kernel`, numba: the `fast` extra) gives the numpy
path's bits, on the paper's controllers and on random systems of the kind it covers; and
only a large batch evaluation that asks for it imports numba."""

from __future__ import annotations

import subprocess
import sys
from typing import Any

import numpy as np
import pytest
from hypothesis import given, settings
from hypothesis import strategies as st

from fuzzapf_cli import load_scenario, simulate
from fuzzapf_cli.engine import lockstep_metrics
from fuzzapf_cli.fuzzy import Controller, FuzzySystem, Joint, paper_controllers
from fuzzapf_cli.scenario.bundled import resolve_scenario

numba = pytest.importorskip("numba")

PAPER = paper_controllers()


def _inputs(c: Controller, n: int, rng: np.random.Generator) -> list[np.ndarray]:
    """n points over (and beyond) each input's universe, with the values where the paths
    could part: set centres, universe ends, ±0, NaN, ±inf, huge angles."""
    cols = []
    for var in c.spec.inputs:
        lo, hi = var.universe
        span = hi - lo
        x = rng.uniform(lo - 0.3 * span, hi + 0.3 * span, n)
        special = [lo, hi, 0.0, -0.0, np.nan, np.inf, -np.inf, 3e15,
                   *(s.shape_params()[1][-1] for s in var.sets)]
        at = rng.integers(0, n, n // 10)
        x[at] = rng.choice(np.array(special, dtype=np.float64), at.size)
        cols.append(x)
    return cols


def _same_bits(a: np.ndarray, b: np.ndarray) -> None:
    a, b = np.asarray(a), np.asarray(b)
    assert a.shape == b.shape
    bad = ~((a.view(np.int64) == b.view(np.int64)) | (np.isnan(a) & np.isnan(b)))
    assert not bad.any(), (np.flatnonzero(bad)[:5], a[bad][:5], b[bad][:5])


@pytest.mark.filterwarnings("ignore::RuntimeWarning")
@pytest.mark.parametrize("key", ["eta", "k_v_rep"])
def test_kernel_equals_the_numpy_path_on_the_paper_controllers(key: str) -> None:
    """60,000 random points (chunks of 1,024, so the numpy path's bucket ranks), bit for bit
    against the kernel; and against small batches (the union ranks), single points (Python
    floats) and the kernel on 1 to 8 points."""
    c = PAPER[key]
    assert c._compiled is not None and c._compiled.ready()
    rng = np.random.default_rng(13)
    x = _inputs(c, 60_000, rng)
    numpy_path = c.evaluate(*x)
    compiled = c.evaluate(*x, compiled=True)
    _same_bits(compiled, numpy_path)
    small = np.concatenate([c.evaluate(*(v[i:i + 100] for v in x)) for i in range(0, 3000, 100)])
    _same_bits(compiled[:3000], small)
    single = np.array([c.evaluate(x[0][i], x[1][i]) for i in range(200)])
    _same_bits(compiled[:200], single)
    few = np.concatenate([c.evaluate(x[0][i:i + n], x[1][i:i + n], compiled=True)
                          for n in range(1, 9) for i in (n * 10,)])
    _same_bits(few, np.concatenate([numpy_path[n * 10:n * 11] for n in range(1, 9)]))


@pytest.mark.parametrize("name", ["min_max_centroid", "gauss_exponents"])
def test_the_kernel_has_no_fused_multiply_add(name: str) -> None:
    """H = Q + c·R, the wrap r + P·ceil(…) and d − P·rint(…) must round twice, as numpy
    does: no FMA in the machine code."""
    from fuzzapf_cli.fuzzy import kernel

    x = np.linspace(0.0, 2.0, 100)
    PAPER["eta"].evaluate(x, x, compiled=True)
    cached = getattr(kernel, name)
    # numba does not show the machine code of cached functions: compile the same function
    # with the same options, without the cache
    options = {k: v for k, v in cached.targetoptions.items() if k not in ("cache", "nopython")}
    fresh = numba.njit(**options)(cached.py_func)
    assert cached.signatures
    for sig in cached.signatures:
        fresh.compile(sig)
        asm = fresh.inspect_asm(sig)
        assert "mulsd" in asm or "mulpd" in asm
        assert not any(op in asm for op in ("fmadd", "fmsub", "fnmadd", "fnmsub"))


@st.composite
def grid_systems(draw: Any) -> dict[str, Any]:
    """Two inputs (one of them maybe periodic) with 2–6 gauss/tri/trap sets, a table of rules
    (AND = min, every pair of sets), an output of 1–5 sets: min–max–centroid, the paper's
    kind, which the kernel evaluates."""

    def sets(lo: float, hi: float, n: int) -> list[dict[str, Any]]:
        out = []
        for i in range(n):
            c = draw(st.floats(lo, hi))
            w = draw(st.floats(0.05, 0.6)) * (hi - lo)
            kind = draw(st.sampled_from(["gaussmf", "trimf", "trapmf"]))
            params = {"gaussmf": [w / 2, c], "trimf": [c - w, c, c + w],
                      "trapmf": [c - w, c - w / 3, c + w / 3, c + w]}[kind]
            out.append({"name": f"s{i}", "mf": kind, "params": params})
        return out

    periodic = draw(st.booleans())
    a = {"name": "a", "universe": [0.0, 4.0], "sets": sets(0.0, 4.0, draw(st.integers(2, 6)))}
    b: dict[str, Any] = {"name": "b", "universe": [-3.0, 3.0],
                         "sets": sets(-2.5, 2.5, draw(st.integers(2, 6)))}
    if periodic:
        b["period"] = 6.0
    y = {"name": "y", "universe": [-1.0, 9.0], "sets": sets(-1.0, 9.0, draw(st.integers(1, 5)))}
    names = [s["name"] for s in y["sets"]]
    table = [[draw(st.sampled_from(names)) for _ in b["sets"]] for _ in a["sets"]]
    return {"inputs": [a, b], "output": y, "rules": table, "and": "min", "implication": "min",
            "aggregation": "max", "defuzzification": "centroid",
            "resolution": draw(st.sampled_from([101, 501, 1001]))}


@settings(max_examples=30, deadline=None)
@given(grid_systems(), st.integers(0, 2**31))
def test_kernel_equals_the_numpy_path_on_random_systems(data: dict[str, Any],
                                                         seed: int) -> None:
    c = Controller(FuzzySystem.model_validate(data))
    assert c._compiled is not None
    rng = np.random.default_rng(seed)
    with np.errstate(invalid="ignore"):
        x = _inputs(c, 5000, rng)
        _same_bits(c.evaluate(*x, compiled=True), c.evaluate(*x))
        _same_bits(c.evaluate(*(v[:300] for v in x), compiled=True),
                   c.evaluate(*(v[:300] for v in x)))


@pytest.mark.filterwarnings("ignore::RuntimeWarning")
def test_joint_evaluation_equals_each_controller_alone() -> None:
    """Both paper controllers in one `Joint` call, θ's memberships computed once, give each
    one's own bits (numpy path), over several chunks and a short last one."""
    eta, k_v = PAPER["eta"], PAPER["k_v_rep"]
    rng = np.random.default_rng(7)
    d, theta = _inputs(eta, 5000, rng)
    dv, _ = _inputs(k_v, 5000, rng)
    joint = Joint([eta, k_v], uses=[(0, 1), (2, 1)], chunk=1500)
    assert joint._n_rows == 4 + 8 + 7  # θ's 8 sets once
    got_eta, got_k_v = joint([d, theta, dv])
    _same_bits(got_eta, eta.evaluate(d, theta))
    _same_bits(got_k_v, k_v.evaluate(dv, theta))


@pytest.mark.filterwarnings("ignore::RuntimeWarning")
def test_joint_keeps_apart_an_input_its_controllers_see_differently() -> None:
    """An input shared by two controllers whose variables differ (another universe, another
    shape) gets rows for each; tri sets go through numpy beside the Gaussians."""
    base = PAPER["eta"].spec.model_dump(by_alias=True)
    other = PAPER["eta"].spec.model_dump(by_alias=True)
    other["inputs"][0]["universe"] = [0.0, 1.5]
    other["inputs"][0]["sets"][1] = {"name": "SD", "mf": "trimf", "params": [0.2, 0.6, 1.0]}
    a = Controller(FuzzySystem.model_validate(base))
    b = Controller(FuzzySystem.model_validate(other))
    rng = np.random.default_rng(3)
    d, theta = _inputs(a, 3000, rng)
    joint = Joint([a, b])
    assert joint._n_rows == 2 * 4 + 8
    got_a, got_b = joint([d, theta])
    _same_bits(got_a, a.evaluate(d, theta))
    _same_bits(got_b, b.evaluate(d, theta))


def test_only_the_kernels_kind_compiles() -> None:
    """`Controller.compiles` for the paper's kind only: a prod AND system is
    refused by `Joint` (those systems run on the numpy path)."""
    assert PAPER["eta"].compiles and PAPER["k_v_rep"].compiles
    spec = PAPER["eta"].spec.model_dump(by_alias=True)
    prod = Controller(FuzzySystem.model_validate({**spec, "and": "prod"}))
    assert not prod.compiles
    with pytest.raises(ValueError, match="compiled kernel's kind"):
        Joint([prod])


def test_controllers_with_the_same_output_sets_share_their_tables() -> None:
    """One table set for both paper controllers, and buckets so fine that a query compares
    against at most two envelope values (one halving step)."""
    eta, k_v = PAPER["eta"], PAPER["k_v_rep"]
    assert eta._outputs[0].cake is k_v._outputs[0].cake
    assert not eta._outputs[0].cake._tab.flags.writeable
    assert eta._outputs[0].cake._rank._steps <= 1


def test_lockstep_uses_the_kernel_one_episode_and_default_calls_do_not(
        monkeypatch: pytest.MonkeyPatch) -> None:
    """Many episodes in lockstep evaluate the controllers through the kernel (`Joint`): both
    in one call where they take the same points (η only inside ρ0, K'_v where the velocity
    term acts: the same under the robust reading), each on its own where not (the paper's
    reading, whose velocity term acts at any distance); a single run and a default call
    never do."""
    scns = [load_scenario(resolve_scenario("fig6_moving")) for _ in range(2)]
    robust = [s.model_copy(update={"planner": s.planner.model_copy(update={
        "velocity_repulsion": "closing"})}) for s in scns]
    calls = []
    monkeypatch.setattr(Joint, "__call__", lambda self, flat: calls.append(len(flat)) or [
        np.full(flat[0].size, 50.0) for _ in self._programs])
    x = np.linspace(0.0, 2.0, 5000)
    PAPER["eta"].evaluate(x, x)
    simulate(scns[0], "fuzzy")
    assert not calls
    lockstep_metrics(scns, "fuzzy")
    assert set(calls) == {2}  # (d, θ) or (ΔV, θ)
    calls.clear()
    lockstep_metrics(robust, "fuzzy")
    assert set(calls) == {3}  # (d, θ, ΔV): both controllers at once


def test_a_single_run_does_not_import_numba() -> None:
    """`fuzzapf run`'s path (one episode: a few points per call) never imports numba."""
    code = ("import sys; from fuzzapf_cli import load_scenario, simulate; "
            "from fuzzapf_cli.scenario.bundled import resolve_scenario; "
            "simulate(load_scenario(resolve_scenario('fig6_moving')), 'fuzzy'); "
            "assert 'numba' not in sys.modules, 'numba imported'")
    subprocess.run([sys.executable, "-c", code], check=True)


@pytest.mark.parametrize("reading", ["paper", "robust"])
def test_lockstep_fuzzy_equals_its_own_runs_with_static_and_moving_obstacles(
        reading: str) -> None:
    """The lockstep paths (the kernel; both controllers at once under the robust reading,
    each on its own points under the paper's) give each episode's own run bit for bit, with
    static and moving obstacles mixed in one batch."""
    from fuzzapf_cli.engine import simulate_lockstep
    from fuzzapf_cli.scenario import Scenario

    rng = np.random.default_rng(11)
    scns = []
    for e in range(6):
        obs = [{"position": [float(x), float(y)], "radius": 0.5, "influence": 4.0,
                "velocity": [0.0, 0.0] if (e + i) % 3 else [float(vx), float(vy)]}
               for i, (x, y, vx, vy) in enumerate(zip(rng.uniform(4, 16, 4),
                                                      rng.uniform(4, 16, 4),
                                                      rng.uniform(-0.3, 0.3, 4),
                                                      rng.uniform(-0.3, 0.3, 4), strict=True))]
        scns.append(Scenario.model_validate({
            "robot": {"start": [0, 0], "velocity": [0.3, 0.2]},
            "goal": {"position": [20, 20]}, "obstacles": obs,
            "planner": {"kind": "fuzzy", "reading": reading}, "sim": {"max_steps": 80}}))
    for run, scn in zip(simulate_lockstep(scns, "fuzzy"), scns, strict=True):
        alone = simulate(scn, "fuzzy")
        for name, want in alone.record.arrays().items():
            np.testing.assert_array_equal(getattr(run.record, name), want, err_msg=name)
