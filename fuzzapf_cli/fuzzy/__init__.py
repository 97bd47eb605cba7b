"""General fuzzy inference (Mamdani and Sugeno), compiled once and evaluated vectorised.

The package depends on nothing above it. Its rooms:

* :mod:`.spec` — the declarative system (pydantic): variables, sets, rules, operators;
* :mod:`.membership` — the registry of membership-function shapes (MATLAB's set);
* :mod:`.operators` — AND/OR/implication/aggregation by name;
* :mod:`.defuzzify` — the registry of defuzzifiers;
* :mod:`.layer_cake` — the exact min–max centroid from sorted tables;
* :mod:`.controller` — :class:`Controller`, the compiled evaluator, and :class:`Joint`,
  several of the paper's kind through the compiled kernel (:mod:`.kernel`, numba) at once;
* :mod:`.table` — a two-input controller as a lookup table (an explicit approximation);
* :mod:`.paper` — the paper's two controllers as data;
* :mod:`.formats` — MATLAB ``.fis`` and fuzzylite ``.fll`` import/export, by file suffix.
"""

from __future__ import annotations

from .controller import Controller, Joint
from .paper import (
    CONTROLLER_KEYS,
    PLANNER_INPUTS,
    UNION_TAGS,
    ControllerSpec,
    FuzzyConfig,
    controllers_from_config,
    paper_controllers,
    paper_fuzzy,
    paper_fuzzy_spec,
    shared_controllers,
    shared_evaluators,
)
from .spec import (
    FuzzySet,
    FuzzySystem,
    FuzzyVariable,
    GaussSet,
    Located,
    Rule,
    ShapeSet,
    TrapSet,
    TriSet,
)

__all__ = [
    "CONTROLLER_KEYS",
    "PLANNER_INPUTS",
    "UNION_TAGS",
    "Controller",
    "ControllerSpec",
    "FuzzyConfig",
    "FuzzySet",
    "FuzzySystem",
    "FuzzyVariable",
    "GaussSet",
    "Joint",
    "Located",
    "Rule",
    "ShapeSet",
    "TrapSet",
    "TriSet",
    "controllers_from_config",
    "paper_controllers",
    "paper_fuzzy",
    "paper_fuzzy_spec",
    "shared_controllers",
    "shared_evaluators",
]
