"""The sweep file: its pydantic schema and its loader, with the scenario loader's located errors.

A sweep file names a base scenario, how many worlds to draw, a seed, the planners to compare on
the same worlds, per-episode random draws (`random:`), optional world generators (`kinds:`) and
an optional grid of scenario settings (`grid:`). The YAML is read by the scenario package's
position-keeping loader, and every problem comes out as `file:line:col: field: message`.
"""

from __future__ import annotations

import itertools
import typing
from functools import cached_property
from pathlib import Path
from typing import Annotated, Any

from pydantic import (
    BaseModel,
    ConfigDict,
    Field,
    TypeAdapter,
    ValidationError,
    field_validator,
    model_validator,
)

from ..randomized import KINDS
from ..scenario import Located, Problem, Scenario, ScenarioError
from ..scenario.problems import did_you_mean as _did_you_mean
from ..scenario.problems import fmt_loc as _fmt_loc
from ..scenario.translate import _message, _unwrap
from ..scenario.translate import problems_from as _problems_from
from ..scenario.yaml12 import compose as _compose

Num = Annotated[float, Field(strict=True, allow_inf_nan=False)]
Int = Annotated[int, Field(strict=True)]
Vec2 = tuple[Num, Num]
Key = tuple[str, ...]


class _Model(BaseModel):
    model_config = ConfigDict(extra="forbid", frozen=True)


def _ordered(lo: float, hi: float, what: str = "range") -> None:
    if lo > hi:
        raise ValueError(f"a {what} [lo, hi] needs lo <= hi, got [{lo:g}, {hi:g}]")


class ObstacleDraws(_Model):
    """Obstacles drawn per episode: a count, then each one's position, radius, speed (in a
    uniformly drawn direction) and influence. A number instead of a [lo, hi] range is fixed."""

    count: tuple[Int, Int] | Int = Field(description="How many obstacles: [lo, hi] inclusive.")
    region: tuple[Vec2, Vec2] = Field(
        description="Box [[x_lo, y_lo], [x_hi, y_hi]] the centres are drawn in.")
    radius: tuple[Num, Num] | Num = Field(0.5, description="Body radius [lo, hi].")
    speed: tuple[Num, Num] | Num = Field(0.0, description="Speed [lo, hi], units/s.")
    influence: tuple[Num, Num] | Num = Field(5.0, description="rho_0 [lo, hi].")

    @model_validator(mode="after")
    def _ranges(self) -> ObstacleDraws:
        problems: list[tuple[tuple[str | int, ...], str]] = []
        for name, low in (("count", 0), ("radius", None), ("speed", 0), ("influence", None)):
            lo, hi = self.range(name)
            if lo > hi:
                problems.append(((name,), f"needs lo <= hi, got [{lo:g}, {hi:g}]"))
            if low is None and lo <= 0:
                problems.append(((name,), f"must be > 0, got {lo:g}"))
            elif low is not None and lo < low:
                problems.append(((name,), f"must be >= {low}, got {lo:g}"))
        (x0, y0), (x1, y1) = self.region
        if x0 > x1 or y0 > y1:
            problems.append((("region",), "needs [[x_lo, y_lo], [x_hi, y_hi]] with lo <= hi"))
        if problems:
            raise Located(problems)
        return self

    def range(self, name: str) -> tuple[float, float]:
        v = getattr(self, name)
        return (v, v) if isinstance(v, int | float) else (v[0], v[1])


def _leaf(path: Key) -> Any:
    """The type annotation of the scenario field at dotted `path`, or a ValueError."""
    return _leaves(path)[0]


def _leaves(path: Key) -> list[Any]:
    """The annotations of every field that may stand at dotted `path`: one per model of a
    union on the way (robot.kinematics.model is 'point' in one, 'diff_drive' in another)."""
    current: list[Any] = [Scenario]
    for i, part in enumerate(path):
        models = [t for t in current if isinstance(t, type) and issubclass(t, BaseModel)]
        fields = {f for m in models for f in m.model_fields}
        if part not in fields:
            where = ".".join(path[:i]) or "a scenario"
            raise ValueError(f"{'.'.join(path)!r} is not a scenario key: {where} has no key "
                             f"{part!r}{_did_you_mean(part, fields)}")
        infos = [m.model_fields[part] for m in models if part in m.model_fields]
        current = [t for fi in infos for t in _unwrap(fi.annotation)]
    # the field's constraints (gt=0, ...) live in its FieldInfo, not in its annotation
    return [Annotated[fi.annotation, fi] for fi in infos]


def _is_vector(annotation: Any) -> bool:
    return any(typing.get_origin(t) is tuple for t in _unwrap(annotation))


def _is_number(annotation: Any) -> bool:
    return any(t in (float, int) for t in _unwrap(annotation))


def _is_integer(annotation: Any) -> bool:
    """An integer key (sim.max_steps): drawn among the integers of its range."""
    types = _unwrap(annotation)
    return int in types and float not in types


def _check_value(path: Key, value: Any) -> str | None:
    """Why `value` cannot stand at scenario key `path` (its field's own checks, in any model
    that has the key), or None."""
    errors = []
    for annotation in _leaves(path):
        try:
            TypeAdapter(annotation).validate_python(value)
        except ValidationError as exc:
            errors.append(exc.errors()[0])
        else:
            return None
    first = errors[0]
    if len(errors) > 1 and all(e["type"] == "literal_error" for e in errors):
        # one literal per model of the union (robot.kinematics.model): name them all
        names = ", ".join(str((e.get("ctx") or {}).get("expected")) for e in errors)
        return f"must be one of {names}, got {value!r}"
    msg = _message(first, tuple(first["loc"]), value)  # worded as the scenario's problems
    return msg if ", got " in msg else f"{msg}, got {value!r}"


class SweepSpec(_Model):
    """A sweep: worlds drawn per episode, run by every planner on the same worlds."""

    name: str | None = Field(None, description="Defaults to the file stem.")
    description: str = ""
    base: str | None = Field(
        None, description="A bundled scenario name or a scenario path (relative to the sweep "
        "file): everything not drawn. Optional when `kinds` or `random` give the robot and goal.")
    episodes: Annotated[Int, Field(gt=0, le=100_000_000)] = Field(
        description="Worlds to draw; episode i is a pure function of (file, seed, i).")
    seed: Annotated[Int, Field(ge=0)] = Field(0, description="Seed of all the draws.")
    planners: list[str] = Field(
        min_length=1, description="Registered planner names (or escape variants such as "
        "fuzzy+wall_follow); all run on the same worlds.")
    random: dict[str, Any] = Field(
        default_factory=dict,
        description="Per-episode uniform draws: `obstacles: {count, region, radius, speed, "
        "influence}`, and any number or [x, y] scenario key as `KEY: [lo, hi]` or "
        "`KEY: [[x_lo, y_lo], [x_hi, y_hi]]`.")
    kinds: list[str] = Field(
        default_factory=list,
        description="World generators of fuzzapf_cli.randomized (episode i uses kinds[i mod "
        f"n]); they draw robot, goal and obstacles. One of: {', '.join(KINDS)}.")
    grid: dict[str, list[Any]] = Field(
        default_factory=dict,
        description="Cartesian product over scenario keys (e.g. planner.xi: [50, 100]); every "
        "world runs at every grid point.")
    batch: Annotated[Int, Field(gt=0, le=100_000)] = Field(
        200, description="Episodes per task (a task draws its episodes once and runs every "
        "grid point and planner on them; episodes of equal structure advance in lockstep).")
    redraw_limit: Annotated[Int, Field(gt=0)] = Field(
        1000, description="Draws per episode before the sweep gives up on a valid world.")

    @field_validator("planners")
    @classmethod
    def _registered(cls, names: list[str]) -> list[str]:
        from ..planners.registry import unknown_planner

        bad = [((i,), problem) for i, n in enumerate(names)
               if (problem := unknown_planner(n)) is not None]
        bad += [((i,), f"planner {n!r} is listed twice") for i, n in enumerate(names)
                if n in names[:i]]
        if bad:
            raise Located(bad)
        return names

    @field_validator("kinds")
    @classmethod
    def _known_kinds(cls, kinds: list[str]) -> list[str]:
        bad = [((i,), f"unknown kind {k!r} (one of: {', '.join(KINDS)})"
                f"{_did_you_mean(k, KINDS)}") for i, k in enumerate(kinds) if k not in KINDS]
        if bad:
            raise Located(bad)
        return kinds

    @field_validator("random")
    @classmethod
    def _draws(cls, draws: dict[str, Any]) -> dict[str, Any]:
        problems: list[tuple[tuple[str | int, ...], str]] = []
        out: dict[str, Any] = {}
        for key, value in draws.items():
            if key == "obstacles":
                try:
                    out[key] = ObstacleDraws.model_validate(value)
                except ValidationError as exc:
                    problems += [((key, *loc), msg) for loc, msg in _obstacle_problems(exc, value)]
                continue
            try:
                annotation = _leaf(tuple(key.split(".")))
            except ValueError as exc:
                problems.append(((key,), str(exc)))
                continue
            vector = _is_vector(annotation)
            if not vector and not _is_number(annotation):
                problems.append(((key,), "only numbers and [x, y] pairs can be drawn"))
                continue
            shape_ok = (isinstance(value, list) and len(value) == 2
                        and all(_is_pair(v) if vector else _is_num(v) for v in value))
            if not shape_ok:
                want = "[[x_lo, y_lo], [x_hi, y_hi]]" if vector else "[lo, hi]"
                problems.append(((key,), f"must be a range {want}, got {value!r}"))
                continue
            lo, hi = value
            if (any(a > b for a, b in zip(lo, hi, strict=True)) if vector else lo > hi):
                problems.append(((key,), f"needs lo <= hi, got {value!r}"))
            for j, end in enumerate(value):
                why = _check_value(tuple(key.split(".")), tuple(end) if vector else end)
                if why:
                    problems.append(((key, j), why))
            out[key] = value
        if problems:
            raise Located(problems)
        return out

    @field_validator("grid")
    @classmethod
    def _grid(cls, grid: dict[str, list[Any]]) -> dict[str, list[Any]]:
        problems: list[tuple[tuple[str | int, ...], str]] = []
        for key, values in grid.items():
            path = tuple(key.split("."))
            if path == ("planner", "kind"):
                problems.append(((key,), "the planners are given by `planners:`, not the grid"))
                continue
            try:
                _leaf(path)
            except ValueError as exc:
                problems.append(((key,), str(exc)))
                continue
            if not values:
                problems.append(((key,), "needs at least one value"))
            for j, v in enumerate(values):
                why = _check_value(path, tuple(v) if isinstance(v, list) else v)
                if why:
                    problems.append(((key, j), why))
        if problems:
            raise Located(problems)
        return grid

    @model_validator(mode="after")
    def _world_given(self) -> SweepSpec:
        drawn = set(self.random)
        if self.base is None and not self.kinds and not {"robot.start",
                                                         "goal.position"} <= drawn:
            raise Located([(("base",), "required unless `kinds` or `random` draw "
                            "robot.start and goal.position")])
        clash = [((k,), f"{k!r} is both drawn (random) and a grid key") for k in self.grid
                 if k in drawn]
        if clash:
            raise Located(clash)
        return self

    @cached_property
    def integer_draws(self) -> frozenset[str]:
        """The `random` keys of integer scenario fields (drawn uniformly among the integers
        in [lo, hi], not as floats the field would refuse)."""
        return frozenset(k for k in self.random if k != "obstacles"
                         and _is_integer(_leaf(tuple(k.split(".")))))

    @cached_property
    def grid_points(self) -> list[dict[str, Any]]:
        """Every grid point as {key: value}, in product order (index = the `grid` column)."""
        keys = list(self.grid)
        return [dict(zip(keys, combo, strict=True))
                for combo in itertools.product(*(self.grid[k] for k in keys))]


def _is_num(v: Any) -> bool:
    return isinstance(v, int | float) and not isinstance(v, bool)


def _is_pair(v: Any) -> bool:
    return isinstance(v, list) and len(v) == 2 and all(_is_num(x) for x in v)


def _obstacle_problems(exc: ValidationError, value: Any) -> list[tuple[tuple[str | int, ...],
                                                                      str]]:
    """`random.obstacles` problems as (loc, message), worded as the scenario's are. A draw
    is a number or a [lo, hi] range (a union): only the branch the value took is reported,
    and pydantic's branch names ('tuple[int, int]') are left out of the location."""
    out: list[tuple[tuple[str | int, ...], str]] = []
    for e in exc.errors():
        loc = tuple(e["loc"])
        ctx = (e.get("ctx") or {}).get("error")
        if isinstance(ctx, Located):
            out += [((*loc, *rel), msg) for rel, msg in ctx.problems]
            continue
        if e["type"] == "extra_forbidden":
            name = str(loc[-1])
            out.append((loc, f"unknown key {name!r}"
                        + _did_you_mean(name, ObstacleDraws.model_fields)))
            continue
        field = loc[0] if loc else None
        given = value.get(field) if isinstance(value, dict) else None
        if len(loc) > 1 and isinstance(loc[1], str) and field != "region":  # a union branch
            ranged = loc[1].startswith("tuple")
            if ranged != isinstance(given, list):
                continue  # the branch the value did not take
            loc = (field, *loc[2:])
            if not ranged:
                number = "an integer" if field == "count" else "a number"
                out.append((loc, f"must be {number} or a range [lo, hi], got {given!r}"))
                continue
        node = given
        for part in loc[1:]:
            node = node[part] if isinstance(node, list) and isinstance(part, int) \
                and part < len(node) else None
        out.append((loc, _message(e, loc, node)))
    return out


class _Errors:
    """A ValidationError look-alike whose unknown-key errors carry the sweep's own hints
    (the scenario translator would suggest scenario keys)."""

    def __init__(self, exc: ValidationError) -> None:
        self.exc = exc

    def errors(self) -> list[dict[str, Any]]:
        out = []
        for e in self.exc.errors():
            if e["type"] == "extra_forbidden":
                loc = tuple(e["loc"])
                model = ObstacleDraws if loc[:2] == ("random", "obstacles") else SweepSpec
                key = str(loc[-1])
                msg = f"unknown key {key!r}" + _did_you_mean(key, model.model_fields)
                e = {**e, "ctx": {"error": Located([((), msg)])}}
            out.append(e)
        return out


def parse_sweep(text: str, path: str = "<string>", *, stem: str | None = None) -> SweepSpec:
    """Validate sweep YAML text; raise ScenarioError with every located problem."""
    marked = _compose(text, path)
    data = marked.data
    if not isinstance(data, dict):
        m = marked.values.get(())
        line, col = (m.line + 1, m.column + 1) if m else (1, 1)
        raise ScenarioError([Problem(path, line, col, "", "a sweep file must be a mapping of "
                                     "keys (name, base, episodes, seed, planners, ...)")])
    if data.get("name") is None and stem is not None:
        data = {**data, "name": stem}
    try:
        return SweepSpec.model_validate(data)
    except ValidationError as exc:
        raise ScenarioError(_problems_from(_Errors(exc), marked, path)) from None  # type: ignore[arg-type]


def read_text(path: Path) -> str:
    """The sweep file's text, or a ScenarioError naming it."""
    try:
        return path.read_text(encoding="utf-8")
    except FileNotFoundError:
        why = "no such file"
    except IsADirectoryError:
        why = "is a directory, not a sweep file"
    except UnicodeDecodeError:
        why = "not UTF-8 text; save the file as UTF-8"
    except OSError as exc:
        why = f"cannot read: {exc.strerror or exc}"
    raise ScenarioError([Problem(str(path), None, None, "", why)])


def load_sweep(path: str | Path) -> SweepSpec:
    """Load and validate a sweep file (raises ScenarioError, a ValueError, on any problem)."""
    p = Path(path)
    return parse_sweep(read_text(p), str(p), stem=p.stem)


def located(path: str, text: str, loc: tuple[str | int, ...], message: str) -> ScenarioError:
    """A ScenarioError at `loc` of the sweep file (for problems found after validation)."""
    marked = _compose(text, path)
    m = next((marked.values[loc[:i]] for i in range(len(loc), -1, -1)
              if loc[:i] in marked.values), None)
    return ScenarioError([Problem(path, m.line + 1 if m else None,
                                  m.column + 1 if m else None, _fmt_loc(loc), message)])
