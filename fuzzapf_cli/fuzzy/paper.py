"""The paper's two controllers (section 3.2, Tables 1 and 2) as data for the general engine.

Controller 1 maps the obstacle distance d and direction angle θ to η (Table 1), controller 2
maps the velocity deviation ΔV and θ to K'_v (Table 2); sets and tables are in
``data/paper_fuzzy.yaml`` (docs/model.md, "Fuzzy controllers").
"""

from __future__ import annotations

import copy
import json
from functools import cache, lru_cache
from importlib import resources
from pathlib import Path
from typing import Annotated, Any, Literal, Union

import yaml
from pydantic import (
    BeforeValidator,
    Discriminator,
    Field,
    Tag,
    ValidationError,
    ValidationInfo,
    model_validator,
)

from ..errors import Located
from .controller import Controller
from .spec import SET_TAGS, FuzzySystem, Model, with_inputs
from .table import TableController

#: What a scenario may give for either controller: a full spec. (Kept as the scenario
#: schema's name for it; any FuzzySystem with two inputs and one output.)
ControllerSpec = FuzzySystem

#: The planner's inputs of each controller, in the order the planner passes them.
PLANNER_INPUTS: dict[str, tuple[str, str]] = {"eta": ("d", "theta"), "k_v_rep": ("dv", "theta")}

#: Keys of the paper's controllers, in the order of section 3.2.
CONTROLLER_KEYS: tuple[str, str] = ("eta", "k_v_rep")


@cache
def _paper_data() -> dict[str, Any]:
    text = resources.files("fuzzapf_cli").joinpath("data", "paper_fuzzy.yaml").read_text(
        encoding="utf-8")
    return yaml.safe_load(text)


def paper_fuzzy_spec() -> dict[str, Any]:
    """The paper's two controllers (`data/paper_fuzzy.yaml`), as a fresh plain dict."""
    return copy.deepcopy(_paper_data())


def _whole(value: Any) -> Any:
    """`2e3` is a float in YAML; accept it where a whole number is wanted."""
    if isinstance(value, float) and value.is_integer():
        return int(value)
    return value


def _deep_merge(base: Any, override: Any) -> Any:
    if isinstance(base, dict) and isinstance(override, dict):
        out = dict(base)
        for k, v in override.items():
            out[k] = _deep_merge(base[k], v) if k in base else v
        return out
    return override


class ControllerFile(Model):
    """A controller read from a MATLAB .fis or fuzzylite .fll file (resolved when the scenario
    is loaded; the schema lists it so that editors accept it)."""

    file: str = Field(min_length=1, description="Path of a .fis or .fll file, relative to the "
                      "scenario file.")
    inputs: dict[str, str] | None = Field(
        None, description="The file's input name for each planner input, e.g. {d: distance, "
        "theta: angle}; default: the same names.")


def _spec_or_file(value: Any) -> str:
    return "file" if isinstance(value, dict | ControllerFile) and (
        not isinstance(value, dict) or "file" in value) else "spec"


#: A controller given inline or by file (a file is read and replaced by its spec on loading).
ControllerRef = Annotated[
    Union[Annotated[FuzzySystem, Tag("spec")], Annotated[ControllerFile, Tag("file")]],  # noqa: UP007
    Discriminator(_spec_or_file),
]


#: Tags pydantic puts into error locations of the fuzzy models' tagged unions (not keys of
#: the document): a loader drops them when it locates a problem.
UNION_TAGS = frozenset({"spec", "file", *SET_TAGS})


class FuzzyConfig(Model):
    """The two controllers. Keys given in a scenario replace the paper's (lists wholesale);
    either controller may come from a file: ``{file: my_eta.fis}`` (path relative to the
    scenario file; inputs named as the planner's, or mapped with ``inputs: {d: dist, …}``)."""

    resolution: Annotated[int, BeforeValidator(_whole), Field(strict=True, ge=11, le=100_001)] = (
        Field(description="Samples of each output universe for the centroid."))
    evaluation: Literal["exact", "table"] = Field(
        description="exact: each controller evaluated for every obstacle and step (the "
        "model); table: read from a table of the exact values by bilinear interpolation "
        "(faster, an approximation: docs/model.md, 'Lookup tables', gives its error).")
    table_size: tuple[Annotated[int, BeforeValidator(_whole), Field(strict=True, ge=2,
                                                                    le=4097)],
                      Annotated[int, BeforeValidator(_whole), Field(strict=True, ge=2,
                                                                    le=4097)]] = Field(
        description="With evaluation: table, the nodes per input (first input, then theta); "
        "the error falls like the node spacing.")
    # always a FuzzySystem once loaded: a file reference is replaced by the file's system
    eta: ControllerRef = Field(description="Controller 1: (d, theta) -> eta. Table 1. Or "
                               "{file: X.fis|X.fll, inputs: {d: NAME, theta: NAME}}.")
    k_v_rep: ControllerRef = Field(description="Controller 2: (dv, theta) -> K'_v. Table 2. "
                                   "Or {file: X.fis|X.fll, inputs: {dv: NAME, theta: NAME}}.")

    @model_validator(mode="before")
    @classmethod
    def _onto_paper(cls, data: Any, info: ValidationInfo) -> Any:
        if data is None:
            data = {}
        if not isinstance(data, dict):
            return data
        files = {key: data[key] for key in PLANNER_INPUTS
                 if isinstance(data.get(key), dict) and "file" in data[key]}
        merged = _deep_merge(paper_fuzzy_spec(), {k: v for k, v in data.items()
                                                  if k not in files})
        base = Path((info.context or {}).get("base_dir", "."))
        problems: list[tuple[tuple[str | int, ...], str]] = []
        for key, ref in files.items():
            loaded = _from_file(key, ref, base, problems)
            if loaded is not None:
                merged[key] = loaded
        # New sets with the paper's rules kept: one message, not one per stale rule cell
        # (all at the same line, since those cells are not in the file).
        problems += [((key,), msg) for key in PLANNER_INPUTS
                     if key not in files and isinstance(data.get(key), dict)
                     and "rules" not in data[key] and {"inputs", "output"} & set(data[key])
                     and (msg := _stale_rules(merged[key]))]
        if problems:
            raise Located(problems)
        return merged

    @model_validator(mode="after")
    def _gains(self) -> FuzzyConfig:
        problems: list[tuple[tuple[str | int, ...], str]] = []
        for key in PLANNER_INPUTS:
            spec = getattr(self, key)
            assert isinstance(spec, FuzzySystem)  # files were read in _onto_paper
            if len(spec.inputs) != 2:
                problems.append(((key, "inputs"), f"the planner gives {key} two inputs "
                                 f"({', '.join(PLANNER_INPUTS[key])}), the spec has "
                                 f"{len(spec.inputs)}"))
            if len(spec.outputs) != 1:
                problems.append(((key, "outputs"), f"{key} must have one output (the gain), "
                                 f"not {len(spec.outputs)}"))
                continue
            lo = spec.outputs[0].universe[0]
            if lo < 0:
                problems.append(((key, *spec.out_loc(0), "universe"), "a gain cannot be "
                                 "negative (a negative η or K'_v pulls the robot toward the "
                                 "obstacle): the output universe must start at 0 or above, "
                                 f"not {lo:g}"))
        if problems:
            raise Located(problems)
        return self


def _from_file(key: str, ref: dict[str, Any], base: Path,
               problems: list[tuple[tuple[str | int, ...], str]]) -> dict[str, Any] | None:
    """The controller `key` read from `ref["file"]`, its inputs put in the planner's order."""
    from .formats import FuzzyFileError, read_system

    extra = sorted(set(ref) - {"file", "inputs"})
    if extra:
        problems.append(((key, extra[0]), f"unknown key {extra[0]!r}: a controller file "
                         "reference takes `file` and optionally `inputs`"))
        return None
    path = ref["file"]
    if not isinstance(path, str) or not path:
        problems.append(((key, "file"), "must be the path of a .fis or .fll file"))
        return None
    mapping = ref.get("inputs") or {}
    wanted = PLANNER_INPUTS[key]
    if not isinstance(mapping, dict) or not all(isinstance(v, str) for v in mapping.values()):
        problems.append(((key, "inputs"), "must map planner inputs to the file's input names, "
                         f"e.g. {{{wanted[0]}: distance, {wanted[1]}: angle}}"))
        return None
    unknown = sorted(set(mapping) - set(wanted))
    if unknown:
        problems.append(((key, "inputs", unknown[0]), f"{key} has no planner input "
                         f"{unknown[0]!r}; its inputs are {', '.join(wanted)}"))
        return None
    full = Path(path) if Path(path).is_absolute() else base / path
    try:
        system = read_system(full)
    except FuzzyFileError as exc:
        problems.append(((key, "file"), str(exc)))
        return None
    names = [mapping.get(w, w) for w in wanted]
    have = [v.name for v in system.inputs]
    missing = [n for n in names if n not in have]
    if missing or len(have) != 2:
        problems.append(((key, "file"), f"{full}: inputs {', '.join(have)}; the planner gives "
                         f"{key} {', '.join(wanted)}" + (f" (looked for {', '.join(missing)}; "
                         f"map them with inputs: {{{wanted[0]}: NAME, {wanted[1]}: NAME}})"
                                                         if missing else "")))
        return None
    return with_inputs(system, names, list(wanted)).to_data()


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


def paper_fuzzy() -> FuzzyConfig:
    """The paper's controllers as a planner configuration."""
    return FuzzyConfig.model_validate({})


def controllers_from_config(cfg: FuzzyConfig) -> dict[str, Controller]:
    """Both controllers of a scenario's ``planner.fuzzy`` block, keyed "eta" and "k_v_rep".

    Newly compiled objects each call (a few milliseconds); see `shared_controllers`.
    """
    return {key: Controller.from_spec(getattr(cfg, key), cfg.resolution)
            for key in CONTROLLER_KEYS}


def shared_controllers(cfg: FuzzyConfig) -> dict[str, Controller]:
    """Like `controllers_from_config`, but compiled once per distinct configuration.

    Compiling costs as much as a short run, so the planners share compiled controllers
    between runs. Their arrays are read-only; do not change their `spec` either.
    """
    return dict(_compiled(cfg.model_dump_json(by_alias=True)))


def shared_evaluators(cfg: FuzzyConfig) -> dict[str, Controller | TableController]:
    """What the planner evaluates, keyed "eta" and "k_v_rep": the shared controllers, or
    with ``evaluation: table`` their lookup tables (built once per configuration)."""
    if cfg.evaluation == "exact":
        return shared_controllers(cfg)
    return dict(_tables(cfg.model_dump_json(by_alias=True)))


@lru_cache(maxsize=8)
def _tables(cfg_json: str) -> tuple[tuple[str, TableController], ...]:
    size = tuple(json.loads(cfg_json)["table_size"])
    return tuple((key, TableController(ctl, size))  # type: ignore[arg-type]
                 for key, ctl in _compiled(cfg_json))


@lru_cache(maxsize=64)
def _compiled(cfg_json: str) -> tuple[tuple[str, Controller], ...]:
    data = json.loads(cfg_json)
    return tuple((key, Controller.from_spec(FuzzySystem.model_validate(data[key]),
                                            data["resolution"])) for key in CONTROLLER_KEYS)


def paper_controllers() -> dict[str, Controller]:
    """The paper's controllers: "eta" (d, θ) → η, Table 1; "k_v_rep" (ΔV, θ) → K'_v, Table 2.

    Newly compiled each call, so callers may do as they like with them.
    """
    data = _paper_data()
    return {key: Controller.from_spec(FuzzySystem.model_validate(data[key]), data["resolution"])
            for key in CONTROLLER_KEYS}
