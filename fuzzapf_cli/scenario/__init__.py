"""Scenario files: schema (pydantic v2), the YAML loader that locates every error, bundled files.

The pydantic models (`schema`; the fuzzy controllers' in `fuzzapf_cli.fuzzy`) are the single
source of truth for what a scenario file may contain; the JSON Schema (`fuzzapf schema`) and
the docs are generated from them. Defaults that come from the paper (gains, fuzzy sets, rule
tables) live in `data/*.yaml`.

`load_scenario(path)` parses YAML with a loader that keeps the line and column of every key
and value, validates, and turns each problem into `file:line:column: field.path: message`.
"""

from __future__ import annotations

from ..fuzzy import (
    ControllerSpec,
    FuzzyConfig,
    FuzzySet,
    FuzzyVariable,
    GaussSet,
    TrapSet,
    TriSet,
    paper_fuzzy_spec,
)
from .base import (
    OUTCOMES,
    Int,
    NonNegative,
    Num,
    Outcome,
    PlannerName,
    Positive,
    Vec2,
    registered_planners,
)
from .bundled import bundled_dir, bundled_scenarios, file_stem, resolve_scenario
from .limits import Limits
from .loader import load_scenario, parse_scenario, with_maps
from .problems import Loc, Located, Problem, ScenarioError
from .readings import (
    READING_KEYS,
    READING_NAMES,
    READINGS,
    planner_kind,
    reading_keys,
    split_planner,
    with_reading,
)
from .schema import (
    MAX_SIM_SECONDS,
    Expect,
    Goal,
    Obstacle,
    Planner,
    Robot,
    Scenario,
    ScheduleEntry,
    Sim,
    Units,
    episode_bodies,
)

__all__ = [
    "MAX_SIM_SECONDS",
    "OUTCOMES",
    "READINGS",
    "READING_KEYS",
    "READING_NAMES",
    "ControllerSpec",
    "Expect",
    "FuzzyConfig",
    "FuzzySet",
    "FuzzyVariable",
    "GaussSet",
    "Goal",
    "Int",
    "Limits",
    "Loc",
    "Located",
    "NonNegative",
    "Num",
    "Obstacle",
    "Outcome",
    "Planner",
    "PlannerName",
    "Positive",
    "Problem",
    "Robot",
    "Scenario",
    "ScenarioError",
    "ScheduleEntry",
    "Sim",
    "TrapSet",
    "TriSet",
    "Units",
    "Vec2",
    "bundled_dir",
    "bundled_scenarios",
    "episode_bodies",
    "file_stem",
    "load_scenario",
    "paper_fuzzy_spec",
    "parse_scenario",
    "planner_kind",
    "reading_keys",
    "registered_planners",
    "resolve_scenario",
    "split_planner",
    "with_maps",
    "with_reading",
]
