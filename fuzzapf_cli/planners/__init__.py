"""Planners: the registry (`registry`), what every planner provides (`base`), the parts the
three APF planners share (`apf`) and one module per planner.

Importing this package registers the built-in planners; `planner_names()` also finds
third-party planners declared in the `fuzzapf.planners` entry-point group.
"""

# isort: off
# Registering the built-in planners, in the order every list of planners shows them.
from . import traditional  # noqa: F401
from . import improved  # noqa: F401
from . import fuzzy  # noqa: F401
from . import orca  # noqa: F401  (its RVO2 binding is imported when one is made)
from . import dwa  # noqa: F401
# isort: on
from .apf import APFPlanner, fuzzy_inputs, heading, reference_direction
from .base import Channel, Forces, Motion, Planner, World
from .fuzzy import FuzzyPlanner
from .improved import ImprovedPlanner
from .registry import (
    ENTRY_POINT_GROUP,
    declared,
    make_planner,
    planner_class,
    planner_names,
    register,
)
from .traditional import TraditionalPlanner

__all__ = [
    "ENTRY_POINT_GROUP",
    "APFPlanner",
    "Channel",
    "Forces",
    "FuzzyPlanner",
    "ImprovedPlanner",
    "Motion",
    "Planner",
    "TraditionalPlanner",
    "World",
    "declared",
    "fuzzy_inputs",
    "heading",
    "make_planner",
    "planner_class",
    "planner_names",
    "reference_direction",
    "register",
]
