"""What every planner provides, and what it is given.

A planner maps the world as the robot sees it (`World`, lengths in force-law units of
`planner.length_unit` metres, per second for velocities) to the command the engine moves the
robot along (`Forces.total`) and the per-step quantities it wants recorded (its `channels`).
All arrays broadcast over leading dimensions, so many episodes (or grid points of a field
plot) are evaluated in one call.
"""

from __future__ import annotations

from collections.abc import Mapping
from dataclasses import dataclass
from typing import TYPE_CHECKING, ClassVar, Literal

import numpy as np
from numpy.typing import NDArray

from ..geometry import Shape
from ..kinematics import Drive

if TYPE_CHECKING:
    from ..scenario import Planner as PlannerConfig

FloatArray = NDArray[np.float64]


@dataclass(frozen=True, slots=True)
class Motion:
    """What the robot may do, for planners that command its velocity (`Planner.commands`):
    force-law units, a float per quantity for one episode, (E,) arrays for several. dt the
    step (s), `speed` the cruise speed, `max_speed` its cap (inf where none), `accel` the
    acceleration limit (None: none), `m` force-law lengths per scenario unit (to convert a
    planner's own parameters, which are in scenario units)."""

    dt: float
    speed: float | FloatArray
    max_speed: float | FloatArray
    accel: float | FloatArray | None
    m: float | FloatArray


@dataclass(slots=True)
class World:
    """Robot, goal and obstacles at one instant, in force-law length units (and per second).

    Read-only by convention (not frozen: the engine builds one per step, and a frozen
    dataclass costs more to build; benchmarks/engine_bench.py). Shapes: x, v, goal, v_goal
    (..., 2); obs_pos, obs_vel (..., k, 2) (each obstacle's reference point and velocity);
    shape: the obstacles' bodies (`geometry.Shape` over k); rho0 (k,) or (..., k);
    robot_radius a scalar or (...,); motion: the robot's limits (the engine always gives
    them; None in a world built for a field plot or by hand).
    """

    x: FloatArray
    v: FloatArray
    goal: FloatArray
    v_goal: FloatArray
    obs_pos: FloatArray
    obs_vel: FloatArray
    shape: Shape
    rho0: FloatArray
    robot_radius: float | FloatArray
    # The robot's kinematic model (name, limits(), heading, lin, omega over the engine's
    # episodes), for planners that plan in its commands; None outside the engine's loop.
    drive: Drive | None = None
    # the robot's limits for planners that command its velocity (`Motion`)
    motion: Motion | None = None
    # A record's world (rows = one episode's steps): that episode's index among the run's
    # scenarios, as `Drive.episodes` gives it for each row of a step's world; None elsewhere.
    episode: int | None = None
    # A step's world: False when no record will ask for this step again (the engine's
    # metrics-only runs), so a planner need not keep what it decided for one.
    recorded: bool = True

    def clearance(self) -> tuple[FloatArray, FloatArray]:
        """ρ (..., k), the robot-to-body surface distance, and ∂ρ/∂X (..., k, 2)."""
        return self.shape.distance(self.x[..., None, :] - self.obs_pos, self.robot_radius)

    def state_keys(self) -> list[bytes]:
        """The bytes of each row's state (robot, its velocity, goal, obstacles, their
        velocities; one row without a leading row axis): the same for a step's world during
        a run and for that step's row of the record, so planners key what they decided by
        them."""
        arrays = ((self.x, 1), (self.v, 1), (self.goal, 1), (self.obs_pos, 2),
                  (self.obs_vel, 2))
        if self.x.ndim == 1:  # one row (the hot path of one episode: no broadcasting)
            return [np.concatenate([a.ravel() for a, _ in arrays]).tobytes()]
        n = len(self.x)
        flat = np.concatenate([a.reshape(n, -1) if a.ndim > tail else
                               np.broadcast_to(a, (n, *a.shape)).reshape(n, -1)
                               for a, tail in arrays], axis=1)
        return list(map(bytes, flat))


@dataclass(frozen=True, slots=True)
class Channel:
    """A named quantity a planner records per step: one value (or 2-vector) per step, or
    one per obstacle. The log writes it to `topic` under `key`: a Record field's are the log
    layout's (`log.FIELD_TOPICS`: the APF forces on /forces, gains and fuzzy inputs on
    /fuzzy), a planner's own channels go on /planner and come back in `Record.channels`
    (tests/test_log.py holds both). The plot and the report show the channels whose
    `panel` / `trace` is set, labelled `label`."""

    name: str
    per: Literal["step", "obstacle"]
    vector: bool = False
    topic: str = "/planner"
    key: str = ""
    label: str = ""
    unit: str = ""
    panel: bool = False  # a per-obstacle plot panel (the `gains` panels of APF planners)
    trace: Literal["mean", "max", "min"] | None = None  # a report sparkline, reduced so

    @property
    def json_key(self) -> str:
        return self.key or self.name

    def shape(self, k: int) -> tuple[int, ...]:
        """Per-step shape of the array: (), (2,), (k,) or (k, 2)."""
        return ((k,) if self.per == "obstacle" else ()) + ((2,) if self.vector else ())


@dataclass(frozen=True, slots=True)
class Forces:
    """What a planner computes at a world: the resultant `total` (..., 2) the robot moves
    along, ρ (..., k) (surface distance, force-law units) and its declared channels."""

    total: FloatArray
    rho: FloatArray
    channels: Mapping[str, FloatArray]

    def __getattr__(self, name: str) -> FloatArray:
        try:
            return self.channels[name]
        except KeyError:
            raise AttributeError(name) from None


class Planner:
    """Base of every planner. Subclasses set `channels` and `parameters`, and implement
    `forces` (everything, for the record and plots) and `resultant` (the engine's hot path:
    the same total, nothing else)."""

    name: ClassVar[str] = "base"
    #: per-step quantities this planner records (Record fields beside the engine's own)
    channels: ClassVar[tuple[Channel, ...]] = ()
    #: the `planner:` keys of a scenario this planner reads (shown by the report)
    parameters: ClassVar[tuple[str, ...]] = ()
    #: the planner's colour in plots (matplotlib colour), None: the plot picks one
    colour: ClassVar[str | None] = None
    #: what `Forces.total` is: "direction" — a force the robot moves along at its cruise
    #: speed (the APF planners); "velocity" — the velocity (force-law units per second) the
    #: robot is commanded, which the engine limits only by max_accel and max_speed
    commands: ClassVar[Literal["direction", "velocity"]] = "direction"
    #: whether the planner takes `planner.prediction_horizon` H: True, the engine gives it
    #: each accelerating body's velocity H seconds on, v + a·H (the APF planners' velocity
    #: terms); False, the current velocities (the baselines, whose own models predict from
    #: them: docs/model.md, "Baseline planners")
    predicts: ClassVar[bool] = True

    def __init__(self, cfg: PlannerConfig) -> None:
        self.cfg = cfg

    @property
    def batch_invariant(self) -> bool:
        """True when an episode's forces do not depend on which other episodes share its
        lockstep batch, bit for bit: then `engine.simulate_lockstep` gives each episode exactly
        its `simulate` run, and sweeps may use it (docs/model.md, "Sweeps"). False unless a
        planner says otherwise."""
        return False

    def forces(self, w: World) -> Forces:
        raise NotImplementedError

    def resultant(self, w: World) -> tuple[FloatArray, FloatArray, FloatArray, bool]:
        """(F_total, F_ref, ρ, acted) at `w`: F_ref is the force the stall detector compares
        F_total with (|F_total| ≤ 1e-3 |F_ref| means the forces cancel; APF: F_att), and
        `acted` False promises F_total == F_ref (then the forces cannot cancel)."""
        f = self.forces(w)
        return f.total, f.total, f.rho, False

    #: what `potential` shows, for the plot's colour bar
    potential_label: ClassVar[str] = "U_att + ΣU_rep"

    def potentials(self, w: World, f: Forces) -> tuple[FloatArray, FloatArray] | None:
        """(U_att (...,), U_rep (..., k)): the potentials behind the forces `f` at `w`
        (force-law units), or None for a planner whose forces come from no potential. The
        record keeps them per step (`u_att`, `u_rep`), the plot draws their sum."""
        return None

    def potential(self, w: World, f: Forces) -> tuple[FloatArray, str] | None:
        """The scalar field the planner descends, (...,), and what it is, for `plot --field`;
        None when the planner has none (the plot then shows |F_total|)."""
        u = self.potentials(w, f)
        return None if u is None else (u[0] + u[1].sum(axis=-1), self.potential_label)

    def parameter_values(self) -> dict[str, object]:
        """The values of `parameters` in this planner's config."""
        return {p: getattr(self.cfg, p) for p in self.parameters}

    def channel(self, name: str) -> Channel:
        return next(c for c in self.channels if c.name == name)

    @classmethod
    def records_forces(cls) -> bool:
        """Whether the planner records the forces it sums, `f_att` and `f_rep` among its
        channels (the APF planners): then the plot's forces panel and a GIF's arrows show
        F_att, ΣF_rep and F_total, and the report traces |F_total|. Otherwise (the planners
        that command a velocity) they show the velocity it commands, its `velocity`
        channel, where it has one."""
        return {"f_att", "f_rep"} <= {c.name for c in cls.channels}
