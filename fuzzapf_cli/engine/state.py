"""The edge where scenarios come in: per-episode constants (`Episodes`), the world state
(`State`) and obstacle velocity schedules, in force-law units (`_setup`), and what episodes
advanced together must share (`lockstep_key`)."""

from __future__ import annotations

import math
from collections.abc import Sequence
from dataclasses import dataclass
from itertools import chain
from operator import attrgetter

import numpy as np
from numpy.typing import NDArray

from .. import geometry
from ..kinematics import MODELS, Drive, DriveInputs
from ..planners import Motion, World
from ..scenario import Obstacle, Scenario, episode_bodies
from .lanes import FloatArray, IntArray, _keep, _lanes

STUCK_WINDOW_S = 60.0  # no progress toward the goal for this long means stuck


STUCK_PROGRESS = 0.25  # ... where progress is getting this fraction of a step closer


SAFETY = 1.0 + 1e-9  # horizons assume bodies a little faster than they can be (rounding)


def _scale(scn: Scenario) -> float:
    """m: scenario units -> force-law units (`planner.length_unit` metres), the one factor
    the engine converts by, in and out."""
    return scn.units.meters_per_unit / scn.planner.length_unit


def cruise_speed(scn: Scenario) -> float:
    """The robot's speed (units/s): `robot.speed`, else |velocity|, else max_speed, capped."""
    r = scn.robot
    s = r.speed or math.hypot(*r.velocity) or r.max_speed or 1.0
    return min(s, r.max_speed) if r.max_speed else s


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
        # A change at t_c applies from the first step with t >= t_c (1e-9 s for rounding).
        return self.next < len(self.times) and self.times[self.next] <= t + 1e-9

    def due(self, t: float) -> list[tuple[int, int, tuple[float, float]]]:
        """The changes that apply from time t on and are not applied yet."""
        out = []
        while self.pending(t):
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
        """Keep only the episodes where `keep` (`Episodes.take`)."""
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
        """Keep only the episodes where `keep` and rebuild `world` (`eps` already taken)."""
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
    m = _scale(scn)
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
           tally_in: list[tuple[geometry.Shape | None, FloatArray]] | None = None,
           recorded: bool = True) -> tuple[Episodes, State]:
    """The edge where scenarios come in: constants and initial state in force-law units.
    `predicts` False: the planner sees current velocities whatever the prediction horizon
    (`Planner.predicts`). `recorded` False: no record will ask the planner for these steps
    again (`Episodes.recorded`). `tally_in`, a list, gets what the metrics tally reads in
    scenario units (`metrics._Tally`): every episode's obstacles as one shape over E·k
    bodies (None where their kind cannot be combined so: a map per episode) and the robots'
    radii (E,), as read here.

    The scenarios are read in one pass (a row of numbers per episode, a column per field,
    and the obstacles' fields over all E·k obstacles at once): in a sweep an episode lasts a
    few dozen steps, so its set-up counts (docs/model.md, "Engine in sweeps")."""
    first = scenarios[0]
    dt, k = first.sim.dt, len(first.obstacles)
    key = lockstep_key(first)
    if any(lockstep_key(s) != key for s in scenarios):
        raise ValueError("episodes advanced together must share dt, the number of obstacles, "
                         "whether the robot has max_accel, its kinematic model, the "
                         "obstacles' kinds in order and which of the model's limits are set")
    n = len(scenarios)
    # one row per episode: m, cruise speed, max_speed, max_accel, the robot's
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
    shape, every = episode_bodies([s.obstacles for s in scenarios], tally_in is not None)
    if tally_in is not None:  # scenario units, for `_Tally`
        tally_in.append((every, robot_radius))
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
    return (_scale(s), cruise_speed(s), r.max_speed or math.inf, r.max_accel or 0.0,
            *r.velocity, *r.start, r.radius, *g.position, *g.velocity, *g.acceleration,
            g.tolerance,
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
    robot has max_accel, its kinematic model, the obstacles' kinds in order (their bodies are
    stacked over the episodes obstacle by obstacle: `scenario.episode_bodies`) and which of
    the model's optional limits are set (a limit is an array over all episodes or absent)."""
    cfg = scn.robot.kinematics
    values = vars(cfg)  # a model's field values (hasattr on a missing one is slow)
    # each obstacle's class (which may bring a shape of its own) and kind (a radius is set
    # exactly for discs: the common case skips `Obstacle.kind`, which builds the outline)
    kinds = tuple((type(o), "disc" if o.radius is not None else o.kind)
                  for o in scn.obstacles)
    return (scn.sim.dt, len(scn.obstacles), scn.robot.max_accel is not None, cfg.model, kinds,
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
