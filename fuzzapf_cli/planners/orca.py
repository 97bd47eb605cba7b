"""ORCA (optimal reciprocal collision avoidance) through RVO2's `pyrvo` binding
(docs/model.md, "ORCA").

van den Berg, Guy, Lin & Manocha, "Reciprocal n-body collision avoidance", Robotics
Research (ISRR 2009), Springer 2011. The RVO2 library (Apache-2.0) is the authors'
implementation; `pyrvo` binds it (optional extra `fuzzapf[baselines]`, imported only when an
ORCA planner is made; the binding itself declares no licence: docs/model.md, "Third-party
licences").

The robot is RVO2 agent 0 with the scenario's radius plus `orca.safety_margin`, the speed
limit and a preferred velocity toward the goal; every disc obstacle is an agent whose current
velocity is its scripted one. Before each step the solver writes every agent's true state
into RVO2 (`OrcaSolver.velocity`) and reads back the robot's new velocity, so the obstacles
never react: the robot's half-planes see exactly their scripted positions and velocities,
whatever RVO2 would make of them. RVO2 still builds the robot's half-planes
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
from dataclasses import dataclass
from typing import Any

import numpy as np
from numpy.typing import NDArray

from ..errors import FuzzapfError
from ..geometry import Disc, Grid, Mixed, Polygon, Shape
from ..geometry.polygon import signed_area
from .base import Channel, FloatArray, Forces, Planner, World
from .registry import register

#: RVO2 clamps each agent's velocity to its max speed; an obstacle's must pass unclamped
#: (among discs only, where RVO2 moves the obstacle agents by their preferred velocity)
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
    polygon obstacles (fixed when it is made). It serves one episode of a run at a time
    (`configure` sets its bodies and limits). Among discs only it writes into RVO2 only
    what changed since its last call (`forget`: everything, at the next call); with
    polygons, every obstacle agent's state at every call (`velocity`)."""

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
        # Obstacle agents see no other agent (max neighbours 0). Without polygons that
        # makes their new velocity their preferred one, i.e. their script, exactly (the
        # speed limit lets it through), so RVO2 moves them as the script does and only
        # changes need writing. RVO2 bends an agent's velocity round the polygons within
        # time_horizon_obst x max speed of it, so with polygons every obstacle's state is
        # written at every step, and their speed limit is 0: they see only the walls they
        # overlap (which costs little) and RVO2 leaves them where they were written.
        self.walls = bool(polygons)
        limit = 0.0 if self.walls else OBSTACLE_SPEED_LIMIT
        for _ in discs:
            sim.add_agent((0.0, 0.0), 0.0, 0, 1.0, 1.0, 1.0, limit, (0.0, 0.0))
        self.owner: dict[int, int] = {}  # RVO2 obstacle vertex -> our obstacle index
        for i, outline in polygons:
            first = sim.add_obstacle(outline.tolist())
            for j in range(len(outline)):
                self.owner[first + j] = i
        if polygons:
            sim.process_obstacles()
        self.discs, self.k = discs, k
        self._disc_of = discs.tolist()  # RVO2 agent i + 1 -> our obstacle index
        self._set: tuple[float, float, float, list[float]] | None = None
        self._vel: list[list[float]] | None = None  # obstacle velocities last written
        self._pos: list[list[float]] | None = None  # obstacle positions last written
        self._moves: list[bool] = []  # which obstacles' last written velocity is not 0
        self._all_move = False

    def forget(self) -> None:
        """Write every obstacle's position and velocity at the next call (another
        episode, or a state that does not follow the last one)."""
        self._vel = self._pos = None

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

    def velocity(self, x: list[float], v: list[float], v_pref: tuple[float, float],
                 pos: list[list[float]], vel: list[list[float]]) -> tuple[float, float]:
        """ORCA's new velocity for the robot at this state: its position x, velocity v and
        preferred velocity, the disc obstacles' positions and velocities (world
        coordinates, since the polygons are fixed in them; plain lists, as the binding
        takes them)."""
        sim = self.sim
        sim.set_agent_position(0, x)
        sim.set_agent_velocity(0, v)
        sim.set_agent_pref_velocity(0, v_pref)
        set_position = sim.set_agent_position
        if self.walls:  # RVO2 would bend them round the walls: the whole state, every step
            set_velocity = sim.set_agent_velocity
            for i, (p, u) in enumerate(zip(pos, vel, strict=True), 1):
                set_position(i, p)
                set_velocity(i, u)
            sim.do_step()
            return sim.get_agent_velocity(0).to_tuple()  # type: ignore[no-any-return]
        last, held = self._pos, self._vel
        if last is None or held is None or self._all_move:
            for i, p in enumerate(pos, 1):
                set_position(i, p)
        else:
            # RVO2 moved each obstacle agent by the velocity it held in the last step: one
            # that held none is still where it was written, and needs writing only if the
            # script moved it since
            for i, (p, q, moves) in enumerate(zip(pos, last, self._moves, strict=True), 1):
                if moves or p != q:
                    set_position(i, p)
        self._pos = pos
        # After a step RVO2 holds each obstacle's velocity as its new one, which is its
        # preferred one (it has no neighbours): only a changed script needs writing.
        if vel != held:
            set_velocity, set_pref = sim.set_agent_velocity, sim.set_agent_pref_velocity
            for i, u in enumerate(vel, 1):
                set_velocity(i, u)
                set_pref(i, u)
            self._vel = vel
            self._moves = [u != [0.0, 0.0] for u in vel]
            self._all_move = all(self._moves)
        sim.do_step()
        return sim.get_agent_velocity(0).to_tuple()  # type: ignore[no-any-return]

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

    def details(self) -> tuple[int, tuple[int, ...]]:
        """Of the last `velocity` call: the number of ORCA half-planes (lines) of the robot's
        linear program and which obstacles were its neighbours (our indices)."""
        sim = self.sim
        disc_of, neighbour = self._disc_of, sim.get_agent_agent_neighbor
        near = [disc_of[neighbour(0, j) - 1]
                for j in range(sim.get_agent_num_agent_neighbors(0))]
        n_obst = sim.get_agent_num_obstacle_neighbors(0) if self.owner else 0
        if n_obst:
            near += [self._owner_of(sim.get_agent_obstacle_neighbor(0, j))
                     for j in range(n_obst)]
        return sim.get_agent_num_orca_lines(0), tuple(near)


Straight = list[tuple[int, FloatArray, bool]]  # (obstacle index, outline, closed)
#: (obstacle index, outline, closed, factor to force-law units)
Scaled = list[tuple[int, FloatArray, bool, float]]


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
    `at`: a simple closed outline as one polygon in counter-clockwise order (RVO2's
    convention); an open one, and a closed one that crosses or touches itself, as one
    two-vertex obstacle per edge. RVO2 takes only simple polygons, and the body of a
    self-crossing outline (a bowtie; inside by the even-odd rule) is bounded by its edges,
    which the robot, starting outside, then cannot cross."""
    outline = np.asarray(outline, dtype=float)
    pts = at + outline * m
    if closed and not _crosses_itself(outline):
        # the orientation of the outline as given (m > 0 keeps it), before scaling and
        # moving it, where the shoelace sum would cancel digits
        return [pts if signed_area(outline) > 0 else pts[::-1]]
    ends = np.concatenate([pts, pts[:1]]) if closed else pts
    return [ends[i:i + 2] for i in range(len(ends) - 1) if (ends[i] != ends[i + 1]).any()]


def _crosses_itself(v: FloatArray) -> bool:
    """Whether the closed outline (n, 2) is not simple: two of its edges that are not
    neighbours meet (cross, or touch: a vertex on another edge, a repeated vertex)."""
    n = len(v)
    if n < 4:
        return False
    a, b = v, np.roll(v, -1, axis=0)
    i, j = np.triu_indices(n, 2)
    keep = (j - i) % n != n - 1  # the last and the first edge are neighbours too
    i, j = i[keep], j[keep]

    def side(p: FloatArray, q: FloatArray, r: FloatArray) -> FloatArray:
        return (q[:, 0] - p[:, 0]) * (r[:, 1] - p[:, 1]) - (q[:, 1] - p[:, 1]) * (r[:, 0] - p[:, 0])

    straddle = ((side(a[i], b[i], a[j]) * side(a[i], b[i], b[j]) <= 0.0)
                & (side(a[j], b[j], a[i]) * side(a[j], b[j], b[i]) <= 0.0))
    lo_i, hi_i = np.minimum(a[i], b[i]), np.maximum(a[i], b[i])
    lo_j, hi_j = np.minimum(a[j], b[j]), np.maximum(a[j], b[j])
    boxes = ((lo_i <= hi_j) & (lo_j <= hi_i)).all(axis=1)  # (collinear ones must overlap)
    return bool((straddle & boxes).any())


def preferred_velocity(x: FloatArray, goal: FloatArray, speed: FloatArray | float, dt: float
                       ) -> FloatArray:
    """Toward the goal at `speed` (...), slower in the last step so as to stop on it
    (..., 2), as RVO2's own examples do."""
    if x.ndim == 1:
        return np.array(_preferred(float(x[0]), float(x[1]), float(goal[0]), float(goal[1]),
                                   float(speed), dt))
    d = goal - x
    dist = np.hypot(d[..., 0], d[..., 1])
    scale = np.minimum(speed, dist / dt) / np.maximum(dist, 1e-300)
    return d * scale[..., None]


def _preferred(x: float, y: float, gx: float, gy: float, speed: float, dt: float
               ) -> tuple[float, float]:
    """`preferred_velocity` of one robot in plain floats (faster than numpy on two numbers,
    and the same arithmetic)."""
    dx, dy = gx - x, gy - y
    dist = math.hypot(dx, dy)
    last = dist / dt  # (conditionals: what min and max give, without their call)
    scale = (last if last < speed else speed) / (1e-300 if dist < 1e-300 else dist)
    return dx * scale, dy * scale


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


@dataclass(slots=True)
class _Episode:
    """What stays fixed over one episode's run: its simulator (its own, kept from step to
    step), which obstacles are discs (all of them, in order: `every`) and which are
    straight-edged (they must stand still), the cruise speed and `OrcaSolver.configure`'s
    arguments."""

    solver: OrcaSolver
    discs: NDArray[np.intp]
    every: bool
    straight: list[int]
    speed: float
    setting: tuple[float, FloatArray, float, float]


#: simulators kept beyond a run (they are reused by the next runs with the same layout)
KEEP_SOLVERS = 512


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
        # RVO2 simulators by (layout of static polygons and discs, slot): slot e serves
        # episode e of a run (slot -1 worlds outside a run)
        self._solvers: dict[tuple[bytes, int], OrcaSolver] = {}
        self._run: object = None  # the run (its Drive) the episodes below belong to
        self._episodes: dict[int, _Episode] = {}
        # the run's decisions by (episode, state bytes): velocity, half-planes, neighbours
        self._memo: dict[tuple[int, bytes], tuple[float, float, int, tuple[int, ...]]] = {}
        # `_step`'s last obstacle velocities: (rows, obstacles, bytes) and their lists
        self._vel_bytes: tuple[int, int, bytes] | None = None
        self._vel_lists: list[list[list[float]]] = []

    @property
    def batch_invariant(self) -> bool:
        """Yes: every episode of a run has its own RVO2 simulator, kept from step to step
        and keyed by the episode (`Drive.episodes`), fed that episode's rows only; so an
        episode's calls into RVO2 are those of its run alone, whatever shares its batch."""
        return True

    def _solver(self, w: World, row: int, discs: NDArray[np.intp], polys: Scaled, slot: int
                ) -> OrcaSolver:
        obs = w.obs_pos if w.obs_pos.ndim == 2 else w.obs_pos[row]
        vel = w.obs_vel if w.obs_vel.ndim == 2 else w.obs_vel[row]
        outlines: list[tuple[int, FloatArray]] = []
        _still(vel, [i for i, _, _, _ in polys])
        for i, outline, closed, scale in polys:
            outlines += [(i, o) for o in outline_for_rvo2(obs[i], outline, closed, scale)]
        # the simulator's agents (which obstacles are discs) and static obstacles are fixed
        key = np.array([w.motion.dt, len(obs), *discs,  # type: ignore[union-attr]
                        *(c for _, o in outlines for c in o.ravel())]).tobytes()
        solver = self._solvers.get((key, slot))
        if solver is None:
            solver = OrcaSolver(discs, len(obs), outlines, w.motion.dt,  # type: ignore[union-attr]
                                self.cfg.orca)
            self._solvers[key, slot] = solver
        return solver

    def _setting(self, w: World, row: int, e: int, slot: int) -> _Episode:
        """Episode row `row` of `w` (its per-episode quantities at index e): bodies,
        simulator and limits."""
        mo = w.motion
        if mo is None:
            raise ValueError("ORCA needs the robot's limits (World.motion)")
        k = w.obs_pos.shape[-2]
        discs, radii, polys = bodies(w.shape, k)
        m = _at(mo.m, e)
        scaled: Scaled = [(i, outline, closed, m) for i, outline, closed in polys]
        if polys and w.obs_pos.ndim == 3:
            scaled = _own_outlines(w.shape, row, scaled)
        solver = self._solver(w, row, discs, scaled, slot)
        speed, cap = _at(mo.speed, e), _at(mo.max_speed, e)
        # the shape's parameters have the episode axis in a step's world of several
        # episodes, none in a record's (one episode's steps)
        radii = np.asarray(radii, dtype=float)
        radius = radii[row] if radii.ndim == 2 and len(radii) > 1 else radii.reshape(-1)
        setting = (_at(w.robot_radius, e), radius, speed if math.isinf(cap) else cap, m)
        every = bool(np.array_equal(discs, np.arange(k)))
        return _Episode(solver, discs, every, [i for i, _, _ in polys], speed, setting)

    def _start(self, run: object) -> None:
        """A new run: its episodes get their simulators afresh (each writes everything at
        its first step, so a reused simulator starts as a new one would)."""
        self._run = run
        self._episodes.clear()
        self._memo.clear()
        self._vel_bytes = None
        if len(self._solvers) > KEEP_SOLVERS:
            self._solvers.clear()
        for solver in self._solvers.values():
            solver.forget()

    def _step(self, w: World) -> FloatArray:
        """The hot path, in a run (w.drive given; rows = its live episodes, or one episode
        without the row axis): each episode's simulator steps once, and the decisions are
        kept for the record (`forces` asks for the same states again) unless none will be
        made (`World.recorded`)."""
        drive = w.drive
        if drive is not self._run:
            self._start(drive)
        single = w.x.ndim == 1
        ids = drive.episodes.tolist()  # type: ignore[union-attr]
        n, k = len(ids), w.obs_pos.shape[-2]
        dt = w.motion.dt  # type: ignore[union-attr]
        xs, vs = w.x.reshape(n, 2).tolist(), w.v.reshape(n, 2).tolist()
        goals = (w.goal.reshape(n, 2).tolist() if w.goal.size == 2 * n else
                 [w.goal.tolist()] * n)
        obs_pos = w.obs_pos.reshape(n, k, 2)
        obs_vel = (w.obs_vel.reshape(n, k, 2) if w.obs_vel.size == 2 * n * k else
                   np.broadcast_to(w.obs_vel, (n, k, 2)))
        pos_all = vel_all = None
        # the obstacles' velocities change seldom: their lists are kept while the bytes
        # stay the same, so each simulator sees the very list it holds (a cheap compare)
        vel_bytes = (n, k, obs_vel.tobytes())
        if vel_bytes == self._vel_bytes:
            vel_all = self._vel_lists
        recorded = w.recorded
        keys = w.state_keys() if recorded else []
        episodes, memo = self._episodes, self._memo
        out = []
        for r, e in enumerate(ids):
            ep = episodes.get(e)
            if ep is None:
                ep = episodes[e] = self._setting(w, r, r, e)
                ep.solver.configure(*ep.setting)
            if ep.straight:
                _still(obs_vel[r], ep.straight)
            if ep.every:
                if pos_all is None:
                    pos_all = obs_pos.tolist()
                if vel_all is None:
                    vel_all = obs_vel.tolist()
                    self._vel_bytes, self._vel_lists = vel_bytes, vel_all
                pos, vel = pos_all[r], vel_all[r]
            else:
                pos, vel = obs_pos[r, ep.discs].tolist(), obs_vel[r, ep.discs].tolist()
            x, goal = xs[r], goals[r]
            pref = _preferred(x[0], x[1], goal[0], goal[1], ep.speed, dt)
            vx, vy = ep.solver.velocity(x, vs[r], pref, pos, vel)
            if recorded:
                memo[e, keys[r]] = (vx, vy, *ep.solver.details())
            out.append((vx, vy))
        return np.array(out[0] if single else out)

    def _evaluate(self, w: World, rows: list[int]) -> list[tuple[float, float, int,
                                                                   tuple[int, ...]]]:
        """Decisions at rows of a world outside the run's steps (a world built by hand or
        for a plot, or a record's row the run did not decide): each from simulators that
        write the whole state, so each is a function of its row alone."""
        mo = w.motion
        if mo is None:
            raise ValueError("ORCA needs the robot's limits (World.motion)")
        single = w.x.ndim == 1
        x = w.x[None] if single else w.x
        n, k = len(x), w.obs_pos.shape[-2]
        obs = np.broadcast_to(w.obs_pos, (n, k, 2))
        obs_vel = np.broadcast_to(w.obs_vel, (n, k, 2))
        goal = np.broadcast_to(w.goal, x.shape)
        v = np.broadcast_to(w.v, x.shape)
        # the rows of a call are episodes, each with its own limits, or one episode's
        # states (a record, a field plot)
        per_episode = n > 1 and np.size(mo.speed) == n
        out = []
        for r in rows:
            e = r if per_episode else 0
            ep = self._setting(w, r if w.obs_pos.ndim == 3 else 0, e, -1)
            if ep.straight:
                _still(obs_vel[r], ep.straight)
            solver = ep.solver
            solver.forget()
            solver.configure(*ep.setting)
            pref = _preferred(float(x[r, 0]), float(x[r, 1]), float(goal[r, 0]),
                              float(goal[r, 1]), ep.speed, mo.dt)
            vx, vy = solver.velocity(x[r].tolist(), v[r].tolist(), pref,
                                     obs[r, ep.discs].tolist(), obs_vel[r, ep.discs].tolist())
            out.append((vx, vy, *solver.details()))
        return out

    def _decisions(self, w: World) -> list[tuple[float, float, int, tuple[int, ...]]]:
        """Every row's decision: a record's rows as its run decided them (by episode and
        state), any other row evaluated (`_evaluate`)."""
        n = len(w.x) if w.x.ndim == 2 else 1
        found: list[Any] = [None] * n
        if w.episode is not None and w.drive is None and self._memo:
            memo, e = self._memo, w.episode
            found = [memo.get((e, key)) for key in w.state_keys()]
        missing = [r for r, hit in enumerate(found) if hit is None]
        if missing:
            for r, d in zip(missing, self._evaluate(w, missing), strict=True):
                found[r] = d
        return found

    def resultant(self, w: World) -> tuple[FloatArray, FloatArray, FloatArray, bool]:
        if w.drive is not None:
            v = self._step(w)
        else:
            d = np.array([row[:2] for row in self._decisions(w)])
            v = d[0] if w.x.ndim == 1 else d
        rho = w.shape.clearance(w.x[..., None, :] - w.obs_pos, w.robot_radius)[0]
        return v, v, rho, False

    def forces(self, w: World) -> Forces:
        rows = self._decisions(w)
        k = w.obs_pos.shape[-2]
        v = np.array([row[:2] for row in rows])
        lines = np.array([float(row[2]) for row in rows])
        neigh = np.zeros((len(rows), k))
        for r, row in enumerate(rows):
            neigh[r, list(row[3])] = 1.0
        if w.x.ndim == 1:
            v, lines, neigh = v[0], lines[0], neigh[0]
        return Forces(v, w.clearance()[0], {"velocity": v * self.cfg.length_unit,
                                            "orca_lines": lines, "neighbour": neigh})


def _own_outlines(shape: Shape, row: int, polys: Scaled) -> Scaled:
    """The straight-edged obstacles of episode `row` of a batch: the shapes stacked over
    episodes keep the first episode's outlines (`geometry.Polygon.stack_episodes`), so an
    episode whose edges are not those outlines (times its m, as `Shape.scaled` made them)
    gets its own back from its edges: the starts of its edges up to the zero-length ones
    that pad them (and the last end, open), in force-law units (scale 1), the same numbers
    as its outline times m."""
    parts = (shape.groups if isinstance(shape, Mixed) else
             [(shape, np.arange(len(getattr(shape, "outlines", ()))))])
    edges: dict[int, tuple[FloatArray, FloatArray]] = {}
    for part, idx in parts:
        if isinstance(part, Polygon) and part.a.ndim == 4:
            for j, i in enumerate(np.asarray(idx).tolist()):
                edges[int(i)] = (part.a[row, j], part.b[row, j])
    out: Scaled = []
    for i, outline, closed, m in polys:
        if i in edges:
            a, b = edges[i]
            starts = outline if closed else outline[:-1]
            if not np.array_equal(a[:len(starts)], starts * m) or (
                    len(a) > len(starts) and not (a[len(starts)] == b[len(starts)]).all()):
                real = int(np.argmax(np.append((a == b).all(axis=-1), True)))
                outline = a[:real] if closed else np.concatenate([a[:real], b[real - 1:real]])
                m = 1.0
        out.append((i, outline, closed, m))
    return out
