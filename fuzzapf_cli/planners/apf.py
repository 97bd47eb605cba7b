"""What the three artificial-potential-field planners share: the fuzzy inputs (d, θ, ΔV),
the attraction of eq (3) or (9), gains, the hot path, the recorded channels and the
potential shown by `plot --field`."""

from __future__ import annotations

from typing import ClassVar

import numpy as np

from .. import fields
from .base import Channel, FloatArray, Forces, Planner, World


def heading(v: FloatArray, x: FloatArray, goal: FloatArray) -> FloatArray:
    """Unit direction of motion (..., 2): along v, or toward the goal while v is zero."""
    speed, u = fields.goal_geometry(np.zeros_like(v), v)
    _, to_goal = fields.goal_geometry(x, goal)
    return np.where((speed > 0.0)[..., None], u, to_goal)


def reference_direction(w: World, reference: str) -> FloatArray:
    """The direction θ and ΔV are measured from (..., 2), per `planner.theta_reference`.

    "goal": the unit vector toward the goal, the robot's intended direction of motion (at
    the goal itself: its heading). "heading": the direction of its current velocity. Near
    an obstacle the velocity reverses every step in a period-2 bounce, so with "heading" θ
    jumps between ≈ 0 and ≈ ±π and the asymmetric tables alternate between their largest
    and smallest gains (docs/model.md, "Fuzzy inputs").
    """
    if reference == "heading":
        return heading(w.v, w.x, w.goal)
    dist, to_goal = fields.goal_geometry(w.x, w.goal)
    if np.all(dist > 0.0):
        return to_goal
    return np.where((dist > 0.0)[..., None], to_goal, heading(w.v, w.x, w.goal))


def fuzzy_inputs(
    world: World, rho: FloatArray, h: FloatArray
) -> tuple[FloatArray, FloatArray, FloatArray]:
    """The controllers' inputs per obstacle (..., k): d, θ and ΔV.

    - d = ρ, the surface-to-surface distance in metres (universe (0, 2) m); `rho` is passed
      in metres.
    - θ = signed angle from the reference direction ĥ (`reference_direction`: toward the
      goal by default) to the direction robot → the body's bearing point
      (`geometry.Shape.bearing`: a disc's centre, the nearest boundary point of a wall or
      polygon, the nearest wall of a map), in (−π, π]; 0 means dead ahead, positive to
      the left (counter-clockwise).
    - ΔV = (v − v0)·ĥ / (|v| + |v0|): the relative velocity along ĥ, normalised into
      [−1, 1]. Positive: the robot gains on what lies ahead; negative: what lies behind
      gains on the robot. (Table 2 fires its large gains for PBV ahead
      (θ ≈ 0) and NBV behind (θ ≈ ±π): exactly the closing cases under this reading.)
    """
    rel = world.shape.bearing(world.x[..., None, :] - world.obs_pos)
    hx, hy = h[..., 0:1], h[..., 1:2]
    theta = np.arctan2(hx * rel[..., 1] - hy * rel[..., 0], hx * rel[..., 0] + hy * rel[..., 1])
    dvel = world.v[..., None, :] - world.obs_vel
    along = dvel[..., 0] * hx + dvel[..., 1] * hy
    norm = np.hypot(world.v[..., 0:1], world.v[..., 1:2]) + np.hypot(
        world.obs_vel[..., 0], world.obs_vel[..., 1]
    )
    # norm = 0 only when both velocities are 0, and then along = 0: the floor gives ΔV = 0.
    # Clipped because rounding can put |ΔV| a hair above 1 when the velocities are parallel.
    dv = np.minimum(np.maximum(along / np.maximum(norm, fields.TINY), -1.0), 1.0)
    return rho, theta, dv


#: The channels every APF planner records: forces, gains per obstacle, the fuzzy inputs
#: (computed for every planner, so logs of different planners compare). Topics and keys are
#: the log layout's `/forces` and `/fuzzy` messages.
APF_CHANNELS: tuple[Channel, ...] = (
    Channel("f_att", "step", vector=True, topic="/forces", key="att", label="F_att"),
    Channel("f_rep", "obstacle", vector=True, topic="/forces", key="rep", label="F_rep"),
    Channel("eta", "obstacle", topic="/fuzzy", label="η", panel=True),
    Channel("k_v_rep", "obstacle", topic="/fuzzy", label="K'_v", panel=True),
    Channel("d", "obstacle", topic="/fuzzy", label="d", unit="m"),
    Channel("theta", "obstacle", topic="/fuzzy", label="θ", unit="rad"),
    Channel("dv", "obstacle", topic="/fuzzy", label="ΔV"),
)


class APFPlanner(Planner):
    """Common parts: gains from the scenario, the attraction of eq (3) or (9)."""

    uses_velocity: ClassVar[bool] = False
    channels = APF_CHANNELS
    parameters = ("xi", "eta", "length_unit")

    def __init__(self, cfg) -> None:  # type: ignore[no-untyped-def]
        super().__init__(cfg)
        cls = type(self)
        self._gains_are_fixed = _defined_in(cls, "gains") is _defined_in(cls, "fixed_gains")

    @property
    def batch_invariant(self) -> bool:
        """Fixed gains: every step is elementwise numpy over episodes, so yes. Gains from a
        subclass's own `gains()`: not known, so no; a planner whose gains are proven
        batch-invariant says so (the fuzzy planner: its controllers evaluate each point on
        its own, docs/model.md "Batch invariance")."""
        return self._gains_are_fixed

    def attraction(self, w: World) -> FloatArray:
        f = fields.attractive_force(w.x, w.goal, self.cfg.xi)
        if self.uses_velocity:
            f = f + fields.attractive_velocity_force(w.v, w.v_goal, self.cfg.k_v)
        return f

    def gains(
        self, d: FloatArray, theta: FloatArray, dv: FloatArray
    ) -> tuple[FloatArray, FloatArray]:
        """η and K'_v per obstacle: fixed for the traditional and improved planners."""
        return np.full_like(d, self.cfg.eta), np.full_like(d, self.cfg.k_v_rep)

    def repulsion(
        self, w: World, rho: FloatArray, n_hat: FloatArray, eta: FloatArray, k_v_rep: FloatArray
    ) -> FloatArray:
        raise NotImplementedError

    def repulsive_potential(self, w: World, rho: FloatArray, eta: FloatArray) -> FloatArray:
        """Each obstacle's repulsive potential (..., k) whose gradient `repulsion` follows."""
        raise NotImplementedError

    def forces(self, w: World) -> Forces:
        """Forces at `w`, with every per-obstacle quantity (what the record holds)."""
        rho, n_hat = w.clearance()
        h = reference_direction(w, self.cfg.theta_reference)
        d, theta, dv = fuzzy_inputs(w, rho * self.cfg.length_unit, h)
        eta, k_v_rep = self.gains(d, theta, dv)
        att = self.attraction(w)
        rep = self.repulsion(w, rho, n_hat, eta, k_v_rep)
        return Forces(att + rep.sum(axis=-2), rho, {
            "f_att": att, "f_rep": rep, "eta": eta, "k_v_rep": k_v_rep, "d": d,
            "theta": theta, "dv": dv})

    def resultant(self, w: World) -> tuple[FloatArray, FloatArray, FloatArray, bool]:
        """The engine's hot path: (F_total, F_att, ρ, acted) at `w`, nothing else.

        Outside its influence ρ0 an obstacle adds exactly 0 to every repulsive term whatever
        its gains (`active`), so nothing repulsive is computed while no obstacle is active
        (then F_total is F_att and `acted` is False), and the gains (the fuzzy controllers)
        only for the active ones. Equals `forces` to rounding (docs/model.md, "Hot path and
        record").
        """
        rel = w.x[..., None, :] - w.obs_pos
        rho, partial = w.shape.clearance(rel, w.robot_radius)
        att = self.attraction(w)
        active = self.active(w, rho)
        if not active.any():
            return att, att, rho, False
        n_hat = w.shape.gradient(rel, partial)
        eta, k_v_rep = self.active_gains(w, rho, active)
        rep = self.repulsion(w, rho, n_hat, eta, k_v_rep)
        return att + rep.sum(axis=-2), att, rho, True

    def fixed_gains(self) -> tuple[float, float]:
        """(η, K'_v) as scalars, valid while `gains` (defined beside this method) returns
        them for every obstacle."""
        return self.cfg.eta, self.cfg.k_v_rep

    def active_gains(
        self, w: World, rho: FloatArray, active: FloatArray
    ) -> tuple[FloatArray | float, FloatArray | float]:
        """Gains for the hot path, where only the `active` obstacles' gains matter.

        The scalars of `fixed_gains` when the class that defines `gains` also defines
        `fixed_gains` (the force laws broadcast them); otherwise `gains` of the fuzzy inputs,
        so a subclass that overrides only `gains` still moves the robot as its record says.
        """
        if self._gains_are_fixed:
            return self.fixed_gains()
        h = reference_direction(w, self.cfg.theta_reference)
        return self.gains(*fuzzy_inputs(w, rho * self.cfg.length_unit, h))

    def active(self, w: World, rho: FloatArray) -> FloatArray:
        """Obstacles whose repulsion can be non-zero: inside ρ0 — or all of them when the
        reading of eq (10) keeps its ρ > ρ0 branch (the velocity term acts at any distance).
        A planner with a longer-range law must override this, or the hot path drops it."""
        beyond = self.cfg.velocity_repulsion in fields.VELOCITY_MODES_BEYOND_RHO0
        if self.uses_velocity and beyond:
            return np.ones_like(rho, dtype=bool)
        return rho < w.rho0

    def potentials(self, w: World, f: Forces) -> tuple[FloatArray, FloatArray] | None:
        """U_att (eq 1) and each obstacle's U_rep (eq 2 or 5, with the planner's goal factor)
        with the gains the planner used (`f.eta`). The velocity terms of eqs (9) and (10) are
        not gradients and have no potential: U covers the positional laws only."""
        u_att = fields.attractive_potential(w.x, w.goal, self.cfg.xi)
        return u_att, self.repulsive_potential(w, f.rho, f.eta)


def _defined_in(cls: type, name: str) -> type:
    """The class in `cls`'s MRO whose body defines `name`."""
    return next(c for c in cls.__mro__ if name in vars(c))
