"""The dynamic window approach (DWA) (docs/model.md, "DWA").

Fox, Burgard & Thrun, "The dynamic window approach to collision avoidance", IEEE Robotics &
Automation Magazine 4(1):23–33, 1997. Their robot is synchro-drive and DWA searches its
(v, ω). DWA searches the robot's own commands: on the differential-drive robot the classic
(v, ω) (`choose_twist`: arcs sampled at the engine's steps, the chosen (v, ω) commanded as it
is); on the holonomic point robot (the paper's) its (v_x, v_y) (`choose`):

- the **dynamic window** is every velocity reachable within one step, |v' − v| ≤ a_max·dt,
  within the speed limit |v'| ≤ v_max; without an acceleration limit, the whole speed disc.
  It is sampled on a fixed polar grid of the unit disc (`unit_disc_grid`: standing still,
  rings of speeds × directions) scaled into the window; samples beyond v_max are moved
  radially onto it (the nearest point of the speed disc, which stays inside the window
  because the window is convex);
- each sample is held for the prediction **horizon** while the obstacles move on with their
  current velocities (predicted motion); the smallest gap and the first contact over the
  horizon are the shapes' swept gap and first contact of that straight relative motion;
- a sample is **admissible** when it touches no obstacle within the horizon (Fox's "the
  robot can stop before it reaches the obstacle", with the horizon in place of the braking
  distance, since stopping does not avoid a moving obstacle);
- the **objective** G = α·heading + β·clearance + γ·velocity, each term in [0, 1]:
  heading = 1 − |angle between v' and the direction from x + v'·dt to the goal| / π (0 for
  standing still), clearance = min(smallest predicted gap / clearance_range, 1),
  velocity = |v'| / v_max;
- the chosen velocity maximises G over the admissible samples; when none is admissible, the
  sample whose first contact comes latest (then the best G) is taken.

Candidate arrays are (C, ..., k): the sample axis leads, so the episode dimensions of the
state and of the shapes' parameters broadcast after it.
"""

from __future__ import annotations

import functools
import math
from collections import deque
from dataclasses import dataclass, replace

import numpy as np
from numpy.typing import NDArray

from ..geometry import Disc, Shape
from ..kinematics import unicycle_step
from .base import Channel, FloatArray, Forces, Motion, Planner, World
from .registry import register


@functools.cache
def unit_disc_grid(rings: int, headings: int) -> FloatArray:
    """Samples of the unit disc (1 + rings·headings, 2): the origin (standing still) and
    `rings` evenly spaced radii up to 1, each at `headings` evenly spaced directions from
    +x. Polar rather than square, so that every direction can be taken at full speed."""
    if rings < 1 or headings < 3:
        raise ValueError(f"the DWA grid needs rings >= 1 and headings >= 3, got {rings}, "
                         f"{headings}")
    ang = 2.0 * np.pi * np.arange(headings) / headings
    rad = np.arange(1, rings + 1) / rings
    ring = np.stack([np.cos(ang), np.sin(ang)], axis=-1)
    pts = np.concatenate([np.zeros((1, 2)), (rad[:, None, None] * ring).reshape(-1, 2)])
    pts.setflags(write=False)
    return pts


def dynamic_window(v: FloatArray, v_max: FloatArray, reach: FloatArray | None,
                   grid: FloatArray) -> FloatArray:
    """Candidate velocities (C, ..., 2) for velocities v (..., 2): `grid` scaled into the
    window. reach (...) = a_max·dt, the largest change in one step (None: no acceleration
    limit, the window is the speed disc |v'| ≤ v_max (...)); samples beyond v_max are moved
    radially onto it."""
    g = grid.reshape(len(grid), *(1,) * (v.ndim - 1), 2)
    if reach is None:
        return g * v_max[..., None]
    cand = v + reach[..., None] * g
    speed = np.sqrt(cand[..., 0] * cand[..., 0] + cand[..., 1] * cand[..., 1])
    scale = np.minimum(1.0, v_max / np.maximum(speed, 1e-300))
    return cand * scale[..., None]


def heading_term(cand: FloatArray, x: FloatArray, goal: FloatArray, dt: float,
                 step: FloatArray | None = None, moving: NDArray[np.bool_] | None = None
                 ) -> FloatArray:
    """1 − |angle(v', goal − (x + v'·dt))| / π per candidate (C, ...); 0 for v' = 0.
    `step` = v'·dt and `moving` = (v' ≠ 0) when the caller has them."""
    to_goal = goal - (x + (cand * dt if step is None else step))
    cross = cand[..., 0] * to_goal[..., 1] - cand[..., 1] * to_goal[..., 0]
    dot = cand[..., 0] * to_goal[..., 0] + cand[..., 1] * to_goal[..., 1]
    term = 1.0 - np.abs(np.arctan2(cross, dot)) / np.pi
    return np.where((cand != 0.0).any(axis=-1) if moving is None else moving, term, 0.0)


@dataclass(frozen=True, slots=True)
class Decision:
    """DWA's choice per episode: velocity (..., 2); the chosen sample's heading, clearance
    and speed terms and its objective G (...); how many samples were admissible (...); the
    chosen sample's predicted smallest gap to each obstacle (..., k), None unless asked for;
    ρ (..., k), the robot's clearance to each obstacle now (the engine needs it too)."""

    velocity: FloatArray
    heading: FloatArray
    clearance: FloatArray
    speed: FloatArray
    objective: FloatArray
    admissible: FloatArray
    gap: FloatArray | None
    rho: FloatArray
    #: on the differential-drive robot, the chosen (v, ω) (..., 2); None on the point
    twist: FloatArray | None = None


#: bodies are taken a little faster than they are when obstacles are left out, and their
#: gaps a little smaller (rounding: the slack is far above a few ulp of the lengths)
SAFETY = 1.0 + 1e-9


def _rows_of(a: FloatArray | float, n: int, tail: tuple[int, ...] = ()) -> FloatArray:
    """A per-episode quantity (a scalar, (*tail), (1, *tail) or (n, *tail)) as an
    (n, *tail) array (a view where it can be)."""
    if isinstance(a, float | int):
        return np.full((n, *tail), float(a))
    a = np.asarray(a, dtype=float)
    if a.shape[:1] == (n,) and a.ndim == len(tail) + 1:
        return a
    if n == 1:
        return a.reshape(1, *tail)
    return np.broadcast_to(a, (n, *tail))


@dataclass(frozen=True, slots=True)
class Setting:
    """What stays fixed over a run, per episode (E,): the speed limit v_max, the largest
    change of velocity in a step (None: no acceleration limit), the robot's radius, the
    clearance range (force-law units); for disc obstacles their radii and radii + robot
    radius (E, k) (None for other bodies); the culling test's coefficients (`reachable`);
    without an acceleration limit the window is the same at every step, so its samples,
    their one-step displacements, which of them move and their speed terms are kept
    (`fixed`). Built once per run by the planner (`setting_of`)."""

    n: int
    v_max: FloatArray
    reach: FloatArray | None
    inflate: FloatArray
    clearance_range: FloatArray
    radius: FloatArray | None
    reach_r: FloatArray | None
    near_a: float
    near_b: FloatArray
    fixed: tuple[FloatArray, FloatArray, NDArray[np.bool_], FloatArray] | None
    #: the differential drive's (v, ω) search: its turn-rate limit and α·dt (None: no
    #: limit) and the prediction's whole steps; None on the point robot
    turn: tuple[FloatArray, FloatArray | None] | None = None
    steps: int = 0


def setting_of(w: World, clearance_range: float | FloatArray, horizon: float,
               grid: FloatArray) -> Setting:
    """The `Setting` of world `w` (its motion, shape and robot radius)."""
    mo = w.motion
    if mo is None:
        raise ValueError("DWA needs the robot's limits (World.motion)")
    n = len(w.x) if w.x.ndim == 2 else 1
    cap = _rows_of(mo.max_speed, n)
    v_max = np.where(np.isinf(cap), _rows_of(mo.speed, n), cap)
    reach = None if mo.accel is None else _rows_of(mo.accel, n) * mo.dt
    inflate, cr = _rows_of(w.robot_radius, n), _rows_of(clearance_range, n)
    radius = reach_r = None
    if isinstance(w.shape, Disc):
        radius = _rows_of(w.shape.radius, n, (w.obs_pos.shape[-2],))
        reach_r = radius + inflate[:, None]
    fixed = None
    if reach is None:
        cand = dynamic_window(np.zeros((n, 2)), v_max, None, grid)
        speed = np.sqrt(cand[..., 0] * cand[..., 0] + cand[..., 1] * cand[..., 1]) / v_max
        fixed = (cand, cand * mo.dt, (cand != 0.0).any(axis=-1), speed)
    return Setting(n, v_max, reach, inflate, cr, radius, reach_r, horizon * SAFETY * SAFETY,
                   ((v_max * (horizon * SAFETY) + cr) * SAFETY)[:, None], fixed)


def twist_setting_of(w: World, clearance_range: float | FloatArray, horizon: float
                     ) -> Setting:
    """The `Setting` of the (v, ω) search on the differential-drive robot of `w.drive`:
    its max_v, max_accel, max_omega and max_alpha, the prediction over the horizon rounded
    up to whole steps (the culling test takes that longer time)."""
    mo, drive = w.motion, w.drive
    if mo is None or drive is None:
        raise ValueError("DWA on the differential drive needs World.motion and World.drive")
    lim = drive.limits()
    n = len(w.x) if w.x.ndim == 2 else 1
    steps = max(1, math.ceil(horizon / mo.dt - 1e-9))
    base = setting_of(w, clearance_range, steps * mo.dt, np.zeros((1, 2)))
    accel, alpha = lim.get("max_accel"), lim.get("max_alpha")
    return replace(base, v_max=_rows_of(lim["max_v"], n),  # type: ignore[arg-type]
                   reach=None if accel is None else _rows_of(accel, n) * mo.dt,
                   near_b=((_rows_of(lim["max_v"], n) * (steps * mo.dt * SAFETY)  # type: ignore[arg-type]
                            + base.clearance_range) * SAFETY)[:, None],
                   fixed=None, steps=steps,
                   turn=(_rows_of(lim["max_omega"], n),  # type: ignore[arg-type]
                         None if alpha is None else _rows_of(alpha, n) * mo.dt))


def reachable(rho: FloatArray, o_speed: FloatArray, st: Setting) -> NDArray[np.bool_]:
    """Which (episode, obstacle) pairs can come within the clearance range of some sample
    within the horizon H: ρ (E, k) now, o_speed (E, k) the obstacles' speeds. A pair with
    ρ ≥ (v_max + |v_obs|)·H + range (times 1 + 1e-9, ρ times 1 − 1e-9, for rounding) keeps
    its gap at or above the range for every sample (|v'| ≤ v_max), so it changes no
    clearance term (min(gap / range, 1) is 1 with or without it) and bars no sample:
    leaving it out is exact."""
    return rho * (1.0 - 1e-9) < o_speed * st.near_a + st.near_b


class _Pairs:
    """The reachable (episode, obstacle) pairs, flat (P,) in episode-major order, and the
    episodes that have any (`rows`, with where their pairs start)."""

    def __init__(self, near: NDArray[np.bool_]) -> None:
        self.e, self.o = np.nonzero(near)
        self.one = len(near) == 1
        if not self.one:
            self.rows, self.starts = np.unique(self.e, return_index=True)

    def reduce(self, a: FloatArray, n: int, fill: float) -> FloatArray:
        """The minimum over each episode's pairs of `a` (C, P) -> (C, n), `fill` where none
        (min is exact: the same whichever pairs are grouped how)."""
        if self.one:
            return a.min(axis=1, keepdims=True)
        out = np.full((len(a), n), fill)
        out[:, self.rows] = np.minimum.reduceat(a, self.starts, axis=1)
        return out


def disc_gap(rel: FloatArray, disp: FloatArray, reach_r: FloatArray, radius: FloatArray,
             inflate: FloatArray) -> tuple[FloatArray, FloatArray | None]:
    """Discs' swept gap and first contact together, with the arithmetic of
    `Disc.swept_gap` and `Disc.first_contact` (so the same bits) sharing their dot products:
    rel (P, 2), disp (C, P, 2), radius, inflate and reach_r = radius + inflate (P,) (or any
    shapes that broadcast so: the arcs' (C, P, N, 2) and (P, 1)). The first contact (the
    fraction of the step; inf where the pair does not touch) is None when no pair touches."""
    d0, d1 = disp[..., 0], disp[..., 1]
    r0, r1 = rel[..., 0], rel[..., 1]
    dd = d0 * d0 + d1 * d1
    ad = r0 * d0 + r1 * d1
    den = np.maximum(dd, 1e-300)
    frac = np.minimum(np.maximum(-ad / den, 0.0), 1.0)
    gap = np.hypot(r0 + frac * d0, r1 + frac * d1) - radius - inflate
    touch = gap <= 0.0
    if not touch.any():
        return gap, None
    c = r0 * r0 + r1 * r1 - reach_r * reach_r
    root = np.sqrt(np.maximum(ad * ad - dd * c, 0.0))
    s = np.minimum(np.maximum((-ad - root) / den, 0.0), 1.0)
    when = np.where((c <= 0.0) | (dd == 0.0), 0.0, s)
    return gap, np.where(touch, when, np.inf)


def _near_only(near: NDArray[np.bool_], shape: Shape, rel: FloatArray, obs_vel: FloatArray
               ) -> tuple[Shape, FloatArray, FloatArray]:
    """The obstacles (other bodies than discs) that some episode can reach (`reachable`):
    their shape and rel, obs_vel (E, k', 2). Keeping an obstacle one episode cannot reach
    for it changes nothing for that episode (its gap stays at or above the range, it
    touches nothing), so each episode's result is the same whatever shares its batch."""
    if near.all():
        return shape, rel, obs_vel
    idx = np.flatnonzero(near.any(axis=0))
    return shape.take(idx), rel[:, idx], obs_vel[:, idx]


def predict(cand: FloatArray, rel: FloatArray, rho: FloatArray, obs_vel: FloatArray,
            shape: Shape, st: Setting, horizon: float, robot_radius: float | FloatArray
            ) -> tuple[FloatArray, FloatArray | None]:
    """Each sample's smallest predicted gap over the horizon divided by the clearance range
    and capped at 1 (C, E), and its first contact (C, E) as a fraction of the horizon (inf:
    none; None when no sample of any episode touches anything). cand (C, E, 2), rel and
    obs_vel (E, k, 2), ρ (E, k), robot_radius as the world gives it. Only the pairs
    `reachable` says can matter are computed: for discs pair by pair, for other bodies the
    obstacles some episode can reach (`_near_only`)."""
    n_c, n = cand.shape[:2]
    near = reachable(rho, np.hypot(obs_vel[..., 0], obs_vel[..., 1]), st)
    if not near.any():
        return np.ones((n_c, n)), None
    cr = st.clearance_range
    if st.radius is not None:
        pairs = _Pairs(near)
        e, o = pairs.e, pairs.o
        # one episode: its samples broadcast against the pairs without a gather
        at = cand if pairs.one else cand[:, e, :]
        disp = (at - obs_vel[e, o]) * horizon  # (C, P, 2)
        gap, first = disc_gap(rel[e, o], disp, st.reach_r[e, o], st.radius[e, o],  # type: ignore[index]
                              st.inflate[e])
        clear = np.minimum(pairs.reduce(gap, n, np.inf) / cr, 1.0)
        return clear, None if first is None else pairs.reduce(first, n, np.inf)
    o_shape, o_rel, o_vel = _near_only(near, shape, rel, obs_vel)
    inflate = robot_radius
    disp = (cand[..., None, :] - o_vel) * horizon  # (C, E, k', 2)
    start = np.broadcast_to(o_rel, disp.shape)
    gap, _ = o_shape.swept_gap(start, disp, inflate)
    clear = np.minimum(gap.min(axis=-1) / cr, 1.0)
    touch = gap <= 0.0
    if not touch.any():
        return clear, None
    when = o_shape.first_contact(start, disp, inflate)
    return clear, np.where(touch, when, np.inf).min(axis=-1)


def rank(g: FloatArray, first: FloatArray | None, span: float
         ) -> tuple[NDArray[np.intp], FloatArray]:
    """The chosen sample per episode (E,) and how many samples were admissible (E,): the
    best objective G (C, E) among the admissible samples (no contact within the horizon);
    where none is, the latest first contact, then the better objective (first contact in
    [0, 1] outweighs G / span · 1e-3)."""
    if first is None:
        return g.argmax(axis=0), np.full(g.shape[1], float(len(g)))
    ok = np.isinf(first)
    n_ok = ok.sum(axis=0).astype(float)
    best = np.where(ok, g, -np.inf).argmax(axis=0)
    none = n_ok == 0.0
    if none.any():
        fallback = (np.minimum(first, 1.0) * span * 0.5 + g / span * 1e-3).argmax(axis=0)
        best = np.where(none, fallback, best)
    return best, n_ok


def choose(w: World, *, alpha: float, beta: float, gamma: float,
           clearance_range: float | FloatArray, horizon: float, rings: int,
           headings: int, details: bool = True, setting: Setting | None = None) -> Decision:
    """The DWA velocity for one step at `w` (module docstring); w.motion gives the limits,
    clearance_range is in force-law units (a float, or one per episode). `details` also
    gives the chosen sample's predicted gap to every obstacle (the record's channel);
    `setting` is `setting_of(w, ...)` when the caller keeps it over a run.

    Works on a leading episode axis (one episode: a world without it, treated as E = 1);
    each episode's decision depends on its own rows only, with the same arithmetic whatever
    else is in the batch (bit for bit: `DwaPlanner.batch_invariant`)."""
    grid = unit_disc_grid(rings, headings)
    st = setting_of(w, clearance_range, horizon, grid) if setting is None else setting
    single = w.x.ndim == 1
    n, k = st.n, w.obs_pos.shape[-2]
    x = w.x.reshape(n, 2)
    goal = w.goal.reshape(n, 2) if w.goal.size == 2 * n else _rows_of(w.goal, n, (2,))
    dt = w.motion.dt  # type: ignore[union-attr]
    if st.fixed is None:
        cand = dynamic_window(w.v.reshape(n, 2), st.v_max, st.reach, grid)  # (C, E, 2)
        step = moving = None
        speed = np.sqrt(cand[..., 0] * cand[..., 0] + cand[..., 1] * cand[..., 1]) / st.v_max
    else:
        cand, step, moving, speed = st.fixed
    rel = x[:, None, :] - w.obs_pos  # (E, k, 2)
    obs_vel = w.obs_vel if w.obs_vel.shape == rel.shape else _rows_of(w.obs_vel, n, (k, 2))
    rho = w.shape.clearance(rel, w.robot_radius)[0]
    if k:
        clear, first = predict(cand, rel, rho, obs_vel, w.shape, st, horizon, w.robot_radius)
    else:
        clear, first = np.ones(cand.shape[:-1]), None
    head = heading_term(cand, x, goal, dt, step, moving)
    g = alpha * head + beta * np.maximum(clear, 0.0) + gamma * speed
    best, n_ok = rank(g, first, alpha + beta + gamma + 1.0)
    if single:
        b = int(best[0])

        def pick(a: FloatArray) -> FloatArray:
            return a[b, 0]
    else:
        cols = np.arange(n)

        def pick(a: FloatArray) -> FloatArray:
            return a[best, cols]

    vel = pick(cand)
    gap = None
    if details:  # the chosen sample's predicted gap to every obstacle, the far ones too
        gap = w.shape.swept_gap(rel, (vel.reshape(n, 1, 2) - obs_vel) * horizon,
                                w.robot_radius)[0]
        gap = gap[0] if single else gap
    return Decision(vel, pick(head), pick(clear), pick(speed), pick(g),
                    n_ok[0] if single else n_ok, gap, rho[0] if single else rho)


# ------------------------------------------------------------- the differential drive


def arc_window(lin: FloatArray, omega: FloatArray, max_v: FloatArray, max_omega: FloatArray,
               v_reach: FloatArray | None, w_reach: FloatArray | None, n_v: int, n_w: int
               ) -> tuple[FloatArray, FloatArray]:
    """The (v, ω) samples (C, E) of the dynamic window of the unicycle at forward speed lin
    and turn rate omega (E,): v in [max(0, lin − a·dt), min(max_v, lin + a·dt)] and ω in
    [max(−Ω, ω − α·dt), min(Ω, ω + α·dt)] (v_reach = a·dt, w_reach = α·dt; None: no such
    limit, the whole range), each on n_v (n_w) evenly spaced values including both ends;
    C = n_v·n_w, v-major."""
    lo_v = np.zeros_like(lin) if v_reach is None else np.maximum(lin - v_reach, 0.0)
    hi_v = max_v if v_reach is None else np.minimum(lin + v_reach, max_v)
    lo_w = -max_omega if w_reach is None else np.maximum(omega - w_reach, -max_omega)
    hi_w = max_omega if w_reach is None else np.minimum(omega + w_reach, max_omega)
    sv, sw = np.linspace(0.0, 1.0, n_v)[:, None], np.linspace(0.0, 1.0, n_w)[:, None]
    v = lo_v + (hi_v - lo_v) * sv  # (n_v, E)
    w = lo_w + (hi_w - lo_w) * sw  # (n_w, E)
    return np.repeat(v, n_w, axis=0), np.tile(w, (n_v, 1))


def arcs(heading: FloatArray, v: FloatArray, w: FloatArray, dt: float, steps: int
         ) -> tuple[FloatArray, FloatArray, FloatArray]:
    """The unicycle's predicted motion with (v, ω) (C, E) held for `steps` steps of dt,
    `kinematics.unicycle_step`'s (turn by ω·dt, then drive v·dt straight): each step's
    heading (C, E, N), displacement (C, E, N, 2) and the offset from the start at the
    beginning of each step (C, E, N, 2)."""
    h, vel = unicycle_step(heading, v, w, dt, steps)
    step = vel * dt
    off = np.cumsum(step, axis=2)
    before = np.concatenate([np.zeros_like(off[:, :, :1]), off[:, :, :-1]], axis=2)
    return h, step, before


def predict_arcs(step: FloatArray, before: FloatArray, rel: FloatArray, rho: FloatArray,
                 obs_vel: FloatArray, shape: Shape, st: Setting, dt: float,
                 robot_radius: float | FloatArray) -> tuple[FloatArray, FloatArray | None]:
    """`predict` along the arcs (`arcs`: step, before (C, E, N, 2)): every step of the
    prediction is a straight segment of the robot against the obstacle's straight motion,
    so each segment's swept gap and first contact are the closed forms of `predict`; the
    first contact is the fraction of the N·dt prediction."""
    n_c, n, steps = step.shape[:3]
    near = reachable(rho, np.hypot(obs_vel[..., 0], obs_vel[..., 1]), st)
    if not near.any():
        return np.ones((n_c, n)), None
    cr = st.clearance_range
    back = (np.arange(steps) * dt)[:, None]  # (N, 1): time at each step's start
    if st.radius is not None:
        pairs = _Pairs(near)
        e, o = pairs.e, pairs.o
        u = obs_vel[e, o][:, None, :]  # (P, 1, 2)
        at_step = step if pairs.one else step[:, e]
        at_before = before if pairs.one else before[:, e]
        start = rel[e, o][:, None, :] + at_before - back * u  # (C, P, N, 2)
        disp = at_step - dt * u
        gap, when = disc_gap(start, disp, st.reach_r[e, o][:, None],  # type: ignore[index]
                             st.radius[e, o][:, None], st.inflate[e][:, None])  # type: ignore[index]
        clear = np.minimum(pairs.reduce(gap.min(axis=-1), n, np.inf) / cr, 1.0)
        if when is None:
            return clear, None
        first = ((np.arange(steps) + when) / steps).min(axis=-1)  # inf stays inf
        return clear, pairs.reduce(first, n, np.inf)
    o_shape, o_rel, o_vel = _near_only(near, shape, rel, obs_vel)
    # (C, N, E, k', 2): the obstacles' parameters broadcast over (E, k')
    start = (o_rel + before.transpose(0, 2, 1, 3)[..., None, :]
             - back[:, :, None, None] * o_vel)
    disp = step.transpose(0, 2, 1, 3)[..., None, :] - dt * o_vel
    gap, _ = o_shape.swept_gap(start, disp, robot_radius)
    clear = np.minimum(gap.min(axis=(1, 3)) / cr, 1.0)
    touch = gap <= 0.0
    if not touch.any():
        return clear, None
    when = o_shape.first_contact(start, disp, robot_radius)
    frac = (np.arange(steps)[:, None, None] + when) / steps
    return clear, np.where(touch, frac, np.inf).min(axis=(1, 3))


def choose_twist(w: World, *, alpha: float, beta: float, gamma: float, horizon: float,
                 rings: int, headings: int, setting: Setting, details: bool = True
                 ) -> Decision:
    """DWA's classic (v, ω) search on the differential-drive robot (w.drive its state):
    the window of `arc_window` (rings + 1 speeds × headings + 1 turn rates), each sample
    held for the horizon rounded up to whole steps along the unicycle's arcs (`arcs`), the
    objective of `choose` with heading = 1 − |angle between the heading after one step and
    the direction from the position after one step to the goal| / π (for every sample,
    turning on the spot too) and velocity = v / max_v. The velocity in the decision is the
    one the step will have, v·(cos φ', sin φ') with φ' = wrap(φ + ω·dt); `twist` is (v, ω)."""
    st, drive = setting, w.drive
    assert drive is not None and st.turn is not None
    single = w.x.ndim == 1
    n, k = st.n, w.obs_pos.shape[-2]
    dt = w.motion.dt  # type: ignore[union-attr]
    x = w.x.reshape(n, 2)
    goal = w.goal.reshape(n, 2) if w.goal.size == 2 * n else _rows_of(w.goal, n, (2,))
    max_omega, w_reach = st.turn
    v, om = arc_window(drive.lin, drive.omega, st.v_max, max_omega, st.reach, w_reach,
                       rings + 1, headings + 1)  # type: ignore[attr-defined]
    h, step, before = arcs(drive.heading, v, om, dt, st.steps)  # type: ignore[arg-type]
    rel = x[:, None, :] - w.obs_pos
    obs_vel = w.obs_vel if w.obs_vel.shape == rel.shape else _rows_of(w.obs_vel, n, (k, 2))
    rho = w.shape.clearance(rel, w.robot_radius)[0]
    if k:
        clear, first = predict_arcs(step, before, rel, rho, obs_vel, w.shape, st, dt,
                                    w.robot_radius)
    else:
        clear, first = np.ones(v.shape), None
    h1 = h[..., 0]
    to_goal = goal - (x + step[:, :, 0])
    c1, s1 = np.cos(h1), np.sin(h1)
    angle = np.arctan2(c1 * to_goal[..., 1] - s1 * to_goal[..., 0],
                       c1 * to_goal[..., 0] + s1 * to_goal[..., 1])
    head = 1.0 - np.abs(angle) / np.pi
    speed = v / st.v_max
    g = alpha * head + beta * np.maximum(clear, 0.0) + gamma * speed
    best, n_ok = rank(g, first, alpha + beta + gamma + 1.0)
    cols = np.arange(n)

    def pick(a: FloatArray) -> FloatArray:
        out = a[best, cols]
        return out[0] if single else out

    lin, turn = v[best, cols], om[best, cols]
    vel = unicycle_step(drive.heading, lin, turn, dt)[1][:, 0]  # type: ignore[arg-type]
    gap = None
    if details:  # the chosen arc's predicted gap to every obstacle
        ch_step = step[best, cols].transpose(1, 0, 2)[:, :, None, :]  # (N, E, 1, 2)
        ch_before = before[best, cols].transpose(1, 0, 2)[:, :, None, :]
        back = (np.arange(st.steps) * dt)[:, None, None, None]
        gap = w.shape.swept_gap(rel + ch_before - back * obs_vel, ch_step - dt * obs_vel,
                                w.robot_radius)[0].min(axis=0)
        gap = gap[0] if single else gap
    twist = np.stack([lin, turn], axis=-1)
    return Decision(vel[0] if single else vel, pick(head), pick(clear), pick(speed),
                    pick(g), n_ok[0] if single else n_ok, gap, rho[0] if single else rho,
                    twist[0] if single else twist)


#: rows of a record evaluated together by `forces` (bounds the (samples, rows, k) arrays)
RECORD_CHUNK = 256


@register("dwa")
class DwaPlanner(Planner):
    """The dynamic window approach (Fox, Burgard & Thrun 1997) in the robot's own commands:
    the point robot's velocity, the differential drive's (v, ω) (docs/model.md, "DWA")."""

    commands = "velocity"
    predicts = False  # current velocities, whatever planner.prediction_horizon
    channels = (
        Channel("velocity", "step", vector=True, label="chosen v", unit="m/s"),
        Channel("heading_term", "step", label="heading term", trace="mean"),
        Channel("clearance_term", "step", label="clearance term", trace="min"),
        Channel("velocity_term", "step", label="velocity term"),
        Channel("objective", "step", label="objective G"),
        Channel("admissible", "step", label="admissible samples", trace="min"),
        Channel("predicted_gap", "obstacle", label="predicted gap", unit="m", panel=True),
    )
    parameters = ("dwa",)

    def __init__(self, cfg) -> None:  # type: ignore[no-untyped-def]
        super().__init__(cfg)
        self._key: tuple[object, object, object, tuple[int, ...], Setting] | None = None
        # the (v, ω) decisions of the current run (its Drive), for the record, since the
        # record's worlds do not carry the robot's heading and turn rate: per episode and
        # state (bytes), the decisions in step order (a robot turning on the spot has the
        # same state step after step; episodes of one batch may share a state)
        self._run: object = None
        self._decided: dict[tuple[int, bytes], deque[tuple[FloatArray, ...]]] = {}

    @property
    def batch_invariant(self) -> bool:
        """Yes: each episode's decision is elementwise numpy over its own rows, and the
        reductions over samples and obstacles (min, argmax) are exact (`choose`)."""
        return True

    def decide(self, w: World, details: bool = True) -> Decision:
        c = self.cfg.dwa
        m = w.motion.m if w.motion is not None else 1.0
        cr = c.clearance_range * np.asarray(m)
        twist = w.drive is not None and w.drive.name == "diff_drive"
        # The engine keeps one World's motion and shape objects over a run (new ones when
        # episodes drop out): what they fix is worked out once for them.
        key = self._key
        if (key is None or key[0] is not w.motion or key[1] is not w.shape
                or key[2] is not w.robot_radius or key[3] != (np.shape(w.x), twist)):
            made = (twist_setting_of(w, cr, c.horizon) if twist else
                    setting_of(w, cr, c.horizon, unit_disc_grid(c.rings, c.headings)))
            self._key = key = (w.motion, w.shape, w.robot_radius, (np.shape(w.x), twist),
                               made)
        kw = dict(alpha=c.heading, beta=c.clearance, gamma=c.velocity, horizon=c.horizon,
                  rings=c.rings, headings=c.headings, details=details, setting=key[4])
        if twist:
            return choose_twist(w, **kw)  # type: ignore[arg-type]
        return choose(w, clearance_range=cr, **kw)  # type: ignore[arg-type]

    def resultant(self, w: World) -> tuple[FloatArray, FloatArray, FloatArray, bool]:
        twist = w.drive is not None and w.drive.name == "diff_drive"
        d = self.decide(w, details=twist)
        if twist:
            assert d.twist is not None and w.drive is not None
            t = d.twist.reshape(-1, 2)
            w.drive.request_twist(t[:, 0].copy(), t[:, 1].copy())  # type: ignore[attr-defined]
            if w.recorded:  # (no record will ask for a metrics-only run's steps)
                self._keep(w, d)
        return d.velocity, d.velocity, d.rho, False

    def _keep(self, w: World, d: Decision) -> None:
        """Keep the decisions of a (v, ω) step for the record (a new run starts afresh)."""
        if self._run is not w.drive:
            self._run, self._decided = w.drive, {}
        n = d.velocity.size // 2
        cols = [np.reshape(a, (n, -1)) for a in (d.velocity, d.heading, d.clearance,
                                                  d.speed, d.objective, d.admissible,
                                                  d.gap, d.rho, d.twist)]
        episodes = w.drive.episodes.tolist()  # type: ignore[union-attr]
        for e, key, *row in zip(episodes, w.state_keys(), *cols, strict=True):
            self._decided.setdefault((e, key), deque()).append(tuple(row))

    def _recall(self, w: World) -> Decision | None:
        """The kept (v, ω) decisions for a record's rows (of episode `w.episode`), None
        unless every row has one."""
        if not self._decided or w.drive is not None or w.x.ndim != 2 or w.episode is None:
            return None
        keys = [(w.episode, key) for key in w.state_keys()]
        if any(not self._decided.get(key) for key in keys):
            return None
        rows = [self._decided[key].popleft() for key in keys]
        parts = [np.array([r[i] for r in rows]) for i in range(9)]
        gap = parts[6]
        return Decision(parts[0], *(p[:, 0] for p in parts[1:6]), gap, parts[7], parts[8])

    def forces(self, w: World) -> Forces:
        """Every row's decision (a record's rows, or episodes), RECORD_CHUNK rows at a time;
        a record of a (v, ω) run gets the decisions its steps made."""
        d = self._recall(w)
        if d is not None:
            pass
        elif w.x.ndim == 1 or len(w.x) <= RECORD_CHUNK:
            d = self.decide(w)
        else:
            parts = [self.decide(_rows(w, i, i + RECORD_CHUNK))
                     for i in range(0, len(w.x), RECORD_CHUNK)]
            d = Decision(*(None if getattr(parts[0], f) is None else
                           np.concatenate([getattr(p, f) for p in parts])
                           for f in Decision.__slots__))
        lu = self.cfg.length_unit  # force-law units -> metres
        return Forces(d.velocity, d.rho, {
            "velocity": d.velocity * lu, "heading_term": d.heading,
            "clearance_term": d.clearance, "velocity_term": d.speed,
            "objective": d.objective, "admissible": d.admissible,
            "predicted_gap": d.gap * lu})  # type: ignore[operator]


def _rows(w: World, start: int, stop: int) -> World:
    """Rows start:stop of a world with a leading row axis (the parameters that have one)."""
    n = len(w.x)

    def cut(a):  # type: ignore[no-untyped-def]
        return a[start:stop] if isinstance(a, np.ndarray) and a.ndim and len(a) == n else a

    mo = w.motion
    return World(cut(w.x), cut(w.v), cut(w.goal), cut(w.v_goal), cut(w.obs_pos),
                 cut(w.obs_vel), w.shape, cut(w.rho0), cut(w.robot_radius), w.drive,
                 None if mo is None else Motion(mo.dt, cut(mo.speed), cut(mo.max_speed),
                                                cut(mo.accel), cut(mo.m)), w.episode)
