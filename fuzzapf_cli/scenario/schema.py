"""The scenario schema (pydantic v2): the single source of truth for what a file may contain."""

from __future__ import annotations

import re
from collections.abc import Sequence
from typing import Annotated, Any, Literal

import numpy as np
from pydantic import (
    BaseModel,
    ConfigDict,
    Field,
    PrivateAttr,
    field_validator,
    model_validator,
)

from .. import geometry
from ..fuzzy import (
    FuzzyConfig,
    paper_fuzzy,
)
from ..kinematics import KinematicsConfig, PointConfig
from .base import (
    OUTCOMES,
    Int,
    Model,
    NonNegative,
    Num,
    Outcome,
    PlannerName,
    Positive,
    Vec2,
    registered_planners,
)
from .defaults import DEFAULTS
from .problems import Located
from .readings import (
    DEFAULT_READING,
    READINGS,
    GoalFactor,
    Reading,
    ThetaReference,
    VelocityRepulsion,
)


class Units(Model):
    meters_per_unit: Positive = Field(
        DEFAULTS["units"]["meters_per_unit"], description="Length of one scenario unit in metres."
    )


#: Longest run a log can hold: its times are integer nanoseconds below 2^63.
MAX_SIM_SECONDS = 9.2e9


class Sim(Model):
    dt: Annotated[float, Field(strict=True, allow_inf_nan=False, ge=1e-6)] = Field(
        DEFAULTS["sim"]["dt"], description="Time step in seconds (at least 1e-6).")
    max_steps: Annotated[Int, Field(gt=0, le=100_000_000)] = Field(
        DEFAULTS["sim"]["max_steps"], description="Steps before the run ends as `timeout`."
    )
    seed: Int = Field(
        DEFAULTS["sim"]["seed"], description="Seed for anything random in the run."
    )

    @model_validator(mode="after")
    def _fits_the_log_clock(self) -> Sim:
        # logs stamp messages in integer nanoseconds (MCAP): at most 2^63 ns ≈ 292 years
        if self.dt * self.max_steps > MAX_SIM_SECONDS:
            raise Located([(("dt",), f"dt × max_steps = {self.dt * self.max_steps:.3g} s is "
                            f"longer than a log can stamp ({MAX_SIM_SECONDS:.3g} s of "
                            "nanoseconds in 64 bits); use a smaller dt or max_steps")])
        return self


class Robot(Model):
    start: Vec2 = Field(description="Start position [x, y], scenario units.")
    velocity: Vec2 = Field((0.0, 0.0), description="Initial velocity [vx, vy], units/s.")
    radius: Positive = Field(0.5, description="Body radius, scenario units.")
    speed: Positive | None = Field(
        None,
        description="Cruise speed, units/s. Default: |velocity|, else max_speed, else 1.",
    )
    max_speed: Positive | None = Field(None, description="Speed limit, units/s.")
    max_accel: Positive | None = Field(None, description="Acceleration limit, units/s².")
    kinematics: KinematicsConfig = Field(
        default_factory=PointConfig,
        description="Kinematic model: point (the paper's holonomic point, the default) or "
        "diff_drive (a unicycle with speed, turn-rate and acceleration limits; "
        "docs/model.md, \"Kinematics\").")

    @model_validator(mode="after")
    def _one_accel_limit(self) -> Robot:
        if self.kinematics.model != "point" and self.max_accel is not None:
            raise Located([(("max_accel",), "is the point robot's limit; a "
                            f"{self.kinematics.model} robot takes kinematics.max_accel")])
        return self


class Goal(Model):
    position: Vec2 = Field(description="Initial goal (target) position [x, y].")
    velocity: Vec2 = Field((0.0, 0.0), description="Target velocity [vx, vy], units/s.")
    acceleration: Vec2 = Field(
        (0.0, 0.0), description="Constant target acceleration [ax, ay], units/s².")
    tolerance: Positive = Field(0.5, description="Reached when the robot centre is this close.")


class ScheduleEntry(Model):
    t: NonNegative = Field(description="Time (s) from which this velocity applies.")
    velocity: Vec2


class Rectangle(Model):
    center: Vec2 = Field(description="Centre [x, y], scenario units.")
    size: tuple[Positive, Positive] = Field(description="[width, height] before rotation.")
    angle: Num = Field(0.0, description="Rotation about the centre, radians, counter-clockwise.")


class MapRef(Model):
    """A ROS map_server occupancy-grid map used as static obstacles (docs/model.md, "Maps")."""

    yaml: str = Field(description="The map.yaml, relative to the scenario file.")
    influence: Positive = Field(5.0, description="rho_0 of the map's walls, from their faces.")
    unknown: Literal["occupied", "free"] = Field(
        "occupied", description="What unknown cells (and the world beyond the map) are.")

    @field_validator("yaml")
    @classmethod
    def _names_a_file(cls, v: str) -> str:
        if not v.strip():
            raise ValueError("must name a map.yaml file")
        return v


#: The obstacle keys that give a body other than a disc, and whether the outline is closed.
SHAPE_KEYS: dict[str, bool] = {"segment": False, "polyline": False, "polygon": True,
                               "rectangle": True}


class Obstacle(Model):
    name: str | None = Field(None, description="Label used in reports and logs.")
    position: Vec2 | None = Field(
        None, description="Disc: initial centre [x, y]. Other shapes: the reference point "
        "their motion is reported for (default: the mean of their vertices).")
    segment: tuple[Vec2, Vec2] | None = Field(
        None, description="A wall from [x1, y1] to [x2, y2] (initial position).")
    polyline: Annotated[list[Vec2], Field(min_length=2)] | None = Field(
        None, description="Connected walls through the points [[x, y], ...].")
    polygon: Annotated[list[Vec2], Field(min_length=3)] | None = Field(
        None, description="A solid polygon (convex or concave) with these vertices in order.")
    rectangle: Rectangle | None = Field(None, description="A solid rotated rectangle.")
    velocity: Vec2 = Field((0.0, 0.0), description="Velocity [vx, vy] until a schedule entry.")
    velocity_schedule: list[ScheduleEntry] = Field(
        default_factory=list,
        description="Piecewise-constant velocity: from each entry's t on, its velocity "
        "(with an acceleration, the velocity changes on from there).",
    )
    acceleration: Vec2 = Field(
        (0.0, 0.0), description="Constant acceleration [ax, ay], units/s² (the velocity "
        "changes by it continuously; docs/model.md, \"Acceleration\").")
    radius: Positive | None = Field(
        None, description="Disc radius, scenario units (discs only; default 0.5).")
    influence: Positive = Field(5.0, description="rho_0, measured from the obstacle surface.")
    map: MapRef | None = Field(
        None, description="An occupancy-grid map (the scenario's top-level `map` is this).")
    _body: Any = PrivateAttr(None)  # a map's geometry.Grid, attached by the loader
    _map_files: Any = PrivateAttr(None)  # and the rosmap.MapFiles it was read from

    @property
    def kind(self) -> str:
        """The registered shape kind of this body: disc, polygon (every straight-edged
        spelling) or map."""
        if self.map is not None:
            return "map"
        return "polygon" if self.outline() is not None else "disc"

    def outline(self) -> tuple[np.ndarray, bool] | None:
        """Vertices (n, 2) at t = 0 in world coordinates and whether they close, for the
        straight-edged spellings; None for a disc or a map."""
        for key, closed in SHAPE_KEYS.items():
            value = getattr(self, key)
            if value is None:
                continue
            if key == "rectangle":
                return geometry.polygon.rectangle_vertices(value.center, value.size,
                                                           value.angle), True
            return np.asarray(value, dtype=np.float64), closed
        return None

    def shape(self) -> geometry.Shape:
        """This obstacle's body (`geometry`), around its reference point `position`."""
        if self.map is not None:
            body = self._body
            if body is None:
                raise ValueError("the map of this obstacle is not loaded; load scenarios with "
                                 "load_scenario / parse_scenario")
            return body
        out = self.outline()
        if out is None:
            return geometry.Disc(self.radius)
        v, closed = out
        return geometry.Polygon.from_vertices(v - np.asarray(self.position), closed)

    @model_validator(mode="after")
    def _one_body(self) -> Obstacle:
        given = [k for k in (*SHAPE_KEYS, "map") if getattr(self, k) is not None]
        if len(given) > 1:
            raise Located([((given[1],), f"an obstacle has one body; {given[0]} and "
                            f"{given[1]} are both given")])
        if given and self.radius is not None:
            raise Located([(("radius",), f"radius is for discs; a {given[0]} has its own "
                            "extent")])
        if not given and self.position is None:
            raise Located([(("position",), "required key is missing (a disc needs its "
                            "centre; or give segment, polyline, polygon or rectangle)")])
        if not given and self.radius is None:
            object.__setattr__(self, "radius", 0.5)
        out = self.outline()
        if out is not None:
            v, closed = out
            key = given[0]
            if closed and _on_one_line(v):
                raise Located([((key,), "the polygon has no area (its vertices are on one "
                                "line); use polyline for walls")])
            if not closed and np.all(np.hypot(*np.diff(v, axis=0).T) == 0.0):
                raise Located([((key,), "all points coincide; a wall needs length")])
            if self.position is None:  # the reference point: the mean of the vertices
                c = v.mean(axis=0)
                object.__setattr__(self, "position", (float(c[0]), float(c[1])))
        elif self.map is not None:
            self._static_map()
        return self

    def _static_map(self) -> None:
        """A map stands where its map.yaml's origin puts it and does not move (the field is
        computed once); its influence may be given on the obstacle or in `map`, not both
        differently (the obstacle's `influence` is the one the planners read)."""
        assert self.map is not None
        moving = [k for k in ("velocity", "acceleration") if getattr(self, k) != (0.0, 0.0)]
        if self.velocity_schedule:
            moving.append("velocity_schedule")
        if moving:
            raise Located([((moving[0],), "a map is static: its walls stand where its "
                            "map.yaml's origin puts them")])
        if self.position not in (None, (0.0, 0.0)):
            raise Located([(("position",), "a map is placed by its map.yaml's origin; leave "
                            "position out")])
        object.__setattr__(self, "position", (0.0, 0.0))
        if "influence" in self.map.model_fields_set:
            if "influence" in self.model_fields_set and self.influence != self.map.influence:
                raise Located([(("influence",), f"is {self.influence:g} here and "
                                f"{self.map.influence:g} in map.influence; give it once")])
            object.__setattr__(self, "influence", self.map.influence)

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


def episode_bodies(episodes: Sequence[Sequence[Obstacle]], every: bool = False
                   ) -> tuple[geometry.Shape, geometry.Shape | None]:
    """The bodies of several episodes' obstacles (the same kinds in the same order in each)
    for advancing them together: one shape with a leading episode dimension (without it for
    one episode), and with `every` also all the episodes' bodies as one shape over E·k (None
    where a kind cannot be combined so: a map per episode).

    The same shapes as `geometry.stack` of each obstacle's `shape()`; discs (a `radius` is set
    exactly for discs: `_one_body`) come straight from one array of their radii, without a
    shape object per obstacle first (a sweep's set-up, docs/model.md "Engine in sweeps"),
    unless a subclass of `Obstacle` gives its own `shape()`."""
    n = len(episodes)
    flat = [o for obs in episodes for o in obs]
    radii = [o.radius for o in flat]
    # (an obstacle class of its own may keep a radius beside its own body: `shape()` it)
    if None not in radii and all(t.shape is Obstacle.shape for t in {type(o) for o in flat}):
        r = np.array(radii, dtype=np.float64)
        # several episodes: the episode axis fastest in memory, the engine's lockstep layout
        return (geometry.Disc(r if n == 1 else np.asfortranarray(r.reshape(n, len(r) // n))),
                geometry.Disc(r) if every else None)
    shapes = [geometry.stack([o.shape() for o in obs]) for obs in episodes]
    flat = None
    if every:
        try:
            flat = geometry.stack(shapes)
        except (NotImplementedError, ValueError, IndexError, TypeError):
            flat = None
    return (shapes[0] if n == 1 else geometry.stack_episodes(shapes)), flat


_ORCA, _DWA = DEFAULTS["planner"]["orca"], DEFAULTS["planner"]["dwa"]


class OrcaConfig(Model):
    """The orca planner's parameters (RVO2; docs/model.md, "ORCA")."""

    time_horizon: Positive = Field(
        _ORCA["time_horizon"], description="Seconds ahead that collisions with agents (the "
        "obstacles) are avoided.")
    time_horizon_obst: Positive = Field(
        _ORCA["time_horizon_obst"], description="The same for static polygon obstacles.")
    neighbor_dist: Positive = Field(
        _ORCA["neighbor_dist"], description="Agents farther than this (centre to centre, "
        "scenario units) are ignored.")
    max_neighbors: Annotated[Int, Field(ge=0)] = Field(
        _ORCA["max_neighbors"], description="At most this many nearest agents give an ORCA "
        "half-plane.")
    safety_margin: NonNegative = Field(
        _ORCA["safety_margin"], description="Added to the robot's radius inside RVO2 (scenario "
        "units): ORCA's reciprocal half-planes converge onto contact with obstacles that do "
        "not react.")


class DwaConfig(Model):
    """The dwa planner's parameters (docs/model.md, "DWA")."""

    heading: NonNegative = Field(_DWA["heading"], description="α, weight of the heading term.")
    clearance: NonNegative = Field(
        _DWA["clearance"], description="β, weight of the clearance term.")
    velocity: NonNegative = Field(_DWA["velocity"], description="γ, weight of the velocity term.")
    clearance_range: Positive = Field(
        _DWA["clearance_range"], description="A predicted gap larger than this (scenario "
        "units) scores as this one: the clearance term is min(gap / range, 1).")
    horizon: Positive = Field(
        _DWA["horizon"], description="Seconds each sampled velocity is held in the prediction.")
    rings: Annotated[Int, Field(ge=1, le=100)] = Field(
        _DWA["rings"], description="Sampled speeds in the dynamic window.")
    headings: Annotated[Int, Field(ge=3, le=3600)] = Field(
        _DWA["headings"], description="Sampled directions per speed.")


class Planner(Model):
    kind: PlannerName = Field(DEFAULTS["planner"]["kind"],
                              description="Planner used by `run`: a registered planner's name.")
    escape: str = Field(
        "none", description="Local-minimum escape when the stuck detector fires: none (the "
        "paper), or a strategy of fuzzapf_cli.escapes (virtual_goal, wall_follow, "
        "random_walk); docs/model.md, 'Escapes'.")

    @field_validator("escape")
    @classmethod
    def _known_escape(cls, v: str) -> str:
        from ..escapes import escape_names

        if v != "none" and v not in escape_names():
            raise ValueError(f"must be one of none, {', '.join(escape_names())}, got {v!r}")
        return v
    xi: Positive = Field(DEFAULTS["planner"]["xi"], description="Attraction gain ξ.")
    eta: Positive = Field(DEFAULTS["planner"]["eta"], description="Fixed repulsion gain η.")
    n: Positive = Field(DEFAULTS["planner"]["n"], description="Goal-distance exponent n.")
    k_v: NonNegative = Field(
        DEFAULTS["planner"]["k_v"], description="Velocity gain K_v (attraction)."
    )
    k_v_rep: NonNegative = Field(
        DEFAULTS["planner"]["k_v_rep"],
        description="Fixed velocity gain K'_v (repulsion, improved).",
    )
    length_unit: Positive = Field(
        DEFAULTS["planner"]["length_unit"],
        description="Metres per length unit of the force laws (sets the balance of attraction "
        "and repulsion; docs/model.md).",
    )
    prediction_horizon: NonNegative = Field(
        0.0, description="Seconds ahead at which the velocity terms (eqs 9, 10; the fuzzy "
        "input ΔV) take an accelerating obstacle's and target's velocity, v + a·horizon; 0 "
        "(the paper): the current velocity. Positions are always the current ones.")
    reading: Reading = Field(
        DEFAULT_READING,
        description="Reading of the paper: a preset of goal_factor, velocity_repulsion and "
        "theta_reference (paper: as printed; robust: the project's measured choices). Each "
        "key given in the file wins over its reading's value; see docs/model.md.",
    )
    velocity_repulsion: VelocityRepulsion = Field(
        READINGS[DEFAULT_READING]["velocity_repulsion"],
        description="Reading of eq (10)'s K'_v(v - v0) term: oriented (both branches, sign "
        "such that obstacles repel), closing (inside rho0, closing speed only) or literal (as "
        "printed). Default: from `reading`.",
    )
    goal_factor: GoalFactor = Field(
        READINGS[DEFAULT_READING]["goal_factor"],
        description="Goal-distance factor of eq (5): rho_g^n (raw) or min(rho_g/rho0, 1)^n "
        "(saturated). Default: from `reading`.",
    )
    theta_reference: ThetaReference = Field(
        READINGS[DEFAULT_READING]["theta_reference"],
        description="Direction the fuzzy inputs theta and dv are measured from: along the "
        "robot's current velocity (heading), or toward the goal. Default: from `reading`.",
    )
    fuzzy: FuzzyConfig = Field(default_factory=paper_fuzzy)
    orca: OrcaConfig = Field(default_factory=OrcaConfig)
    dwa: DwaConfig = Field(default_factory=DwaConfig)

    @model_validator(mode="before")
    @classmethod
    def _reading_preset(cls, data: Any) -> Any:
        """Fill the interpretation keys the data does not give from its reading."""
        if not isinstance(data, dict):
            return data
        preset = READINGS.get(data.get("reading", DEFAULT_READING))
        if preset is None:  # an unknown reading: the field's own error names it
            return data
        return {**preset, **data}


def _escapes() -> tuple[str, ...]:
    from ..escapes import escape_names

    return escape_names()


def _expect_schema(schema: dict[str, Any]) -> None:
    """One optional key per registered planner (the registry is the one list), and their
    escape variants PLANNER+STRATEGY."""
    outcome = {"anyOf": [{"enum": list(OUTCOMES), "type": "string"}, {"type": "null"}],
               "default": None}
    schema["properties"] = {name: dict(outcome) for name in registered_planners()}
    names = "|".join(re.escape(n) for n in registered_planners())
    schema["patternProperties"] = {
        f"^({names})\\+({'|'.join(_escapes())})$": dict(outcome)}
    schema["additionalProperties"] = False


class Expect(BaseModel):
    """Expected outcome per planner (keys: registered planners' names), checked by
    `run --check` and the tests."""

    model_config = ConfigDict(extra="allow", frozen=True, json_schema_extra=_expect_schema)
    __pydantic_extra__: dict[str, Outcome | None] = Field(init=False)

    @model_validator(mode="before")
    @classmethod
    def _registered(cls, data: Any) -> Any:
        if isinstance(data, dict):
            from ..planners.registry import unknown_planner

            bad = [((key,), problem) for key in data
                   if (problem := unknown_planner(str(key))) is not None]
            if bad:
                raise Located(bad)
        return data

    def outcomes(self) -> dict[str, str | None]:
        """Every registered planner's expected outcome (None where the file gives none),
        then the escape variants the file gives (`fuzzy+wall_follow`)."""
        given = self.model_extra or {}
        known = registered_planners()
        return {**{name: given.get(name) for name in known},
                **{k: v for k, v in given.items() if k not in known}}


class Scenario(Model):
    name: str | None = Field(None, description="Defaults to the file stem.")
    description: str = ""
    units: Units = Field(default_factory=Units)
    sim: Sim = Field(default_factory=Sim)
    robot: Robot
    goal: Goal
    obstacles: list[Obstacle] = Field(default_factory=list)
    map: MapRef | None = Field(
        None, description="A ROS map_server map (map.yaml) as static obstacles; it becomes "
        "the last obstacle, named 'map'.")
    planner: Planner = Field(default_factory=Planner)
    expect: Expect = Field(default_factory=Expect)

    @model_validator(mode="after")
    def _one_map(self) -> Scenario:
        maps: list[tuple[str | int, ...]] = [("obstacles", i, "map")
                                             for i, ob in enumerate(self.obstacles)
                                             if ob.map is not None]
        if self.map is not None:
            maps.append(("map",))
        if len(maps) > 1:
            first = "map" if maps[0] == ("map",) else f"obstacles[{maps[0][1]}].map"
            raise Located([(maps[1], f"a scenario has at most one map; {first} is one "
                            "already")])
        return self

    @model_validator(mode="after")
    def _geometry(self) -> Scenario:
        # a map's body exists once its file is read (the loader checks it then)
        problems = body_problems(self, [i for i, ob in enumerate(self.obstacles)
                                        if ob.map is None])
        if problems:
            raise Located(problems)
        return self


def body_problems(scn: Scenario, indices: list[int]) -> list[tuple[tuple[str | int, ...], str]]:
    """Start and goal against the bodies of the obstacles at `indices`: a robot that starts
    touching one, a goal inside one or too close to a static one to be reached."""
    problems: list[tuple[tuple[str | int, ...], str]] = []
    sx, sy = scn.robot.start
    gx, gy = scn.goal.position
    for i in indices:
        ob = scn.obstacles[i]
        ox, oy = ob.position or (0.0, 0.0)
        label = _obstacle_label(i, ob)
        at = f" at ({ox:g}, {oy:g})" if ob.kind == "disc" else ""
        body = ob.shape()
        gap = float(body.clearance(np.array([[sx - ox, sy - oy]]), scn.robot.radius)[0][0])
        if gap <= 0:
            how = f"bodies overlap by {-gap:.3g} units" if gap < 0 else "bodies touch"
            problems.append((("robot", "start"), f"robot starts inside {label}{at}: {how}"))
        # + 0.0: a goal on a closed outline's edge is −0 inside the rule, "0 units" in words
        goal_gap = float(body.clearance(np.array([[gx - ox, gy - oy]]))[0][0]) + 0.0
        static = (ob.velocity == (0.0, 0.0) and not ob.velocity_schedule
                  and ob.acceleration == (0.0, 0.0))
        if goal_gap < 0.0:
            problems.append(
                (("goal", "position"),
                 f"goal lies inside the body of {label}{at}; a goal inside "
                 f"its influence is allowed, inside its body it is unreachable")
            )
        elif (static and scn.goal.velocity == (0.0, 0.0) and scn.goal.acceleration == (0.0, 0.0)
              and goal_gap <= scn.robot.radius - scn.goal.tolerance):
            # reached is distance ≤ tolerance, contact ρ ≤ 0: at the gap r − tol exactly
            # (a goal on a wall with tolerance = radius) the robot reaches it only touching
            problems.append(
                (("goal", "position"),
                 f"goal is {goal_gap:.3g} units from the body of {label}: the robot "
                 f"(radius {scn.robot.radius:g}) cannot get within the tolerance "
                 f"{scn.goal.tolerance:g} without touching it")
            )
    return problems


def _on_one_line(v: np.ndarray) -> bool:
    """Whether the points (n, 2) lie on one straight line, to rounding relative to their
    extent. (Not a zero signed area: a self-crossing outline such as a bowtie has lobes
    of opposite orientation whose signed areas cancel, yet has an inside by the even-odd
    rule.)"""
    rel = v - v[0]
    far = rel[np.argmax(np.hypot(rel[:, 0], rel[:, 1]))]
    length = float(np.hypot(*far))
    if length == 0.0:
        return True
    off = np.abs(far[0] * rel[:, 1] - far[1] * rel[:, 0]) / length  # distance from the line
    return bool(off.max() <= 1e-12 * length)


def _obstacle_label(i: int, ob: Obstacle) -> str:
    return f"obstacles[{i}]" + (f" ({ob.name!r})" if ob.name else "")
