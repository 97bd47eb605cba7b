"""ORCA (optimal reciprocal collision avoidance) through RVO2's `pyrvo` binding
(docs/model.md, "ORCA").

van den Berg, Guy, Lin & Manocha, "Reciprocal n-body collision avoidance", Robotics
Research (ISRR 2009), Springer 2011. The RVO2 library (Apache-2.0) is the authors'
implementation; `pyrvo` binds it (optional extra `fuzzapf[baselines]`, imported only when an
ORCA planner is made; the binding itself declares no licence: docs/model.md, "Third-party
licences").

The robot is RVO2 agent 0 with the scenario's radius plus `orca.safety_margin`, the speed
limit and a preferred velocity toward the goal; every disc obstacle is an agent whose current
and preferred velocity is its scripted one. Before each step the solver writes every agent's
true state into RVO2 and reads back the robot's new velocity, so the obstacles never react:
they follow their scripts whatever the robot does. RVO2 still builds the robot's half-planes
*reciprocally* (the robot takes half of each avoidance, expecting the other agent to take
the other half): that is ORCA's definition and no option of the library, and against a
non-reacting obstacle the robot converges onto contact, hence the safety margin.

Straight-edged obstacles (segments, polylines, polygons, rectangles) that stand still are
RVO2's static obstacles (the robot takes full responsibility for those), and so is a map, as
rectangles tiling its occupied cells (`map_rectangles`); a moving polygon is a user error.
RVO2 computes in single precision, in world coordinates (its static obstacles are fixed in
them).
"""

from __future__ import annotations

import math
from typing import Any

import numpy as np
from numpy.typing import NDArray

from ..errors import FuzzapfError
from ..geometry import Disc, Grid, Mixed, Polygon, Shape
from .base import Channel, FloatArray, Forces, Planner, World
from .registry import register

#: RVO2 clamps each agent's velocity to its max speed; an obstacle's must pass unclamped.
OBSTACLE_SPEED_LIMIT = 1e9


def load_pyrvo() -> Any:
    """The pyrvo module, or a user error saying how to install it."""
    try:
        import pyrvo  # type: ignore[import-not-found]
    except ImportError as exc:
        raise OrcaUnavailable(
            "the orca planner needs the RVO2 binding pyrvo: pip install 'fuzzapf[baselines]'"
        ) from exc
    return pyrvo


class OrcaUnavailable(FuzzapfError, ImportError):
    """pyrvo is not installed."""


class OrcaShapes(FuzzapfError, ValueError):
    """The scenario has obstacles the orca planner cannot represent."""


class OrcaSolver:
    """One RVO2 simulator: the robot (agent 0), an agent per disc obstacle and the static
    polygon obstacles (fixed when it is made); `configure` sets an episode's bodies and
    limits, so episodes with the same polygons share one."""

    def __init__(self, discs: NDArray[np.intp], k: int, polygons: list[tuple[int, FloatArray]],
                 dt: float, cfg: Any) -> None:
        """discs: the obstacle indices that are agents; polygons: (obstacle index, outline
        (n, 2) in world coordinates, counter-clockwise; two vertices for a segment), force-law
        units; `cfg` the scenario's `planner.orca` (its lengths in scenario units)."""
        rvo = load_pyrvo()
        self.sim = sim = rvo.RVOSimulator()
        self.cfg = cfg
        sim.set_time_step(float(dt))
        sim.add_agent((0.0, 0.0), 0.0, int(cfg.max_neighbors), float(cfg.time_horizon),
                      float(cfg.time_horizon_obst), 1.0, 1.0, (0.0, 0.0))
        # Obstacle agents see no one (neighbour distance 0): their new velocity is their
        # preferred one, i.e. their script; the speed limit only has to let it through.
        for _ in discs:
            sim.add_agent((0.0, 0.0), 0.0, 0, 1.0, 1.0, 1.0, OBSTACLE_SPEED_LIMIT, (0.0, 0.0))
        self.owner: dict[int, int] = {}  # RVO2 obstacle vertex -> our obstacle index
        for i, outline in polygons:
            first = sim.add_obstacle(outline.tolist())
            for j in range(len(outline)):
                self.owner[first + j] = i
        if polygons:
            sim.process_obstacles()
        self.discs, self.k = discs, k
        self._set: tuple[float, float, float, list[float]] | None = None
        self._vel: list[list[float]] | None = None  # obstacle velocities RVO2 holds
        self._pos: list[list[float]] | None = None  # obstacle positions last written

    def configure(self, robot_radius: float, disc_radius: FloatArray, max_speed: float,
                  m: float) -> None:
        """The episode's radii and speed limit (force-law units, m of them per scenario
        unit for the config's lengths); only what changed is written."""
        radius = disc_radius.tolist()
        key = (robot_radius, max_speed, m, radius)
        if key == self._set:
            return
        sim, cfg = self.sim, self.cfg
        sim.set_agent_radius(0, robot_radius + cfg.safety_margin * m)
        sim.set_agent_max_speed(0, max_speed)
        sim.set_agent_neighbor_dist(0, cfg.neighbor_dist * m)
        for i, r in enumerate(radius):
            sim.set_agent_radius(i + 1, r)
        self._set = key

    def velocity(self, x: FloatArray, v: FloatArray, v_pref: FloatArray, disc_pos: FloatArray,
                 disc_vel: FloatArray) -> FloatArray:
        """ORCA's new velocity for the robot (2,) at this state (world coordinates, since
        the polygons are fixed in them); RVO2 keeps nothing from one call to the next that
        this call does not set."""
        sim = self.sim
        sim.set_agent_position(0, (float(x[0]), float(x[1])))
        sim.set_agent_velocity(0, (float(v[0]), float(v[1])))
        sim.set_agent_pref_velocity(0, (float(v_pref[0]), float(v_pref[1])))
        pos, last, held = disc_pos.tolist(), self._pos, self._vel
        if last is None or held is None:
            for i, p in enumerate(pos):
                sim.set_agent_position(i + 1, p)
        else:
            # RVO2 moved each obstacle agent by the velocity it held in the last step: one
            # that held none is still where it was written, and needs writing only if the
            # script moved it since
            for i, p in enumerate(pos):
                if p != last[i] or held[i] != [0.0, 0.0]:
                    sim.set_agent_position(i + 1, p)
        self._pos = pos
        vel = disc_vel.tolist()
        # After a step RVO2 holds each obstacle's velocity as its new one, which is its
        # preferred one (it has no neighbours): only a changed script needs writing.
        if vel != self._vel:
            for i, u in enumerate(vel):
                sim.set_agent_velocity(i + 1, u)
                sim.set_agent_pref_velocity(i + 1, u)
            self._vel = vel
        sim.do_step()
        out = sim.get_agent_velocity(0)
        return np.array([out.x, out.y])

    def _owner_of(self, vertex: int) -> int:
        """Our obstacle whose outline RVO2's obstacle `vertex` belongs to: building its
        obstacle tree splits edges into new vertices, found along the outline's chain."""
        seen = []
        while vertex not in self.owner:
            seen.append(vertex)
            vertex = self.sim.get_next_obstacle_vertex(vertex)
        for s in seen:
            self.owner[s] = self.owner[vertex]
        return self.owner[vertex]

    def details(self) -> tuple[int, FloatArray]:
        """Of the last `velocity` call: the number of ORCA half-planes (lines) of the robot's
        linear program and which obstacles were its neighbours, (k,) as 0/1."""
        sim = self.sim
        neighbours = np.zeros(self.k)
        for j in range(sim.get_agent_num_agent_neighbors(0)):
            neighbours[self.discs[sim.get_agent_agent_neighbor(0, j) - 1]] = 1.0
        for j in range(sim.get_agent_num_obstacle_neighbors(0)):
            neighbours[self._owner_of(sim.get_agent_obstacle_neighbor(0, j))] = 1.0
        return sim.get_agent_num_orca_lines(0), neighbours


Straight = list[tuple[int, FloatArray, bool]]  # (obstacle index, outline, closed)


def bodies(shape: Shape, k: int) -> tuple[NDArray[np.intp], FloatArray, Straight]:
    """How RVO2 sees the obstacles: the indices of the discs (agents) and their radii
    (..., k_discs), and (index, outline, closed) of the straight-edged ones and of a map's
    rectangles (static obstacles). Any other body is a user error."""
    groups = shape.groups if isinstance(shape, Mixed) else [(shape, np.arange(k))]
    discs, radii, polys = [], [], []
    for part, idx in groups:
        if isinstance(part, Disc):
            discs.append(np.asarray(idx))
            radii.append(np.broadcast_to(part.radius, (*np.shape(part.radius)[:-1], len(idx))))
        elif isinstance(part, Polygon):
            polys += [(int(i), part.outlines[j], bool(part.closed[j]))
                      for j, i in enumerate(np.asarray(idx).tolist())]
        elif isinstance(part, Grid):  # a map: one obstacle, its occupied cells as rectangles
            (i,) = np.asarray(idx).tolist()
            polys += [(int(i), rect, True) for rect in map_rectangles(part)]
        else:
            raise OrcaShapes(f"the orca planner takes discs and straight-edged obstacles "
                             f"and maps (RVO2 agents and polygons); this scenario has "
                             f"{getattr(part, 'kind', '') or 'other'} obstacles")
    if discs:
        order = np.concatenate(discs)
        return order, np.concatenate(radii, axis=-1), polys
    return np.zeros(0, dtype=np.intp), np.zeros((0,)), polys


def map_rectangles(grid: Grid) -> list[FloatArray]:
    """A map's occupied cells (those of its padded field whose centre lies inside, D < 0:
    the map's cells, and the ring beyond it when unknown counts as occupied) as RVO2
    polygons: runs of occupied cells along each row, merged with the same run of the rows
    above into one rectangle, so the rectangles tile exactly the union of occupied cells.
    Each is four corners counter-clockwise, relative to the map's reference point in
    scenario units (origin + yaw rotation of the grid's own frame). Cached on the grid."""
    cached = getattr(grid, "_rvo2_rectangles", None)
    if cached is not None:
        return cached  # type: ignore[no-any-return]
    occ = grid.sdf < 0.0
    h = occ.shape[0]
    edge = np.diff(np.pad(occ.astype(np.int8), ((0, 0), (1, 1))), axis=1)
    boxes: list[tuple[int, int, int, int]] = []  # cells [i0, i1) x [j0, j1)
    open_runs: dict[tuple[int, int], int] = {}
    for j in range(h + 1):
        runs = set()
        if j < h:
            starts, ends = np.flatnonzero(edge[j] == 1), np.flatnonzero(edge[j] == -1)
            runs = set(zip(starts.tolist(), ends.tolist(), strict=True))
        for run in [r for r in open_runs if r not in runs]:
            boxes.append((*run, open_runs.pop(run), j))
        for run in runs - open_runs.keys():
            open_runs[run] = j
    res = grid.resolution
    c, s = math.cos(grid.yaw), math.sin(grid.yaw)
    rot = np.array([[c, -s], [s, c]])
    out = []
    for i0, i1, j0, j1 in boxes:
        corners = np.array([[i0, j0], [i1, j0], [i1, j1], [i0, j1]], dtype=float) * res
        out.append(grid.origin + corners @ rot.T)
    grid._rvo2_rectangles = out  # type: ignore[attr-defined]
    return out


def outline_for_rvo2(at: FloatArray, outline: FloatArray, closed: bool, m: float
                     ) -> list[FloatArray]:
    """RVO2 obstacles (world coordinates, force-law units) for one straight-edged body at
    `at`: a closed outline as one polygon in counter-clockwise order (RVO2's convention),
    an open one as one two-vertex obstacle per segment."""
    pts = at + np.asarray(outline, dtype=float) * m
    if not closed:
        return [pts[i:i + 2] for i in range(len(pts) - 1)]
    x, y = pts[:, 0], pts[:, 1]
    area = float(np.dot(x, np.roll(y, -1)) - np.dot(y, np.roll(x, -1)))
    return [pts if area > 0 else pts[::-1]]


def preferred_velocity(x: FloatArray, goal: FloatArray, speed: FloatArray | float, dt: float
                       ) -> FloatArray:
    """Toward the goal at `speed` (...), slower in the last step so as to stop on it
    (..., 2), as RVO2's own examples do."""
    if x.ndim == 1:  # one episode: plain floats are faster than numpy on two numbers
        dx, dy = float(goal[0] - x[0]), float(goal[1] - x[1])
        dist = math.hypot(dx, dy)
        scale = min(float(speed), dist / dt) / max(dist, 1e-300)
        return np.array([dx * scale, dy * scale])
    d = goal - x
    dist = np.hypot(d[..., 0], d[..., 1])
    scale = np.minimum(speed, dist / dt) / np.maximum(dist, 1e-300)
    return d * scale[..., None]


def _setting_key(robot_radius: float, radii: FloatArray, max_speed: float, m: float,
                 speed: float, solver: OrcaSolver) -> bytes:
    """What besides the state decides ORCA's velocity: bodies, limits, the simulator."""
    return np.array([id(solver), robot_radius, max_speed, m, speed, *radii]).tobytes()


def _still(vel: FloatArray, straight: list[int]) -> None:
    """RVO2's polygon obstacles are static: a straight-edged obstacle that moves is an error."""
    moving = [i for i in straight if vel[i].any()]
    if moving:
        raise OrcaShapes(f"the orca planner takes straight-edged obstacles only when they "
                         f"stand still (RVO2's obstacles are static); obstacles[{moving[0]}] "
                         "moves")


def _at(a: Any, row: int) -> float:
    """Row `row` of a per-episode quantity given as a float or an (E,) / (1,) array."""
    a = np.asarray(a, dtype=float).reshape(-1)
    return float(a[row if len(a) > 1 else 0])


@register("orca")
class OrcaPlanner(Planner):
    """ORCA through RVO2 (module docstring): it commands the velocity RVO2 computes for the
    robot among the obstacles as non-reacting agents."""

    commands = "velocity"
    predicts = False  # current velocities, whatever planner.prediction_horizon
    channels = (
        Channel("velocity", "step", vector=True, label="chosen v", unit="m/s"),
        Channel("orca_lines", "step", label="ORCA half-planes", trace="max"),
        Channel("neighbour", "obstacle", label="ORCA neighbour", panel=True),
    )
    parameters = ("orca",)

    def __init__(self, cfg) -> None:  # type: ignore[no-untyped-def]
        super().__init__(cfg)
        load_pyrvo()  # fail at once, with the install hint, not at the first step
        # one RVO2 simulator per layout of static polygons (the discs are set per call)
        self._solvers: dict[bytes, OrcaSolver] = {}
        self._last: tuple[Any, ...] | None = None  # _one's shape and what it found for it
        self._memo: dict[bytes, tuple[FloatArray, int, FloatArray]] = {}

    def _solver(self, w: World, row: int, discs: NDArray[np.intp],
                polys: Straight, m: float) -> OrcaSolver:
        obs = w.obs_pos if w.obs_pos.ndim == 2 else w.obs_pos[row]
        vel = w.obs_vel if w.obs_vel.ndim == 2 else w.obs_vel[row]
        outlines: list[tuple[int, FloatArray]] = []
        _still(vel, [i for i, _, _ in polys])
        for i, outline, closed in polys:
            outlines += [(i, o) for o in outline_for_rvo2(obs[i], outline, closed, m)]
        # the simulator's agents (which obstacles are discs) and static obstacles are fixed
        key = np.array([m, len(obs), *discs, *(c for _, o in outlines for c in o.ravel())]
                       ).tobytes()
        if key not in self._solvers:
            self._solvers[key] = OrcaSolver(discs, len(obs), outlines, w.motion.dt,  # type: ignore[union-attr]
                                            self.cfg.orca)
        return self._solvers[key]

    def _rows(self, w: World, details: bool
              ) -> tuple[FloatArray, FloatArray | None, FloatArray | None]:
        """Each row's velocity (rows = the episodes of a call, or a record's steps), and
        with `details` each row's half-plane count and neighbours."""
        mo = w.motion
        if mo is None:
            raise ValueError("ORCA needs the robot's limits (World.motion)")
        single = w.x.ndim == 1
        x = w.x[None] if single else w.x
        rows, k = len(x), w.obs_pos.shape[-2]
        discs, radii, polys = bodies(w.shape, k)
        obs, obs_vel = (w.obs_pos[None], w.obs_vel[None]) if single else (w.obs_pos, w.obs_vel)
        goal = np.broadcast_to(w.goal, x.shape)
        radii = np.broadcast_to(radii, (rows, len(discs)))
        v = np.broadcast_to(w.v, x.shape)
        out = np.empty((rows, 2))
        lines = np.empty(rows) if details else None
        neigh = np.empty((rows, k)) if details else None
        # the rows of a lockstep call are episodes, each with its own limits; the rows of a
        # record are one episode's steps
        per_episode = rows > 1 and np.size(mo.speed) == rows
        keys: list[bytes | None] = [None] * rows
        states = w.state_keys() if details else None
        if details and rows > 1 and not per_episode and obs.ndim == obs_vel.ndim == 3:
            # a record's rows (one episode): one setting, the hot path's decisions looked up
            # for all rows at once; only the rows it did not decide are asked of RVO2
            m = _at(mo.m, 0)
            solver = self._solver(w, 0, discs, polys, m)
            if polys:
                _still(obs_vel.any(axis=0), [i for i, _, _ in polys])
            speed, cap = _at(mo.speed, 0), _at(mo.max_speed, 0)
            tag = _setting_key(_at(w.robot_radius, 0), np.asarray(radii[0], dtype=float),
                               speed if math.isinf(cap) else cap, m, speed, solver)
            keys = [tag + key for key in w.state_keys()]
        for r in range(rows):
            if keys[r] is not None:
                hit = self._memo.get(keys[r])  # type: ignore[arg-type]
                if hit is not None:
                    out[r], lines[r], neigh[r] = hit  # type: ignore[index]
                    continue
            e = r if per_episode else 0
            m = _at(mo.m, e)
            solver = self._solver(w, r if w.obs_pos.ndim == 3 else 0, discs, polys, m)
            speed, cap = _at(mo.speed, e), _at(mo.max_speed, e)
            setting = (_at(w.robot_radius, e), np.asarray(radii[r], dtype=float),
                       speed if math.isinf(cap) else cap, m)
            if details and keys[r] is None:
                hit = self._memo.get(_setting_key(*setting, speed, solver)
                                     + states[r])  # type: ignore[index]
                if hit is not None:
                    out[r], lines[r], neigh[r] = hit  # type: ignore[index]
                    continue
            solver.configure(*setting)
            pref = preferred_velocity(x[r], goal[r], speed, mo.dt)
            out[r] = solver.velocity(x[r], v[r], pref, obs[r][discs], obs_vel[r][discs])
            if details:
                lines[r], neigh[r] = solver.details()  # type: ignore[index]
        if single:
            return out[0], None if lines is None else lines[0], None if neigh is None else neigh[0]
        return out, lines, neigh

    def _one(self, w: World) -> FloatArray:
        """The hot path for one episode (a world without the episode axis, which the engine
        builds once per run): its bodies and simulator are looked up once."""
        mo = w.motion
        if self._last is None or self._last[0] is not w.shape:
            if mo is None:
                raise ValueError("ORCA needs the robot's limits (World.motion)")
            discs, radii, polys = bodies(w.shape, len(w.obs_pos))
            solver = self._solver(w, 0, discs, polys, float(mo.m))
            self._memo.clear()  # another run
            cap = float(mo.max_speed)
            speed = float(mo.speed)
            straight = [i for i, _, _ in polys]
            setting = (float(w.robot_radius), np.asarray(radii, dtype=float),
                       speed if math.isinf(cap) else cap, float(mo.m))
            self._last = (w.shape, discs, solver, speed, straight, setting,
                          _setting_key(*setting, speed, solver))
        _, discs, solver, speed, straight, setting, tag = self._last
        if straight:
            _still(w.obs_vel, straight)
        solver.configure(*setting)  # (nothing to write unless another call changed it)
        pref = preferred_velocity(w.x, w.goal, speed, mo.dt)  # type: ignore[union-attr]
        every = len(discs) == len(w.obs_pos)  # all discs (in order): no gather needed
        v = solver.velocity(w.x, w.v, pref, w.obs_pos if every else w.obs_pos[discs],
                            w.obs_vel if every else w.obs_vel[discs])
        # The decision is a pure function of the state: kept for `forces`, which asks for
        # the same states again when the record is made, instead of asking RVO2 twice.
        self._memo[tag + w.state_keys()[0]] = (v, *solver.details())
        return v

    def resultant(self, w: World) -> tuple[FloatArray, FloatArray, FloatArray, bool]:
        v = self._one(w) if w.x.ndim == 1 else self._rows(w, False)[0]
        rho = w.shape.clearance(w.x[..., None, :] - w.obs_pos, w.robot_radius)[0]
        return v, v, rho, False

    def forces(self, w: World) -> Forces:
        v, lines, neigh = self._rows(w, True)
        return Forces(v, w.clearance()[0], {"velocity": v * self.cfg.length_unit,
                                            "orca_lines": lines, "neighbour": neigh})
