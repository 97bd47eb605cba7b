"""Time stepping: one state, a step of named phases, the record and the metrics.

`simulate(scenario, planner)` advances the world with a fixed step dt and returns a `Run`:
the per-step `Record` (row i = the world at t_i = i·dt and the forces acting there) and the
`Metrics`. `simulate_lockstep(scenarios, planner)` advances several episodes together through
the same phases: every array of the `State` has a leading episode dimension (one run is one
episode), episodes that end drop out, and each episode's run equals its own `simulate`.

A step reads as its phases (docs/model.md, "Engine"):

    forces → velocity limits → kinematics → swept events → termination → record

Units: the state is kept in force-law lengths (`planner.length_unit` metres), the units the
planners compute in; `_setup` converts the scenarios in, `_finish` converts the record back to
scenario units (forces stay in force-law units). Nothing in between converts.

Termination is exact but not evaluated on every step: each detector has a horizon, the first
step at which it could fire given how fast the bodies can close in (`Episodes.closing`), and
the no-progress detector is brought up to date from the recorded positions when it is due;
steps before every horizon skip the checks (docs/model.md, "Engine").
"""

from __future__ import annotations

import math
from collections.abc import Callable, Mapping, Sequence
from dataclasses import asdict, dataclass, field, fields, replace
from itertools import chain
from operator import attrgetter
from pathlib import Path
from typing import Any, Protocol

import numpy as np
from numpy.typing import NDArray

from . import geometry
from .errors import FuzzapfError
from .escapes import MAX_ENGAGEMENTS, Escape, Sweep, make_escape
from .kinematics import MODELS, Drive, DriveInputs, wrap_angle
from .planners import Motion, Planner, World, make_planner
from .scenario import Obstacle, Scenario, episode_bodies

FloatArray = NDArray[np.float64]
IntArray = NDArray[np.int64]

OSCILLATION_ANGLE = math.pi / 2  # a heading change above this counts as one reversal
STUCK_WINDOW_S = 60.0  # no progress toward the goal for this long means stuck
STUCK_PROGRESS = 0.25  # ... where progress is getting this fraction of a step closer
STALL_FORCE = 1e-3  # |F_total| below this fraction of |F_att| away from the goal: stuck
SAFETY = 1.0 + 1e-9  # horizons assume bodies a little faster than they can be (rounding)


def _lanes(a: FloatArray) -> FloatArray:
    """`a` (E, ...) with the episode axis fastest in memory (Fortran order), for E > 1.

    The lockstep phases reduce over the obstacle axis (the resultant's sum, each episode's
    nearest obstacle) and work on (E, k, 2) arrays: with the episodes contiguous those are
    long vectorized loops, where row-major (E, k, 2) makes numpy loop over rows of 2 or k
    numbers (docs/model.md, "Engine in sweeps").
    Only the memory order changes: every elementwise result is the same, and a sum over
    the obstacles runs in obstacle order either way, as it does for one episode's (k, 2)
    rows. One episode stays row-major, the layout `simulate` evaluates (there a sum over
    the contiguous obstacle axis would be numpy's pairwise sum, not the sequential one)."""
    if a.ndim < 2:
        return a
    return np.asfortranarray(a) if len(a) > 1 else np.ascontiguousarray(a)


def _all_but(n: int, rows: Mapping[int, object]) -> NDArray[np.bool_]:
    """A mask over n episode rows, False at `rows` (the episodes that end at a step)."""
    mask = np.ones(n, dtype=bool)
    if rows:
        mask[np.fromiter(rows, dtype=np.int64, count=len(rows))] = False
    return mask


def _nonzero(flags: NDArray[np.bool_]) -> tuple[IntArray, IntArray]:
    """The (row, column) pairs where an (E, k) mask is set, in any order (in the order of
    memory: for the layout of `_lanes`, one pass over it instead of numpy's row-major walk)."""
    if not flags.flags.f_contiguous:
        return np.nonzero(flags)
    cols, rows = np.divmod(np.flatnonzero(flags.ravel(order="K")), flags.shape[0])
    return rows, cols


def _pairs(a: FloatArray, rows: IntArray, cols: IntArray) -> FloatArray:
    """a[rows, cols] (P, 2) of an (E, k, 2) array: for the layout of `_lanes`, two 1-D takes
    from its memory instead of a 2-D fancy index (the same numbers)."""
    if not a.flags.f_contiguous:
        return a[rows, cols]
    e, k = a.shape[:2]
    flat, at = a.ravel(order="K"), rows + e * cols
    out = np.empty((2, len(at)))
    np.take(flat, at, out=out[0])
    np.take(flat, at + e * k, out=out[1])
    return out.T


def _keep(a: FloatArray, keep: NDArray[np.bool_]) -> FloatArray:
    """a[keep] along the episode axis, in the layout of `_lanes`."""
    if a.ndim < 2:
        return a[keep]
    out = np.compress(keep, a.T, axis=-1).T  # the episode axis stays fastest
    return out if len(out) > 1 else np.ascontiguousarray(out)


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


def cruise_speed(scn: Scenario) -> float:
    """The robot's speed (units/s): `robot.speed`, else |velocity|, else max_speed, capped."""
    r = scn.robot
    s = r.speed or math.hypot(*r.velocity) or r.max_speed or 1.0
    return min(s, r.max_speed) if r.max_speed else s


# --------------------------------------------------------------------------- state


class _Schedule:
    """Piecewise-constant obstacle velocities (scenario units/s), as changes in time order."""

    def __init__(self, scenarios: Sequence[Scenario],
                 obstacles: Sequence[Obstacle] | None = None) -> None:
        """`obstacles`: every episode's obstacles in order, if the caller has them."""
        k = len(scenarios[0].obstacles) if scenarios else 0
        if obstacles is None:
            obstacles = [o for scn in scenarios for o in scn.obstacles]
        events = sorted((e.t, *divmod(j, k), e.velocity)
                        for j, o in enumerate(obstacles) if o.velocity_schedule
                        for e in o.velocity_schedule)
        self.times = [e[0] for e in events]
        self.who = [(e[1], e[2]) for e in events]
        self.vel = [e[3] for e in events]
        self.next = 0

    def pending(self, t: float) -> bool:
        """Whether a change applies from time t on and is not applied yet (`due`)."""
        return self.next < len(self.times) and self.times[self.next] <= t + 1e-9

    def due(self, t: float) -> list[tuple[int, int, tuple[float, float]]]:
        """The changes that apply from time t on and are not applied yet."""
        out = []
        # A change at t_c applies from the first step with t >= t_c (1e-9 s for rounding).
        while self.next < len(self.times) and self.times[self.next] <= t + 1e-9:
            out.append((*self.who[self.next], self.vel[self.next]))
            self.next += 1
        return out

    def fastest(self, base: FloatArray) -> FloatArray:
        """The largest speed any obstacle of each episode ever has (E,), scenario units/s;
        `base` (E, k, 2) the velocities before any change."""
        top = np.hypot(base[..., 0], base[..., 1]).max(axis=-1, initial=0.0)
        if self.who:
            vel = np.array(self.vel, dtype=float).reshape(-1, 2)
            np.maximum.at(top, np.array([ep for ep, _ in self.who]),
                          np.hypot(vel[:, 0], vel[:, 1]))
        return top


@dataclass
class Accel:
    """Accelerating obstacles and target, per episode, force-law units (docs/model.md,
    "Acceleration"): constant accelerations, their ½·a·dt² terms and, with a prediction
    horizon H, a·H (what the planner's velocity terms add to the current velocities)."""

    obs: FloatArray  # (E, k, 2) obstacle accelerations
    goal: FloatArray  # (E, 2) target acceleration
    obs_half: FloatArray  # (E, k, 2) ½·a·dt²
    goal_half: FloatArray  # (E, 2)
    obs_h: FloatArray | None  # (E, k, 2) a·H, None when no episode predicts
    goal_h: FloatArray | None  # (E, 2)
    goal_step: FloatArray  # (E, 2) the target's displacement over the last step

    def take(self, keep: NDArray[np.bool_]) -> None:
        for name in ("obs", "goal", "obs_half", "goal_half", "obs_h", "goal_h", "goal_step"):
            a = getattr(self, name)
            if a is not None:
                setattr(self, name, _keep(a, keep))


@dataclass
class Episodes:
    """What does not change during a run, per episode (leading dimension E), force-law units.

    Episodes advanced together share the planner, dt, the number of obstacles (and their
    shape kinds), the robot's kinematic model and which of its limits are set; all else may
    differ.
    """

    scenarios: list[Scenario]
    m: FloatArray  # (E,) scenario units -> force-law units
    dt: float
    max_steps: IntArray  # (E,)
    speed: FloatArray  # (E,) cruise speed
    drive: Drive  # the robot's kinematic model, its limits and state (`kinematics`)
    tol: FloatArray  # (E,) goal tolerance
    v_goal: FloatArray  # (E, 2) target velocity
    shape: geometry.Shape  # the obstacles' bodies, parameters (E, k)
    rho0: FloatArray  # (E, k) influence distances
    robot_radius: FloatArray  # (E,)
    window: IntArray  # (E,) steps without progress that mean stuck
    progress_eps: FloatArray  # (E,) how much closer counts as progress
    closing_goal: FloatArray  # (E,) most the goal distance can shrink in one step
    closing_obs: FloatArray  # (E,) most any clearance can shrink in one step
    schedule: _Schedule
    accel: Accel | None = None  # accelerating obstacles or target in some episode
    v_goal_seen: FloatArray | None = None  # (E, 2) the target velocity the planner sees
    # over all live episodes, as Python numbers for the per-step guards
    first_timeout: int = 0  # the smallest max_steps
    obs_reach: float = 0.0  # the largest closing_obs
    # one live episode: (v_goal, shape, rho0, robot radius) without the episode axis
    one: tuple[FloatArray, geometry.Shape, FloatArray, float] | None = None
    motion: Motion | None = None  # the robot's limits as planners get them
    # whether a record will ask the planner for these steps again (`World.recorded`):
    # False in `lockstep_metrics`, which keeps no record
    recorded: bool = True

    def __post_init__(self) -> None:
        self.first_timeout = int(self.max_steps.min())
        self.obs_reach = float(self.closing_obs.max(initial=0.0))
        if self.v_goal_seen is None or self.accel is None or self.accel.goal_h is None:
            self.v_goal_seen = self.v_goal  # the same array: no prediction
        self.one = None if len(self.m) != 1 else (
            self.v_goal_seen[0], self.shape.take_episodes(0), self.rho0[0],
            float(self.robot_radius[0]))
        self.motion = _motion(self)

    def take(self, keep: NDArray[np.bool_]) -> None:
        """Keep only the episodes where `keep` (the others ended)."""
        self.drive.take(keep)
        if self.accel is not None:
            self.accel.take(keep)
            if self.v_goal_seen is not self.v_goal:
                self.v_goal_seen = _keep(self.v_goal_seen, keep)
        for name in ("m", "max_steps", "speed", "tol", "v_goal", "rho0",
                     "robot_radius", "window", "progress_eps", "closing_goal", "closing_obs"):
            a = getattr(self, name)
            if a is not None:
                setattr(self, name, _keep(a, keep))
        self.shape = self.shape.take_episodes(keep)
        self.__post_init__()


@dataclass(slots=True)
class State:
    """The world at time step·dt, one row per live episode, force-law units.

    The phases update the arrays in place, so `world` (what the planner is given: the same
    arrays, or for one episode their row without the episode axis) stays valid and is built
    once. Whoever keeps a value for later copies it (the record, the swept events)."""

    step: int
    x: FloatArray  # (E, 2) robot
    v: FloatArray  # (E, 2) robot velocity (over the step that led here)
    goal: FloatArray  # (E, 2)
    obs: FloatArray  # (E, k, 2) obstacles' reference points
    obs_vel: FloatArray  # (E, k, 2)
    obs_step: FloatArray  # (E, k, 2) how far the obstacles move in the coming step
    vel_version: int = 0  # counts changes of obs_vel (the record keeps each version)
    world: World | None = None
    # no obstacle has moved yet nor can before a schedule change: phase 3 leaves them
    still: bool = False
    # the obstacle velocities the planner sees: obs_vel itself, or with a prediction
    # horizon obs_vel + a·H (updated before the forces)
    obs_vel_seen: FloatArray | None = None

    def take(self, keep: NDArray[np.bool_], eps: Episodes) -> None:
        self.x, self.v, self.goal = _keep(self.x, keep), _keep(self.v, keep), _keep(self.goal,
                                                                                   keep)
        seen = None if self.obs_vel_seen is self.obs_vel else _keep(self.obs_vel_seen, keep)
        self.obs, self.obs_vel, self.obs_step = (
            _keep(self.obs, keep), _keep(self.obs_vel, keep), _keep(self.obs_step, keep))
        self.obs_vel_seen = self.obs_vel if seen is None else seen
        self.vel_version += 1
        self.see(eps)

    def see(self, eps: Episodes) -> None:
        """Build `world` over the current arrays."""
        if eps.one is not None:
            v_goal, shape, rho0, robot_radius = eps.one
            self.world = World(self.x[0], self.v[0], self.goal[0], v_goal, self.obs[0],
                               self.obs_vel_seen[0], shape, rho0, robot_radius, eps.drive,
                               eps.motion, recorded=eps.recorded)
        else:
            self.world = World(self.x, self.v, self.goal, eps.v_goal_seen, self.obs,
                               self.obs_vel_seen, eps.shape, eps.rho0, eps.robot_radius,
                               eps.drive, eps.motion, recorded=eps.recorded)


def motion_of(scn: Scenario) -> Motion:
    """The robot's limits in `scn` for one world outside a run (`world_at`): the point
    model's (robot.max_speed, robot.max_accel), force-law units."""
    m = scn.units.meters_per_unit / scn.planner.length_unit
    r = scn.robot
    return Motion(scn.sim.dt, cruise_speed(scn) * m,
                  math.inf if r.max_speed is None else r.max_speed * m,
                  None if r.max_accel is None else r.max_accel * m, m)


def _motion(eps: Episodes, e: int | None = None) -> Motion:
    """The robot's limits as planners get them (force-law units): floats for one episode
    (or episode `e`), else (E,) arrays. From the kinematic model's limits: the speed cap
    (point: max_speed; diff_drive: max_v), inf where none, and the acceleration limit."""
    lim = eps.drive.limits()
    n = len(eps.m)
    cap = lim.get("max_speed", lim.get("max_v"))
    cap = np.full(n, math.inf) if cap is None else np.asarray(cap, dtype=float)
    accel = lim.get("max_accel")
    if e is None and n > 1:
        return Motion(eps.dt, eps.speed, cap, accel, eps.m)
    i = 0 if e is None else e
    return Motion(eps.dt, float(eps.speed[i]), float(cap[i]),
                  None if accel is None else float(accel[i]), float(eps.m[i]))


def _setup(scenarios: Sequence[Scenario], predicts: bool = True,
           bodies: list[geometry.Shape | None] | None = None, recorded: bool = True
           ) -> tuple[Episodes, State]:
    """The edge where scenarios come in: constants and initial state in force-law units.
    `predicts` False: the planner sees current velocities whatever the prediction horizon
    (`Planner.predicts`). `recorded` False: no record will ask the planner for these steps
    again (`Episodes.recorded`). `bodies`, a list, gets every episode's obstacles as one
    shape over E·k bodies in scenario units (None where their kind cannot be combined so: a
    map per episode).

    The scenarios are read in one pass (a row of numbers per episode, a column per field,
    and the obstacles' fields over all E·k obstacles at once): in a sweep an episode lasts a
    few dozen steps, so its set-up counts (docs/model.md, "Engine in sweeps")."""
    first = scenarios[0]
    dt, k = first.sim.dt, len(first.obstacles)
    key = lockstep_key(first)
    if any(lockstep_key(s) != key for s in scenarios):
        raise ValueError("episodes advanced together must share dt, the number of obstacles, "
                         "whether the robot has max_accel, its kinematic model and which "
                         "of the model's limits are set")
    n = len(scenarios)
    # one row per episode: m's two factors, cruise speed, max_speed, max_accel, the robot's
    # velocity, start, radius, the goal's position, velocity, acceleration, tolerance, H
    rows = np.array([_numbers(s, predicts) for s in scenarios], dtype=float)
    m = rows[:, 0].copy()
    speed = rows[:, 1] * m
    cap = rows[:, 2] * m
    accel = rows[:, 3] * m if key[2] else None  # every episode has max_accel, or none
    v = rows[:, 4:6] * m[:, None]
    start, robot_radius = rows[:, 6:8], rows[:, 8]
    goal, v_goal_s, a_goal_s, tolerance = rows[:, 9:11], rows[:, 11:13], rows[:, 13:15], rows[:, 15]
    v_goal = v_goal_s * m[:, None]
    max_steps = np.fromiter((s.sim.max_steps for s in scenarios), dtype=np.int64, count=n)
    obstacles = [o for s in scenarios for o in s.obstacles]

    # every obstacle's position, velocity and acceleration in one pass, (n, k, 3, 2)
    vectors = np.fromiter(chain.from_iterable(chain.from_iterable(map(
        attrgetter("position", "velocity", "acceleration"), obstacles))), dtype=float,
        count=6 * n * k).reshape(n, k, 3, 2)
    base_vel, a_obs = vectors[:, :, 1], vectors[:, :, 2]
    schedule = _Schedule(scenarios, obstacles)
    to_goal = goal - start
    drive = MODELS[first.robot.kinematics.model](DriveInputs(
        [s.robot.kinematics for s in scenarios], m, speed, cap, accel, v,
        np.arctan2(to_goal[:, 1], to_goal[:, 0]), np.full(n, STUCK_WINDOW_S)))
    v, v_max, window_s = drive.v0, drive.v_max, drive.window_s
    obs_max = schedule.fastest(base_vel) * m
    accel_, goal_max = _accel(a_obs * m[:, None, None], a_goal_s * m[:, None], rows[:, 16],
                              max_steps * dt, dt)
    if accel_ is not None:  # accelerating bodies: as fast as they can get within max_steps
        obs_max = obs_max + accel_[1]
    window = np.maximum(1, np.ceil(np.minimum(window_s / dt, max_steps + 1))).astype(np.int64)
    shape, every = episode_bodies([s.obstacles for s in scenarios], bodies is not None)
    if bodies is not None:  # every episode's bodies in scenario units, one shape (`_Tally`)
        bodies.append(every)
    influence = np.fromiter(map(attrgetter("influence"), obstacles), dtype=float, count=n * k)
    eps = Episodes(
        scenarios=list(scenarios), m=m, dt=dt, max_steps=max_steps, speed=speed, drive=drive,
        tol=tolerance * m, v_goal=_lanes(v_goal), shape=shape.scaled(m),
        rho0=_lanes(influence.reshape(n, k) * m[:, None]), robot_radius=robot_radius * m,
        window=window, progress_eps=STUCK_PROGRESS * np.minimum(speed, v_max) * dt,
        closing_goal=(v_max + np.hypot(v_goal[:, 0], v_goal[:, 1]) + goal_max) * dt * SAFETY,
        closing_obs=(v_max + obs_max) * dt * SAFETY, schedule=schedule,
        accel=None if accel_ is None else accel_[0],
        v_goal_seen=None if accel_ is None or accel_[0].goal_h is None
        else _lanes(v_goal.copy()), recorded=recorded,
    )
    # + 0.0: a position of -0.0 becomes 0.0, as the first step's p + 0·dt makes it, so
    # phase 3 can leave obstacles that do not move where they are
    state = State(0, *map(_lanes, (
        start * m[:, None], v, goal * m[:, None],
        vectors[:, :, 0] * m[:, None, None] + 0.0, base_vel * m[:, None, None],
        base_vel * m[:, None, None] * dt)))
    state.still = accel_ is None and not base_vel.any()
    state.obs_vel_seen = (state.obs_vel.copy(order="K") if eps.accel is not None
                          and eps.accel.obs_h is not None else state.obs_vel)
    state.see(eps)
    return eps, state


def _numbers(s: Scenario, predicts: bool) -> tuple[float, ...]:
    """`_setup`'s row of numbers of one scenario (its columns are read there by position)."""
    r, g = s.robot, s.goal
    return (s.units.meters_per_unit / s.planner.length_unit, cruise_speed(s),
            r.max_speed or math.inf, r.max_accel or 0.0, *r.velocity, *r.start, r.radius,
            *g.position, *g.velocity, *g.acceleration, g.tolerance,
            s.planner.prediction_horizon if predicts else 0.0)


def _accel(a_obs: FloatArray, a_goal: FloatArray, horizon: FloatArray, t_max: FloatArray,
           dt: float) -> tuple[tuple[Accel, FloatArray] | None, FloatArray]:
    """The episodes' accelerations (None when no body accelerates), the most an obstacle's
    speed can grow within max_steps (E,), and the same for the target (E,). `a_obs` (E, k, 2)
    and `a_goal` (E, 2) force-law units, `horizon` the prediction horizon the planner takes
    (E,), `t_max` max_steps·dt (E,)."""
    n = len(a_goal)
    if not (a_obs.any() or a_goal.any()):
        return None, np.zeros(n)
    predict = bool((horizon > 0).any())
    obs_grow = np.hypot(a_obs[..., 0], a_obs[..., 1]).max(axis=-1, initial=0.0) * t_max
    goal_grow = np.hypot(a_goal[:, 0], a_goal[:, 1]) * t_max
    acc = Accel(a_obs, a_goal, 0.5 * a_obs * (dt * dt), 0.5 * a_goal * (dt * dt),
                a_obs * horizon[:, None, None] if predict else None,
                a_goal * horizon[:, None] if predict else None, np.zeros((n, 2)))
    return (acc, obs_grow), goal_grow


def lockstep_key(scn: Scenario) -> tuple[object, ...]:
    """What episodes advanced together must share: dt, the number of obstacles, whether the
    robot has max_accel, its kinematic model and which of the model's optional limits are
    set (a limit is an array over all episodes or absent)."""
    cfg = scn.robot.kinematics
    values = vars(cfg)  # a model's field values (hasattr on a missing one is slow)
    return (scn.sim.dt, len(scn.obstacles), scn.robot.max_accel is not None, cfg.model,
            *(values[f] is None for f in ("max_accel", "max_alpha") if f in values))


def _apply_schedule(eps: Episodes, s: State, live: IntArray) -> bool:
    """Set the obstacle velocities in force from the state's time on; True if any changed.
    A change makes a new array: the record keeps the old one for the earlier rows."""
    changes = eps.schedule.due(s.step * eps.dt)
    if not changes:
        return False
    s.still = False
    row = {int(e): j for j, e in enumerate(live)}
    for ep, i, value in changes:
        if ep in row:
            j = row[ep]
            s.obs_vel[j, i] = np.array(value, dtype=float) * eps.m[j]
            s.obs_step[j, i] = s.obs_vel[j, i] * eps.dt
    s.vel_version += 1
    return True


# --------------------------------------------------------------------------- phases


def forces(planner: Planner, eps: Episodes, s: State
           ) -> tuple[FloatArray, FloatArray, FloatArray, bool]:
    """Phase 1: the planner's resultant at the state, (F_total, F_ref, ρ, acted)
    (`Planner.resultant`). One episode is handed over, and comes back, without its episode
    axis: numpy evaluates (k,) arrays faster than (1, k) ones (benchmarks/engine_bench.py);
    the phases broadcast either."""
    acc = eps.accel
    if acc is not None and acc.obs_h is not None:  # the horizon's predicted velocities
        np.add(s.obs_vel, acc.obs_h, out=s.obs_vel_seen)
        np.add(eps.v_goal, acc.goal_h, out=eps.v_goal_seen)
    return planner.resultant(s.world)  # type: ignore[arg-type]


def velocity_limits(eps: Episodes, s: State, total: FloatArray, f_mag: FloatArray | float,
                    commanded: bool = False) -> FloatArray:
    """Phase 2: the robot's velocity for the coming step, as its kinematic model makes it
    from the resultant (`kinematics.Drive.command`; docs/model.md, "Kinematics"), or from
    the velocity the planner `commanded` (`Planner.commands`)."""
    return eps.drive.command(total, f_mag, s.v, eps.dt, commanded)


def kinematics(eps: Episodes, s: State, v: FloatArray, goal_moves: bool) -> None:
    """Phase 3: every body moves in a straight line for dt, the robot with velocity `v`
    (in place)."""
    dt = eps.dt
    acc = eps.accel
    if acc is not None:  # constant acceleration over the step: exact (docs/model.md)
        acc.goal_step = eps.v_goal * dt + acc.goal_half
        np.add(s.goal, acc.goal_step, out=s.goal)
        eps.v_goal += acc.goal * dt
        np.add(s.obs_vel * dt, acc.obs_half, out=s.obs_step)
    elif goal_moves:
        np.add(s.goal, eps.v_goal * dt, out=s.goal)
    s.step += 1
    np.add(s.x, v * dt, out=s.x)
    s.v[...] = v
    eps.drive.advance()
    if not s.still:  # (obstacles at rest: p + 0 is p, bit for bit)
        np.add(s.obs, s.obs_step, out=s.obs)
    if acc is not None:
        s.obs_vel += acc.obs * dt
        s.vel_version += 1


# the step's start: step, x, goal, the obstacles (of the rows `near` only, if not None) and
# the rows whose obstacles phase 4a checks (None: all)
Before = tuple[int, FloatArray, FloatArray, FloatArray, "IntArray | None"]


def near_rows(eps: Episodes, near: FloatArray) -> IntArray | None:
    """The episode rows phase 4a must check: those with an obstacle closer than the most a
    clearance can shrink in one step (`Episodes.closing_obs`); no other can touch one
    within the step. None: every row (or one episode)."""
    if len(near) < 2:
        return None
    rows = np.flatnonzero(near <= eps.closing_obs)
    return None if len(rows) == len(near) else rows


def swept_obstacles(eps: Episodes, before: Before, v: FloatArray, obs_step: FloatArray
                    ) -> dict[int, tuple[int, float]]:
    """Phase 4a: contacts between two samples that both samples miss — the bodies overlap
    during the step but are clear at both ends. `before`: the step's start (`Before`);
    `obs_step` the obstacles' displacement over the step. {episode row: (obstacle, time of
    contact)}."""
    dt = eps.dt
    step, x, _, obs, rows = before
    v = v.reshape(-1, 2)
    shape, radius = eps.shape, eps.robot_radius
    if rows is not None:  # only these rows can touch an obstacle within the step
        if not len(rows):
            return {}
        x, v, obs_step = x[rows], v[rows], obs_step[rows]
        shape, radius = shape.take_episodes(rows), radius[rows]
    rel = x[:, None, :] - obs
    disp = (v * dt)[:, None, :] - obs_step
    gap, _ = shape.swept_gap(rel, disp, radius)
    if not (gap <= 0.0).any():
        return {}
    end, _ = shape.clearance(rel + disp, radius)
    through = (gap <= 0.0) & (end > 0.0)
    if not through.any():
        return {}
    frac = shape.first_contact(rel, disp, radius)
    hits = {}
    for e in np.flatnonzero(through.any(axis=-1)):
        j = int(np.flatnonzero(through[e])[0])  # the first such obstacle
        hits[int(e) if rows is None else int(rows[e])] = (j, step * dt + float(frac[e, j]) * dt)
    return hits


def swept_goal(eps: Episodes, before: Before, v: FloatArray) -> dict[int, float]:
    """Phase 4b: the goal tolerance entered and left again within the step (a robot crossing
    the goal at full speed). {episode row: time of entry}."""
    dt = eps.dt
    step, x, goal, _, _ = before
    rel = x - goal
    disp = v.reshape(-1, 2) * dt - (eps.v_goal * dt if eps.accel is None
                                    else eps.accel.goal_step)
    tol = geometry.Disc(eps.tol)
    gap, _ = tol.swept_gap(rel, disp)
    end = np.hypot(rel[:, 0] + disp[:, 0], rel[:, 1] + disp[:, 1])
    crossed = (gap <= 0.0) & (end > eps.tol)  # inside at the next row: reached there
    if not crossed.any():
        return {}
    when = tol.first_contact(rel, disp)
    return {int(e): step * dt + float(when[e]) * dt for e in np.flatnonzero(crossed)}


@dataclass
class _Detectors:
    """The detectors' own state, per live episode: progress so far and the horizons."""

    best: FloatArray  # closest approach to the goal so far ...
    best_step: IntArray  # ... and the step it happened
    scanned: int  # progress is up to date through this step
    goal_due: IntArray  # first step a goal event can happen, per episode
    goal_next: int  # ... and for any episode
    stuck_due: int  # first step any episode can be stuck

    def take(self, keep: NDArray[np.bool_], window: IntArray) -> None:
        self.best, self.best_step = self.best[keep], self.best_step[keep]
        self.goal_due = self.goal_due[keep]
        self.goal_next = int(self.goal_due.min())
        self.stuck_due = int((self.best_step + window).min())


Ending = tuple[str, str, float | None]  # outcome, reason, time the goal was reached


def _goal_distance(x: FloatArray, goal: FloatArray) -> FloatArray:
    return np.hypot(goal[..., 0] - x[..., 0], goal[..., 1] - x[..., 1])


def _goal_horizon(eps: Episodes, step: int, dist: FloatArray) -> IntArray:
    """First step at which each episode can reach (or cross) the goal tolerance, given how
    fast the distance can shrink: a step from a distance above tol + closing cannot."""
    with np.errstate(invalid="ignore", divide="ignore"):
        q = np.floor((dist - eps.tol) / eps.closing_goal)
    q[np.isnan(q)] = 1.0  # (the clip takes ±inf to its bounds)
    return step + np.clip(q, 1, 2**62).astype(np.int64)


def termination(eps: Episodes, s: State, det: _Detectors, rho: FloatArray, ref: FloatArray,
                f_mag: FloatArray | float, swept: dict[int, tuple[int, float]],
                crossed: dict[int, float], history: Callable[[int, int], FloatArray],
                checks: tuple[bool, bool, bool, bool, bool], near: FloatArray | None = None
                ) -> dict[int, Ending]:
    """Phase 5: which live episodes end at this step, and how.

    The detectors in order (docs/model.md, "Termination"): contact first — a step that ends
    inside the tolerance but touched an obstacle on the way, or touches one now, is a
    collision; then the goal (crossed between samples, or within tolerance now); max_steps;
    no progress toward the goal for the window; a non-finite force; forces that cancel.
    `checks` says which detectors can fire at this step (contact, goal, time, progress,
    forces); the others cannot and are skipped. `history(first, last)` gives the recorded
    goal distances of steps first..last (rows) for the progress detector to catch up on;
    `near`, if known, each episode's smallest ρ.
    """
    contact, goal, time, progress, stall = checks
    step, t, m = s.step, s.step * eps.dt, eps.m
    rows = len(s.x)  # one episode's arrays may come without their episode axis
    rho, ref = rho.reshape(rows, -1), ref.reshape(rows, 2)
    ended: dict[int, Ending] = {}

    def end(e: int, outcome: str, reason: str, reached: float | None = None) -> None:
        ended.setdefault(e, (outcome, reason, reached))

    if contact:
        for e, (i, when) in swept.items():
            end(e, "collision", f"passed through obstacles[{i}] between steps "
                f"(first contact at t = {when:.4g} s)")
        if rho.shape[-1]:
            for e in np.flatnonzero((rho.min(axis=-1) if near is None else near) <= 0.0):
                end(int(e), "collision", f"touched obstacles[{int(rho[e].argmin())}] at "
                    f"t = {t:g} s")
    dist: FloatArray | None = None
    if goal:
        for e, when in crossed.items():
            end(e, "reached", f"passed within {_tol(eps, e):g} of the goal between steps "
                f"(at t = {when:.4g} s)", when)
        dist = _goal_distance(s.x, s.goal)
        for e in np.flatnonzero(dist <= eps.tol):
            end(int(e), "reached", f"within {_tol(eps, e):g} of the goal at t = {t:g} s")
        det.goal_due = _goal_horizon(eps, step, dist)
        det.goal_next = int(det.goal_due.min())
    if time:
        for e in np.flatnonzero(step >= eps.max_steps):
            end(int(e), "timeout", f"max_steps = {int(eps.max_steps[e])} elapsed")
    if progress:
        if det.scanned + 1 < step:
            _catch_up(eps, det, history(det.scanned + 1, step - 1), det.scanned + 1)
        if dist is None:
            dist = _goal_distance(s.x, s.goal)
        better = dist < det.best - eps.progress_eps
        for e in np.flatnonzero(~better & (step - det.best_step >= eps.window)):
            end(int(e), "stuck", f"no progress toward the goal for "
                f"{int(eps.window[e]) * eps.dt:g} s (closest {det.best[e] / m[e]:.3g} "
                f"units, at t = {int(det.best_step[e]) * eps.dt:g} s)")
        live = _all_but(len(dist), ended)
        upd = better & live
        det.best, det.best_step = np.where(upd, dist, det.best), np.where(upd, step,
                                                                          det.best_step)
        det.scanned = step
        det.stuck_due = int((det.best_step + eps.window)[live].min(initial=2**62))
    if stall:
        f_mag = np.atleast_1d(f_mag)
        ref_mag = np.atleast_1d(_norms(ref))
        for e in np.flatnonzero(~np.isfinite(f_mag) | (f_mag <= STALL_FORCE * ref_mag)):
            if e in ended:
                continue
            fm = float(f_mag[e])
            if not math.isfinite(fm):
                raise SimulationError(
                    f"the force became {fm} at t = {t:g} s (step {step}): the scenario's "
                    "gains or lengths overflow double precision; use smaller values")
            end(int(e), "stuck", f"forces cancel (|F| = {fm:.3g}) at t = {t:g} s")
    return ended


def _catch_up(eps: Episodes, det: _Detectors, dist: FloatArray, first: int) -> None:
    """Bring the progress detector up to date over recorded steps first.. (rows of `dist`,
    (steps, E)): the closest approach so far moves only when beaten by progress_eps."""
    for e in range(dist.shape[1]):
        best, best_step, eps_e = float(det.best[e]), int(det.best_step[e]), eps.progress_eps[e]
        for i, d in enumerate(dist[:, e].tolist()):
            if d < best - eps_e:
                best, best_step = d, first + i
        det.best[e], det.best_step[e] = best, best_step


def _tol(eps: Episodes, e: int) -> float:
    """Episode row e's goal tolerance in scenario units, for messages."""
    return float(eps.tol[e] / eps.m[e])


# --------------------------------------------------------------------------- the run


class _Buffers:
    """Rows of the record, (steps, E, ...) for all episodes. In memory (no stream) they grow
    by doubling, so memory follows the steps taken, not max_steps; streamed (`stream`) they
    hold a fixed number of rows and hand the older ones to the stream when full."""

    def __init__(self, n: int, k: int, cap: int, limit: int) -> None:
        self.cap, self.limit = cap, limit
        self.x, self.v = np.empty((cap, n, 2)), np.empty((cap, n, 2))
        self.goal, self.obs = np.empty((cap, n, 2)), np.empty((cap, n, k, 2))
        self.total = np.empty((cap, n, 2))
        self.heading: FloatArray | None = None  # (cap, n) for a model with a heading
        self.goal_vel: FloatArray | None = None  # (cap, n, 2) for an accelerating target
        # obstacle velocities change only at schedule events: (first step, rows, velocities)
        self.vel_changes: list[tuple[int, IntArray, FloatArray]] = []
        self.vel_version = -1
        self.base = 0  # the step of row 0 (the steps before it went to the stream)
        self.last = -1  # the last step recorded
        self.stream: _Stream | None = None
        self.keep = 0  # rows a flush leaves for the progress detector's history
        self.goal0: FloatArray | None = None  # (n, 2) a goal that does not move

    def grow(self) -> None:
        self.cap = min(2 * self.cap, self.limit)
        for name in ("x", "v", "goal", "obs", "total", "heading", "goal_vel"):
            a = getattr(self, name)
            if a is None:
                continue
            out = np.empty((self.cap, *a.shape[1:]))
            out[: len(a)] = a
            setattr(self, name, out)

    def stream_to(self, stream: _Stream, goal_moves: bool, window: int, motion: Motion
                  ) -> None:
        """From now on keep `stream.chunk` rows (plus the last `window`, which the progress
        detector may still read) and hand older rows to `stream` (one episode)."""
        self.stream, self.keep = stream, window + 1
        stream.buf, stream.motion = self, motion
        self.goal0 = None if goal_moves else self.goal[0].copy()
        self.cap = self.limit = stream.chunk + self.keep
        for name in ("x", "v", "goal", "obs", "total"):  # nothing recorded yet
            a = getattr(self, name)
            setattr(self, name, np.empty((self.cap, *a.shape[1:])))

    def rows(self, first: int, last: int) -> slice:
        """The buffer rows of steps first..last."""
        if first < self.base:  # a bug, not a user error: the history went to the stream
            raise AssertionError(f"step {first} was streamed out (rows from {self.base})")
        return slice(first - self.base, last + 1 - self.base)

    def flush(self, upto: int) -> None:
        """Hand steps base..upto-1 to the stream and move the rest to the front."""
        stream = self.stream
        assert stream is not None
        if upto <= self.base:
            return
        for lo in range(self.base, upto, stream.chunk):
            stream.emit(self, lo, min(upto, lo + stream.chunk))
        cut, rest = upto - self.base, self.last + 1 - upto
        for name in ("x", "v", "goal", "obs", "total", "heading", "goal_vel"):
            a = getattr(self, name)
            if a is not None and rest > 0:
                a[:rest] = a[cut:cut + rest]
        self.base = upto
        # the velocity version in force at `upto` and the later ones
        while len(self.vel_changes) > 1 and self.vel_changes[1][0] <= upto:
            del self.vel_changes[0]


def record(buf: _Buffers, s: State, total: FloatArray, live: IntArray, all_live: bool,
           goal_moves: bool, heading: FloatArray | None,
           goal_vel: FloatArray | None = None) -> None:
    """Phase 6: the state and the force acting on it become row `s.step` of the record."""
    i = s.step - buf.base
    if i == buf.cap:
        if buf.stream is None:
            buf.grow()
        else:  # full: the older rows go to the stream
            buf.flush(s.step - buf.keep)
            i = s.step - buf.base
    if goal_vel is not None:
        if buf.goal_vel is None:
            buf.goal_vel = np.empty(buf.x.shape)
        buf.goal_vel[i, live] = goal_vel
    if heading is not None:
        if buf.heading is None:
            buf.heading = np.empty(buf.x.shape[:2])
        buf.heading[i, live] = heading
    if all_live:
        buf.x[i], buf.v[i], buf.obs[i], buf.total[i] = s.x, s.v, s.obs, total
        if goal_moves:
            buf.goal[i] = s.goal
    else:
        buf.x[i, live], buf.v[i, live], buf.obs[i, live], buf.total[i, live] = (
            s.x, s.v, s.obs, total)
        if goal_moves:
            buf.goal[i, live] = s.goal
    if buf.vel_version != s.vel_version:
        buf.vel_changes.append((s.step, live, s.obs_vel.copy()))
        buf.vel_version = s.vel_version
    buf.last = s.step


#: steps a streamed run holds before handing them on (`simulate(..., sink=)`)
CHUNK = 4096

RecordSink = Callable[[Record], None]


class _Stream:
    """Where a streamed run's steps go (one episode): every `chunk` steps the engine's
    rows become a `Record` chunk (scenario units, with the breakdown) that feeds the
    metrics and the sink, and are dropped from memory."""

    def __init__(self, scn: Scenario, planner: Planner, sink: RecordSink | None,
                 chunk: int) -> None:
        self.scn, self.planner, self.sink, self.chunk = scn, planner, sink, max(1, chunk)
        self.motion: Motion | None = None
        self.metrics = MetricsAccumulator(
            _bodies(scn), scn.robot.radius)
        self.first_bad: tuple[int, float] | None = None  # first non-finite F_total handed on
        self.buf: _Buffers | None = None
        self.sunk = self.counted = 0  # steps the sink and the metrics have had

    def emit(self, buf: _Buffers, first: int, end: int) -> None:
        """Hand steps first..end-1 on (the buffer still holds them). Each consumer's
        progress is its own, so steps handed on before an interrupt are not handed on
        twice (`interrupted`)."""
        self.buf = buf
        if self.first_bad is None:
            total = buf.total[buf.rows(first, end - 1), 0]
            bad = ~np.isfinite(total).all(axis=-1)
            if bad.any():
                i = int(np.argmax(bad))
                self.first_bad = (first + i, math.hypot(*total[i]))
        lo = min(self.sunk, self.counted)
        if lo >= end:
            return
        rec = _record_rows(self.scn, self.planner, buf, 0, lo, end, buf.goal0 is None,
                           True, self.motion)
        if self.sink is not None and self.sunk < end:
            self.sink(rec if self.sunk == lo else _record_rows(
                self.scn, self.planner, buf, 0, self.sunk, end, buf.goal0 is None, True,
                self.motion))
        self.sunk = end
        if self.counted < end:
            self.metrics.add(rec if self.counted == lo else _record_rows(
                self.scn, self.planner, buf, 0, self.counted, end, buf.goal0 is None, True,
                self.motion))
        self.counted = end

    def finish(self, buf: _Buffers, last: int, ending: Ending) -> Run:
        """The last rows through `last`, then the run's metrics (the record went out)."""
        buf.flush(last + 1)
        outcome, reason, reached_at = ending
        metrics = self.metrics.result(outcome, reason, self.scn.sim.dt, reached_at)
        _check_metrics(metrics)
        return Run(self.scn, self.planner.name, None, metrics)

    def interrupted(self) -> Run | None:
        """The run so far, after an interrupt: every step recorded until then handed on,
        outcome `interrupted`. None before the first step."""
        buf = self.buf
        if buf is None or buf.last < 0:
            return None
        t = buf.last * self.scn.sim.dt
        return self.finish(buf, buf.last, ("interrupted", f"interrupted at t = {t:g} s", None))


def simulate(
    scn: Scenario,
    planner: Planner | str | None = None,
    *,
    progress: Callable[[int, int], None] | None = None,
    sink: RecordSink | None = None,
    chunk: int = CHUNK,
) -> Run:
    """Simulate `scn` with `planner` (an instance, a registered name, or the scenario's own).

    Without `sink` the run comes back with its whole record in memory. With `sink` the run
    is streamed: every `chunk` steps the engine calls `sink(record_chunk)` with the next
    rows of the record (a `Record` whose `t` goes on where the previous chunk's ended) and
    drops them, so memory stays bounded however long the run; the run comes back with its
    metrics and `record=None`. Both give the same rows and metrics, bit for bit.

    A streamed run interrupted by KeyboardInterrupt (SIGINT, or SIGTERM inside
    `io_safety.interrupts()`) first hands on every step recorded so far; the exception then
    carries the run so far as `exc.partial_run` (outcome `interrupted`)."""
    if sink is None:
        return simulate_lockstep([scn], planner, progress=progress)[0]
    if not isinstance(planner, Planner):
        planner = make_planner(scn.planner, planner)
    stream = _Stream(scn, planner, sink, chunk)
    try:
        return simulate_lockstep([scn], planner, progress=progress, _stream=stream)[0]
    except KeyboardInterrupt as exc:
        exc.partial_run = stream.interrupted()  # type: ignore[attr-defined]
        raise


class _EscapeState:
    """Local-minimum escapes (`fuzzapf_cli.escapes`, docs/model.md "Escapes") of the episodes
    of one run: the strategy (the planner's PLANNER+STRATEGY name, else `planner.escape`),
    the engagement in force per episode and how many each has had."""

    def __init__(self, planner: Planner, scenarios: Sequence[Scenario]) -> None:
        name = getattr(planner, "escape", None) or scenarios[0].planner.escape
        self.name = None if name == "none" else name
        self.seeds = [s.sim.seed for s in scenarios]
        self.active: dict[int, Escape] = {}  # episode -> its engagement in force
        self.count: dict[int, int] = {}

    def _row(self, live: IntArray, e: int) -> int:
        return int(np.flatnonzero(live == e)[0])

    def _view(self, eps: Episodes, s: State, clear: tuple[FloatArray, FloatArray], row: int
              ) -> tuple[FloatArray, FloatArray, FloatArray, FloatArray, FloatArray]:
        """One escaping episode's inputs; `clear` is the world's clearance, computed once
        per phase for every escaping episode."""
        rho, n_hat = clear
        rho0 = eps.rho0
        if eps.one is None:
            rho, n_hat, rho0 = rho[row], n_hat[row], rho0[row]
        else:
            rho0 = eps.one[2]
        return s.x[row], s.goal[row], rho, n_hat, rho0

    def hand_over(self, eps: Episodes, s: State, det: _Detectors, live: IntArray,
                  ended: dict[int, Ending], step: int) -> None:
        """Phase 5b: a `stuck` ending becomes an engagement while the episode has some left;
        an engagement ends when progress resumes (the robot closer to the goal than ever)."""
        for e in list(self.active):
            row = self._row(live, e)
            if det.best_step[row] == step:
                del self.active[e]
        clear = None
        for row, (outcome, reason, _) in list(ended.items()):
            e = int(live[row])
            if outcome != "stuck":
                continue
            if e in self.active and reason.startswith("forces cancel"):
                del ended[row]  # the strategy is moving the robot out of the balance
                continue
            n = self.count.get(e, 0)
            if n >= MAX_ENGAGEMENTS:
                continue
            del ended[row]
            self.count[e] = n + 1
            esc = make_escape(self.name, self.seeds[e], n)  # type: ignore[arg-type]
            if clear is None:
                clear = s.world.clearance()  # type: ignore[union-attr]
            # an engagement in force that made no progress for a window: the new one may
            # continue it (wall_follow keeps its side)
            esc.start(*self._view(eps, s, clear, row), previous=self.active.get(e))
            self.active[e] = esc
            det.best_step[row] = step  # a fresh window from here
        det.stuck_due = int((det.best_step + eps.window).min())

    def _sweep(self, eps: Episodes, s: State, row: int) -> Sweep:
        """The escape guard's view of one episode's next step: displacements (m, 2) of the
        robot -> the smallest ρ per obstacle along each (m, k), the obstacles moving as
        they will in the step (the swept check of phase 4a)."""
        if eps.one is not None:
            shape, radius = eps.one[1], eps.one[3]
        else:
            shape, radius = eps.shape.take_episodes(row), float(eps.robot_radius[row])
        rel, obs_step = s.x[row] - s.obs[row], s.obs_step[row]

        def sweep(disp: FloatArray) -> FloatArray:
            m = len(disp)
            gap, _ = shape.swept_gap(np.broadcast_to(rel, (m, *rel.shape)),
                                     disp[:, None, :] - obs_step, radius)
            return gap

        return sweep

    def steer(self, planner: Planner, eps: Episodes, s: State, live: IntArray,
              total: FloatArray) -> FloatArray:
        """Phase 1b: each escaping episode's direction replaces its resultant (the record
        keeps the planner's); a strategy that hands back leaves the resultant."""
        total = total.copy()
        clear = s.world.clearance()  # type: ignore[union-attr]
        for e, esc in list(self.active.items()):
            row = self._row(live, e)
            x, goal, rho, n_hat, rho0 = self._view(eps, s, clear, row)

            def toward(g: FloatArray, row: int = row) -> FloatArray:
                w = s.world
                if eps.one is not None:
                    return planner.resultant(replace(w, goal=g))[0]  # type: ignore[arg-type]
                goals = s.goal.copy()
                goals[row] = g
                return planner.resultant(replace(w, goal=goals))[0][row]  # type: ignore[arg-type]

            d = esc.steer(x, goal, rho, n_hat, rho0, toward, self._sweep(eps, s, row),
                          float(eps.drive.v_max[row]) * eps.dt)
            if d is None:
                del self.active[e]
            elif eps.one is not None:  # one episode: the resultant has no episode axis
                total = d
            else:
                total[row] = d
        return total


def simulate_lockstep(
    scenarios: Sequence[Scenario],
    planner: Planner | str | None = None,
    *,
    progress: Callable[[int, int], None] | None = None,
    breakdown: bool = True,
    _stream: _Stream | None = None,
) -> list[Run]:
    """Simulate several episodes together, one planner for all (an instance, a registered
    name, or the first scenario's own): every phase works on all live episodes at once, and
    each episode's run equals `simulate` of its scenario. Episodes must share dt, the
    number and kinds of obstacles and whether the robot has max_accel.

    `breakdown=False` skips recomputing the per-obstacle breakdown for the record: its
    planner channels (f_att, f_rep, gains, fuzzy inputs) are NaN and its potentials None, so
    such a run cannot be logged, and `att_dominance` is None; every other metric is the same,
    since it depends only on positions, clearances and F_total (docs/model.md, "Sweeps").
    A caller that wants the metrics only uses `lockstep_metrics`, which keeps no record."""
    if not isinstance(planner, Planner):
        planner = make_planner(scenarios[0].planner, planner)
    n = len(scenarios)
    buf, steps_of, endings, goal_moves, motions = _advance(scenarios, planner, progress, True,
                                                           _stream)
    assert isinstance(buf, _Buffers)
    return [_finish(scenarios[e], planner, buf, e, steps_of[e], endings[e], goal_moves,
                    breakdown, motions[e]) for e in range(n)]


def lockstep_metrics(
    scenarios: Sequence[Scenario],
    planner: Planner | str | None = None,
    *,
    progress: Callable[[int, int], None] | None = None,
) -> list[Metrics]:
    """The metrics of `simulate_lockstep`'s runs (what a sweep row needs) without any record:
    they are accumulated step by step over the live episodes (`_Tally`), so the cost follows
    the live episodes and nothing is done per episode inside the loop. Equal to the metrics
    of each episode's `simulate` to rounding (their sums run in another order), except
    `att_dominance`, which needs the potentials and is None (as with `breakdown=False`)."""
    if not isinstance(planner, Planner):
        planner = make_planner(scenarios[0].planner, planner)
    tally = _advance(scenarios, planner, progress, False)[0]
    assert isinstance(tally, _Tally)
    return [tally.out[e] for e in range(len(scenarios))]


def _advance(scenarios: Sequence[Scenario], planner: Planner,
             progress: Callable[[int, int], None] | None, keep_record: bool,
             stream: _Stream | None = None
             ) -> tuple[_Buffers | _Tally, dict[int, int], dict[int, Ending], bool,
                        list[Motion]]:
    """The loop of the phases over all episodes until every one has ended: the record's
    buffers (`keep_record`; with each episode's limits for the record, its steps and ending)
    or else the metrics tallied on the way (`_Tally`); `stream`: the record's rows go there
    as the buffers fill (`simulate(..., sink=)`, one episode)."""
    bodies: list[geometry.Shape | None] = []
    # without a record the planner need keep nothing for one (`Episodes.recorded`)
    eps, s = _setup(scenarios, planner.predicts, None if keep_record else bodies,
                    recorded=keep_record)
    motions = [_motion(eps, e) for e in range(len(scenarios))] if keep_record else []
    commanded = planner.commands == "velocity"
    n, k = len(scenarios), s.obs.shape[1]
    max_steps = int(eps.max_steps.max())
    goal_moves = bool(eps.v_goal.any()) or (eps.accel is not None and bool(eps.accel.goal.any()))
    buf = _Buffers(n, k, min(max_steps + 1, 1024), max_steps + 1) if keep_record else None
    tally = None if keep_record else _Tally(eps, s, scenarios, bodies[0])
    if buf is not None and not goal_moves:
        buf.goal[0] = s.goal
    if stream is not None and buf is not None:  # `simulate` with a sink: one episode
        buf.stream_to(stream, goal_moves, int(eps.window.max()), motions[0])
    live = np.arange(n)
    all_live = True
    steps_of: dict[int, int] = {}
    endings: dict[int, Ending] = {}
    dist0 = _goal_distance(s.x, s.goal)
    det = _Detectors(dist0, np.zeros(n, dtype=np.int64), 0, np.zeros(n, dtype=np.int64), 0,
                     int(eps.window.min()))
    _apply_schedule(eps, s, live)

    def history(first: int, last: int) -> FloatArray:
        """Recorded goal distances of steps first..last, (steps, live episodes)."""
        assert buf is not None  # without a record the detector is kept up to date (_Tally)
        rows = buf.rows(first, last)
        x = buf.x[rows] if all_live else buf.x[rows][:, live]
        if goal_moves:
            g = buf.goal[rows] if all_live else buf.goal[rows][:, live]
        else:
            g = s.goal[None]
        return _goal_distance(x, g)

    swept: dict[int, tuple[int, float]] = {}
    crossed: dict[int, float] = {}
    escapes = _EscapeState(planner, scenarios)
    while True:
        # phase 1 (the robot's step of the previous iteration led here)
        total, ref, rho, acted = forces(planner, eps, s)
        f_mag = _norms(total)
        near = tally.row(rho, f_mag) if tally is not None else None
        rmin = float(np.minimum.reduce(rho if near is None else near, axis=None)) if k else math.inf
        step = s.step
        # phase 5: only the detectors that can fire at this step; forces that do not act
        # leave F_total = F_ref, which cannot be below a fraction of itself (docs/model.md)
        stall = acted and _stalls(f_mag, ref)
        ended = {}
        if (stall or swept or not rmin > 0.0 or step >= det.goal_next
                or step >= eps.first_timeout or step >= det.stuck_due or escapes.active):
            checks = (bool(swept) or not rmin > 0.0, step >= det.goal_next,
                      step >= eps.first_timeout,
                      step >= det.stuck_due or bool(escapes.active), stall)
            ended = termination(eps, s, det, rho, ref, f_mag, swept, crossed, history, checks,
                                near)
        if escapes.name is not None and (ended or escapes.active):
            escapes.hand_over(eps, s, det, live, ended, step)
        if buf is not None:
            record(buf, s, total, live, all_live, goal_moves, eps.drive.heading,  # phase 6
                   None if eps.accel is None else eps.v_goal)
        else:
            _progress_so_far(eps, s, det)
        if progress is not None:
            progress(step, max_steps)
        if ended:
            for row, ending in ended.items():
                e = int(live[row])
                if buf is not None and ending[0] in ("stuck", "timeout"):
                    _check_finite_forces(buf, e, step, eps.dt)
                endings[e], steps_of[e] = ending, step
                escapes.active.pop(e, None)  # an episode that ends mid-engagement
            keep = _all_but(len(live), ended)
            if tally is not None:
                tally.finish(eps, s, live, ended, step)
            if not keep.any():
                break
            live, all_live = live[keep], False
            eps.take(keep)
            s.take(keep, eps)
            det.take(keep, eps.window)
            if tally is not None:
                tally.take(keep)
            total, rho = _keep(total, keep), _keep(rho, keep)
            near = None if near is None else near[keep]
            f_mag = _norms(total)
            rmin = float(rho.min()) if k else math.inf
        if escapes.active:  # phase 1b: an escaping episode moves as its strategy says
            total = escapes.steer(planner, eps, s, live, total)
            f_mag = _norms(total)
        # an escape strategy steers by a direction, whatever the planner commands
        v = velocity_limits(eps, s, total, f_mag, commanded and not escapes.active)  # phase 2
        # phase 4 below is only possible where some gap is smaller than how far the bodies
        # move in a step; it needs the step's start, which phase 3 moves on
        sweep_obs, sweep_goal = bool(k) and rmin <= eps.obs_reach, step + 1 >= det.goal_next
        if tally is not None and k:  # the closest approach along the step, where it counts
            tally.before_step(eps, s, rho)
        rows = (near_rows(eps, rho.min(axis=-1) if near is None else near)
                if sweep_obs and eps.one is None else None)
        before = ((step, s.x.copy(), s.goal.copy(),
                   s.obs.copy() if rows is None else s.obs[rows], rows)
                  if sweep_obs or sweep_goal else None)
        kinematics(eps, s, v, goal_moves)  # phase 3
        if tally is not None:
            tally.moved(eps, s)
        swept = (swept_obstacles(eps, before, v, s.obs_step)  # type: ignore[arg-type]
                 if sweep_obs else {})
        crossed = swept_goal(eps, before, v) if sweep_goal else {}  # type: ignore[arg-type]
        if eps.schedule.pending(s.step * eps.dt):
            _apply_schedule(eps, s, live)
    return (buf if buf is not None else tally), steps_of, endings, goal_moves, motions  # type: ignore[return-value]


def _progress_so_far(eps: Episodes, s: State, det: _Detectors) -> None:
    """The progress detector brought up to date with this step's goal distance (runs that
    keep no record, which `history` reads): the same recurrence as `_catch_up`."""
    step = s.step
    if det.scanned >= step:
        return
    dist = _goal_distance(s.x, s.goal)
    better = dist < det.best - eps.progress_eps
    if better.any():
        det.best = np.where(better, dist, det.best)
        det.best_step = np.where(better, step, det.best_step)
    det.scanned = step


class _Tally:
    """A sweep row's metrics accumulated as the episodes advance, one array entry per live
    episode (`lockstep_metrics`): what `compute_metrics` reads from a record, step by step,
    with the same operations on the same numbers (scenario units, as the record holds them).

    Per row: the smallest sample clearance and Σ|F_total|; per step: the path, its heading
    changes, and the closest approach between the two samples (`Shape.swept_gap`), evaluated
    only for the (episode, obstacle) pairs where it can undercut the episode's smallest
    clearance so far — ρ is 1-Lipschitz in the robot's position and no gap closes by more
    than `Episodes.closing_obs` in a step, so elsewhere it cannot."""

    def __init__(self, eps: Episodes, s: State, scenarios: Sequence[Scenario],
                 bodies: geometry.Shape | None) -> None:
        n, k = s.obs.shape[:2]
        self.k = k
        self.clear = np.full(n, math.inf)  # smallest clearance so far
        self.force = np.zeros(n)  # Σ|F_total| over the rows
        self.path = np.zeros(n)
        self.turn = np.zeros(n)  # Σ heading changes
        self.osc = np.zeros(n, dtype=np.int64)
        self.heading = np.full(n, math.nan)  # the last moving segment's heading
        self.m = eps.m.copy()
        self.xs = s.x / self.m[:, None]  # the robot in scenario units at the last row
        self.episode = np.arange(n)  # original index of each live row
        self.out: dict[int, Metrics] = {}
        radius = np.array([scn.robot.radius for scn in scenarios], dtype=float)
        # one robot radius for all: the very float compute_metrics subtracts
        self.radius: float | FloatArray = (float(radius[0]) if (radius == radius[0]).all()
                                           else radius)
        # every episode's obstacles as one shape over E·k bodies (scenario units), so the
        # swept gap is evaluated for the candidate pairs only; None where a kind cannot be
        # combined so (a map per episode): then per candidate episode
        self.bodies = bodies if k else None
        self.pending: tuple[IntArray, IntArray, FloatArray, FloatArray] | None = None

    def take(self, keep: NDArray[np.bool_]) -> None:
        for name in ("clear", "force", "path", "turn", "osc", "heading", "m", "xs",
                     "episode"):
            setattr(self, name, _keep(getattr(self, name), keep))
        if not isinstance(self.radius, float):
            self.radius = self.radius[keep]

    def row(self, rho: FloatArray, f_mag: FloatArray | float) -> FloatArray | None:
        """Row i: its clearances (E, k) and |F_total|; returns each episode's smallest ρ
        (force-law units)."""
        self.force += f_mag
        if not self.k:
            return None
        near = rho.reshape(len(self.clear), -1).min(axis=-1)
        # min(ρ)/m is min(ρ/m) bit for bit (division by m > 0 keeps the order)
        np.minimum(self.clear, near / self.m, out=self.clear)
        return near

    def before_step(self, eps: Episodes, s: State, rho: FloatArray) -> None:
        """Before phase 3: the pairs whose gap can undercut the smallest clearance within
        the coming step, and their obstacles' start (scenario units)."""
        rho = rho.reshape(len(self.clear), -1)
        bound = self.clear * self.m
        slack = eps.closing_obs + 1e-9 * (np.abs(bound) + eps.closing_obs)  # rounding
        cand = rho - slack[:, None] < bound[:, None]
        if not cand.any():
            self.pending = None
            return
        if self.bodies is None:  # whole candidate episodes
            rows = np.flatnonzero(cand.any(axis=-1))
            self.pending = (rows, np.empty(0, dtype=np.int64), self.xs[rows],
                            s.obs[rows] / self.m[rows, None, None])
            return
        rows, cols = _nonzero(cand)
        self.pending = (rows, cols, self.xs[rows], _pairs(s.obs, rows, cols) / self.m[rows, None])

    def moved(self, eps: Episodes, s: State) -> None:
        """After phase 3: the robot's step from the last row to this one — path, heading
        changes — and the candidates' closest approach along it."""
        xs = s.x / self.m[:, None]
        seg = xs - self.xs
        self.xs = xs
        length = np.hypot(seg[:, 0], seg[:, 1])
        self.path += length
        moving = length > 0
        heading = np.arctan2(seg[:, 1], seg[:, 0])
        with np.errstate(invalid="ignore"):
            dh = np.abs(wrap_angle(heading - self.heading))
        turned = moving & ~np.isnan(self.heading)
        if turned.any():
            self.turn += np.where(turned, dh, 0.0)
            self.osc += turned & (dh > OSCILLATION_ANGLE)
        self.heading = np.where(moving, heading, self.heading)
        if self.pending is not None:
            self._swept(eps, s, xs)

    def _swept(self, eps: Episodes, s: State, xs: FloatArray) -> None:
        rows, cols, x0, o0 = self.pending  # type: ignore[misc]
        self.pending = None
        radius = self.radius if isinstance(self.radius, float) else self.radius[rows]
        if self.bodies is None:  # candidate episodes with all their obstacles
            o1 = s.obs[rows] / self.m[rows, None, None]
            rel = x0[:, None, :] - o0
            disp = (xs[rows] - x0)[:, None, :] - (o1 - o0)
            shape = eps.shape.take_episodes(rows).scaled(1.0 / eps.m[rows])
            gap, _ = shape.swept_gap(rel, disp, radius)
            low = gap.reshape(len(rows), -1).min(axis=-1)
            self.clear[rows] = np.minimum(self.clear[rows], low)
            return
        o1 = _pairs(s.obs, rows, cols) / self.m[rows, None]
        rel = x0 - o0
        disp = (xs[rows] - x0) - (o1 - o0)
        bodies = self.bodies.take(self.episode[rows] * self.k + cols)
        if isinstance(radius, float):
            gap, _ = bodies.swept_gap(rel[None], disp[None], radius)
        else:  # robots of several sizes: the same gap, its radius subtracted here
            gap, _ = bodies.swept_gap(rel[None], disp[None], 0.0)
            gap = gap - radius
        low = np.full(len(self.clear), math.inf)
        np.minimum.at(low, rows, gap.reshape(-1))
        np.minimum(self.clear, low, out=self.clear)

    def finish(self, eps: Episodes, s: State, live: IntArray, ended: dict[int, Ending],
               step: int) -> None:
        """The metrics of the episodes that end at this row (`compute_metrics`'s)."""
        rows = np.fromiter(ended, dtype=np.int64, count=len(ended))
        values = (s.x[rows], s.goal[rows], s.obs[rows], self.force[rows], self.path[rows],
                  self.turn[rows], self.clear[rows] if self.k else 0.0)
        if not all(np.isfinite(a).all() for a in values):
            raise SimulationError("the state, the force or a metric became non-finite (the "
                                  "scenario's gains or lengths overflow double precision); "
                                  "use smaller values")
        t = step * eps.dt
        # each array's rows as Python numbers at once (the same values as float(a[row]))
        path, force, turn = values[4].tolist(), values[3].tolist(), values[5].tolist()
        clear = values[6].tolist() if self.k else None
        osc, who = self.osc[rows].tolist(), live[rows].tolist()
        for i, (outcome, reason, reached_at) in enumerate(ended.values()):
            self.out[who[i]] = Metrics(
                outcome=outcome, steps=step, sim_time=t, path_length=path[i],
                min_clearance=None if clear is None else clear[i],
                collisions=int(outcome == "collision"), oscillations=osc[i],
                time_to_goal=(reached_at if reached_at is not None else t)
                if outcome == "reached" else None,
                mean_force=force[i] / (step + 1), heading_smoothness=turn[i], reason=reason)


def _norms(a: FloatArray) -> FloatArray | float:
    """|a| of each episode's row of `a` (E, 2) by numpy's hypot (the C library's), for one
    episode (every `simulate`; `a` (2,)) as a Python float: an episode gets the same bits
    alone and in lockstep (Python's math.hypot differs from it in the last bit about once in
    200 calls). numpy broadcasts the float like the (1,) array it stands for."""
    if a.ndim == 1:
        x, y = a.tolist()  # the same hypot, on Python floats rather than numpy scalars
        return float(np.hypot(x, y))
    return np.hypot(a[:, 0], a[:, 1])


def _stalls(f_mag: FloatArray | float, ref: FloatArray) -> bool:
    """Whether the forces cancel in some episode: |F_total| ≤ STALL_FORCE·|F_ref|. One
    episode's |F_ref| (numpy's hypot, costly on two numbers) only when
    |F_ref| ≤ |x| + |y| does not already rule it out (with a margin far above the rounding
    of either side), which it does unless the forces nearly cancel."""
    if isinstance(f_mag, float):
        rx, ry = ref.tolist()
        if f_mag > STALL_FORCE * (abs(rx) + abs(ry)) * (1.0 + 1e-9):
            return False
        return bool(f_mag <= STALL_FORCE * float(np.hypot(rx, ry)))
    return bool((f_mag <= STALL_FORCE * _norms(ref)).any())


def _check_finite_forces(buf: _Buffers, e: int, step: int, dt: float) -> None:
    """A run that ends without progress may have run on non-finite numbers: the first
    non-finite force before `step` is the error (the detectors skip such steps)."""
    bad_at = None if buf.stream is None else buf.stream.first_bad
    if bad_at is None:
        bad = ~np.isfinite(buf.total[:step - buf.base, e]).all(axis=-1)
        if bad.any():
            i = int(np.argmax(bad))
            bad_at = (buf.base + i, math.hypot(*buf.total[i, e]))
    if bad_at is not None:
        i, f = bad_at
        raise SimulationError(
            f"the force became {f} at t = {i * dt:g} s (step {i}): the scenario's gains or "
            "lengths overflow double precision; use smaller values")


def _finish(scn: Scenario, planner: Planner, buf: _Buffers, e: int, last: int,
            ending: Ending, goal_moves: bool, breakdown: bool = True,
            motion: Motion | None = None) -> Run:
    """The edge where the run goes out: episode e's record in scenario units, its forces'
    breakdown (unless `breakdown` is False: see `simulate_lockstep`), the metrics. A
    streamed run hands its last rows to the stream and comes out without its record."""
    if buf.stream is not None:
        return buf.stream.finish(buf, last, ending)
    bodies = _bodies(scn)  # (built once for the record and the metrics)
    record = _record_rows(scn, planner, buf, e, 0, last + 1, goal_moves, breakdown, motion,
                          bodies)
    outcome, reason, reached_at = ending
    metrics = compute_metrics(record, outcome, reason, scn.sim.dt, bodies, scn.robot.radius,
                              reached_at)
    _check_metrics(metrics)
    return Run(scn, planner.name, record, metrics)


def _bodies(scn: Scenario) -> geometry.Shape:
    """The obstacles' bodies of one scenario as one shape (scenario units): each obstacle's
    `shape()` stacked (`scenario.episode_bodies`, which reads discs' radii at once)."""
    return episode_bodies([scn.obstacles])[0]


def _check_metrics(metrics: Metrics) -> None:
    for f in fields(Metrics):  # (to_dict's asdict would deep-copy)
        name, value = f.name, getattr(metrics, f.name)
        if isinstance(value, float) and not math.isfinite(value):
            raise SimulationError(f"the metric {name} overflows double precision ({value}); the "
                                  "scenario's lengths or speeds are too large, use smaller values")


def _record_rows(scn: Scenario, planner: Planner, buf: _Buffers, e: int, first: int,
                 end: int, goal_moves: bool, breakdown: bool = True,
                 motion: Motion | None = None, bodies: geometry.Shape | None = None
                 ) -> Record:
    """Steps first..end-1 of episode e as a record in scenario units, with the forces'
    breakdown. Every row is a function of its own state only, so a run cut into chunks
    gives the same rows, bit for bit, as in one piece. `bodies`: `_bodies(scn)`, if the
    caller has it."""
    n = end - first
    rows = buf.rows(first, end - 1)
    m = scn.units.meters_per_unit / scn.planner.length_unit
    k = len(scn.obstacles)
    x, v, obs, total = buf.x[rows, e], buf.v[rows, e], buf.obs[rows, e], buf.total[rows, e]
    if goal_moves:
        goal = buf.goal[rows, e]
    else:
        goal = np.broadcast_to(buf.goal[0, e] if buf.goal0 is None else buf.goal0[e], (n, 2))
    v_goal = (np.broadcast_to(np.array(scn.goal.velocity, dtype=float) * m, (n, 2))
              if buf.goal_vel is None else buf.goal_vel[rows, e])
    obs_vel = np.empty((n, k, 2))
    changes = buf.vel_changes
    for (start, who, vel), (stop, _, _) in zip(changes, [*changes[1:], (end, None, None)],
                                               strict=True):
        if start >= end:
            break
        hit = np.flatnonzero(who == e)
        lo, hi = max(start, first), min(stop, end)
        if hit.size and hi > lo:
            obs_vel[lo - first:hi - first] = vel[hit[0]]
    shape = (_bodies(scn) if bodies is None else bodies).scaled(np.array([m]))
    rho0 = np.array([o.influence for o in scn.obstacles], dtype=float) * m
    # The breakdown (per-obstacle forces, fuzzy inputs) is a pure function of the recorded
    # state: recompute it for all steps in one vectorized call instead of inside the loop.
    obs_seen, goal_seen = seen_velocities(scn, obs_vel, v_goal, m, planner.predicts)
    world = World(x, v, goal, goal_seen, obs, obs_seen, shape, rho0,
                  np.array([scn.robot.radius * m]), motion=motion or motion_of(scn), episode=e)
    if breakdown:
        full = planner.forces(world)
        potentials = planner.potentials(world, full)
        ch, rho = full.channels, full.rho
    else:  # geometry only: the clearance the metrics need, the same call `forces` makes
        rho, _ = world.clearance()
        potentials = None
        ch = {c.name: np.full((n, *c.shape(k)), np.nan) for c in planner.channels}
    record = Record(
        t=np.arange(first, end) * scn.sim.dt, robot=x / m, robot_vel=v / m, goal=goal / m,
        goal_vel=v_goal / m, obstacles=obs / m,
        obstacle_vel=obs_vel / m, f_total=total.copy(), clearance=rho / m,
        **{name: ch[name] for name in CHANNEL_FIELDS if name in ch},
        channels={c.name: np.asarray(ch[c.name], dtype=float) for c in planner.channels
                  if c.name not in Record.FIELDS},
        u_att=None if potentials is None else potentials[0],
        u_rep=None if potentials is None else potentials[1].sum(axis=-1),
        heading=None if buf.heading is None else buf.heading[rows, e].copy(),
    )
    for name, arr in [*record.arrays().items(), *record.channels.items()]:
        if (breakdown or name not in ch) and not np.isfinite(arr).all():
            raise SimulationError(f"{name} is not finite in the record (the scenario's gains or "
                                  "lengths overflow double precision); use smaller values")
    return record


def seen_velocities(scn: Scenario, obs_vel: FloatArray, v_goal: FloatArray, m: float,
                    predicts: bool = True) -> tuple[FloatArray, FloatArray]:
    """The obstacle and target velocities (force-law units, rows of a record) as the
    planner saw them: v + a·H with the prediction horizon H, else v itself (also for a
    planner that does not take the horizon: `predicts` False)."""
    h = scn.planner.prediction_horizon if predicts else 0.0
    a_obs = np.array([o.acceleration for o in scn.obstacles], dtype=float).reshape(-1, 2) * m
    a_goal = np.array(scn.goal.acceleration, dtype=float) * m
    if h == 0 or not (a_obs.any() or a_goal.any()):
        return obs_vel, v_goal
    return obs_vel + a_obs * h, v_goal + a_goal * h


#: Record fields a planner fills from its channels of the same name
CHANNEL_FIELDS = ("f_att", "f_rep", "eta", "k_v_rep", "d", "theta", "dv")


def world_at(scn: Scenario, rec: Record, index: int, *, robot: FloatArray | None = None,
             predicts: bool = True) -> World:
    """Row `index` of a record as planners see it (force-law units, the engine's conversion).
    `robot` (g, 2), scenario units, puts the robot at each of g points instead (moving with
    its recorded velocity there): a field plot's grid. `predicts`: the planner's
    `Planner.predicts`."""
    m = scn.units.meters_per_unit / scn.planner.length_unit
    k = len(scn.obstacles)
    x = rec.robot[index] if robot is None else np.asarray(robot, dtype=float)
    rows = x.shape[:-1]

    def at(a: FloatArray) -> FloatArray:
        return np.broadcast_to(a * m, (*rows, 2)).copy()

    shape = _bodies(scn).scaled(np.array([m]))
    obs_vel, v_goal = seen_velocities(scn, rec.obstacle_vel[index].reshape(k, 2) * m,
                                      rec.goal_vel[index] * m, m, predicts)
    return World(x * m, at(rec.robot_vel[index]), at(rec.goal[index]), at(v_goal / m),
                 rec.obstacles[index].reshape(k, 2) * m, obs_vel,
                 shape.take_episodes(0), np.array([o.influence for o in scn.obstacles],
                                                  dtype=float) * m, scn.robot.radius * m,
                 motion=motion_of(scn))


def _running_sum(start: float, values: FloatArray) -> float:
    """start + values[0] + values[1] + ..., added in this order."""
    if not values.size:
        return start
    return float(np.add.accumulate(np.concatenate([[start], values]))[-1])


def att_dominance(u_att: FloatArray, u_rep_sum: FloatArray) -> float:
    """Fraction of rows at which U_att > ΣU_rep: the paper's condition (section 3.1) that
    "the gravitational potential field is always greater than the repulsive" one holds at
    every step exactly when this is 1."""
    return float(np.mean(u_att > u_rep_sum))


def compute_metrics(rec: Record, outcome: str, reason: str, dt: float, shape: geometry.Shape,
                    robot_radius: float, reached_at: float | None = None) -> Metrics:
    """Whole-run metrics from a record (docs/model.md, "Metrics"); `shape` the obstacles'
    bodies and `robot_radius` the robot's, scenario units; `reached_at` the time the goal
    tolerance was entered between two rows (default: the last row's time)."""
    acc = MetricsAccumulator(shape, robot_radius)
    acc.add(rec)
    return acc.result(outcome, reason, dt, reached_at)


class MetricsAccumulator:
    """The metrics of a run fed to it in chunks of its record (`add`, in order), without
    holding the record: running minima, counts and sums, the previous chunk's last row
    carried into the next. The sums run in step order (a sequential sum, as
    `np.add.accumulate`), so they do not depend on how the record is cut, and equal the
    per-step tally of `lockstep_metrics`."""

    def __init__(self, shape: geometry.Shape, robot_radius: float) -> None:
        self.shape, self.robot_radius = shape, robot_radius
        self.n = 0
        self.k = 0
        self.clear_min = math.inf  # the smallest clearance, at the samples and between
        self.path = 0.0
        self.force = 0.0  # Σ|F_total|
        self.turn = 0.0  # Σ|Δψ|
        self.oscillations = 0
        self.above = 0  # rows with U_att > ΣU_rep
        self.potentials = True
        # the previous chunk's last row: robot, obstacles, clearances
        self._last: tuple[FloatArray, FloatArray, FloatArray] | None = None
        self._hdg: float | None = None  # heading of the last moving segment so far

    def add(self, rec: Record) -> None:
        robot, obs, rho = rec.robot, rec.obstacles, rec.clearance
        if self._last is not None:  # the step from the previous chunk's last row
            robot = np.concatenate([self._last[0][None], robot])
            obs = np.concatenate([self._last[1][None], obs])
            rho = np.concatenate([self._last[2][None], rho])
        seg = np.diff(robot, axis=0)
        seg_len = np.hypot(seg[:, 0], seg[:, 1])
        self.path = _running_sum(self.path, seg_len)
        self.k = rho.shape[1] if rho.ndim == 2 else 0
        if rho.size:
            self.clear_min = min(self.clear_min, float(rec.clearance.min()))
            if len(robot) > 1:  # also between samples: closest approach along each step
                rel = robot[:-1, None, :] - obs[:-1]
                disp = seg[:, None, :] - np.diff(obs, axis=0)
                self.clear_min = geometry.min_swept_gap(
                    self.shape, rel, disp, self.robot_radius, rho[:-1], rho[1:],
                    self.clear_min)
        moving = seg_len > 0
        hdg = np.arctan2(seg[moving, 1], seg[moving, 0])
        if self._hdg is not None:
            hdg = np.concatenate([[self._hdg], hdg])
        dh = np.abs((np.diff(hdg) + math.pi) % (2 * math.pi) - math.pi)
        self.turn = _running_sum(self.turn, dh)
        self.oscillations += int((dh > OSCILLATION_ANGLE).sum())
        if hdg.size:
            self._hdg = float(hdg[-1])
        self.force = _running_sum(self.force, np.hypot(rec.f_total[:, 0], rec.f_total[:, 1]))
        if rec.u_att is None or rec.u_rep is None:
            self.potentials = False
        else:
            self.above += int(np.count_nonzero(rec.u_att > rec.u_rep))
        self.n += len(rec)
        self._last = (robot[-1].copy(), obs[-1].copy(), rho[-1].copy())

    def result(self, outcome: str, reason: str, dt: float,
               reached_at: float | None = None) -> Metrics:
        steps = self.n - 1
        return Metrics(
            outcome=outcome,
            steps=steps,
            sim_time=steps * dt,
            path_length=self.path,
            min_clearance=self.clear_min if self.k else None,
            collisions=int(outcome == "collision"),
            oscillations=self.oscillations,
            time_to_goal=(reached_at if reached_at is not None else steps * dt)
            if outcome == "reached" else None,
            mean_force=self.force / self.n,
            heading_smoothness=self.turn,
            reason=reason,
            att_dominance=self.above / self.n if self.potentials else None,
        )

