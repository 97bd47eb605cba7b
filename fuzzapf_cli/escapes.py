"""Local-minimum escape strategies (`planner.escape`, or a planner named PLANNER+STRATEGY).

When the engine's stuck detector fires (no progress toward the goal for the window, or forces
that cancel), a strategy takes over the robot's direction of motion until progress resumes
(the robot gets closer to the goal than ever before) or the strategy hands back; the
planner's own forces are still computed and recorded. Each is documented with its source in
docs/model.md ("Escapes"). Strategies register by name (`@register_escape("wall_follow")`);
the scenario schema, `--planner fuzzy+wall_follow` and `compare` ask `escape_names()`.

A strategy instance serves one episode for one engagement: `engage` sees the world where the
robot got stuck, `command` returns a unit direction per step (or None to hand back). Lengths
are in force-law units; `rho`, `n_hat`, `rho0` are per obstacle, (k,) and (k, 2).

Every direction passes the guard (`safe_direction`) before the robot moves: the direction
nearest the strategy's whose step moves the robot into no body within its influence — per
body, not only the nearest one, checked on the step itself (the swept clearance of the
world's shapes along the displacement the robot's kinematic model will make of the
direction, which lags it under an acceleration limit or on a differential drive), so a
corner of two walls, a concave polygon or a map (one body, many walls) cannot ratchet the
robot into a wall. A strategy says how close it may come back
(`Escape.guard`).
"""

from __future__ import annotations

import math
from collections.abc import Callable
from typing import ClassVar

import numpy as np
from numpy.typing import NDArray

from .registry import Registry

FloatArray = NDArray[np.float64]
#: the swept clearance of a step: displacements (m, 2) -> the smallest ρ along each (m, k)
Sweep = Callable[[FloatArray], FloatArray]
#: the robot's step for each of m candidate directions (m, 2) -> its displacements (m, 2):
#: what its kinematic model makes of the direction (`kinematics.Drive.displacement`)
Move = Callable[[FloatArray], FloatArray]
#: how often one episode may engage an escape before it is stuck for good
MAX_ENGAGEMENTS = 5

#: strategy name -> its Escape class; `@register_escape("name")` sets `cls.name`
ESCAPES: Registry[type[Escape]] = Registry("escape strategy", attr="name")
register_escape = ESCAPES.register


def escape_names() -> tuple[str, ...]:
    """The registered strategies (not counting `none`, the paper's method)."""
    return ESCAPES.names()


def make_escape(name: str, seed: int, engagement: int) -> Escape:
    return ESCAPES[name](seed, engagement)


def _unit(v: FloatArray) -> FloatArray:
    n = math.hypot(float(v[0]), float(v[1]))
    return v / n if n > 0.0 else np.zeros(2)


def _left(v: FloatArray) -> FloatArray:
    return np.array([-v[1], v[0]])


#: directions the guard tries around the wanted one when that one is refused (every 2.5°)
RING = 144
#: how many of them (nearest first) the guard sweeps before the rest
GUARD_BATCH = 24


def safe_direction(want: FloatArray, rho: FloatArray, n_hat: FloatArray, rho0: FloatArray,
                   sweep: Sweep, step: float | Move, floor: float | None = None
                   ) -> FloatArray | None:
    """The unit direction nearest `want` (largest cosine) whose step moves the robot into
    no body within its influence, or None when there is none.

    `step` is the step the robot takes for a direction: a `Move` (directions -> the
    displacements the robot's kinematic model will actually make of them: under an
    acceleration limit, or on a differential drive, not along the direction), or a length
    (the step is the direction times it: a robot that goes where it is pointed). A
    direction is safe when along its step (`sweep`: the smallest ρ per body on the way)
    every body with ρ < ρ0 stays at least min(ρ, `floor`) away (no `floor`: ρ, its
    clearance now, so no step comes closer to it; a floor lets a strategy come back as
    close as the floor) and every other body stays clear (ρ > 0). Tried: `want`, its
    projections off each such body's normal and that body's two tangents (so motion along
    a wall is exact), then `RING` directions around it. A map or a concave polygon is one
    body with several walls: checking the step, not the normal, covers all of them.
    """
    u = _unit(np.asarray(want, dtype=np.float64))
    if not u.any():
        return None
    near = rho < rho0
    cands = [u]
    for n in n_hat[near]:
        t = _left(n)
        cands += [_unit(u - min(float(u @ n), 0.0) * n), t, -t]
    ang = math.atan2(float(u[1]), float(u[0])) + 2 * math.pi / RING * np.arange(1, RING)
    dirs = np.concatenate([np.array(cands).reshape(-1, 2),
                           np.stack([np.cos(ang), np.sin(ang)], axis=-1)])
    dirs = dirs[np.hypot(dirs[:, 0], dirs[:, 1]) > 0.0]
    keep = rho if floor is None else np.minimum(rho, floor)
    scale = 1.0 + float(np.abs(rho[np.isfinite(rho)]).max(initial=0.0))
    move: Move = step if callable(step) else (lambda d: d * step)  # type: ignore[operator]

    def passes(d: FloatArray) -> FloatArray:
        disp = move(d)
        reach = float(np.hypot(disp[:, 0], disp[:, 1]).max(initial=0.0))
        return _passes(sweep(disp), near, keep, 1e-9 * (scale + reach))

    # the wanted direction alone first: the guard passes it on most steps
    if passes(dirs[:1])[0]:
        return dirs[0]
    # then the others, nearest first, a batch at a time (a sweep's cost is mostly per
    # call): the first batch with a safe direction holds the nearest one, and the stable
    # sort keeps the earlier of equally near ones, as one pass over all of them would
    cos = dirs @ u
    order = np.argsort(-cos, kind="stable")
    order = order[order != 0]
    for idx in (order[:GUARD_BATCH], order[GUARD_BATCH:]):
        good = idx[passes(dirs[idx])] if idx.size else idx
        if good.size:
            return dirs[good[int(np.argmax(cos[good]))]]
    return None


def _passes(gap: FloatArray, near: FloatArray, keep: FloatArray, tol: float) -> FloatArray:
    """Which steps (m,) keep each body's swept clearance `gap` (m, k) where the guard
    wants it: ≥ `keep` − tol for the bodies `near` (within their influence), > 0 else."""
    return np.all(np.where(near, gap >= keep - tol, gap > 0.0), axis=-1)


class Escape:
    """One engagement of a strategy in one episode."""

    name: ClassVar[str] = ""
    #: how close the guard (`safe_direction`) lets the strategy come to a body within its
    #: influence: "now" — never closer than it is (no step into any body); "engaged" — no
    #: closer than min(now, the nearest clearance where the robot got stuck), so a strategy
    #: may close in on a wall it follows, never nearer than it started
    guard: ClassVar[str] = "now"

    def __init__(self, seed: int, engagement: int) -> None:
        self.seed, self.engagement, self.steps = seed, engagement, 0
        self.floor = math.inf

    def start(self, x: FloatArray, goal: FloatArray, rho: FloatArray, n_hat: FloatArray,
              rho0: FloatArray, previous: Escape | None = None) -> None:
        """The engine's call when the stuck detector fires: note the clearance, `engage`;
        `previous` is the engagement in force when the detector fired during it (the
        escape made no progress for a window), which `resume` may continue."""
        self.floor = float(rho.min()) if len(rho) else math.inf
        self.engage(x, goal, rho, n_hat, rho0)
        if previous is not None:
            self.resume(previous)

    def resume(self, previous: Escape) -> None:
        """Continue `previous`, the engagement this one follows without a hand-back in
        between; by default each engagement starts afresh."""

    def steer(self, x: FloatArray, goal: FloatArray, rho: FloatArray, n_hat: FloatArray,
              rho0: FloatArray, toward: Callable[[FloatArray], FloatArray], sweep: Sweep,
              step: float | Move) -> FloatArray | None:
        """The engine's call each step: `command`, through the guard (`safe_direction`
        for the step `step` the robot takes); None hands back, also when no direction is
        safe."""
        d = self.command(x, goal, rho, n_hat, rho0, toward)
        if d is None or not len(rho):
            return d
        return safe_direction(d, rho, n_hat, rho0, sweep, step,
                              self.floor if self.guard == "engaged" else None)

    def engage(self, x: FloatArray, goal: FloatArray, rho: FloatArray, n_hat: FloatArray,
               rho0: FloatArray) -> None:
        raise NotImplementedError

    def command(self, x: FloatArray, goal: FloatArray, rho: FloatArray, n_hat: FloatArray,
                rho0: FloatArray, toward: Callable[[FloatArray], FloatArray]
                ) -> FloatArray | None:
        """The unit direction of motion for this step, or None to hand back to the planner.
        `toward(g)` is the planner's resultant with the goal moved to g."""
        raise NotImplementedError


@register_escape("wall_follow")
class WallFollow(Escape):
    """Boundary following (Lumelsky & Stepanov 1987, the Bug algorithms): move along the
    tangent of the nearest body, t = side·(−n̂_y, n̂_x), on the side that turns toward
    the goal (left on a tie), keeping the clearance it had when it engaged:
    d = t + clip((ρ_e − ρ)/ρ_e, −1, 1)·n̂. Side and clearance are chosen once per
    boundary, as Bug does: an engagement that follows one without a hand-back (following
    the wall took longer than the no-progress window, in a deep trap) resumes them; a
    fresh choice there turned the robot back into the trap, to and fro until it had no
    engagements left."""

    guard = "engaged"  # its clearance term closes in on the wall it follows

    def engage(self, x, goal, rho, n_hat, rho0):  # type: ignore[no-untyped-def]
        j = int(np.argmin(rho))
        to_goal = _unit(goal - x)
        self.side = 1.0 if float(_left(n_hat[j]) @ to_goal) >= 0.0 else -1.0
        self.keep = max(float(rho[j]), 1e-9)

    def resume(self, previous: Escape) -> None:
        if isinstance(previous, WallFollow):
            self.side, self.keep, self.floor = previous.side, previous.keep, previous.floor

    def command(self, x, goal, rho, n_hat, rho0, toward):  # type: ignore[no-untyped-def]
        j = int(np.argmin(rho))
        n = n_hat[j]
        push = min(max((self.keep - float(rho[j])) / self.keep, -1.0), 1.0)
        return _unit(self.side * _left(n) + push * n)


@register_escape("virtual_goal")
class VirtualGoal(Escape):
    """A temporary target beside the trap (after the temporary target points of
    Silva-Contreras & Godoy-Calderon 2024): the planner's own field, attracted to a point
    4·ρ0 of the nearest body to the side of the goal direction away from that body (left
    on a tie), until the robot is within ρ0 of it."""

    guard = "engaged"  # the planner's field toward the target passes the trap's walls

    def engage(self, x, goal, rho, n_hat, rho0):  # type: ignore[no-untyped-def]
        j = int(np.argmin(rho))
        to_goal = _unit(goal - x)
        body_left = float(_left(to_goal) @ -n_hat[j]) > 0.0  # the body lies left of the way
        perp = -_left(to_goal) if body_left else _left(to_goal)
        self.reach = float(rho0[j])
        self.target = x + 4.0 * self.reach * perp

    def command(self, x, goal, rho, n_hat, rho0, toward):  # type: ignore[no-untyped-def]
        if math.hypot(*(self.target - x)) <= self.reach:
            return None
        return _unit(toward(self.target))


@register_escape("random_walk")
class RandomWalk(Escape):
    """Random motions (Barraquand & Latombe 1991, the randomized path planner's escape from
    local minima): a uniformly random direction, held for a random 20–60 steps; the guard
    turns it off every body within its influence (the nearest safe direction: along a
    wall, out of a corner). Seeded by the scenario's `sim.seed` and the engagement number,
    so runs repeat bit for bit."""

    def engage(self, x, goal, rho, n_hat, rho0):  # type: ignore[no-untyped-def]
        rng = np.random.default_rng([self.seed, self.engagement])
        a = rng.uniform(-math.pi, math.pi)
        self.dir = np.array([math.cos(a), math.sin(a)])
        self.left = int(rng.integers(20, 61))

    def command(self, x, goal, rho, n_hat, rho0, toward):  # type: ignore[no-untyped-def]
        self.left -= 1
        return None if self.left < 0 else self.dir
