"""The run loops: one episode (`simulate`, in memory or streamed to a sink), several in
lockstep with their records (`simulate_lockstep`) or their metrics only (`lockstep_metrics`),
all through `_advance`, the loop of the phases until every episode has ended."""

from __future__ import annotations

import math
from collections.abc import Callable, Sequence

import numpy as np

from .. import geometry
from ..planners import Motion, Planner, make_planner
from ..scenario import Scenario
from .escape import _EscapeState
from .lanes import FloatArray, _all_but, _keep
from .metrics import _Tally
from .phases import (
    _Detectors,
    _goal_distance,
    _norms,
    _progress_so_far,
    _stalls,
    forces,
    kinematics,
    near_rows,
    swept_goal,
    swept_obstacles,
    termination,
    velocity_limits,
)
from .recorder import CHUNK, _Buffers, _check_finite_forces, _finish, _Stream, record
from .records import Ending, Metrics, RecordSink, Run
from .state import _apply_schedule, _motion, _setup


def simulate(
    scn: Scenario,
    planner: Planner | str | None = None,
    *,
    progress: Callable[[int, int], None] | None = None,
    sink: RecordSink | None = None,
    chunk: int = CHUNK,
) -> Run:
    """Simulate `scn` with `planner` (an instance, a registered name, or the scenario's own).

    Without `sink` the run comes back with its whole record in memory. With `sink` the run
    is streamed: every `chunk` steps the engine calls `sink(record_chunk)` with the next
    rows of the record (a `Record` whose `t` goes on where the previous chunk's ended) and
    drops them, so memory stays bounded however long the run; the run comes back with its
    metrics and `record=None`. Both give the same rows and metrics, bit for bit.

    A streamed run interrupted by KeyboardInterrupt (SIGINT, or SIGTERM inside
    `io_safety.interrupts()`) first hands on every step recorded so far; the exception then
    carries the run so far as `exc.partial_run` (outcome `interrupted`)."""
    if sink is None:
        return simulate_lockstep([scn], planner, progress=progress)[0]
    planner = _planner(scn, planner)
    stream = _Stream(scn, planner, sink, chunk)
    try:
        return simulate_lockstep([scn], planner, progress=progress, _stream=stream)[0]
    except KeyboardInterrupt as exc:
        exc.partial_run = stream.interrupted()  # type: ignore[attr-defined]
        raise


def simulate_lockstep(
    scenarios: Sequence[Scenario],
    planner: Planner | str | None = None,
    *,
    progress: Callable[[int, int], None] | None = None,
    breakdown: bool = True,
    _stream: _Stream | None = None,
) -> list[Run]:
    """Simulate several episodes together, one planner for all (an instance, a registered
    name, or the first scenario's own): every phase works on all live episodes at once, and
    each episode's run equals `simulate` of its scenario. Episodes must share what
    `lockstep_key` names (ValueError otherwise).

    `breakdown=False` skips recomputing the per-obstacle breakdown for the record: its
    planner channels (f_att, f_rep, gains, fuzzy inputs) are NaN and its potentials None, so
    such a run cannot be logged, and `att_dominance` is None; every other metric is the same,
    since it depends only on positions, clearances and F_total (docs/model.md, "Sweeps").
    A caller that wants the metrics only uses `lockstep_metrics`, which keeps no record."""
    planner = _planner(scenarios[0], planner)
    n = len(scenarios)
    buf, steps_of, endings, goal_moves, motions = _advance(scenarios, planner, progress, True,
                                                           _stream)
    assert isinstance(buf, _Buffers)
    return [_finish(scenarios[e], planner, buf, e, steps_of[e], endings[e], goal_moves,
                    breakdown, motions[e]) for e in range(n)]


def lockstep_metrics(
    scenarios: Sequence[Scenario],
    planner: Planner | str | None = None,
    *,
    progress: Callable[[int, int], None] | None = None,
) -> list[Metrics]:
    """The metrics of `simulate_lockstep`'s runs (what a sweep row needs) without any record:
    they are accumulated step by step over the live episodes (`_Tally`), so the cost follows
    the live episodes and nothing is done per episode inside the loop. The tally does
    `compute_metrics`' operations in the same order (sums in step order), so the metrics
    equal those of `simulate_lockstep`'s records bit for bit (of each episode's `simulate`
    too where the planner is `batch_invariant`), except `att_dominance`, which needs the
    potentials and is None (as with `breakdown=False`)."""
    planner = _planner(scenarios[0], planner)
    tally = _advance(scenarios, planner, progress, False)[0]
    assert isinstance(tally, _Tally)
    return [tally.out[e] for e in range(len(scenarios))]


def _planner(scn: Scenario, planner: Planner | str | None) -> Planner:
    """`planner` itself, or the registered planner of that name (None: `scn`'s own kind)
    with `scn`'s parameters."""
    return planner if isinstance(planner, Planner) else make_planner(scn.planner, planner)


def _advance(scenarios: Sequence[Scenario], planner: Planner,
             progress: Callable[[int, int], None] | None, keep_record: bool,
             stream: _Stream | None = None
             ) -> tuple[_Buffers | _Tally, dict[int, int], dict[int, Ending], bool,
                        list[Motion]]:
    """The loop of the phases over all episodes until every one has ended: the record's
    buffers (`keep_record`; with each episode's limits for the record, its steps and ending)
    or else the metrics tallied on the way (`_Tally`); `stream`: the record's rows go there
    as the buffers fill (`simulate(..., sink=)`, one episode)."""
    tally_in: list[tuple[geometry.Shape | None, FloatArray]] = []
    # without a record the planner need keep nothing for one (`Episodes.recorded`)
    eps, s = _setup(scenarios, planner.predicts, None if keep_record else tally_in,
                    recorded=keep_record)
    motions = [_motion(eps, e) for e in range(len(scenarios))] if keep_record else []
    commanded = planner.commands == "velocity"
    n, k = len(scenarios), s.obs.shape[1]
    max_steps = int(eps.max_steps.max())
    goal_moves = bool(eps.v_goal.any()) or (eps.accel is not None and bool(eps.accel.goal.any()))
    buf = _Buffers(n, k, min(max_steps + 1, 1024), max_steps + 1) if keep_record else None
    tally = None if keep_record else _Tally(eps, s, *tally_in[0])
    if buf is not None and not goal_moves:
        buf.goal[0] = s.goal
    if stream is not None and buf is not None:  # `simulate` with a sink: one episode
        buf.stream_to(stream, goal_moves, int(eps.window.max()), motions[0])
    live = np.arange(n)
    all_live = True
    steps_of: dict[int, int] = {}
    endings: dict[int, Ending] = {}
    dist0 = _goal_distance(s.x, s.goal)
    det = _Detectors(dist0, np.zeros(n, dtype=np.int64), 0, np.zeros(n, dtype=np.int64), 0,
                     int(eps.window.min()))
    _apply_schedule(eps, s, live)

    def history(first: int, last: int) -> FloatArray:
        """Recorded goal distances of steps first..last, (steps, live episodes)."""
        assert buf is not None  # without a record the detector is kept up to date (_Tally)
        rows = buf.rows(first, last)
        x = buf.x[rows] if all_live else buf.x[rows][:, live]
        if goal_moves:
            g = buf.goal[rows] if all_live else buf.goal[rows][:, live]
        else:
            g = s.goal[None]
        return _goal_distance(x, g)

    swept: dict[int, tuple[int, float]] = {}
    crossed: dict[int, float] = {}
    escapes = _EscapeState(planner, scenarios)
    while True:
        # phase 1 (the robot's step of the previous iteration led here)
        total, ref, rho, acted = forces(planner, eps, s)
        f_mag = _norms(total)
        near = tally.row(rho, f_mag) if tally is not None else None
        rmin = float(np.minimum.reduce(rho if near is None else near, axis=None)) if k else math.inf
        step = s.step
        # phase 5: only the detectors that can fire at this step; forces that do not act
        # leave F_total = F_ref, which cannot be below a fraction of itself (docs/model.md)
        stall = acted and _stalls(f_mag, ref)
        ended = {}
        if (stall or swept or not rmin > 0.0 or step >= det.goal_next
                or step >= eps.first_timeout or step >= det.stuck_due or escapes.active):
            checks = (bool(swept) or not rmin > 0.0, step >= det.goal_next,
                      step >= eps.first_timeout,
                      step >= det.stuck_due or bool(escapes.active), stall)
            ended = termination(eps, s, det, rho, ref, f_mag, swept, crossed, history, checks,
                                near)
        if escapes.name is not None and (ended or escapes.active):
            escapes.hand_over(eps, s, det, live, ended, step)
        if buf is not None:
            record(buf, s, total, live, all_live, goal_moves, eps.drive.heading,  # phase 6
                   None if eps.accel is None else eps.v_goal)
        else:
            _progress_so_far(eps, s, det)
        if progress is not None:
            progress(step, max_steps)
        if ended:
            for row, ending in ended.items():
                e = int(live[row])
                if buf is not None and ending[0] in ("stuck", "timeout"):
                    _check_finite_forces(buf, e, step, eps.dt)
                endings[e], steps_of[e] = ending, step
                escapes.active.pop(e, None)  # an episode that ends mid-engagement
            keep = _all_but(len(live), ended)
            if tally is not None:
                tally.finish(eps, s, live, ended, step)
            if not keep.any():
                break
            live, all_live = live[keep], False
            eps.take(keep)
            s.take(keep, eps)
            det.take(keep, eps.window)
            if tally is not None:
                tally.take(keep)
            total, rho = _keep(total, keep), _keep(rho, keep)
            near = None if near is None else near[keep]
            f_mag = f_mag[keep]  # (several episodes: an array)
            rmin = float((rho if near is None else near).min()) if k else math.inf
        if escapes.active:  # phase 1b: an escaping episode moves as its strategy says
            total = escapes.steer(planner, eps, s, live, total)
            f_mag = _norms(total)
        # an escape strategy steers by a direction, whatever the planner commands
        v = velocity_limits(eps, s, total, f_mag, escapes.commanded(commanded, live))  # phase 2
        # phase 4 below is only possible where some gap is smaller than how far the bodies
        # move in a step; it needs the step's start, which phase 3 moves on
        sweep_obs, sweep_goal = bool(k) and rmin <= eps.obs_reach, step + 1 >= det.goal_next
        if tally is not None and k:  # the closest approach along the step, where it counts
            tally.before_step(eps, s, rho)
        rows = (near_rows(eps, rho.min(axis=-1) if near is None else near)
                if sweep_obs and eps.one is None else None)
        before = None
        if sweep_obs or sweep_goal:  # (the obstacles only for phase 4a; a goal that phase 3
            # leaves where it is is not copied)
            before = (step, s.x.copy(),
                      s.goal.copy() if goal_moves or eps.accel is not None else s.goal,
                      None if not sweep_obs else s.obs.copy() if rows is None else s.obs[rows],
                      rows)
        kinematics(eps, s, v, goal_moves)  # phase 3
        if tally is not None:
            tally.moved(eps, s)
        swept = (swept_obstacles(eps, before, v, s.obs_step)  # type: ignore[arg-type]
                 if sweep_obs else {})
        crossed = swept_goal(eps, before, v) if sweep_goal else {}  # type: ignore[arg-type]
        if eps.schedule.pending(s.step * eps.dt):
            _apply_schedule(eps, s, live)
    return (buf if buf is not None else tally), steps_of, endings, goal_moves, motions  # type: ignore[return-value]
