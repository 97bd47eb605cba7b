"""Scenario schema (pydantic v2) and the YAML loader that locates every error.

The pydantic models below are the single source of truth for what a scenario file may
contain; the JSON Schema (`fuzzapf schema`) and the docs are generated from them. Defaults
that come from the paper (gains, fuzzy sets, rule tables) live in `data/*.yaml`.

`load_scenario(path)` parses YAML with a loader that keeps the line and column of every key
and value, validates, and turns each problem into `file:line:column: field.path: message`.
"""

from __future__ import annotations

import copy
import difflib
import math
import re
import types
import typing
from functools import cache
from importlib import resources
from pathlib import Path
from typing import Annotated, Any, Literal, Union

import yaml
from pydantic import (
    BaseModel,
    BeforeValidator,
    ConfigDict,
    Discriminator,
    Field,
    Tag,
    ValidationError,
    field_validator,
    model_validator,
)

# --------------------------------------------------------------------------- defaults


@cache
def _data(name: str) -> dict[str, Any]:
    text = resources.files("fuzzapf_cli").joinpath("data", name).read_text(encoding="utf-8")
    return yaml.safe_load(text)


def default_values() -> dict[str, Any]:
    """The non-geometric defaults of a scenario (`data/defaults.yaml`), as a fresh copy."""
    return copy.deepcopy(_data("defaults.yaml"))


def paper_fuzzy_spec() -> dict[str, Any]:
    """The paper's two controllers (`data/paper_fuzzy.yaml`), as a fresh plain dict."""
    return copy.deepcopy(_data("paper_fuzzy.yaml"))


_D = _data("defaults.yaml")

# --------------------------------------------------------------------------- field types

Num = Annotated[float, Field(strict=True, allow_inf_nan=False)]


def _whole(value: Any) -> Any:
    """`2e3` is a float in YAML; accept it where a whole number is wanted."""
    if isinstance(value, float) and math.isfinite(value) and value.is_integer():
        return int(value)
    return value


Int = Annotated[int, BeforeValidator(_whole), Field(strict=True)]
Positive = Annotated[float, Field(strict=True, allow_inf_nan=False, gt=0)]
NonNegative = Annotated[float, Field(strict=True, allow_inf_nan=False, ge=0)]
Vec2 = tuple[Num, Num]
Outcome = Literal["reached", "collision", "stuck", "timeout"]
PlannerKind = Literal["traditional", "improved", "fuzzy"]
PLANNER_KINDS: tuple[str, ...] = typing.get_args(PlannerKind)


class Located(ValueError):
    """Raised by validators to report problems at paths below the validated object.

    pydantic keeps the exception in the error's context, so the loader can append each
    relative path to the object's location and point at the exact YAML node.
    """

    def __init__(self, problems: list[tuple[tuple[str | int, ...], str]]):
        self.problems = problems
        super().__init__("; ".join(f"{_fmt_loc(loc) or '<root>'}: {m}" for loc, m in problems))


class _Model(BaseModel):
    model_config = ConfigDict(extra="forbid", frozen=True)


# --------------------------------------------------------------------------- bodies


class Units(_Model):
    meters_per_unit: Positive = Field(
        _D["units"]["meters_per_unit"], description="Length of one scenario unit in metres."
    )


#: Longest run a log can hold: its times are integer nanoseconds below 2^63.
MAX_SIM_SECONDS = 9.2e9


class Sim(_Model):
    dt: Annotated[float, Field(strict=True, allow_inf_nan=False, ge=1e-6)] = Field(
        _D["sim"]["dt"], description="Time step in seconds (at least 1e-6).")
    max_steps: Annotated[Int, Field(gt=0, le=100_000_000)] = Field(
        _D["sim"]["max_steps"], description="Steps before the run ends as `timeout`."
    )
    seed: Int = Field(
        _D["sim"]["seed"], description="Seed for anything random in the run."
    )

    @model_validator(mode="after")
    def _fits_the_log_clock(self) -> Sim:
        # logs stamp messages in integer nanoseconds (MCAP): at most 2^63 ns ≈ 292 years
        if self.dt * self.max_steps > MAX_SIM_SECONDS:
            raise Located([(("dt",), f"dt × max_steps = {self.dt * self.max_steps:.3g} s is "
                            f"longer than a log can stamp ({MAX_SIM_SECONDS:.3g} s of "
                            "nanoseconds in 64 bits); use a smaller dt or max_steps")])
        return self


class Robot(_Model):
    start: Vec2 = Field(description="Start position [x, y], scenario units.")
    velocity: Vec2 = Field((0.0, 0.0), description="Initial velocity [vx, vy], units/s.")
    radius: Positive = Field(0.5, description="Body radius, scenario units.")
    speed: Positive | None = Field(
        None,
        description="Cruise speed, units/s. Default: |velocity|, else max_speed, else 1.",
    )
    max_speed: Positive | None = Field(None, description="Speed limit, units/s.")
    max_accel: Positive | None = Field(None, description="Acceleration limit, units/s².")


class Goal(_Model):
    position: Vec2 = Field(description="Initial goal (target) position [x, y].")
    velocity: Vec2 = Field((0.0, 0.0), description="Target velocity [vx, vy], units/s.")
    tolerance: Positive = Field(0.5, description="Reached when the robot centre is this close.")


class ScheduleEntry(_Model):
    t: NonNegative = Field(description="Time (s) from which this velocity applies.")
    velocity: Vec2


class Obstacle(_Model):
    name: str | None = Field(None, description="Label used in reports and logs.")
    position: Vec2 = Field(description="Initial centre [x, y], scenario units.")
    velocity: Vec2 = Field((0.0, 0.0), description="Velocity [vx, vy] until a schedule entry.")
    velocity_schedule: list[ScheduleEntry] = Field(
        default_factory=list,
        description="Piecewise-constant velocity: from each entry's t on, its velocity.",
    )
    radius: Positive = Field(0.5, description="Body radius, scenario units.")
    influence: Positive = Field(5.0, description="rho_0, measured from the obstacle surface.")

    @field_validator("velocity_schedule")
    @classmethod
    def _increasing(cls, v: list[ScheduleEntry]) -> list[ScheduleEntry]:
        bad = [
            ((i, "t"), f"must be later than the previous entry's t = {v[i - 1].t:g}")
            for i in range(1, len(v))
            if v[i].t <= v[i - 1].t
        ]
        if bad:
            raise Located(bad)
        return v


# --------------------------------------------------------------------------- fuzzy sets


class _SetBase(_Model):
    name: str = Field(min_length=1)
    aliases: list[str] = Field(default_factory=list, description="Other accepted names.")


class GaussSet(_SetBase):
    mf: Literal["gauss"] = "gauss"
    mean: Num
    sigma: Positive


class TriSet(_SetBase):
    mf: Literal["tri"]
    points: tuple[Num, Num, Num] = Field(description="[a, b, c], a <= b <= c; peak at b.")

    @field_validator("points")
    @classmethod
    def _ordered(cls, p: tuple[float, ...]) -> tuple[float, ...]:
        if not (p[0] <= p[1] <= p[2]) or p[0] == p[2]:
            raise ValueError("must satisfy a <= b <= c with a < c")
        return p


class TrapSet(_SetBase):
    mf: Literal["trap"]
    points: tuple[Num, Num, Num, Num] = Field(description="[a, b, c, d], a <= b <= c <= d.")

    @field_validator("points")
    @classmethod
    def _ordered(cls, p: tuple[float, ...]) -> tuple[float, ...]:
        if not (p[0] <= p[1] <= p[2] <= p[3]) or p[0] == p[3]:
            raise ValueError("must satisfy a <= b <= c <= d with a < d")
        return p


def _mf_kind(value: Any) -> str | None:
    """The set's kind: its `mf`, "gauss" when omitted (the default the schema states)."""
    if isinstance(value, dict):
        kind = value.get("mf", "gauss")
        return kind if isinstance(kind, str) else repr(kind)  # e.g. mf: null -> 'None'
    return getattr(value, "mf", None)


FuzzySet = Annotated[
    Union[  # noqa: UP007
        Annotated[GaussSet, Tag("gauss")], Annotated[TriSet, Tag("tri")],
        Annotated[TrapSet, Tag("trap")],
    ],
    Discriminator(_mf_kind),
]


class FuzzyVariable(_Model):
    name: str = Field(min_length=1)
    universe: Vec2 = Field(description="[lo, hi]; inputs outside are clipped to it.")
    period: Positive | None = Field(
        None, description="For angles: memberships use the distance wrapped by this period."
    )
    sets: list[FuzzySet] = Field(min_length=1)

    @model_validator(mode="after")
    def _check(self) -> FuzzyVariable:
        problems: list[tuple[tuple[str | int, ...], str]] = []
        lo, hi = self.universe
        if not lo < hi:
            problems.append((("universe",), f"lower bound {lo:g} must be below upper {hi:g}"))
        seen: dict[str, int] = {}
        for i, s in enumerate(self.sets):
            if isinstance(s, GaussSet) and lo < hi and s.sigma < 1e-9 * (hi - lo):
                problems.append((("sets", i, "sigma"), f"sigma {s.sigma:g} is too small for "
                                 f"the universe [{lo:g}, {hi:g}] (at least 1e-9 of its width)"))
            if self.period is not None and not isinstance(s, GaussSet):
                # x is wrapped into the period centred on the peak: a ramp reaching farther
                # than half a period from it would be cut off
                peak = (s.points[1] + s.points[-2]) / 2.0
                reach = max(peak - s.points[0], s.points[-1] - peak)
                if reach > self.period / 2.0:
                    problems.append((("sets", i, "points"), f"the set reaches {reach:g} from "
                                     f"its peak {peak:g}, more than half the period "
                                     f"{self.period:g}"))
            for label in (s.name, *s.aliases):
                if label in seen:
                    problems.append(
                        (("sets", i, "name"), f"name {label!r} already used by set {seen[label]}")
                    )
                seen[label] = i
        if problems:
            raise Located(problems)
        return self

    def index_of(self, label: str) -> int | None:
        """Index of the set called `label` (its name or an alias), else None."""
        for i, s in enumerate(self.sets):
            if label == s.name or label in s.aliases:
                return i
        return None


class ControllerSpec(_Model):
    """A two-input, one-output Mamdani controller: sets of each variable and the rule table."""

    inputs: list[FuzzyVariable] = Field(min_length=2, max_length=2)
    output: FuzzyVariable
    rules: list[list[str]] = Field(
        description="One row per set of input 1, one output-set name per set of input 2."
    )

    @model_validator(mode="after")
    def _table(self) -> ControllerSpec:
        rows, cols = (len(v.sets) for v in self.inputs)
        names = [s.name for s in self.output.sets]
        problems: list[tuple[tuple[str | int, ...], str]] = []
        if self.output.universe[0] < 0:
            problems.append((("output", "universe"), "a gain cannot be negative (a negative η "
                             "or K'_v pulls the robot toward the obstacle): the output universe "
                             f"must start at 0 or above, not {self.output.universe[0]:g}"))
        if self.output.period is not None:
            problems.append((("output", "period"), "an output universe cannot be periodic: the "
                             "centroid is taken over a straight interval"))
        if len(self.rules) != rows:
            problems.append(
                (("rules",), f"needs {rows} rows (one per set of {self.inputs[0].name!r}), "
                 f"got {len(self.rules)}")
            )
        for i, row in enumerate(self.rules):
            if len(row) != cols:
                problems.append(
                    (("rules", i), f"needs {cols} cells (one per set of {self.inputs[1].name!r}), "
                     f"got {len(row)}")
                )
            for j, cell in enumerate(row):
                if self.output.index_of(cell) is None:
                    hint = _did_you_mean(cell, names)
                    problems.append(
                        (("rules", i, j),
                         f"{cell!r} is not a set of output {self.output.name!r} "
                         f"(sets: {', '.join(names)}){hint}")
                    )
        if problems:
            raise Located(problems)
        return self

    def rule_indices(self) -> list[list[int]]:
        """The rule table as output-set indices (aliases resolved)."""
        return [[self.output.index_of(c) for c in row] for row in self.rules]  # type: ignore[misc]


def _deep_merge(base: Any, override: Any) -> Any:
    if isinstance(base, dict) and isinstance(override, dict):
        out = dict(base)
        for k, v in override.items():
            out[k] = _deep_merge(base[k], v) if k in base else v
        return out
    return override


class FuzzyConfig(_Model):
    """The two controllers. Keys given in a scenario replace the paper's (lists wholesale)."""

    resolution: Annotated[Int, Field(ge=11, le=100_001)] = Field(
        description="Samples of each output universe for the centroid."
    )
    eta: ControllerSpec = Field(description="Controller 1: (d, theta) -> eta. Table 1.")
    k_v_rep: ControllerSpec = Field(description="Controller 2: (dv, theta) -> K'_v. Table 2.")

    @model_validator(mode="before")
    @classmethod
    def _onto_paper(cls, data: Any) -> Any:
        if data is None:
            data = {}
        if not isinstance(data, dict):
            return data
        merged = _deep_merge(paper_fuzzy_spec(), data)
        # New sets with the paper's rules kept: one message, not one per stale rule cell
        # (all at the same line, since those cells are not in the file).
        problems = [((key,), msg) for key in ("eta", "k_v_rep")
                    if isinstance(data.get(key), dict) and "rules" not in data[key]
                    and {"inputs", "output"} & set(data[key])
                    and (msg := _stale_rules(merged[key]))]
        if problems:
            raise Located(problems)
        return merged


def _stale_rules(spec: Any) -> str | None:
    """Why the paper's rule table does not fit `spec`'s (new) sets, or None if it does or if
    anything else is wrong with `spec` (the usual checks then speak)."""
    try:
        ControllerSpec.model_validate(spec)
        return None
    except ValidationError as exc:
        errors = exc.errors()
        only_rules = all(
            isinstance(ctx := (e.get("ctx") or {}).get("error"), Located)
            and all(loc[:1] == ("rules",) for loc, _ in ctx.problems) for e in errors)
        if not only_rules:
            return None
    try:
        ins, out, rules = spec["inputs"], spec["output"], spec["rules"]
        labels = {lab for st in out["sets"] for lab in (st["name"], *st.get("aliases", ()))}
        shape = (len(ins[0]["sets"]), len(ins[1]["sets"]))
        cells = {c for row in rules for c in row}
        if (len(rules), len(rules[0])) == shape and cells <= labels:
            return None
        names = (ins[0]["name"], ins[1]["name"], out["name"])
    except (KeyError, IndexError, TypeError):
        return None
    return (f"new sets, but the paper's rule table is kept and no longer fits ({len(rules)}×"
            f"{len(rules[0])} cells of {', '.join(sorted(cells))}; the sets give "
            f"{shape[0]}×{shape[1]} of {', '.join(sorted(labels))}): give `rules` too, one row "
            f"per set of {names[0]!r}, one set of {names[2]!r} per set of {names[1]!r}")


def _paper_fuzzy() -> FuzzyConfig:
    return FuzzyConfig.model_validate({})


class Planner(_Model):
    kind: PlannerKind = Field(_D["planner"]["kind"], description="Planner used by `run`.")
    xi: Positive = Field(_D["planner"]["xi"], description="Attraction gain ξ.")
    eta: Positive = Field(_D["planner"]["eta"], description="Fixed repulsion gain η.")
    n: Positive = Field(_D["planner"]["n"], description="Goal-distance exponent n.")
    k_v: NonNegative = Field(_D["planner"]["k_v"], description="Velocity gain K_v (attraction).")
    k_v_rep: NonNegative = Field(
        _D["planner"]["k_v_rep"], description="Fixed velocity gain K'_v (repulsion, improved)."
    )
    velocity_repulsion: Literal["closing", "literal"] = Field(
        _D["planner"]["velocity_repulsion"],
        description="Reading of eq (10)'s K'_v(v - v0) term; see docs/model.md.",
    )
    length_unit: Positive = Field(
        _D["planner"]["length_unit"],
        description="Metres per length unit of the force laws (sets the balance of attraction "
        "and repulsion; docs/model.md).",
    )
    goal_factor: Literal["saturated", "raw"] = Field(
        _D["planner"]["goal_factor"],
        description="Goal-distance factor of eq (5): min(rho_g/rho0, 1)^n or rho_g^n.",
    )
    theta_reference: Literal["goal", "heading"] = Field(
        _D["planner"]["theta_reference"],
        description="Direction the fuzzy inputs theta and dv are measured from: toward the "
        "goal, or along the robot's current velocity; see docs/model.md.",
    )
    fuzzy: FuzzyConfig = Field(default_factory=_paper_fuzzy)


class Expect(_Model):
    """Expected outcome per planner, checked by `run --check` and the tests."""

    traditional: Outcome | None = None
    improved: Outcome | None = None
    fuzzy: Outcome | None = None


class Scenario(_Model):
    name: str | None = Field(None, description="Defaults to the file stem.")
    description: str = ""
    units: Units = Field(default_factory=Units)
    sim: Sim = Field(default_factory=Sim)
    robot: Robot
    goal: Goal
    obstacles: list[Obstacle] = Field(default_factory=list)
    planner: Planner = Field(default_factory=Planner)
    expect: Expect = Field(default_factory=Expect)

    @model_validator(mode="after")
    def _geometry(self) -> Scenario:
        problems: list[tuple[tuple[str | int, ...], str]] = []
        sx, sy = self.robot.start
        gx, gy = self.goal.position
        for i, ob in enumerate(self.obstacles):
            ox, oy = ob.position
            label = _obstacle_label(i, ob)
            gap = math.hypot(sx - ox, sy - oy) - ob.radius - self.robot.radius
            if gap <= 0:
                how = f"bodies overlap by {-gap:.3g} units" if gap < 0 else "bodies touch"
                problems.append(
                    (("robot", "start"),
                     f"robot starts inside {label} at ({ox:g}, {oy:g}): {how}")
                )
            goal_gap = math.hypot(gx - ox, gy - oy)
            static = ob.velocity == (0.0, 0.0) and not ob.velocity_schedule
            if goal_gap < ob.radius:
                problems.append(
                    (("goal", "position"),
                     f"goal lies inside the body of {label} at ({ox:g}, {oy:g}); a goal inside "
                     f"its influence is allowed, inside its body it is unreachable")
                )
            elif (static and self.goal.velocity == (0.0, 0.0)
                  and goal_gap < ob.radius + self.robot.radius - self.goal.tolerance):
                problems.append(
                    (("goal", "position"),
                     f"goal is {goal_gap:.3g} units from the centre of {label}: the robot "
                     f"(radius {self.robot.radius:g}) cannot get within the tolerance "
                     f"{self.goal.tolerance:g} without touching it")
                )
        if problems:
            raise Located(problems)
        return self


def _obstacle_label(i: int, ob: Obstacle) -> str:
    return f"obstacles[{i}]" + (f" ({ob.name!r})" if ob.name else "")


# --------------------------------------------------------------------------- YAML loading


class _Loader(yaml.SafeLoader):
    """SafeLoader with the YAML 1.2 core schema's numbers and booleans.

    PyYAML follows YAML 1.1: `1e3` is a string, `010` is octal 8, `1:30` is 90 (base 60), and
    `no`/`on` are booleans, `2026-01-01` a date. Here `1e3` and `5e-2` are floats, `010` is
    ten, `0o10` octal, `0x10` hex, only true/false (any case style) are booleans, and there
    are no timestamps. As in YAML 1.2, numbers have no `_` separators.
    """


_FLOAT_RE = re.compile(
    r"""^(?:[-+]?[0-9]+\.[0-9]*(?:[eE][-+]?[0-9]+)?
    |[-+]?[0-9]+[eE][-+]?[0-9]+
    |[-+]?\.[0-9]+(?:[eE][-+]?[0-9]+)?
    |[-+]?\.(?:inf|Inf|INF)
    |\.(?:nan|NaN|NAN))$""",
    re.X,
)
_INT_RE = re.compile(r"^(?:[-+]?[0-9]+|0o[0-7]+|0x[0-9a-fA-F]+)$")
_BOOL_RE = re.compile(r"^(?:true|True|TRUE|false|False|FALSE)$")
# YAML 1.2's core schema has no timestamps either: `name: 2026-01-01` stays a string.
_REPLACED = {"tag:yaml.org,2002:float", "tag:yaml.org,2002:int", "tag:yaml.org,2002:bool",
             "tag:yaml.org,2002:timestamp"}
_Loader.yaml_implicit_resolvers = {
    ch: [(tag, rx) for tag, rx in lst if tag not in _REPLACED]
    for ch, lst in yaml.SafeLoader.yaml_implicit_resolvers.items()
}
_Loader.add_implicit_resolver("tag:yaml.org,2002:float", _FLOAT_RE, list("-+0123456789."))
_Loader.add_implicit_resolver("tag:yaml.org,2002:int", _INT_RE, list("-+0123456789"))
_Loader.add_implicit_resolver("tag:yaml.org,2002:bool", _BOOL_RE, list("tTfF"))


def _construct_int(loader: yaml.SafeLoader, node: yaml.ScalarNode) -> int:
    text = str(loader.construct_scalar(node))
    if text.startswith("0x"):
        return int(text, 16)
    if text.startswith("0o"):
        return int(text[2:], 8)
    return int(text, 10)  # "010" is ten in YAML 1.2


_Loader.add_constructor("tag:yaml.org,2002:int", _construct_int)


class ScenarioError(ValueError):
    """A scenario file is wrong. Carries the first problem's location and all problems.

    `str(err)` is one `file:line:column: field: message` line per problem.
    """

    def __init__(self, problems: list[Problem]):
        self.problems = problems
        first = problems[0]
        self.path, self.line, self.column, self.field = (
            first.path, first.line, first.column, first.field
        )
        super().__init__("\n".join(p.format() for p in problems))


class Problem(typing.NamedTuple):
    path: str
    line: int | None  # 1-based
    column: int | None  # 1-based
    field: str  # e.g. "obstacles[2].radius", "" for the whole file
    message: str

    def format(self) -> str:
        where = self.path
        if self.line is not None:
            where += f":{self.line}:{self.column}"
        field = f" {self.field}:" if self.field else ""
        return f"{where}:{field} {self.message}"

    def to_dict(self) -> dict[str, Any]:
        return self._asdict()


Loc = tuple[str | int, ...]


class _Marked(typing.NamedTuple):
    data: Any
    values: dict[Loc, yaml.Mark]  # where each value starts
    keys: dict[Loc, yaml.Mark]  # where each mapping key starts


def _compose(text: str, path: str) -> _Marked:
    loader = _Loader(text)
    try:
        root = loader.get_single_node()
        values: dict[Loc, yaml.Mark] = {}
        keys: dict[Loc, yaml.Mark] = {}
        dups: list[Problem] = []

        def build(node: yaml.Node, loc: Loc) -> Any:
            values[loc] = node.start_mark
            if isinstance(node, yaml.MappingNode):
                own = {id(k) for k, _ in node.value if k.tag != "tag:yaml.org,2002:merge"}
                loader.flatten_mapping(node)  # resolves `<<` merge keys
                out: dict[Any, Any] = {}
                own_keys: set[Any] = set()
                for knode, vnode in node.value:
                    if not isinstance(knode, yaml.ScalarNode):
                        kind = "list" if isinstance(knode, yaml.SequenceNode) else "mapping"
                        dups.append(_problem_at(path, loc, knode,
                                                f"a {kind} cannot be a key; keys are field names"))
                        continue
                    key = loader.construct_object(knode, deep=True)
                    if not isinstance(key, str):
                        # every scenario key is a field name: 1, 1.5, true or null as a key
                        # is a typo, and pydantic's "Keys should be strings" says less
                        kind = ("null (no value)" if key is None
                                else "a boolean" if isinstance(key, bool) else "a number")
                        dups.append(_problem_at(
                            path, loc, knode, f"the key {knode.value} reads as {kind}, not a field "
                            f"name; write \"{knode.value}\" if the text is meant"))
                        continue
                    if id(knode) in own and key in own_keys:
                        dups.append(_problem_at(
                            path, (*loc, key), knode,
                            f"duplicate key {key!r} (an earlier value would be ignored)"))
                    if id(knode) in own:
                        own_keys.add(key)
                    keys[(*loc, key)] = knode.start_mark
                    out[key] = build(vnode, (*loc, key))
                return out
            if isinstance(node, yaml.SequenceNode):
                return [build(item, (*loc, i)) for i, item in enumerate(node.value)]
            try:
                return loader.construct_object(node, deep=True)
            except (ValueError, OverflowError) as exc:  # e.g. an integer of 5000 digits
                raise yaml.constructor.ConstructorError(
                    None, None, f"cannot read this value: {exc}", node.start_mark) from None

        data = None if root is None else build(root, ())
    except yaml.MarkedYAMLError as exc:
        mark = exc.problem_mark or exc.context_mark
        msg = " ".join(str(x) for x in (exc.context, exc.problem) if x) or str(exc)
        line = mark.line + 1 if mark else None
        col = mark.column + 1 if mark else None
        raise ScenarioError([Problem(path, line, col, "", f"YAML syntax error: {msg}")]) from None
    except RecursionError:
        raise ScenarioError(
            [Problem(path, None, None, "", "YAML aliases refer to themselves (a recursive "
                     "anchor); a scenario must be a finite tree")]
        ) from None
    except yaml.YAMLError as exc:
        raise ScenarioError([Problem(path, None, None, "", f"YAML error: {exc}")]) from None
    finally:
        loader.dispose()
    if dups:
        raise ScenarioError(dups)
    return _Marked(data, values, keys)


def _problem_at(path: str, loc: Loc, node: yaml.Node, message: str) -> Problem:
    m = node.start_mark
    return Problem(path, m.line + 1, m.column + 1, _fmt_loc(loc), message)


def _fmt_loc(loc: Loc) -> str:
    out = ""
    for part in loc:
        out += f"[{part}]" if isinstance(part, int) else (f".{part}" if out else str(part))
    return out


def _did_you_mean(word: str, options: typing.Iterable[str]) -> str:
    close = difflib.get_close_matches(word, list(options), n=1, cutoff=0.6)
    return f"; did you mean {close[0]!r}?" if close else ""


def _unwrap(tp: Any) -> list[Any]:
    """The model classes / containers a type annotation may hold."""
    origin = typing.get_origin(tp)
    if origin is Annotated:
        return _unwrap(typing.get_args(tp)[0])
    if origin in (Union, types.UnionType):
        return [t for a in typing.get_args(tp) for t in _unwrap(a)]
    return [tp]


def _models_at(loc: Loc) -> list[type[BaseModel]]:
    """The scenario model classes that can sit at `loc` (for 'did you mean' hints)."""
    current: list[Any] = [Scenario]
    for part in loc:
        nxt: list[Any] = []
        for tp in current:
            origin = typing.get_origin(tp)
            if isinstance(tp, type) and issubclass(tp, BaseModel):
                if isinstance(part, str) and part in tp.model_fields:
                    nxt += _unwrap(tp.model_fields[part].annotation)
            elif origin in (list, tuple) and isinstance(part, int):
                nxt += [t for a in typing.get_args(tp) if a is not Ellipsis for t in _unwrap(a)]
            elif origin is dict and isinstance(part, str):
                nxt += _unwrap(typing.get_args(tp)[1])
        current = nxt
    return [t for t in current if isinstance(t, type) and issubclass(t, BaseModel)]


def _message(err: dict[str, Any], loc: Loc, data_here: Any) -> str:
    kind, ctx = err["type"], err.get("ctx") or {}
    if kind == "extra_forbidden":
        key = str(loc[-1])
        fields = {f for m in _models_at(loc[:-1]) for f in m.model_fields}
        return f"unknown key {key!r}" + _did_you_mean(key, fields)
    if kind == "missing":
        return "required key is missing"
    if kind == "short_tuple":
        got = err["input"]
        return f"must have exactly {ctx['want']} numbers, got {len(got)}: {got!r}"
    if kind in ("greater_than", "greater_than_equal", "less_than", "less_than_equal"):
        op = {"greater_than": ">", "greater_than_equal": ">=", "less_than": "<",
              "less_than_equal": "<="}[kind]
        bound = next(iter(ctx.values()))
        return f"must be {op} {bound}, got {err['input']!r}"
    if kind == "finite_number":
        return f"must be a finite number, got {err['input']!r}"
    if kind in ("float_type", "int_type", "float_parsing", "int_parsing", "int_from_float"):
        want = "an integer" if kind.startswith("int") else "a number"
        return f"must be {want}, got {err['input']!r}"
    if kind in ("too_long", "too_short") and ctx.get("field_type") == "Tuple":
        n = ctx.get("max_length") or ctx.get("min_length")
        return f"must have exactly {n} numbers, got {len(data_here or [])}: {err['input']!r}"
    if kind in ("too_long", "too_short") and isinstance(data_here, list):
        want = ctx.get("max_length") if kind == "too_long" else ctx.get("min_length")
        return f"must have {'at most' if kind == 'too_long' else 'at least'} {want} items, " \
            f"got {len(data_here)}"
    if kind == "tuple_type" or (kind in ("too_long", "too_short")):
        return f"must be a list of numbers [x, y], got {err['input']!r}"
    if kind == "list_type":
        return f"must be a list, got {_kind_of(err['input'])}"
    if kind in ("model_type", "dict_type", "model_attributes_type"):
        return f"must be a mapping of keys, got {_kind_of(err['input'])}"
    if kind in ("string_type",):
        return f"must be a string, got {_kind_of(err['input'])}"
    if kind == "literal_error":
        return f"must be one of {ctx.get('expected')}, got {err['input']!r}"
    if kind == "union_tag_invalid":
        return f"unknown kind {ctx.get('tag')!r}; expected one of {ctx.get('expected_tags')}"
    if kind == "union_tag_not_found":  # a fuzzy set that is not a mapping
        return (f"must be a mapping such as {{name: NA, mf: gauss, mean: 1, sigma: 5}}, got "
                f"{_kind_of(err['input'])}")
    msg = err["msg"]
    return msg.removeprefix("Value error, ")


def _kind_of(value: Any) -> str:
    if isinstance(value, dict):
        return "a mapping"
    if isinstance(value, list):
        return "a list"
    return repr(value)


def _short_tuples(errors: list[Any], data: Any) -> list[Any]:
    """A tuple given too few items ([30] for [x, y]) gives one 'missing' error per absent
    index; turn them into one too-short error at the list itself."""
    out: list[Any] = []
    by_list: dict[Loc, dict[str, Any]] = {}
    for err in errors:
        loc = tuple(err["loc"])
        if err["type"] == "missing" and loc and isinstance(loc[-1], int):
            parent, node = _resolve(loc[:-1], data)
            if isinstance(node, list) and loc[-1] >= len(node):
                short = by_list.get(parent)
                if short is None:
                    short = by_list[parent] = {"type": "short_tuple", "loc": loc[:-1],
                                               "input": node, "ctx": {"want": 0}}
                    out.append(short)
                short["ctx"]["want"] = max(short["ctx"]["want"], loc[-1] + 1)
                continue
        out.append(err)
    return out


def _problems_from(exc: ValidationError, marked: _Marked, path: str) -> list[Problem]:
    problems: list[Problem] = []
    for err in _short_tuples(exc.errors(), marked.data):
        raw_loc = tuple(err["loc"])
        if err["type"] == "union_tag_invalid":  # only fuzzy sets are tagged unions
            raw_loc += ("mf",)
        ctx_err = (err.get("ctx") or {}).get("error")
        subs = ctx_err.problems if isinstance(ctx_err, Located) else [((), None)]
        for rel, sub_msg in subs:
            loc, node = _resolve(raw_loc + tuple(rel), marked.data)
            if err["type"] == "extra_forbidden" and loc in marked.keys:
                mark = marked.keys[loc]
            else:
                mark = next(
                    (marked.values[loc[:i]] for i in range(len(loc), -1, -1)
                     if loc[:i] in marked.values), None
                )
            msg = sub_msg if sub_msg is not None else _message(err, loc, node)
            problems.append(
                Problem(path, mark.line + 1 if mark else None, mark.column + 1 if mark else None,
                        _fmt_loc(loc), msg)
            )
    problems.sort(key=lambda p: (p.line or 0, p.column or 0))
    return problems


def _resolve(loc: Loc, data: Any) -> tuple[Loc, Any]:
    """Drop the parts of a pydantic loc that are not in the document (union tags, etc.)."""
    out: list[str | int] = []
    node: Any = data
    for part in loc:
        in_dict = isinstance(node, dict) and part in node
        in_list = isinstance(node, list) and isinstance(part, int) and 0 <= part < len(node)
        if in_dict or in_list:
            node = node[part]
            out.append(part)
        elif isinstance(part, str) and part in {"gauss", "tri", "trap"} and isinstance(node, dict):
            continue  # discriminated-union tag
        else:
            out.append(part)
            node = None
    return tuple(out), node


def parse_scenario(text: str, path: str = "<string>", *, stem: str | None = None) -> Scenario:
    """Validate scenario YAML text; raise ScenarioError with every located problem."""
    marked = _compose(text, path)
    data = marked.data
    if data is None:
        raise ScenarioError(
            [Problem(path, 1, 1, "", "file is empty; a scenario needs at least robot and goal")]
        )
    if not isinstance(data, dict):
        m = marked.values[()]
        raise ScenarioError(
            [Problem(path, m.line + 1, m.column + 1, "",
                     f"a scenario must be a mapping of keys, got a {type(data).__name__}")]
        )
    if data.get("name") is None and stem is not None:
        data = {**data, "name": stem}
    try:
        return Scenario.model_validate(data)
    except ValidationError as exc:
        raise ScenarioError(_problems_from(exc, marked, path)) from None


def load_scenario(path: str | Path) -> Scenario:
    """Load and validate a scenario file. Raises ScenarioError (a ValueError) on any problem."""
    p = Path(path)
    line = column = None
    try:
        raw = p.read_bytes()
        text = raw.decode("utf-8")
    except FileNotFoundError:
        why = "no such file"
    except IsADirectoryError:
        why = "is a directory, not a scenario file"
    except UnicodeDecodeError as exc:
        before = raw[: exc.start]
        line = before.count(b"\n") + 1
        # column in characters of the valid text before the bad byte on its line
        column = len(before[before.rfind(b"\n") + 1:].decode("utf-8", "replace")) + 1
        why = (f"not UTF-8 text (the byte 0x{raw[exc.start]:02x} here is not valid UTF-8);"
               " save the file as UTF-8")
    except OSError as exc:
        why = f"cannot read: {exc.strerror or exc}"
    else:
        return parse_scenario(text, str(p), stem=p.stem)
    raise ScenarioError([Problem(str(p), line, column, "", why)])


# --------------------------------------------------------------------------- bundled files


def file_stem(name: str | None) -> str:
    """A file-name-safe form of a scenario name, for log and figure names."""
    return re.sub(r"[^A-Za-z0-9._-]+", "_", name or "") or "scenario"


def bundled_dir() -> Path:
    """Folder of the bundled scenarios: inside the installed package, else the repo's."""
    packaged = Path(str(resources.files("fuzzapf_cli"))) / "scenarios"
    if packaged.is_dir():
        return packaged
    return Path(__file__).resolve().parent.parent / "scenarios"


def bundled_scenarios() -> dict[str, Path]:
    """Bundled scenario names (file stems) to paths, sorted by name."""
    d = bundled_dir()
    return {p.stem: p for p in sorted(d.glob("*.yaml"))} if d.is_dir() else {}


def resolve_scenario(ref: str) -> Path:
    """A path if `ref` names an existing file, else the bundled scenario of that name."""
    p = Path(ref)
    if p.exists() or p.suffix in (".yaml", ".yml") or "/" in ref:
        return p
    found = bundled_scenarios()
    if ref in found:
        return found[ref]
    hint = _did_you_mean(ref, found)
    raise ScenarioError(
        [Problem(ref, None, None, "", "no such file, and no bundled scenario of that name"
                 f"{hint} (see `fuzzapf scenarios`)")]
    )
