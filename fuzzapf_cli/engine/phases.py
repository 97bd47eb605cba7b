"""The phases of a step (docs/model.md, "Engine"), on the state of every live episode:

    forces → velocity limits → kinematics → swept events → termination

(the record, phase 6, is `recorder.record`). Termination is exact but not evaluated on every
step: each detector has a horizon, the first step at which it could fire given how fast the
bodies can close in (`Episodes.closing_goal`, `closing_obs`), and the no-progress detector is
brought up to date from the recorded positions when it is due; steps before every horizon
skip the checks (docs/model.md, "Engine")."""

from __future__ import annotations

import math
from collections.abc import Callable
from dataclasses import dataclass

import numpy as np
from numpy.typing import NDArray

from .. import geometry
from ..planners import Planner
from .lanes import FloatArray, IntArray, _all_but
from .records import Ending, _force_overflow
from .state import Episodes, State

STALL_FORCE = 1e-3  # |F_total| below this fraction of |F_att| away from the goal: stuck


def forces(planner: Planner, eps: Episodes, s: State
           ) -> tuple[FloatArray, FloatArray, FloatArray, bool]:
    """Phase 1: the planner's resultant at the state, (F_total, F_ref, ρ, acted)
    (`Planner.resultant`). One episode is handed over, and comes back, without its episode
    axis: numpy evaluates (k,) arrays faster than (1, k) ones (benchmarks/engine_bench.py);
    the phases broadcast either."""
    acc = eps.accel
    if acc is not None and acc.obs_h is not None:  # the horizon's predicted velocities
        np.add(s.obs_vel, acc.obs_h, out=s.obs_vel_seen)
        np.add(eps.v_goal, acc.goal_h, out=eps.v_goal_seen)
    return planner.resultant(s.world)  # type: ignore[arg-type]


def velocity_limits(eps: Episodes, s: State, total: FloatArray, f_mag: FloatArray | float,
                    commanded: bool | NDArray[np.bool_] = False) -> FloatArray:
    """Phase 2: the robot's velocity for the coming step, as its kinematic model makes it
    from the resultant (`kinematics.Drive.command`; docs/model.md, "Kinematics"), or from
    the velocity the planner `commanded` (`Planner.commands`)."""
    return eps.drive.command(total, f_mag, s.v, eps.dt, commanded)


def kinematics(eps: Episodes, s: State, v: FloatArray, goal_moves: bool) -> None:
    """Phase 3: every body moves in a straight line for dt, the robot with velocity `v`
    (in place)."""
    dt = eps.dt
    acc = eps.accel
    if acc is not None:  # constant acceleration over the step: exact (docs/model.md)
        acc.goal_step = eps.v_goal * dt + acc.goal_half
        np.add(s.goal, acc.goal_step, out=s.goal)
        eps.v_goal += acc.goal * dt
        np.add(s.obs_vel * dt, acc.obs_half, out=s.obs_step)
    elif goal_moves:
        np.add(s.goal, eps.v_goal * dt, out=s.goal)
    s.step += 1
    np.add(s.x, v * dt, out=s.x)
    s.v[...] = v
    eps.drive.advance()
    if not s.still:  # (obstacles at rest: p + 0 is p, bit for bit)
        np.add(s.obs, s.obs_step, out=s.obs)
    if acc is not None:
        s.obs_vel += acc.obs * dt
        s.vel_version += 1


# the step's start: step, x, goal, the obstacles (None when phase 4a does not run; of the
# rows `near` only, if not None) and the rows whose obstacles phase 4a checks (None: all)
Before = tuple[int, FloatArray, FloatArray, "FloatArray | None", "IntArray | None"]


def near_rows(eps: Episodes, near: FloatArray) -> IntArray | None:
    """The episode rows phase 4a must check: those with an obstacle closer than the most a
    clearance can shrink in one step (`Episodes.closing_obs`); no other can touch one
    within the step. None: every row (or one episode)."""
    if len(near) < 2:
        return None
    rows = np.flatnonzero(near <= eps.closing_obs)
    return None if len(rows) == len(near) else rows


def swept_obstacles(eps: Episodes, before: Before, v: FloatArray, obs_step: FloatArray
                    ) -> dict[int, tuple[int, float]]:
    """Phase 4a: contacts between two samples that both samples miss — the bodies overlap
    during the step but are clear at both ends. `before`: the step's start (`Before`);
    `obs_step` the obstacles' displacement over the step. {episode row: (obstacle, time of
    contact)}."""
    dt = eps.dt
    step, x, _, obs, rows = before
    v = v.reshape(-1, 2)
    shape, radius = eps.shape, eps.robot_radius
    if rows is not None:  # only these rows can touch an obstacle within the step
        if not len(rows):
            return {}
        x, v, obs_step = x[rows], v[rows], obs_step[rows]
        shape, radius = shape.take_episodes(rows), radius[rows]
    rel = x[:, None, :] - obs
    disp = (v * dt)[:, None, :] - obs_step
    gap, _ = shape.swept_gap(rel, disp, radius)
    if not (gap <= 0.0).any():
        return {}
    end, _ = shape.clearance(rel + disp, radius)
    through = (gap <= 0.0) & (end > 0.0)
    if not through.any():
        return {}
    frac = shape.first_contact(rel, disp, radius)
    hits = {}
    for e in np.flatnonzero(through.any(axis=-1)):
        j = int(np.flatnonzero(through[e])[0])  # the first such obstacle
        hits[int(e) if rows is None else int(rows[e])] = (j, step * dt + float(frac[e, j]) * dt)
    return hits


def swept_goal(eps: Episodes, before: Before, v: FloatArray) -> dict[int, float]:
    """Phase 4b: the goal tolerance entered and left again within the step (a robot crossing
    the goal at full speed). {episode row: time of entry}."""
    dt = eps.dt
    step, x, goal, _, _ = before
    rel = x - goal
    disp = v.reshape(-1, 2) * dt - (eps.v_goal * dt if eps.accel is None
                                    else eps.accel.goal_step)
    tol = geometry.Disc(eps.tol)
    gap, _ = tol.swept_gap(rel, disp)
    end = np.hypot(rel[:, 0] + disp[:, 0], rel[:, 1] + disp[:, 1])
    crossed = (gap <= 0.0) & (end > eps.tol)  # inside at the next row: reached there
    if not crossed.any():
        return {}
    when = tol.first_contact(rel, disp)
    return {int(e): step * dt + float(when[e]) * dt for e in np.flatnonzero(crossed)}


@dataclass
class _Detectors:
    """The detectors' own state, per live episode: progress so far and the horizons."""

    best: FloatArray  # closest approach to the goal so far ...
    best_step: IntArray  # ... and the step it happened
    scanned: int  # progress is up to date through this step
    goal_due: IntArray  # first step a goal event can happen, per episode
    goal_next: int  # ... and for any episode
    stuck_due: int  # first step any episode can be stuck

    def take(self, keep: NDArray[np.bool_], window: IntArray) -> None:
        self.best, self.best_step = self.best[keep], self.best_step[keep]
        self.goal_due = self.goal_due[keep]
        self.goal_next = int(self.goal_due.min())
        self.stuck_due = int((self.best_step + window).min())


def _goal_distance(x: FloatArray, goal: FloatArray) -> FloatArray:
    return np.hypot(goal[..., 0] - x[..., 0], goal[..., 1] - x[..., 1])


def _goal_horizon(eps: Episodes, step: int, dist: FloatArray) -> IntArray:
    """First step at which each episode can reach (or cross) the goal tolerance, given how
    fast the distance can shrink: a step from a distance above tol + closing cannot."""
    with np.errstate(invalid="ignore", divide="ignore"):
        q = np.floor((dist - eps.tol) / eps.closing_goal)
    q[np.isnan(q)] = 1.0  # (the clip takes ±inf to its bounds)
    return step + np.clip(q, 1, 2**62).astype(np.int64)


def termination(eps: Episodes, s: State, det: _Detectors, rho: FloatArray, ref: FloatArray,
                f_mag: FloatArray | float, swept: dict[int, tuple[int, float]],
                crossed: dict[int, float], history: Callable[[int, int], FloatArray],
                checks: tuple[bool, bool, bool, bool, bool], near: FloatArray | None = None
                ) -> dict[int, Ending]:
    """Phase 5: which live episodes end at this step, and how.

    The detectors in order (docs/model.md, "Termination"): contact first — a step that ends
    inside the tolerance but touched an obstacle on the way, or touches one now, is a
    collision; then the goal (crossed between samples, or within tolerance now); max_steps;
    no progress toward the goal for the window; a non-finite force; forces that cancel.
    `checks` says which detectors can fire at this step (contact, goal, time, progress,
    forces); the others cannot and are skipped. `history(first, last)` gives the recorded
    goal distances of steps first..last (rows) for the progress detector to catch up on;
    `near`, if known, each episode's smallest ρ.
    """
    contact, goal, time, progress, stall = checks
    step, t, m = s.step, s.step * eps.dt, eps.m
    rows = len(s.x)  # one episode's arrays may come without their episode axis
    rho, ref = rho.reshape(rows, -1), ref.reshape(rows, 2)
    ended: dict[int, Ending] = {}

    def end(e: int, outcome: str, reason: str, reached: float | None = None) -> None:
        ended.setdefault(e, (outcome, reason, reached))

    if contact:
        for e, (i, when) in swept.items():
            end(e, "collision", f"passed through obstacles[{i}] between steps "
                f"(first contact at t = {when:.4g} s)")
        if rho.shape[-1]:
            for e in np.flatnonzero((rho.min(axis=-1) if near is None else near) <= 0.0):
                end(int(e), "collision", f"touched obstacles[{int(rho[e].argmin())}] at "
                    f"t = {t:g} s")
    dist: FloatArray | None = None
    if goal:
        for e, when in crossed.items():
            end(e, "reached", f"passed within {_tol(eps, e):g} of the goal between steps "
                f"(at t = {when:.4g} s)", when)
        dist = _goal_distance(s.x, s.goal)
        for e in np.flatnonzero(dist <= eps.tol):
            end(int(e), "reached", f"within {_tol(eps, e):g} of the goal at t = {t:g} s")
        det.goal_due = _goal_horizon(eps, step, dist)
        det.goal_next = int(det.goal_due.min())
    if time:
        for e in np.flatnonzero(step >= eps.max_steps):
            end(int(e), "timeout", f"max_steps = {int(eps.max_steps[e])} elapsed")
    if progress:
        if det.scanned + 1 < step:
            _catch_up(eps, det, history(det.scanned + 1, step - 1), det.scanned + 1)
        if dist is None:
            dist = _goal_distance(s.x, s.goal)
        better = dist < det.best - eps.progress_eps
        for e in np.flatnonzero(~better & (step - det.best_step >= eps.window)):
            end(int(e), "stuck", f"no progress toward the goal for "
                f"{int(eps.window[e]) * eps.dt:g} s (closest {det.best[e] / m[e]:.3g} "
                f"units, at t = {int(det.best_step[e]) * eps.dt:g} s)")
        live = _all_but(len(dist), ended)
        upd = better & live
        det.best, det.best_step = np.where(upd, dist, det.best), np.where(upd, step,
                                                                          det.best_step)
        det.scanned = step
        det.stuck_due = int((det.best_step + eps.window)[live].min(initial=2**62))
    if stall:
        f_mag = np.atleast_1d(f_mag)
        ref_mag = np.atleast_1d(_norms(ref))
        for e in np.flatnonzero(~np.isfinite(f_mag) | (f_mag <= STALL_FORCE * ref_mag)):
            if e in ended:
                continue
            fm = float(f_mag[e])
            if not math.isfinite(fm):
                raise _force_overflow(fm, step, eps.dt)
            end(int(e), "stuck", f"forces cancel (|F| = {fm:.3g}) at t = {t:g} s")
    return ended


def _catch_up(eps: Episodes, det: _Detectors, dist: FloatArray, first: int) -> None:
    """Bring the progress detector up to date over recorded steps first.. (rows of `dist`,
    (steps, E)): the closest approach so far moves only when beaten by progress_eps."""
    for e in range(dist.shape[1]):
        best, best_step, eps_e = float(det.best[e]), int(det.best_step[e]), eps.progress_eps[e]
        for i, d in enumerate(dist[:, e].tolist()):
            if d < best - eps_e:
                best, best_step = d, first + i
        det.best[e], det.best_step[e] = best, best_step


def _tol(eps: Episodes, e: int) -> float:
    """Episode row e's goal tolerance in scenario units, for messages."""
    return float(eps.tol[e] / eps.m[e])


def _progress_so_far(eps: Episodes, s: State, det: _Detectors) -> None:
    """The progress detector brought up to date with this step's goal distance (runs that
    keep no record, which `history` reads): the same recurrence as `_catch_up`."""
    step = s.step
    if det.scanned >= step:
        return
    dist = _goal_distance(s.x, s.goal)
    better = dist < det.best - eps.progress_eps
    if better.any():
        det.best = np.where(better, dist, det.best)
        det.best_step = np.where(better, step, det.best_step)
    det.scanned = step


def _norms(a: FloatArray) -> FloatArray | float:
    """|a| of each episode's row of `a` (E, 2) by numpy's hypot (the C library's), for one
    episode (every `simulate`; `a` (2,)) as a Python float: an episode gets the same bits
    alone and in lockstep (Python's math.hypot differs from it in the last bit about once in
    200 calls). numpy broadcasts the float like the (1,) array it stands for."""
    if a.ndim == 1:
        x, y = a.tolist()  # the same hypot, on Python floats rather than numpy scalars
        return float(np.hypot(x, y))
    return np.hypot(a[:, 0], a[:, 1])


def _stalls(f_mag: FloatArray | float, ref: FloatArray) -> bool:
    """Whether the forces cancel in some episode: |F_total| ≤ STALL_FORCE·|F_ref|. One
    episode's |F_ref| (numpy's hypot, costly on two numbers) only when
    |F_ref| ≤ |x| + |y| does not already rule it out (with a margin far above the rounding
    of either side), which it does unless the forces nearly cancel."""
    if isinstance(f_mag, float):
        rx, ry = ref.tolist()
        if f_mag > STALL_FORCE * (abs(rx) + abs(ry)) * (1.0 + 1e-9):
            return False
        return bool(f_mag <= STALL_FORCE * float(np.hypot(rx, ry)))
    # many episodes: the same bound rules out most steps without a hypot over the rows
    if not (f_mag <= (np.abs(ref[:, 0]) + np.abs(ref[:, 1])) * (STALL_FORCE * (1.0 + 1e-9))
            ).any():
        return False
    return bool((f_mag <= STALL_FORCE * _norms(ref)).any())
