"""Episode generation: world i of a sweep is a pure function of (file, seed, i).

Each episode has its own numpy Generator seeded from `SeedSequence(seed, spawn_key=(i,))` (the
i-th child of the sweep's seed sequence), so it does not depend on how many workers draw
episodes or in which order. A world whose bodies overlap at the start, or whose goal lies in an
obstacle (or that a grid point makes invalid), is redrawn from the same generator; the redraws
are counted per reason.
"""

from __future__ import annotations

import copy
import hashlib
import json
import math
from dataclasses import dataclass, field
from functools import cached_property
from pathlib import Path
from typing import Any

import numpy as np
from pydantic import ValidationError

from ..randomized import KINDS
from ..scenario import (
    READINGS,
    Located,
    Planner,
    Scenario,
    ScenarioError,
    Sim,
    Units,
    load_scenario,
    resolve_scenario,
    with_maps,
)
from ..scenario.problems import fmt_loc
from .spec import SweepSpec, located, parse_sweep, read_text

#: sections validated once per grid point (unless a key inside them is drawn per episode)
_SECTIONS = {"planner": Planner, "sim": Sim, "units": Units}
REASONS = ("overlap", "goal_in_obstacle", "invalid")


class DrawError(ValueError):
    """No valid world within the sweep's redraw limit."""


@dataclass
class Episode:
    """One drawn world (before grid values are applied) and what was drawn for it."""

    index: int
    data: dict[str, Any]  # robot, goal, obstacles (+ any drawn section keys)
    drawn: dict[str, Any]  # column name -> value
    redraws: dict[str, int] = field(default_factory=dict)
    scenarios: dict[int, Scenario] = field(default_factory=dict, repr=False)  # per grid point


def set_path(data: dict[str, Any], path: str, value: Any) -> None:
    """Set the dotted `path` in `data`, copying each nested mapping on the way (never the
    caller's: the base and the drawn worlds are shared, not deep-copied, for speed)."""
    parts = path.split(".")
    node = data
    for p in parts[:-1]:
        child = node.get(p)
        node[p] = {**child} if isinstance(child, dict) else {}
        node = node[p]
    node[parts[-1]] = value


def set_grid_value(data: dict[str, Any], path: str, value: Any) -> None:
    """`set_path` for a grid value. `planner.reading` also sets the keys of that reading: the
    base is a resolved scenario, with every key its own reading gave it written out, and
    those would otherwise win over the grid's reading (as `fuzzy@robust` does on the command
    line; docs/model.md, "Readings")."""
    set_path(data, path, value)
    if path == "planner.reading" and value in READINGS:
        for key, v in READINGS[value].items():
            set_path(data, f"planner.{key}", v)


def _columns(key: str, value: Any) -> dict[str, Any]:
    """Table columns of a drawn or grid value: a number as is, a pair as KEY[0], KEY[1]."""
    if isinstance(value, list | tuple):
        return {f"{key}[{j}]": float(v) for j, v in enumerate(value)}
    # numbers as floats, so a table read back from CSV has the same types
    return {key: float(value) if isinstance(value, int) and not isinstance(value, bool)
            else value}


@dataclass
class Plan:
    """A loaded sweep ready to draw from: the spec, its source text and the base scenario.

    Picklable and small, so it is what workers (processes or Dask) receive.
    """

    spec: SweepSpec
    path: str
    text: str
    base: dict[str, Any]  # the base scenario as plain data (defaults filled in), or {}

    @classmethod
    def load(cls, path: str | Path) -> Plan:
        p = Path(path)
        text = read_text(p)
        spec = parse_sweep(text, str(p), stem=p.stem)
        base: dict[str, Any] = {}
        if spec.base is not None:
            ref = spec.base
            rel = p.parent / ref
            try:
                target = rel if (rel.exists() or "/" in ref
                                 or ref.endswith((".yaml", ".yml"))) else resolve_scenario(ref)
            except ScenarioError as exc:
                raise located(str(p), text, ("base",), str(exc.problems[0].message)) from None
            try:
                base = load_scenario(target).model_dump(mode="json")
            except ScenarioError as exc:
                first = exc.problems[0]
                if not Path(target).exists() or first.line is None:  # not a readable file
                    where = "" if first.path in ref else f"{first.path}: "
                    raise located(str(p), text, ("base",), where + first.message) from None
                raise
        plan = cls(spec, str(p), text, base)
        plan._check_grid()
        return plan

    @property
    def name(self) -> str:
        return self.spec.name or "sweep"

    @cached_property
    def sweep_id(self) -> str:
        """A short hash of the sweep file and base: results of another file are not resumed.
        Hashed once (every row carries it; with a base scenario it took ~0.25 ms a row)."""
        h = hashlib.sha256(self.text.encode())
        h.update(json.dumps(self.base, sort_keys=True).encode())
        return h.hexdigest()[:12]

    @property
    def drawn_sections(self) -> set[str]:
        return {k.split(".")[0] for k in self.spec.random if k != "obstacles"} & set(_SECTIONS)

    def _section_data(self, g: int) -> dict[str, Any]:
        data = {k: copy.deepcopy(self.base.get(k, {})) for k in _SECTIONS}
        for key, value in self.spec.grid_points[g].items():
            if key.split(".")[0] in _SECTIONS:
                set_grid_value(data, key, value)
        return data

    def _check_grid(self) -> None:
        """Each grid point's sections must validate (located at the grid's values)."""
        self._sections: dict[int, dict[str, Any]] = {}
        for g in range(len(self.spec.grid_points)):
            data = self._section_data(g)
            for name, model in _SECTIONS.items():
                if name in self.drawn_sections:
                    continue
                try:
                    data[name] = model.model_validate(data[name])
                except ValidationError as exc:
                    point = self.spec.grid_points[g]
                    e = exc.errors()[0]
                    msg = str(e["msg"]).removeprefix("Value error, ")
                    at = ".".join(map(str, (name, *e["loc"])))
                    if at in point:  # one grid value's own problem: at that value
                        j = self.spec.grid[at].index(point[at])
                        raise located(self.path, self.text, ("grid", at, j), msg) from None
                    key = next((k for k in point if k.startswith(name + ".")), None)
                    loc: tuple[str | int, ...] = ("grid", key) if key else ("base",)
                    raise located(self.path, self.text, loc,
                                  f"at grid point {point}: {at}: {msg}") from None
            self._sections[g] = data

    def sections(self, g: int) -> dict[str, Any]:
        if not hasattr(self, "_sections"):
            self._check_grid()
        return self._sections[g]

    # ----------------------------------------------------------------------- drawing

    def rng(self, i: int) -> np.random.Generator:
        return np.random.default_rng(np.random.SeedSequence(self.spec.seed, spawn_key=(i,)))

    def episode(self, i: int) -> Episode:
        """Episode i: drawn from its own generator, redrawn until valid at every grid point."""
        spec = self.spec
        rng = self.rng(i)
        redraws = dict.fromkeys(REASONS, 0)
        last = ""
        # a base's map stays whatever else is drawn (kinds' worlds, random.obstacles)
        maps = [o for o in self.base.get("obstacles", []) if o.get("map")]
        for _ in range(spec.redraw_limit):
            data = {k: self.base[k] for k in ("robot", "goal", "obstacles") if k in self.base}
            drawn: dict[str, Any] = {}
            if spec.kinds:
                kind = spec.kinds[i % len(spec.kinds)]
                world = KINDS[kind](rng)
                for k in ("robot", "goal"):
                    data[k] = {**data.get(k, {}), **world[k]}
                data["obstacles"] = world["obstacles"]
                drawn["kind"] = kind
            for key, rule in spec.random.items():
                if key == "obstacles":
                    drawn_obs = _draw_obstacles(rng, rule)
                    data["obstacles"] = (data["obstacles"] if spec.kinds else []) + drawn_obs
                    drawn["obstacles.count"] = len(drawn_obs)
                    drawn["obstacles"] = drawn_obs  # a JSON text once the world is kept
                    continue
                lo, hi = rule
                if isinstance(lo, list):
                    value: Any = [float(rng.uniform(a, b)) for a, b in zip(lo, hi, strict=True)]
                elif key in spec.integer_draws:
                    value = int(rng.integers(lo, hi + 1))
                else:
                    value = float(rng.uniform(lo, hi))
                set_path(data, key, value)
                drawn.update(_columns(key, value))
            data.setdefault("obstacles", [])
            if maps:  # the world the obstacles are drawn into: kept, last, as loaded
                data["obstacles"] = [o for o in data["obstacles"] if not o.get("map")] + maps
            reason = _world_problem(data)
            if reason is None:
                ep = Episode(i, data, drawn, redraws)
                try:
                    for g in range(len(spec.grid_points)):
                        ep.scenarios[g] = self._build(ep, g)
                except ValueError as exc:
                    reason = "invalid"
                    last = _why(exc) + (f" (grid point {spec.grid_points[g]})"
                                        if len(spec.grid_points) > 1 else "")
                else:
                    reason = "overlap" if _discs_overlap_bodies(ep.scenarios[0]) else None
                if reason is None:
                    if "obstacles" in drawn:
                        drawn["obstacles"] = json.dumps(
                            [[o["position"][0], o["position"][1], o["velocity"][0],
                              o["velocity"][1], o["radius"], o["influence"]]
                             for o in drawn["obstacles"]])
                    return ep
            redraws[reason] += 1
        why = f"; the last invalid one: {last}" if redraws["invalid"] else ""
        raise DrawError(f"episode {i}: no valid world in {spec.redraw_limit} draws "
                        f"({', '.join(f'{k}: {v}' for k, v in redraws.items() if v)}{why}); "
                        "widen the ranges or lower obstacles.count")

    def scenario(self, ep: Episode, g: int) -> Scenario:
        """The scenario of episode `ep` at grid point g (planner.kind: the base's)."""
        return ep.scenarios[g] if g in ep.scenarios else self._build(ep, g)

    def _build(self, ep: Episode, g: int) -> Scenario:
        data: dict[str, Any] = {**self.sections(g)}
        for name in self.drawn_sections:  # drawn per episode: validate per episode
            data[name] = _merged(self.base.get(name, {}), ep.data.get(name, {}))
        data.update({k: ep.data[k] for k in ("robot", "goal", "obstacles")})
        for key, value in self.spec.grid_points[g].items():
            if key.split(".")[0] not in _SECTIONS or key.split(".")[0] in self.drawn_sections:
                set_grid_value(data, key, value)
        sim = data["sim"]
        seed = int(np.random.SeedSequence(self.spec.seed, spawn_key=(ep.index,))
                   .generate_state(1)[0])
        data["sim"] = (sim.model_copy(update={"seed": seed}) if isinstance(sim, Sim)
                       else {**sim, "seed": seed})
        data["name"] = f"{self.name}-ep{ep.index}" + (f"-g{g}" if len(self.spec.grid_points) > 1
                                                      else "")
        data["description"] = (f"Episode {ep.index} of sweep {self.name} (seed "
                               f"{self.spec.seed}), grid point {self.spec.grid_points[g]}")
        # a map's body is read by the loader, not by validation (the base's paths are absolute)
        return with_maps(Scenario.model_validate(data))

    def grid_columns(self, g: int) -> dict[str, Any]:
        out: dict[str, Any] = {}
        for key, value in self.spec.grid_points[g].items():
            out.update(_columns(key, value))
        return out


def _discs_overlap_bodies(scn: Scenario) -> bool:
    """Whether a disc touches or overlaps a body of another kind (a polygon, a wall, a map)
    at the start; discs among themselves are `_world_problem`'s."""
    discs = [o for o in scn.obstacles if o.kind == "disc"]
    others = [o for o in scn.obstacles if o.kind != "disc"]
    if not discs or not others:
        return False
    centres = np.array([o.position for o in discs], dtype=float)
    radii = np.array([o.radius for o in discs], dtype=float)
    for o in others:
        rho = o.shape().clearance(centres - np.asarray(o.position or (0.0, 0.0)))[0]
        if (rho <= radii).any():
            return True
    return False


def _why(exc: ValueError) -> str:
    """The first problem of a world the scenario refused, as `field: message`."""
    if isinstance(exc, ValidationError):
        e = exc.errors()[0]
        ctx = (e.get("ctx") or {}).get("error")
        loc, msg = ctx.problems[0] if isinstance(ctx, Located) else ((), e["msg"])
        where = fmt_loc((*e["loc"], *loc))
        return f"{where}: {msg}" if where else str(msg).removeprefix("Value error, ")
    if isinstance(exc, ScenarioError):
        p = exc.problems[0]
        return f"{p.field}: {p.message}" if p.field else p.message
    return str(exc)


def _merged(base: dict[str, Any], over: dict[str, Any]) -> dict[str, Any]:
    out = {**base}
    for k, v in over.items():
        out[k] = _merged(base[k], v) if isinstance(v, dict) and isinstance(base.get(k),
                                                                           dict) else v
    return out


def _uniform(rng: np.random.Generator, r: tuple[float, float]) -> float:
    return float(rng.uniform(r[0], r[1])) if r[0] != r[1] else float(r[0])


def _draw_obstacles(rng: np.random.Generator, rule: Any) -> list[dict[str, Any]]:
    lo, hi = rule.range("count")
    n = int(rng.integers(lo, hi + 1))
    (x0, y0), (x1, y1) = rule.region
    out = []
    for _ in range(n):
        pos = [float(rng.uniform(x0, x1)), float(rng.uniform(y0, y1))]
        radius = _uniform(rng, rule.range("radius"))
        speed = _uniform(rng, rule.range("speed"))
        heading = float(rng.uniform(-math.pi, math.pi))
        out.append({"position": pos, "velocity": [speed * math.cos(heading),
                                                  speed * math.sin(heading)],
                    "radius": radius, "influence": _uniform(rng, rule.range("influence"))})
    return out


def _world_problem(data: dict[str, Any]) -> str | None:
    """Why a drawn world must be redrawn: bodies overlapping at the start (robot and an
    obstacle, or two obstacles), or the goal inside an obstacle's body; else None."""
    robot = data.get("robot", {})
    goal = data.get("goal", {})
    # discs only: walls, polygons and maps are checked by the scenario schema itself
    shapes = {"segment", "polyline", "polygon", "rectangle", "map"}
    obs = [o for o in data["obstacles"] if "position" in o and not shapes & set(o)]
    if not obs or "start" not in robot or "position" not in goal:
        return None
    pos = np.array([o["position"] for o in obs], dtype=float)
    rad = np.array([o.get("radius", 0.5) for o in obs], dtype=float)
    start = np.asarray(robot["start"], dtype=float)
    if (np.hypot(*(pos - start).T) <= rad + robot.get("radius", 0.5)).any():
        return "overlap"
    if len(obs) > 1:
        gap = np.hypot(pos[:, None, 0] - pos[None, :, 0], pos[:, None, 1] - pos[None, :, 1])
        touch = gap <= rad[:, None] + rad[None, :]
        np.fill_diagonal(touch, False)
        if touch.any():
            return "overlap"
    if (np.hypot(*(pos - np.asarray(goal["position"], dtype=float)).T) <= rad).any():
        return "goal_in_obstacle"
    return None
