"""What a run gives: the per-step `Record`, the `Metrics`, the `Run` that holds both, and
`SimulationError` (a scenario whose numbers overflow)."""

from __future__ import annotations

from collections.abc import Callable, Mapping
from dataclasses import asdict, dataclass, field, fields
from pathlib import Path
from typing import Any, Protocol

from ..errors import FuzzapfError
from ..scenario import Scenario
from .lanes import FloatArray


@dataclass
class Record:
    """Per-step arrays; row i is time t_i = i·dt. k = number of obstacles.

    Positions/velocities in scenario units (units/s); forces and gains as the planner
    computes them (force-law units of planner.length_unit, docs/model.md); d in metres,
    theta in radians.
    """

    t: FloatArray  # (N,)
    robot: FloatArray  # (N, 2)
    robot_vel: FloatArray  # (N, 2)
    goal: FloatArray  # (N, 2)
    goal_vel: FloatArray  # (N, 2)
    obstacles: FloatArray  # (N, k, 2)
    obstacle_vel: FloatArray  # (N, k, 2)
    f_total: FloatArray  # (N, 2) what moved the robot: a force, or a commanded velocity
    clearance: FloatArray  # (N, k) surface-to-surface distance, scenario units
    # The APF planners' forces and gains, and the fuzzy inputs; None for a planner that
    # does not declare them as channels (the velocity planners).
    f_att: FloatArray | None = None  # (N, 2)
    f_rep: FloatArray | None = None  # (N, k, 2)
    eta: FloatArray | None = None  # (N, k)
    k_v_rep: FloatArray | None = None  # (N, k)
    d: FloatArray | None = None  # (N, k)
    theta: FloatArray | None = None  # (N, k)
    dv: FloatArray | None = None  # (N, k)
    # The potentials at the robot (force-law units; eqs 1, 2/5 of the planner in use), or None
    # for a planner whose forces come from no potential (`Planner.potentials`).
    u_att: FloatArray | None = None  # (N,) U_att
    u_rep: FloatArray | None = None  # (N,) ΣU_rep over the obstacles
    # The robot's heading (rad) for kinematic models that have one (diff_drive), else None.
    heading: FloatArray | None = None  # (N,)
    # the planner's other declared channels (`Planner.channels`), by name, as it computed them
    channels: dict[str, FloatArray] = field(default_factory=dict)

    FIELDS = (
        "t", "robot", "robot_vel", "goal", "goal_vel", "obstacles", "obstacle_vel", "f_att",
        "f_rep", "f_total", "eta", "k_v_rep", "d", "theta", "dv", "clearance", "u_att", "u_rep",
        "heading",
    )

    # fields only some runs have, absent (None) from the others' logs by design: the heading
    # of a kinematic model that has one
    PER_RUN = ("heading",)

    def __len__(self) -> int:
        return len(self.t)

    def arrays(self) -> dict[str, FloatArray]:
        """Every field that holds an array (a planner without potentials has no u_att,
        u_rep; a velocity planner no forces or gains)."""
        return {name: a for name in self.FIELDS if (a := getattr(self, name)) is not None}

    def channel(self, name: str) -> FloatArray | None:
        """A planner channel's array: a Record field of that name, else `channels`."""
        if name in self.FIELDS:
            return getattr(self, name)
        return self.channels.get(name)


@dataclass
class Metrics:
    """A run's summary (docs/model.md, "Metrics"): how it ended (`outcome` and `reason`),
    its length in steps and seconds, and the measures of its path and forces, scenario
    units; None where a measure does not apply (no obstacle, goal not reached, no
    potentials)."""

    outcome: str
    steps: int
    sim_time: float
    path_length: float
    min_clearance: float | None
    collisions: int
    oscillations: int
    time_to_goal: float | None
    mean_force: float
    heading_smoothness: float
    reason: str = ""
    att_dominance: float | None = None

    def to_dict(self) -> dict[str, object]:
        """The fields by name (a log's /summary, the JSON summary's metrics)."""
        return asdict(self)

    @classmethod
    def from_dict(cls, values: Mapping[str, Any]) -> Metrics:
        """The metrics `to_dict` gave (a log's /summary); keys Metrics does not have are
        left out. TypeError names a missing one."""
        names = {f.name for f in fields(cls)}
        return cls(**{k: v for k, v in values.items() if k in names})


class RunSource(Protocol):
    """Where a run was read from (`log.read_log` gives a `log.LogSource`): the file, and the
    scenario as it was logged."""

    path: Path

    def scenario(self) -> Scenario: ...


class _ScenarioOf:
    """`Run.scenario`: the scenario the run was given, or, for a run read from a log (given
    None), its source's scenario parsed on first use and kept. Lazily, so a log whose scenario
    no longer validates can still be diffed and its record read."""

    def __get__(self, run: Run | None, owner: type | None = None) -> Scenario:
        if run is None:
            raise AttributeError("scenario")  # the dataclass field has no default
        scn = run.__dict__.get("_scenario")
        if scn is None:
            if run.source is None:
                raise ValueError("a Run needs a scenario or a source to parse it from")
            scn = run.__dict__["_scenario"] = run.source.scenario()
        return scn

    def __set__(self, run: Run, value: Scenario | None) -> None:
        run.__dict__["_scenario"] = value


@dataclass(eq=False)  # eq would compare numpy arrays: ambiguous
class Run:
    """One run: its scenario, the planner's name (as run: `fuzzy@robust`, `fuzzy+wall_follow`),
    the per-step record (None for a run streamed to a sink: `simulate(..., sink=)`) and the
    metrics. `source`: the log it was read from (`log.read_log`), None for a run simulated
    here; such a run's scenario is parsed from the log when first asked for."""

    scenario: Scenario = _ScenarioOf()  # type: ignore[assignment]
    planner: str
    record: Record | None
    metrics: Metrics
    source: RunSource | None = None

    def __repr__(self) -> str:
        # short (no arrays), and a logged run's scenario is not parsed for it
        scn = self.__dict__.get("_scenario")
        name = scn.name if scn is not None else "<not parsed>"
        rows = "streamed" if self.record is None else f"{len(self.record)} rows"
        source = "" if self.source is None else f", source={str(self.source.path)!r}"
        return (f"Run({name!r}, {self.planner!r}, {rows}, outcome "
                f"{self.metrics.outcome!r}{source})")


class SimulationError(FuzzapfError, ValueError):
    """The scenario cannot be simulated (its numbers overflow): a user error, not a bug."""


def _force_overflow(force: float, step: int, dt: float) -> SimulationError:
    """The error for a force that became non-finite (`force`) at `step`."""
    return SimulationError(
        f"the force became {force} at t = {step * dt:g} s (step {step}): the scenario's gains "
        "or lengths overflow double precision; use smaller values")


Ending = tuple[str, str, float | None]  # outcome, reason, time the goal was reached


RecordSink = Callable[[Record], None]


#: Record fields a planner fills from its channels of the same name
CHANNEL_FIELDS = ("f_att", "f_rep", "eta", "k_v_rep", "d", "theta", "dv")
