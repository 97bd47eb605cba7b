"""pydantic validation errors translated into located, readable problems."""

from __future__ import annotations

import types
import typing
from typing import Annotated, Any, Union

from pydantic import (
    BaseModel,
    ValidationError,
)

from ..fuzzy import UNION_TAGS
from .problems import Loc, Located, Problem, did_you_mean, fmt_loc
from .schema import (
    Scenario,
)
from .yaml12 import (
    Marked,
)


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


def _items(given: Any) -> str:
    """What a fixed-length list holds, for its message: numbers ([x, y]) or points (a
    segment's [[x1, y1], [x2, y2]])."""
    if isinstance(given, list) and given and all(isinstance(g, list) for g in given):
        return "points"
    return "numbers"


def _message(err: dict[str, Any], loc: Loc, data_here: Any) -> str:
    kind, ctx = err["type"], err.get("ctx") or {}
    if kind == "extra_forbidden":
        key = str(loc[-1])
        fields = {f for m in _models_at(loc[:-1]) for f in m.model_fields}
        return f"unknown key {key!r}" + did_you_mean(key, fields)
    if kind == "missing":
        return "required key is missing"
    if kind == "short_tuple":
        got = err["input"]
        return f"must have exactly {ctx['want']} {_items(got)}, got {len(got)}: {got!r}"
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
        return (f"must have exactly {n} {_items(data_here)}, got {len(data_here or [])}: "
                f"{err['input']!r}")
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


def problems_from(exc: ValidationError, marked: Marked, path: str) -> list[Problem]:
    problems: list[Problem] = []
    for err in _short_tuples(exc.errors(), marked.data):
        raw_loc = tuple(err["loc"])
        if err["type"] == "union_tag_invalid":  # the tag's key: a field name, else a set's mf
            key = str((err.get("ctx") or {}).get("discriminator", "")).strip("'")
            raw_loc += (key if key.isidentifier() else "mf",)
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
                        fmt_loc(loc), msg)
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
        elif isinstance(part, str) and part in UNION_TAGS and isinstance(node, dict):
            continue  # discriminated-union tag
        elif isinstance(node, dict) and isinstance(part, str) and node.get("model") == part:
            continue  # the tag of a model-tagged union (robot.kinematics)
        else:
            out.append(part)
            node = None
    return tuple(out), node
