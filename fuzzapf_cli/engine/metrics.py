"""A run's metrics (docs/model.md, "Metrics"): from a record (`compute_metrics`), from a
record fed in chunks (`MetricsAccumulator`, a streamed run) or tallied step by step over the
live episodes of a lockstep run that keeps no record (`_Tally`, `lockstep_metrics`)."""

from __future__ import annotations

import math
from dataclasses import fields

import numpy as np
from numpy.typing import NDArray

from .. import geometry
from ..kinematics import wrap_angle
from .lanes import FloatArray, IntArray, _keep, _nonzero, _pairs
from .records import Ending, Metrics, Record, SimulationError
from .state import Episodes, State

OSCILLATION_ANGLE = math.pi / 2  # a heading change above this counts as one reversal


class _Tally:
    """A sweep row's metrics accumulated as the episodes advance, one array entry per live
    episode (`lockstep_metrics`): what `compute_metrics` reads from a record, step by step,
    with the same operations on the same numbers (scenario units, as the record holds them).

    Per row: the smallest sample clearance and Σ|F_total|; per step: the path, its heading
    changes, and the closest approach between the two samples (`Shape.swept_gap`), evaluated
    only for the (episode, obstacle) pairs where it can undercut the episode's smallest
    clearance so far — ρ is 1-Lipschitz in the robot's position and no gap closes by more
    than `Episodes.closing_obs` in a step, so elsewhere it cannot."""

    def __init__(self, eps: Episodes, s: State, bodies: geometry.Shape | None,
                 radius: FloatArray) -> None:
        """`bodies` and `radius` (E,): the obstacles and the robots, scenario units, as
        `state._setup` read them (`tally_in`)."""
        n, k = s.obs.shape[:2]
        self.k = k
        self.clear = np.full(n, math.inf)  # smallest clearance so far
        self.force = np.zeros(n)  # Σ|F_total| over the rows
        self.path = np.zeros(n)
        self.turn = np.zeros(n)  # Σ heading changes
        self.osc = np.zeros(n, dtype=np.int64)
        self.heading = np.full(n, math.nan)  # the last moving segment's heading
        self.m = eps.m.copy()
        self.xs = s.x / self.m[:, None]  # the robot in scenario units at the last row
        self.episode = np.arange(n)  # original index of each live row
        self.out: dict[int, Metrics] = {}
        # one robot radius for all: the very float compute_metrics subtracts
        self.radius: float | FloatArray = (float(radius[0]) if (radius == radius[0]).all()
                                           else radius)
        # every episode's obstacles as one shape over E·k bodies (scenario units), so the
        # swept gap is evaluated for the candidate pairs only; None where a kind cannot be
        # combined so (a map per episode): then per candidate episode
        self.bodies = bodies if k else None
        self.pending: tuple[IntArray, IntArray, FloatArray, FloatArray] | None = None

    def take(self, keep: NDArray[np.bool_]) -> None:
        for name in ("clear", "force", "path", "turn", "osc", "heading", "m", "xs",
                     "episode"):
            setattr(self, name, _keep(getattr(self, name), keep))
        if not isinstance(self.radius, float):
            self.radius = self.radius[keep]

    def row(self, rho: FloatArray, f_mag: FloatArray | float) -> FloatArray | None:
        """Row i: its clearances (E, k) and |F_total|; returns each episode's smallest ρ
        (force-law units)."""
        self.force += f_mag
        if not self.k:
            return None
        near = rho.reshape(len(self.clear), -1).min(axis=-1)
        # min(ρ)/m is min(ρ/m) bit for bit (division by m > 0 keeps the order)
        np.minimum(self.clear, near / self.m, out=self.clear)
        return near

    def before_step(self, eps: Episodes, s: State, rho: FloatArray) -> None:
        """Before phase 3: the pairs whose gap can undercut the smallest clearance within
        the coming step, and their obstacles' start (scenario units)."""
        rho = rho.reshape(len(self.clear), -1)
        bound = self.clear * self.m
        slack = eps.closing_obs + 1e-9 * (np.abs(bound) + eps.closing_obs)  # rounding
        # (ρ < bound + slack rather than ρ − slack < bound: one pass over the pairs fewer,
        # the two differing by rounding only, far inside the slack's margin)
        cand = rho < (bound + slack)[:, None]
        if not cand.any():
            self.pending = None
            return
        if self.bodies is None:  # whole candidate episodes
            rows = np.flatnonzero(cand.any(axis=-1))
            self.pending = (rows, np.empty(0, dtype=np.int64), self.xs[rows],
                            s.obs[rows] / self.m[rows, None, None])
            return
        rows, cols = _nonzero(cand)
        self.pending = (rows, cols, self.xs[rows], _pairs(s.obs, rows, cols) / self.m[rows, None])

    def moved(self, eps: Episodes, s: State) -> None:
        """After phase 3: the robot's step from the last row to this one — path, heading
        changes — and the candidates' closest approach along it."""
        xs = s.x / self.m[:, None]
        seg = xs - self.xs
        self.xs = xs
        length = np.hypot(seg[:, 0], seg[:, 1])
        self.path += length
        moving = length > 0
        heading = np.arctan2(seg[:, 1], seg[:, 0])
        dh = np.abs(wrap_angle(heading - self.heading))  # NaN before a first heading (quiet)
        turned = moving & (self.heading == self.heading)  # (not NaN)
        if turned.any():
            np.add(self.turn, dh, out=self.turn, where=turned)
            self.osc += turned & (dh > OSCILLATION_ANGLE)
        self.heading = np.where(moving, heading, self.heading)
        if self.pending is not None:
            self._swept(eps, s, xs)

    def _swept(self, eps: Episodes, s: State, xs: FloatArray) -> None:
        rows, cols, x0, o0 = self.pending  # type: ignore[misc]
        self.pending = None
        radius = self.radius if isinstance(self.radius, float) else self.radius[rows]
        if self.bodies is None:  # candidate episodes with all their obstacles
            o1 = s.obs[rows] / self.m[rows, None, None]
            rel = x0[:, None, :] - o0
            disp = (xs[rows] - x0)[:, None, :] - (o1 - o0)
            shape = eps.shape.take_episodes(rows).scaled(1.0 / eps.m[rows])
            gap, _ = shape.swept_gap(rel, disp, radius)
            low = gap.reshape(len(rows), -1).min(axis=-1)
            self.clear[rows] = np.minimum(self.clear[rows], low)
            return
        rel = x0 - o0
        if s.still:  # the obstacles stayed: (xs − x0) − 0, bit for bit
            disp = xs[rows] - x0
        else:
            disp = (xs[rows] - x0) - (_pairs(s.obs, rows, cols) / self.m[rows, None] - o0)
        bodies = self.bodies.take(self.episode[rows] * self.k + cols)
        if isinstance(radius, float):
            gap, _ = bodies.swept_gap(rel[None], disp[None], radius)
        else:  # robots of several sizes: the same gap, its radius subtracted here
            gap, _ = bodies.swept_gap(rel[None], disp[None], 0.0)
            gap = gap - radius
        low = np.full(len(self.clear), math.inf)
        np.minimum.at(low, rows, gap.reshape(-1))
        np.minimum(self.clear, low, out=self.clear)

    def finish(self, eps: Episodes, s: State, live: IntArray, ended: dict[int, Ending],
               step: int) -> None:
        """The metrics of the episodes that end at this row (`compute_metrics`'s)."""
        rows = np.fromiter(ended, dtype=np.int64, count=len(ended))
        values = (s.x[rows], s.goal[rows], s.obs[rows], self.force[rows], self.path[rows],
                  self.turn[rows], self.clear[rows] if self.k else 0.0)
        if not np.isfinite(np.concatenate([np.ravel(a) for a in values])).all():
            raise SimulationError("the state, the force or a metric became non-finite (the "
                                  "scenario's gains or lengths overflow double precision); "
                                  "use smaller values")
        t = step * eps.dt
        # each array's rows as Python numbers at once (the same values as float(a[row]))
        path, force, turn = values[4].tolist(), values[3].tolist(), values[5].tolist()
        clear = values[6].tolist() if self.k else None
        osc, who = self.osc[rows].tolist(), live[rows].tolist()
        for i, (outcome, reason, reached_at) in enumerate(ended.values()):
            self.out[who[i]] = Metrics(
                outcome=outcome, steps=step, sim_time=t, path_length=path[i],
                min_clearance=None if clear is None else clear[i],
                collisions=int(outcome == "collision"), oscillations=osc[i],
                time_to_goal=(reached_at if reached_at is not None else t)
                if outcome == "reached" else None,
                mean_force=force[i] / (step + 1), heading_smoothness=turn[i], reason=reason)


def _check_metrics(metrics: Metrics) -> None:
    for f in fields(Metrics):  # (to_dict's asdict would deep-copy)
        name, value = f.name, getattr(metrics, f.name)
        if isinstance(value, float) and not math.isfinite(value):
            raise SimulationError(f"the metric {name} overflows double precision ({value}); the "
                                  "scenario's lengths or speeds are too large, use smaller values")


def _running_sum(start: float, values: FloatArray) -> float:
    """start + values[0] + values[1] + ..., added in this order."""
    if not values.size:
        return start
    return float(np.add.accumulate(np.concatenate([[start], values]))[-1])


def att_dominance(u_att: FloatArray, u_rep_sum: FloatArray) -> float:
    """Fraction of rows at which U_att > ΣU_rep: the paper's condition (section 3.1) that
    "the gravitational potential field is always greater than the repulsive" one holds at
    every step exactly when this is 1."""
    return float(np.mean(u_att > u_rep_sum))


def compute_metrics(rec: Record, outcome: str, reason: str, dt: float, shape: geometry.Shape,
                    robot_radius: float, reached_at: float | None = None) -> Metrics:
    """Whole-run metrics from a record (docs/model.md, "Metrics"); `shape` the obstacles'
    bodies and `robot_radius` the robot's, scenario units; `reached_at` the time the goal
    tolerance was entered between two rows (default: the last row's time)."""
    acc = MetricsAccumulator(shape, robot_radius)
    acc.add(rec)
    return acc.result(outcome, reason, dt, reached_at)


class MetricsAccumulator:
    """The metrics of a run fed to it in chunks of its record (`add`, in order), without
    holding the record: running minima, counts and sums, the previous chunk's last row
    carried into the next. The sums run in step order (a sequential sum, as
    `np.add.accumulate`), so they do not depend on how the record is cut, and equal the
    per-step tally of `lockstep_metrics`."""

    def __init__(self, shape: geometry.Shape, robot_radius: float) -> None:
        self.shape, self.robot_radius = shape, robot_radius
        self.n = 0
        self.k = 0
        self.clear_min = math.inf  # the smallest clearance, at the samples and between
        self.path = 0.0
        self.force = 0.0  # Σ|F_total|
        self.turn = 0.0  # Σ|Δψ|
        self.oscillations = 0
        self.above = 0  # rows with U_att > ΣU_rep
        self.potentials = True
        # the previous chunk's last row: robot, obstacles, clearances
        self._last: tuple[FloatArray, FloatArray, FloatArray] | None = None
        self._hdg: float | None = None  # heading of the last moving segment so far

    def add(self, rec: Record) -> None:
        """Take the next chunk of the record (rows in step order, after the previous
        chunk's)."""
        robot, obs, rho = rec.robot, rec.obstacles, rec.clearance
        if self._last is not None:  # the step from the previous chunk's last row
            robot = np.concatenate([self._last[0][None], robot])
            obs = np.concatenate([self._last[1][None], obs])
            rho = np.concatenate([self._last[2][None], rho])
        seg = np.diff(robot, axis=0)
        seg_len = np.hypot(seg[:, 0], seg[:, 1])
        self.path = _running_sum(self.path, seg_len)
        self.k = rho.shape[1] if rho.ndim == 2 else 0
        if rho.size:
            self.clear_min = min(self.clear_min, float(rec.clearance.min()))
            if len(robot) > 1:  # also between samples: closest approach along each step
                rel = robot[:-1, None, :] - obs[:-1]
                disp = seg[:, None, :] - np.diff(obs, axis=0)
                self.clear_min = geometry.min_swept_gap(
                    self.shape, rel, disp, self.robot_radius, rho[:-1], rho[1:],
                    self.clear_min)
        moving = seg_len > 0
        hdg = np.arctan2(seg[moving, 1], seg[moving, 0])
        if self._hdg is not None:
            hdg = np.concatenate([[self._hdg], hdg])
        dh = np.abs(wrap_angle(np.diff(hdg)))
        self.turn = _running_sum(self.turn, dh)
        self.oscillations += int((dh > OSCILLATION_ANGLE).sum())
        if hdg.size:
            self._hdg = float(hdg[-1])
        self.force = _running_sum(self.force, np.hypot(rec.f_total[:, 0], rec.f_total[:, 1]))
        if rec.u_att is None or rec.u_rep is None:
            self.potentials = False
        else:
            self.above += int(np.count_nonzero(rec.u_att > rec.u_rep))
        self.n += len(rec)
        self._last = (robot[-1].copy(), obs[-1].copy(), rho[-1].copy())

    def result(self, outcome: str, reason: str, dt: float,
               reached_at: float | None = None) -> Metrics:
        """The metrics of the rows added so far, for a run that ended so (`compute_metrics`'s
        arguments)."""
        steps = self.n - 1
        return Metrics(
            outcome=outcome,
            steps=steps,
            sim_time=steps * dt,
            path_length=self.path,
            min_clearance=self.clear_min if self.k else None,
            collisions=int(outcome == "collision"),
            oscillations=self.oscillations,
            time_to_goal=(reached_at if reached_at is not None else steps * dt)
            if outcome == "reached" else None,
            mean_force=self.force / self.n,
            heading_smoothness=self.turn,
            reason=reason,
            att_dominance=self.above / self.n if self.potentials else None,
        )
