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
"""

from __future__ import annotations

import math
from collections.abc import Callable
from typing import ClassVar

import numpy as np
from numpy.typing import NDArray

from .registry import Registry

FloatArray = NDArray[np.float64]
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


class Escape:
    """One engagement of a strategy in one episode."""

    name: ClassVar[str] = ""

    def __init__(self, seed: int, engagement: int) -> None:
        self.seed, self.engagement, self.steps = seed, engagement, 0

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
    tangent of the nearest body, on the side that turns toward the goal (left on a tie),
    keeping the clearance it had when it engaged: d = t + clip((ρ_e − ρ)/ρ_e, −1, 1)·n̂."""

    def engage(self, x, goal, rho, n_hat, rho0):  # type: ignore[no-untyped-def]
        j = int(np.argmin(rho))
        to_goal = _unit(goal - x)
        self.side = 1.0 if float(_left(n_hat[j]) @ to_goal) >= 0.0 else -1.0
        self.keep = max(float(rho[j]), 1e-9)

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
    local minima): a uniformly random direction, held for a random 20–60 steps, its
    component into the nearest body removed while inside that body's ρ0. Seeded by the
    scenario's `sim.seed` and the engagement number, so runs repeat bit for bit."""

    def engage(self, x, goal, rho, n_hat, rho0):  # type: ignore[no-untyped-def]
        rng = np.random.default_rng([self.seed, self.engagement])
        a = rng.uniform(-math.pi, math.pi)
        self.dir = np.array([math.cos(a), math.sin(a)])
        self.left = int(rng.integers(20, 61))

    def command(self, x, goal, rho, n_hat, rho0, toward):  # type: ignore[no-untyped-def]
        self.left -= 1
        if self.left < 0:
            return None
        d = self.dir
        if len(rho):
            j = int(np.argmin(rho))
            into = float(d @ n_hat[j])
            if rho[j] < rho0[j] and into < 0.0:
                d = d - into * n_hat[j]
        return _unit(d)
