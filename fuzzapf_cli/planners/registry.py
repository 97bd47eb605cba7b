"""The planner registry: the one list of planners, by name.

Built-in planners register with `@register("name")` when `fuzzapf_cli.planners` is imported;
third-party planners are found through the `fuzzapf.planners` entry-point group (each entry
point names a planner class; its entry-point name is the planner's name), looked up lazily the
first time a name is asked for. The scenario schema (`planner.kind`, `expect:`), `--planner`,
`compare`, the log reader, the report and the plot all ask this module.
"""

from __future__ import annotations

from typing import TYPE_CHECKING, Any

from ..registry import Registry

if TYPE_CHECKING:
    from ..scenario import Planner as PlannerConfig
    from .base import Planner

ENTRY_POINT_GROUP = "fuzzapf.planners"


def _planner_class(where: str, cls: Any) -> type[Planner]:
    from .base import Planner

    if not (isinstance(cls, type) and issubclass(cls, Planner)):
        raise TypeError(f"{where} is not a fuzzapf_cli.planners.Planner subclass")
    return cls


#: planner name -> class; `@register("name")` sets `cls.name`
PLANNERS: Registry[type[Planner]] = Registry("planner", attr="name", group=ENTRY_POINT_GROUP,
                                            check=_planner_class)
#: class decorator: make a planner available by name (`--planner NAME`, `planner.kind`)
register = PLANNERS.register


def planner_names() -> tuple[str, ...]:
    """Every registered planner's name: the built-in ones first, then plugins."""
    return PLANNERS.names()


#: a planner name may carry an escape strategy: PLANNER+STRATEGY (`fuzzy+wall_follow`)
VARIANT = "+"


def split_variant(name: str) -> tuple[str, str | None]:
    """`"fuzzy+wall_follow"` -> `("fuzzy", "wall_follow")`; ValueError for an unknown
    strategy (the registry of `fuzzapf_cli.escapes`)."""
    from ..escapes import escape_names

    base, sep, strategy = name.partition(VARIANT)
    if not sep:
        return name, None
    if strategy not in escape_names():
        raise ValueError(f"unknown escape strategy {strategy!r} in {name!r}; choose one of: "
                         f"{', '.join(escape_names())}")
    return base, strategy


def unknown_planner(name: str, *, variants: bool = True) -> str | None:
    """None when `name` is a registered planner (with `variants`, also PLANNER+STRATEGY of a
    registered planner and escape strategy), else the message that says so, naming the
    registered ones: the one check of `planner.kind`, `expect:` keys and a sweep's planners."""
    from ..errors import did_you_mean
    from ..escapes import escape_names

    known = planner_names()
    base, sep, strategy = name.partition(VARIANT)
    if base in known and (not sep or (variants and strategy in escape_names())):
        return None
    also = f"; escape variants PLANNER{VARIANT}{'|'.join(escape_names())}" if variants else ""
    return f"unknown planner {name!r} (registered: {', '.join(known)}{also})" + did_you_mean(
        name, known)


def planner_class(name: str) -> type[Planner]:
    """The planner class registered as `name` (an escape variant: its planner's class);
    KeyError naming the known ones otherwise."""
    return PLANNERS[name.partition(VARIANT)[0]]


def declared(label: str) -> type[Planner]:
    """The class of the planner a run ran as (`Run.planner`: `fuzzy`, `fuzzy@robust`,
    `fuzzy+wall_follow`), for what it declares (`channels`, `parameters`, `colour`,
    `records_forces`); the base `Planner`, which declares nothing, when no planner of that
    name is registered here (say, a log of a plugin that is not installed). The one lookup
    of the log writer, the report and the plot."""
    from ..scenario import planner_kind
    from .base import Planner

    try:
        return planner_class(planner_kind(label))
    except KeyError:
        return Planner


def make_planner(cfg: PlannerConfig, kind: str | None = None) -> Planner:
    """The planner called `kind` (default: the config's `kind`) with the config's parameters."""
    name = kind or cfg.kind
    base, strategy = split_variant(name)
    try:
        cls = planner_class(base)
    except KeyError as exc:
        raise ValueError(exc.args[0]) from None
    planner = cls(cfg)
    if strategy is not None:  # the engine hands the robot to the strategy when stuck
        planner.name = name  # type: ignore[misc]
        planner.escape = strategy
    return planner
