"""Fuzzing the scenario loader and the CLI with generated documents, valid and hostile.

The law: whatever the bytes, `load_scenario` returns a Scenario or raises ScenarioError with
located problems, and `fuzzapf validate` / `fuzzapf run --no-log` exit 0 or 2 with a message,
never 1, a traceback or a hang.

Profiles (hypothesis): `ci` (default, a few hundred examples, well under 30 s) and `long`
(10,000 examples per test): `FUZZAPF_FUZZ=long pytest tests/test_fuzz_scenarios.py`.
"""

from __future__ import annotations

import dataclasses
import math
import os
import tempfile
from pathlib import Path
from typing import Any

import yaml
from hypothesis import HealthCheck, given, settings
from hypothesis import strategies as st
from typer.testing import CliRunner

from fuzzapf_cli.cli import app
from fuzzapf_cli.scenario import Limits, Scenario, ScenarioError, load_scenario

settings.register_profile("ci", max_examples=300, deadline=None, derandomize=True,
                          suppress_health_check=[HealthCheck.too_slow])
settings.register_profile("long", max_examples=10_000, deadline=None,
                          suppress_health_check=[HealthCheck.too_slow])
PROFILE = os.environ.get("FUZZAPF_FUZZ", "ci")

# Small limits keep the hostile cases quick; the limits themselves are tested in test_limits.
LIMITS = Limits(max_file_bytes=256 * 1024, max_nodes=20_000, max_aliases=500,
                max_obstacles=200, max_memory_bytes=64 * 1024 * 1024)
RUN_BUDGET = 20_000  # steps × bodies above this are validated, not simulated (time, not law)

# ------------------------------------------------------------------- documents

NUMBERS = st.one_of(
    st.floats(allow_nan=True, allow_infinity=True),
    st.floats(min_value=-100, max_value=100),
    st.integers(min_value=-10**30, max_value=10**30),
    st.sampled_from([0, -0.0, 1e-300, 5e-324, 1e308, 10**400, 2**63, -1, 0.5]),
)
TEXT = st.text(st.characters(codec="utf-8"), max_size=12)
SCALARS = st.one_of(NUMBERS, TEXT, st.booleans(), st.none())
JUNK = st.recursive(SCALARS, lambda inner: st.one_of(
    st.lists(inner, max_size=3), st.dictionaries(TEXT, inner, max_size=3)), max_leaves=6)


def vec(lo: float = -50, hi: float = 50) -> st.SearchStrategy[list[float]]:
    return st.lists(st.floats(min_value=lo, max_value=hi), min_size=2, max_size=2)


OBSTACLE = st.fixed_dictionaries(
    {"position": vec()},
    optional={"velocity": vec(-1, 1), "radius": st.floats(0.1, 3),
              "influence": st.floats(0.1, 10)})

VALID = st.fixed_dictionaries(
    {"robot": st.fixed_dictionaries({"start": vec()}, optional={
        "velocity": vec(-1, 1), "radius": st.floats(0.1, 2), "max_speed": st.floats(0.1, 3)}),
     "goal": st.fixed_dictionaries({"position": vec()}, optional={
         "velocity": vec(-0.5, 0.5), "tolerance": st.floats(0.1, 2)})},
    optional={
        "name": TEXT,
        "sim": st.fixed_dictionaries({}, optional={
            "dt": st.floats(0.01, 2), "max_steps": st.integers(1, 400),
            "seed": st.integers(0, 2**31)}),
        "obstacles": st.lists(OBSTACLE, max_size=4),
        "planner": st.fixed_dictionaries({}, optional={
            "kind": st.sampled_from(["traditional", "improved", "fuzzy", "orca", "dwa", "x"]),
            "xi": st.floats(0.1, 200), "eta": st.floats(0.1, 200)}),
        "units": st.fixed_dictionaries({}, optional={"meters_per_unit": st.floats(0.01, 10)}),
    })


def _paths(doc: Any, prefix: tuple[Any, ...] = ()) -> list[tuple[Any, ...]]:
    out = [prefix]
    if isinstance(doc, dict):
        for k, v in doc.items():
            out += _paths(v, (*prefix, k))
    elif isinstance(doc, list):
        for i, v in enumerate(doc):
            out += _paths(v, (*prefix, i))
    return out


@st.composite
def mutated(draw: st.DrawFn) -> Any:
    """A valid document with one to three values replaced, deleted or re-typed."""
    doc = draw(VALID)
    for _ in range(draw(st.integers(1, 3))):
        paths = [p for p in _paths(doc) if p]
        if not paths:
            break
        path = draw(st.sampled_from(paths))
        parent = doc
        for part in path[:-1]:
            parent = parent[part]
        action = draw(st.sampled_from(["replace", "delete", "rename"]))
        if action == "delete":
            del parent[path[-1]]
        elif action == "rename" and isinstance(parent, dict):
            parent[draw(TEXT)] = parent.pop(path[-1])
        else:
            parent[path[-1]] = draw(JUNK)
    return doc


def _dump(doc: Any) -> str:
    return yaml.safe_dump(doc, allow_unicode=True, sort_keys=False)


@st.composite
def text_edits(draw: st.DrawFn) -> str:
    """YAML text of a valid document, then edited as text: duplicate keys, anchors and
    aliases, deep nesting, control bytes, stray characters, tags, cuts."""
    text = _dump(draw(VALID))
    kind = draw(st.sampled_from(["dup", "alias", "deep", "insert", "cut", "tag", "bomb"]))
    if kind == "dup":
        return text + draw(st.sampled_from(["robot: {start: [1, 1]}\n", "goal: 3\n",
                                            "name: a\nname: b\n"]))
    if kind == "alias":
        return ("base: &b {position: [3, 3], radius: 0.5}\n" + text +
                "obstacles: [*b, {<<: *b, radius: 1}, *b]\n")
    if kind == "deep":
        n = draw(st.integers(1, 400))
        return text + "sim: " + "[" * n + "]" * draw(st.integers(0, n)) + "\n"
    if kind == "insert":
        at = draw(st.integers(0, len(text)))
        junk = draw(st.text(st.characters(min_codepoint=0, max_codepoint=0x10FFFF,
                                          exclude_categories=["Cs"]), min_size=1,
                            max_size=4))
        return text[:at] + junk + text[at:]
    if kind == "cut":
        return text[: draw(st.integers(0, len(text)))]
    if kind == "tag":
        tag = draw(st.sampled_from(["!!python/object:os.system", "!!binary", "!!set",
                                    "!!omap", "!custom", "!!timestamp", "!!float", "!!str"]))
        return text.replace("robot:", f"robot: {tag}", 1)
    levels = draw(st.integers(1, 8))
    lines = ['l0: &l0 ["x", "x", "x", "x", "x", "x", "x", "x"]']
    lines += [f"l{i}: &l{i} [{', '.join([f'*l{i - 1}'] * 8)}]" for i in range(1, levels + 1)]
    return text + "\n".join(lines) + "\n"


ROOTS = st.sampled_from(["", "~\n", "[1, 2]\n", "42\n", "'text'\n", "- a\n- b\n", "---\n",
                         "--- {}\n--- {}\n", "null\n", "...\n", "\ufeffrobot: {}\n"])

DOCUMENTS = st.one_of(
    VALID.map(_dump),
    mutated().map(_dump),
    text_edits(),
    ROOTS,
    JUNK.map(_dump),
)
RAW = st.one_of(DOCUMENTS.map(lambda t: t.encode("utf-8", "surrogatepass")),
                st.binary(max_size=200))

# --------------------------------------------------------------------------- the law

_DIR = Path(tempfile.mkdtemp(prefix="fuzzapf-fuzz-"))


def _file(data: bytes) -> Path:
    p = _DIR / "case.yaml"
    p.write_bytes(data)
    return p


def _load(data: bytes, limits: Limits = LIMITS) -> Scenario | ScenarioError:
    try:
        return load_scenario(_file(data), limits=limits)
    except ScenarioError as exc:
        return exc


def _check_problem(exc: ScenarioError, path: Path) -> None:
    assert exc.problems, "a ScenarioError without problems"
    for p in exc.problems:
        assert p.path == str(path) and p.message.strip(), p
        assert (p.line is None) == (p.column is None), p
        if p.line is not None:
            assert p.line >= 1 and p.column >= 1, p


@settings.get_profile(PROFILE)
@given(RAW)
def test_load_scenario_returns_a_scenario_or_located_problems(data: bytes) -> None:
    result = _load(data)
    if isinstance(result, ScenarioError):
        _check_problem(result, _DIR / "case.yaml")
    else:
        assert isinstance(result, Scenario)
        for v in (result.sim.dt, *result.robot.start, *result.goal.position):
            assert math.isfinite(v)


_runner = CliRunner()
_ENV = {"FUZZAPF_MAX_FILE_BYTES": str(LIMITS.max_file_bytes),
        "FUZZAPF_MAX_YAML_NODES": str(LIMITS.max_nodes),
        "FUZZAPF_MAX_YAML_ALIASES": str(LIMITS.max_aliases),
        "FUZZAPF_MAX_OBSTACLES": str(LIMITS.max_obstacles),
        "FUZZAPF_MAX_MEMORY": str(LIMITS.max_memory_bytes)}


def _cli(*args: str) -> Any:
    return _runner.invoke(app, list(args), env=_ENV, catch_exceptions=True)


def _assert_clean(result: Any, allowed: set[int]) -> None:
    assert result.exception is None or isinstance(result.exception, SystemExit), (
        f"{type(result.exception).__name__}: {result.exception}")
    assert result.exit_code in allowed, result.output
    assert "Traceback" not in result.output and "internal error" not in result.output, \
        result.output


CLI_SETTINGS = settings(settings.get_profile(PROFILE),
                        max_examples=max(40, settings.get_profile(PROFILE).max_examples // 3))


@CLI_SETTINGS
@given(RAW)
def test_validate_and_run_exit_0_or_2_with_a_message(data: bytes) -> None:
    path = _file(data)
    result = _cli("validate", str(path), "--json")
    _assert_clean(result, {0, 2})
    loaded = _load(data)
    assert (result.exit_code == 0) == isinstance(loaded, Scenario)
    # `run` streams, so it skips the memory estimate (limits.Limits.streamed)
    loaded = _load(data, dataclasses.replace(LIMITS, streamed=True))
    if isinstance(loaded, Scenario) and \
            loaded.sim.max_steps * (1 + len(loaded.obstacles)) > RUN_BUDGET:
        return
    run = _cli("run", str(path), "--no-log", "--json")
    _assert_clean(run, {0, 2})
    if run.exit_code == 2:
        assert run.stderr.strip(), "exit 2 without a message"
