"""The dynamic window approach (DWA) for the holonomic point robot (docs/model.md, "DWA").

Fox, Burgard & Thrun, "The dynamic window approach to collision avoidance", IEEE Robotics &
Automation Magazine 4(1):23–33, 1997. Their robot is synchro-drive and DWA searches its
(v, ω); this simulator's robot is a holonomic point, so DWA searches (v_x, v_y):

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
from dataclasses import dataclass

import numpy as np
from numpy.typing import NDArray

from ..geometry import Disc, Shape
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
    rel (P, 2), disp (C, P, 2), radius, inflate and reach_r = radius + inflate (P,). The
    first contact (inf where the pair does not touch) is None when no pair touches."""
    d0, d1 = disp[..., 0], disp[..., 1]
    r0, r1 = rel[:, 0], rel[:, 1]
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


def predict(cand: FloatArray, rel: FloatArray, rho: FloatArray, obs_vel: FloatArray,
            shape: Shape, st: Setting, horizon: float, robot_radius: float | FloatArray
            ) -> tuple[FloatArray, FloatArray | None]:
    """Each sample's smallest predicted gap over the horizon divided by the clearance range
    and capped at 1 (C, E), and its first contact (C, E) as a fraction of the horizon (inf:
    none; None when no sample of any episode touches anything). cand (C, E, 2), rel and
    obs_vel (E, k, 2), ρ (E, k), robot_radius as the world gives it. Only the pairs
    `reachable` says can matter are computed: for discs pair by pair, for other bodies (one
    episode) the obstacles it can reach."""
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
    o_shape, o_rel, o_vel = shape, rel, obs_vel
    if n == 1 and not near.all():  # (shapes take obstacles over their last axis only
        idx = np.flatnonzero(near[0])  # without an episode axis: Shape.take)
        o_shape, o_rel, o_vel = shape.take(idx), rel[:, idx], obs_vel[:, idx]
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


#: rows of a record evaluated together by `forces` (bounds the (samples, rows, k) arrays)
RECORD_CHUNK = 256


@register("dwa")
class DwaPlanner(Planner):
    """The dynamic window approach (Fox, Burgard & Thrun 1997) in the holonomic robot's
    velocity space: it commands the velocity it chooses (docs/model.md, "DWA")."""

    commands = "velocity"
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

    @property
    def batch_invariant(self) -> bool:
        """Yes: each episode's decision is elementwise numpy over its own rows, and the
        reductions over samples and obstacles (min, argmax) are exact (`choose`)."""
        return True

    def decide(self, w: World, details: bool = True) -> Decision:
        c = self.cfg.dwa
        m = w.motion.m if w.motion is not None else 1.0
        cr = c.clearance_range * np.asarray(m)
        # The engine keeps one World's motion and shape objects over a run (new ones when
        # episodes drop out): what they fix is worked out once for them.
        key = self._key
        if (key is None or key[0] is not w.motion or key[1] is not w.shape
                or key[2] is not w.robot_radius or key[3] != np.shape(w.x)):
            self._key = key = (w.motion, w.shape, w.robot_radius, np.shape(w.x),
                               setting_of(w, cr, c.horizon, unit_disc_grid(c.rings,
                                                                           c.headings)))
        return choose(w, alpha=c.heading, beta=c.clearance, gamma=c.velocity,
                      clearance_range=cr, horizon=c.horizon, rings=c.rings,
                      headings=c.headings, details=details, setting=key[4])

    def resultant(self, w: World) -> tuple[FloatArray, FloatArray, FloatArray, bool]:
        d = self.decide(w, details=False)
        return d.velocity, d.velocity, d.rho, False

    def forces(self, w: World) -> Forces:
        """Every row's decision (a record's rows, or episodes), RECORD_CHUNK rows at a time."""
        if w.x.ndim == 1 or len(w.x) <= RECORD_CHUNK:
            d = self.decide(w)
        else:
            parts = [self.decide(_rows(w, i, i + RECORD_CHUNK))
                     for i in range(0, len(w.x), RECORD_CHUNK)]
            d = Decision(*(np.concatenate([getattr(p, f) for p in parts])
                           for f in Decision.__slots__))
        lu = self.cfg.length_unit  # force-law units -> metres
        return Forces(d.velocity, d.rho, {
            "velocity": d.velocity * lu, "heading_term": d.heading,
            "clearance_term": d.clearance, "velocity_term": d.speed,
            "objective": d.objective, "admissible": d.admissible,
            "predicted_gap": d.gap * lu})


def _rows(w: World, start: int, stop: int) -> World:
    """Rows start:stop of a world with a leading row axis (the parameters that have one)."""
    n = len(w.x)

    def cut(a):  # type: ignore[no-untyped-def]
        return a[start:stop] if isinstance(a, np.ndarray) and a.ndim and len(a) == n else a

    mo = w.motion
    return World(cut(w.x), cut(w.v), cut(w.goal), cut(w.v_goal), cut(w.obs_pos),
                 cut(w.obs_vel), w.shape, cut(w.rho0), cut(w.robot_radius), w.drive,
                 None if mo is None else Motion(mo.dt, cut(mo.speed), cut(mo.max_speed),
                                                cut(mo.accel), cut(mo.m)))
