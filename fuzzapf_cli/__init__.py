"""fuzzapf: mobile-robot path planning with the dynamic fuzzy artificial potential field method.

The public API, importable from the package itself (`from fuzzapf_cli import simulate`):

- `load_scenario(path) -> Scenario`, raising `ScenarioError` (located problems);
- `simulate(scenario, planner=None) -> Run` (the engine; `Run` is also what `read_log` gives);
- `write_log(run, path)`, `read_log(path)`, `summarize_log(path)` (MCAP logs);
- `planner_names()`, `make_planner(config, kind)`, `register(name)` (the planner registry);
- `Controller`, `paper_controllers()` (the fuzzy controllers);
- `FuzzapfError`, the base of every error raised on purpose (bad user input).

Each name is imported from its stage on first use (module `__getattr__`), so importing the
package, as the command line does for `fuzzapf --help`, loads none of numpy or pydantic.
"""

from __future__ import annotations

import importlib
from typing import TYPE_CHECKING, Any

__version__ = "0.1.0"

# public name -> the module that defines it
_EXPORTS = {
    "load_scenario": "fuzzapf_cli.scenario",
    "ScenarioError": "fuzzapf_cli.scenario",
    "simulate": "fuzzapf_cli.engine",
    "Run": "fuzzapf_cli.engine",
    "write_log": "fuzzapf_cli.log",
    "read_log": "fuzzapf_cli.log",
    "summarize_log": "fuzzapf_cli.log",
    "planner_names": "fuzzapf_cli.planners",
    "make_planner": "fuzzapf_cli.planners",
    "register": "fuzzapf_cli.planners",
    "Controller": "fuzzapf_cli.fuzzy",
    "paper_controllers": "fuzzapf_cli.fuzzy",
    "FuzzapfError": "fuzzapf_cli.errors",
}

__all__ = [
    "Controller",
    "FuzzapfError",
    "Run",
    "ScenarioError",
    "__version__",
    "load_scenario",
    "make_planner",
    "paper_controllers",
    "planner_names",
    "read_log",
    "register",
    "simulate",
    "summarize_log",
    "write_log",
]

if TYPE_CHECKING:  # what a type checker and an IDE see; at run time __getattr__ imports
    from .engine import Run, simulate
    from .errors import FuzzapfError
    from .fuzzy import Controller, paper_controllers
    from .log import read_log, summarize_log, write_log
    from .planners import make_planner, planner_names, register
    from .scenario import ScenarioError, load_scenario


def __getattr__(name: str) -> Any:
    module = _EXPORTS.get(name)
    if module is None:
        raise AttributeError(f"module 'fuzzapf_cli' has no attribute {name!r}")
    value = getattr(importlib.import_module(module), name)
    globals()[name] = value  # the next access is a plain lookup
    return value


def __dir__() -> list[str]:
    return sorted({*globals(), *_EXPORTS})
