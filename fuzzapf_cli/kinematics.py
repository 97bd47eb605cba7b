"""Kinematic models of the robot: how the planner's resultant becomes the step's velocity.

A model is added in one place: its configuration (a pydantic model tagged by `model`, the
`robot.kinematics` entry of a scenario) and its law (`Drive`, the state and limits over a
leading episode axis) registered in `MODELS` (`@MODELS.register("name")`). The engine asks
the model in its velocity limits and kinematics phases; planners may read the model's state
from `World.drive` (name, limits, heading, speed, turn rate), e.g. a (v, ω) window of a
dynamic-window planner.

Models (docs/model.md, "Kinematics"):

- `point`: the paper's holonomic point, moving along the resultant at the cruise speed (with
  the robot's optional `max_accel` / `max_speed`). The default.
- `diff_drive`: a differential-drive (unicycle) robot, state (x, y, φ), commands (v, ω), held
  over each step; a proportional heading controller turns the resultant into (v, ω).

All lengths here are force-law units (the engine converts), angles radians, times seconds.
"""

from __future__ import annotations

import math
from collections.abc import Sequence
from dataclasses import dataclass
from typing import Annotated, ClassVar, Literal, Union

import numpy as np
from numpy.typing import NDArray
from pydantic import BaseModel, ConfigDict, Field

from .registry import Registry

FloatArray = NDArray[np.float64]

Num = Annotated[float, Field(strict=True, allow_inf_nan=False)]
Positive = Annotated[float, Field(strict=True, allow_inf_nan=False, gt=0)]


class _Model(BaseModel):
    model_config = ConfigDict(extra="forbid", frozen=True)


class PointConfig(_Model):
    """The paper's holonomic point robot (limits: robot.max_speed, robot.max_accel)."""

    model: Literal["point"] = "point"


class DiffDriveConfig(_Model):
    """A differential-drive (unicycle) robot: state (x, y, heading), commands (v, ω)."""

    model: Literal["diff_drive"]
    max_v: Positive | None = Field(
        None, description="Forward speed limit, units/s. Default: the robot's cruise speed.")
    max_omega: Positive = Field(1.0, description="Turn-rate limit |ω|, rad/s.")
    max_accel: Positive | None = Field(
        None, description="Limit of |dv/dt|, units/s² (none: v changes at once).")
    max_alpha: Positive | None = Field(
        None, description="Limit of |dω/dt|, rad/s² (none: ω changes at once).")
    k_heading: Positive = Field(
        1.0, description="Gain of the heading controller, ω = k_heading·(heading error), 1/s.")
    heading: Num | None = Field(
        None, description="Initial heading, rad. Default: along robot.velocity, else toward "
        "the goal.")


KinematicsConfig = Annotated[Union[PointConfig, DiffDriveConfig],  # noqa: UP007
                             Field(discriminator="model")]


def wrap_angle(a: FloatArray) -> FloatArray:
    """a wrapped to [-π, π)."""
    return (a + math.pi) % (2 * math.pi) - math.pi


def heading_control(force: FloatArray, heading: FloatArray, k_heading: FloatArray,
                    max_omega: FloatArray, v_cap: FloatArray
                    ) -> tuple[FloatArray, FloatArray]:
    """The commanded (v*, ω*) (E,) of a proportional heading controller toward the resultant.

    With e = wrap(atan2(F_y, F_x) − φ) the heading error:
        ω* = clip(k_heading · e, −max_omega, max_omega)
        v* = v_cap · max(cos e, 0)
    — the steering law of the "moving to a point" unicycle controller (Corke, Robotics,
    Vision and Control, 2nd ed. 2017, §4.1.1.1) with the goal direction replaced by the APF
    resultant's direction, as in the unicycle APF literature; the forward speed falls with
    the heading error and is zero while the robot faces more than 90° away (it turns first).
    """
    e = wrap_angle(np.arctan2(force[:, 1], force[:, 0]) - heading)
    omega = np.clip(k_heading * e, -max_omega, max_omega)
    v = v_cap * np.maximum(np.cos(e), 0.0)
    return v, omega


def rate_limit(new: FloatArray, old: FloatArray, limit: FloatArray | None,
               dt: float) -> FloatArray:
    """`new` with its change from `old` limited to ±limit·dt (no limit: `new`)."""
    if limit is None:
        return new
    step = limit * dt
    return old + np.clip(new - old, -step, step)


def unicycle_step(heading: FloatArray, v: FloatArray, omega: FloatArray, dt: float,
                  steps: int = 1) -> tuple[FloatArray, FloatArray]:
    """The discrete unicycle with (v, ω) (...) held for `steps` steps of dt: in each step
    the heading turns by ω·dt, then the robot drives v·dt straight along the new heading
    (the motion model of PythonRobotics' dynamic window approach). The path between samples
    is the straight segment the engine's swept checks assume, so they stay exact.

    Returns the heading after each step, φ_j = wrap(φ + ω·j·dt) (..., N), and the velocity
    over it, v·(cos φ_j, sin φ_j) (..., N, 2); the step moves the robot by velocity·dt. With
    `steps` 1 this is the engine's step (`DiffDrive.command`); DWA's (v, ω) prediction
    takes N steps at once (the heading in closed form: the engine's turn step by step
    differs from it by rounding only)."""
    j = dt if steps == 1 else np.arange(1, steps + 1) * dt
    h = wrap_angle(heading[..., None] + omega[..., None] * j)
    return h, v[..., None, None] * np.stack([np.cos(h), np.sin(h)], axis=-1)


@dataclass
class DriveInputs:
    """What every model is built from, per episode (force-law units): the configurations,
    scenario-to-force-law factors m, the cruise speed, robot.max_speed (inf: none) and
    robot.max_accel (None: none robot has one), the initial velocity (E, 2), the direction
    to the goal (E,) and the engine's no-progress window (s)."""

    cfgs: Sequence[PointConfig | DiffDriveConfig]
    m: FloatArray
    speed: FloatArray
    cap: FloatArray
    accel: FloatArray | None
    v0: FloatArray
    toward_goal: FloatArray
    window_s: FloatArray


class Drive:
    """A kinematic model's limits and state over E episodes (force-law units).

    `command` (velocity limits phase) gives the robot's velocity for the coming step from the
    resultant; `advance` (kinematics phase) commits the model's own state for that command.
    """

    name: ClassVar[str]
    heading: FloatArray | None = None  # (E,) for models with a heading

    v0: FloatArray  # (E, 2) the robot's initial velocity
    #: (E,) each row's episode: its index among the run's scenarios (rows drop out with
    #: `take`), so a planner can tell the episodes of a step apart (`World.episode`)
    episodes: NDArray[np.intp]
    v_max: FloatArray  # (E,) fastest the robot can move, ever
    window_s: FloatArray  # (E,) shortest no-progress window that cannot cut a manoeuvre

    def __init__(self, inp: DriveInputs) -> None:
        raise NotImplementedError

    def command(self, total: FloatArray, f_mag: FloatArray | float, v: FloatArray,
                dt: float, commanded: bool | NDArray[np.bool_] = False) -> FloatArray:
        """`commanded`: `total` is a velocity the planner wants (orca, dwa), not a force;
        for all rows, or per row (E,) (an escaping episode of a batch steers by a
        direction while the others take their planner's velocity)."""
        raise NotImplementedError

    def displacement(self, row: int, total: FloatArray, v: FloatArray, dt: float
                     ) -> FloatArray:
        """The step (m, 2) the robot of episode row `row` would take if the coming step's
        resultant were each of the m rows of `total` (m, 2), each with its own magnitude
        (a force, not a commanded velocity: what an escape strategy hands the engine):
        `command`'s velocity for it times dt, by the same arithmetic on that row, so the
        step the robot then takes is this one bit for bit. `v` (E, 2) is the robot's
        velocity now. Nothing is committed (the escape guard asks it about candidates)."""
        raise NotImplementedError

    def advance(self) -> None:
        """Commit the state of the last command (the step was taken)."""

    def take(self, keep: NDArray[np.bool_]) -> None:
        raise NotImplementedError

    def limits(self) -> dict[str, FloatArray | None]:
        """The model's limits per episode (force-law units), for planners that sample them."""
        raise NotImplementedError


#: model name -> its Drive class; a scenario's `robot.kinematics.model` picks one.
MODELS: Registry[type[Drive]] = Registry("kinematic model", attr="name")


def _column(num: FloatArray | float, den: FloatArray | float) -> FloatArray | float:
    """num / den per episode, shaped to scale the episodes' rows of an (E, 2) array."""
    q = num / den
    return q if isinstance(q, float) else q[:, None]


def _per_row(commanded: bool | NDArray[np.bool_]) -> bool | NDArray[np.bool_]:
    """A per-row `commanded` mask (E,) that is all one value as that bool (the one path)."""
    if isinstance(commanded, np.ndarray):
        if commanded.all():
            return True
        if not commanded.any():
            return False
    return commanded


def _hypot_rows(a: FloatArray) -> FloatArray:
    """|a| of each row of a (m, 2), numpy's hypot as the engine's `_norms`."""
    return np.hypot(a[:, 0], a[:, 1])


def accel_limited(v_new: FloatArray, v: FloatArray, limit: FloatArray | float,
                  max_speed: FloatArray | float | None) -> FloatArray:
    """The point robot's new velocity (m, 2) under its acceleration limit: the change from
    `v` limited to |Δv| ≤ `limit` (max_accel·dt), then the speed capped at `max_speed`
    (None: no cap); limits per row (m,) or one for all."""
    dv = v_new - v
    dv_norm = _hypot_rows(dv)
    over = dv_norm > limit
    if over.any():
        scale = limit / np.where(over, dv_norm, 1.0)
        v_new = np.where(over[:, None], v + dv * scale[:, None], v_new)
    if max_speed is not None:
        v_norm = _hypot_rows(v_new)
        fast = v_norm > max_speed
        if fast.any():
            scale = max_speed / np.where(fast, v_norm, 1.0)
            v_new = np.where(fast[:, None], v_new * scale[:, None], v_new)
    return v_new


@MODELS.register("point")
class PointDrive(Drive):
    """The paper's point: along the resultant at the cruise speed; with `max_accel`, the
    change limited to max_accel·dt and the speed then capped at `max_speed`."""

    def __init__(self, inp: DriveInputs) -> None:
        speed, cap, accel, v0, window_s = inp.speed, inp.cap, inp.accel, inp.v0, inp.window_s
        self.episodes = np.arange(len(speed))
        self.speed, self.accel = speed, accel
        self.max_speed = None if np.isinf(cap).all() else cap
        self.speed_one = float(speed[0])
        n0 = np.hypot(v0[:, 0], v0[:, 1])
        over = n0 > cap
        if over.any():  # the limit holds from the first instant
            v0 = v0.copy()
            v0[over] *= (cap[over] / n0[over])[:, None]
            n0 = np.hypot(v0[:, 0], v0[:, 1])
        self.v0 = v0
        # The robot is never faster than its initial or cruise speed: with an acceleration
        # limit its new velocity lies between the old one and the cruise velocity (capped).
        self.v_max = np.minimum(np.maximum(n0, speed), cap)
        if accel is not None:
            # A robot that must turn around at max_accel makes no progress while it does:
            # the window covers twice the time from full speed one way to full speed back.
            window_s = np.maximum(window_s, 4 * speed / accel)
        self.window_s = window_s

    def command(self, total: FloatArray, f_mag: FloatArray | float, v: FloatArray,
                dt: float, commanded: bool | NDArray[np.bool_] = False) -> FloatArray:
        commanded = _per_row(commanded)
        if commanded is True:  # the planner's velocity as it is (the record keeps `total`)
            v_new = total.copy()
        else:
            v_new = total * _column(self.speed_one if isinstance(f_mag, float) else self.speed,
                                    f_mag)
            if commanded is not False:  # these rows' planner commands a velocity
                v_new = np.where(commanded[:, None], total, v_new)
        if self.accel is None:
            return v_new
        # one episode's resultant comes without its axis
        return accel_limited(v_new.reshape(v.shape), v, self.accel * dt, self.max_speed)

    def displacement(self, row: int, total: FloatArray, v: FloatArray, dt: float
                     ) -> FloatArray:
        v_new = total * (self.speed[row] / _hypot_rows(total))[:, None]
        if self.accel is not None:
            cap = None if self.max_speed is None else self.max_speed[row]
            v_new = accel_limited(v_new, np.broadcast_to(v[row], total.shape),
                                  self.accel[row] * dt, cap)
        return v_new * dt  # type: ignore[no-any-return]

    def take(self, keep: NDArray[np.bool_]) -> None:
        self.episodes = self.episodes[keep]
        self.speed = self.speed[keep]
        self.speed_one = float(self.speed[0])
        self.accel = None if self.accel is None else self.accel[keep]
        self.max_speed = None if self.max_speed is None else self.max_speed[keep]

    def limits(self) -> dict[str, FloatArray | None]:
        return {"max_speed": self.max_speed, "max_accel": self.accel}


@MODELS.register("diff_drive")
class DiffDrive(Drive):
    """The unicycle: (v, ω) from `heading_control`, each rate-limited (`rate_limit`), then
    `unicycle_step`. State per episode: heading φ, forward speed v ≥ 0, turn rate ω."""

    def __init__(self, inp: DriveInputs) -> None:
        cfgs = [c for c in inp.cfgs if isinstance(c, DiffDriveConfig)]
        m, speed, v0, window_s = inp.m, inp.speed, inp.v0, inp.window_s
        self.episodes = np.arange(len(cfgs))
        self.k_heading = np.array([c.k_heading for c in cfgs])
        self.max_omega = np.array([c.max_omega for c in cfgs])
        self.max_v = np.array([math.inf if c.max_v is None else c.max_v for c in cfgs]) * m
        self.v_cap = np.minimum(speed, self.max_v)
        self.max_v = np.where(np.isinf(self.max_v), self.v_cap, self.max_v)
        acc = [c.max_accel for c in cfgs]
        alp = [c.max_alpha for c in cfgs]
        self.max_accel = None if acc[0] is None else np.array(acc, dtype=float) * m
        self.max_alpha = None if alp[0] is None else np.array(alp, dtype=float)
        along = np.arctan2(v0[:, 1], v0[:, 0])
        moving = np.hypot(v0[:, 0], v0[:, 1]) > 0
        given = np.array([math.nan if c.heading is None else c.heading for c in cfgs])
        self.heading = wrap_angle(np.where(np.isnan(given), np.where(moving, along,
                                                                     inp.toward_goal), given))
        u = np.stack([np.cos(self.heading), np.sin(self.heading)], axis=-1)
        # the initial velocity's component along the heading, forward only, within max_v
        self.lin = np.minimum(np.maximum((v0 * u).sum(axis=-1), 0.0), self.max_v)
        self.omega = np.zeros(len(cfgs))
        self.v0 = self.lin[:, None] * u
        self.v_max = np.maximum(self.lin, self.v_cap)
        # turning around (π at max_omega, spinning up and down at max_alpha) and speeding up
        # from and down to rest (max_accel) make no progress: the window covers that twice
        turn = math.pi / self.max_omega
        if self.max_alpha is not None:
            turn = turn + 2 * self.max_omega / self.max_alpha
        if self.max_accel is not None:
            turn = turn + 2 * self.v_cap / self.max_accel
        self.window_s = np.maximum(window_s, 2 * turn)
        self._next: tuple[FloatArray, FloatArray, FloatArray] | None = None
        self._twist: tuple[FloatArray, FloatArray] | None = None  # `request_twist`

    def request_twist(self, lin: FloatArray, omega: FloatArray) -> None:
        """A planner that searches this model's own commands (DWA's (v, ω) window) hands
        them over, (E,) each: the coming step's `command` applies them instead of the
        heading controller, if that step takes the planner's command (an escape's direction
        does not); either way the request ends with that step."""
        self._twist = (lin, omega)

    def command(self, total: FloatArray, f_mag: FloatArray | float, v: FloatArray,
                dt: float, commanded: bool | NDArray[np.bool_] = False) -> FloatArray:
        total = total.reshape(v.shape)  # one episode's resultant comes without its axis
        twist, self._twist = self._twist, None
        commanded = _per_row(commanded)
        # a commanded velocity (orca, dwa on the point's terms) steers the same way, at most
        # at its own speed
        cap = self.v_cap
        if commanded is not False:
            cap = np.minimum(cap, _hypot_rows(total))
            if commanded is not True:
                cap = np.where(commanded, cap, self.v_cap)
        lin, omega, h, vel = self._law(
            total, self.heading, self.k_heading, self.max_omega, cap, self.lin, self.omega,
            self.max_accel, self.max_alpha, dt,
            None if twist is None or commanded is False else (twist, commanded))
        self._next = (h[:, 0], lin, omega)
        return vel[:, 0]

    def displacement(self, row: int, total: FloatArray, v: FloatArray, dt: float
                     ) -> FloatArray:
        m = len(total)

        def at(a: FloatArray | None) -> FloatArray | None:
            return None if a is None else np.broadcast_to(a[row], (m,))

        vel = self._law(total, at(self.heading), at(self.k_heading), at(self.max_omega),
                        at(self.v_cap), at(self.lin), at(self.omega), at(self.max_accel),
                        at(self.max_alpha), dt, None)[3]
        return vel[:, 0] * dt  # type: ignore[no-any-return]

    @staticmethod
    def _law(total: FloatArray, heading: FloatArray, k_heading: FloatArray,
             max_omega: FloatArray, cap: FloatArray, lin0: FloatArray, omega0: FloatArray,
             max_accel: FloatArray | None, max_alpha: FloatArray | None, dt: float,
             twist: tuple[tuple[FloatArray, FloatArray], bool | NDArray[np.bool_]] | None
             ) -> tuple[FloatArray, ...]:
        """The model's step for each row: (v*, ω*) from `heading_control` (or the
        requested twist, on the rows it applies to), rate-limited, then `unicycle_step`;
        `command` and `displacement` both take it, so they agree bit for bit."""
        if twist is not None and twist[1] is True:
            v_star, w_star = twist[0]
        else:
            v_star, w_star = heading_control(total, heading, k_heading, max_omega, cap)
            if twist is not None:
                (v_tw, w_tw), rows = twist
                v_star, w_star = np.where(rows, v_tw, v_star), np.where(rows, w_tw, w_star)
        lin = rate_limit(v_star, lin0, max_accel, dt)
        omega = rate_limit(w_star, omega0, max_alpha, dt)
        h, vel = unicycle_step(heading, lin, omega, dt)
        return lin, omega, h, vel

    def advance(self) -> None:
        assert self._next is not None
        self.heading, self.lin, self.omega = self._next
        self._next = None

    def take(self, keep: NDArray[np.bool_]) -> None:
        for name in ("episodes", "k_heading", "max_omega", "max_v", "v_cap", "max_accel",
                     "max_alpha", "heading", "lin", "omega"):
            a = getattr(self, name)
            if a is not None:
                setattr(self, name, a[keep])
        if self._twist is not None:  # episodes ended between the request and the command
            self._twist = (self._twist[0][keep], self._twist[1][keep])

    def limits(self) -> dict[str, FloatArray | None]:
        return {"max_v": self.max_v, "max_omega": self.max_omega, "max_accel": self.max_accel,
                "max_alpha": self.max_alpha}
