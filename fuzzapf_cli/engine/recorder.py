"""Phase 6 and the edge where a run goes out: the record's buffers (`_Buffers`, `record`), a
streamed run's chunks (`_Stream`), episode rows as a `Record` in scenario units with the
forces' breakdown (`_record_rows`, `_finish`), and a record's row as planners saw it
(`world_at`)."""

from __future__ import annotations

import math

import numpy as np

from .. import geometry
from ..planners import Motion, Planner, World
from ..scenario import Scenario, episode_bodies
from .lanes import FloatArray, IntArray
from .metrics import MetricsAccumulator, _check_metrics, compute_metrics
from .records import (
    CHANNEL_FIELDS,
    Ending,
    Record,
    RecordSink,
    Run,
    SimulationError,
    _force_overflow,
)
from .state import State, _scale, motion_of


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


class _Stream:
    """Where a streamed run's steps go (one episode): every `chunk` steps the engine's
    rows become a `Record` chunk (scenario units, with the breakdown) that feeds the
    metrics and the sink, and are dropped from memory."""

    def __init__(self, scn: Scenario, planner: Planner, sink: RecordSink | None,
                 chunk: int) -> None:
        self.scn, self.planner, self.sink, self.chunk = scn, planner, sink, max(1, chunk)
        self.motion: Motion | None = None
        self.bodies = _bodies(scn)  # built once for every chunk's record and the metrics
        self.metrics = MetricsAccumulator(self.bodies, scn.robot.radius)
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
        rec = self._rows(buf, lo, end)
        if self.sink is not None and self.sunk < end:
            self.sink(rec if self.sunk == lo else self._rows(buf, self.sunk, end))
        self.sunk = end
        if self.counted < end:
            self.metrics.add(rec if self.counted == lo else self._rows(buf, self.counted, end))
        self.counted = end

    def _rows(self, buf: _Buffers, first: int, end: int) -> Record:
        """Steps first..end-1 as a record chunk (`_record_rows`)."""
        return _record_rows(self.scn, self.planner, buf, 0, first, end, buf.goal0 is None,
                            True, self.motion, self.bodies)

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
        raise _force_overflow(bad_at[1], bad_at[0], dt)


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


def _scaled_bodies(scn: Scenario, m: float, bodies: geometry.Shape | None = None
                   ) -> tuple[geometry.Shape, FloatArray]:
    """One scenario's obstacle bodies (`bodies`: `_bodies(scn)`, if the caller has it) and
    influence distances ρ0 (k,) in force-law units, as a planner gets them for its rows."""
    shape = (_bodies(scn) if bodies is None else bodies).scaled(np.array([m]))
    return shape, np.array([o.influence for o in scn.obstacles], dtype=float) * m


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
    m = _scale(scn)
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
    shape, rho0 = _scaled_bodies(scn, m, bodies)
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


def world_at(scn: Scenario, rec: Record, index: int, *, robot: FloatArray | None = None,
             predicts: bool = True) -> World:
    """Row `index` of a record as planners see it (force-law units, the engine's conversion).
    `robot` (g, 2), scenario units, puts the robot at each of g points instead (moving with
    its recorded velocity there): a field plot's grid. `predicts`: the planner's
    `Planner.predicts`."""
    m = _scale(scn)
    k = len(scn.obstacles)
    x = rec.robot[index] if robot is None else np.asarray(robot, dtype=float)
    rows = x.shape[:-1]

    def at(a: FloatArray) -> FloatArray:
        return np.broadcast_to(a * m, (*rows, 2)).copy()

    shape, rho0 = _scaled_bodies(scn, m)
    obs_vel, v_goal = seen_velocities(scn, rec.obstacle_vel[index].reshape(k, 2) * m,
                                      rec.goal_vel[index] * m, m, predicts)
    return World(x * m, at(rec.robot_vel[index]), at(rec.goal[index]), at(v_goal / m),
                 rec.obstacles[index].reshape(k, 2) * m, obs_vel, shape.take_episodes(0),
                 rho0, scn.robot.radius * m, motion=motion_of(scn))
