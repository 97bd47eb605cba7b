"""Running a sweep: tasks (one planner, one grid point, a batch of episodes) on a process
pool or a Dask cluster, rows written per batch, resumable, stoppable.

A task re-draws its episodes from the plan (a pure function of the sweep file, its seed and
the episode index), so only the plan and the task's indices travel to a worker and the rows
do not depend on the worker count, the scheduler or the order of completion.
"""

from __future__ import annotations

import contextlib
import gc
import os
import signal
import time
import warnings
from collections.abc import Callable
from concurrent.futures import FIRST_COMPLETED, Future, ProcessPoolExecutor, wait
from dataclasses import dataclass, field
from pathlib import Path
from typing import Any

from ..engine import SimulationError, lockstep_key, lockstep_metrics, simulate
from ..io_safety import Interrupted, checkpoint, interrupts
from ..planners import make_planner
from ..scenario import file_stem
from .draw import REASONS, Plan
from .table import Parts, TableError, key, read_table, sort_rows, write_table

LOG_CHOICES = ("none", "failures", "all")
FLUSH_EVERY_S = 10.0  # rewrite the output file from all rows at most this often ...
FLUSH_SHARE = 0.05  # ... and spend at most this share of the time on it (big tables)


@dataclass(frozen=True)
class Task:
    """A batch of episodes, drawn once, and the runs to make on them: (grid point, planner,
    the episodes of the batch that run there) — every missing row of the batch."""

    episodes: tuple[int, ...]
    runs: tuple[tuple[int, str, tuple[int, ...]], ...]

    @classmethod
    def one(cls, planner: str, grid: int, episodes: tuple[int, ...]) -> Task:
        """Episodes run by one planner at one grid point."""
        return cls(tuple(episodes), ((grid, planner, tuple(episodes)),))


@dataclass
class SweepResult:
    rows: list[dict[str, Any]]
    path: Path | None
    wall_s: float
    ran: int  # rows computed in this invocation
    interrupted: bool = False
    exit_code: int = 0  # 130 after SIGINT, 143 after SIGTERM
    redrawn: dict[str, int] = field(default_factory=dict)


def all_keys(plan: Plan) -> list[tuple[int, int, str]]:
    spec = plan.spec
    return [(i, g, p) for i in range(spec.episodes) for g in range(len(spec.grid_points))
            for p in spec.planners]


def make_tasks(plan: Plan, todo: list[tuple[int, int, str]]) -> list[Task]:
    """Group missing rows into tasks, one per batch of episodes: a task draws its episodes
    once for every grid point and planner (drawing costs about as much as a lockstep run).

    The biggest tasks (most rows) come first and those of equal size in episode order: the
    last tasks to finish are then the small ones (a short last batch, what a --resume left
    of a batch), so no worker waits long for the others at the end."""
    size = plan.spec.batch
    batches: dict[int, dict[tuple[int, str], list[int]]] = {}
    for i, g, p in todo:
        batches.setdefault(i // size, {}).setdefault((g, p), []).append(i)
    order = {p: j for j, p in enumerate(plan.spec.planners)}
    tasks = []
    for b in sorted(batches):
        runs = sorted(batches[b].items(), key=lambda kv: (kv[0][0], order[kv[0][1]]))
        episodes = sorted({i for _, eps in runs for i in eps})
        tasks.append(Task(tuple(episodes), tuple((g, p, tuple(eps)) for (g, p), eps in runs)))
    return sorted(tasks, key=lambda t: -sum(len(eps) for _, _, eps in t.runs))


def episode_row(plan: Plan, ep: Any, g: int, planner: str, m: Any, wall: float,
                error: str | None = None) -> dict[str, Any]:
    """The table row of episode `ep` at grid point g: `m` its `engine.Metrics` (None for an
    episode that could not be simulated: then `error` says why)."""
    row: dict[str, Any] = {
        "episode": ep.index, "grid": g, "planner": planner,
        "outcome": "error" if m is None else m.outcome,
        "steps": None if m is None else m.steps,
        "sim_time": None if m is None else m.sim_time,
        "path_length": None if m is None else m.path_length,
        "min_clearance": None if m is None else m.min_clearance,
        "collisions": None if m is None else m.collisions,
        "oscillations": None if m is None else m.oscillations,
        "time_to_goal": None if m is None else m.time_to_goal,
        "wall_s": wall, "reason": error if m is None else m.reason,
        "redraws": sum(ep.redraws.values()), "sweep_id": plan.sweep_id,
    }
    for reason in REASONS:
        row[f"redraws.{reason}"] = ep.redraws.get(reason, 0)
    row.update(plan.grid_columns(g))
    row.update(ep.drawn)
    return row


def log_path(log_dir: Path, plan: Plan, episode: int, g: int, planner: str) -> Path:
    return log_dir / f"{file_stem(plan.name)}-ep{episode}-g{g}-{file_stem(planner)}.mcap"


def _alone(scn: Any, planner: Any) -> tuple[Any, str | None]:
    # the same tally as a lockstep group's, so a row does not depend on its batch's other
    # episodes even in the last digit (sums over steps run in one order)
    try:
        return lockstep_metrics([scn], planner)[0], None
    except SimulationError as exc:
        return None, str(exc)


def run_task(plan: Plan, task: Task, logs: str = "none", log_dir: Path | None = None,
             lockstep: bool | None = None) -> list[dict[str, Any]]:
    """The rows of one task (runs in a worker): its episodes drawn once, then each run's rows
    in episode order (`_run`)."""
    drawn = {i: plan.episode(i) for i in task.episodes}
    rows = []
    for g, planner, episodes in task.runs:
        rows += _run(plan, [drawn[i] for i in episodes], g, planner, logs, log_dir, lockstep)
    return rows


def _run(plan: Plan, eps: list[Any], grid: int, name: str, logs: str, log_dir: Path | None,
         lockstep: bool | None) -> list[dict[str, Any]]:
    """The rows of episodes `eps` at grid point `grid` with planner `name`.

    `lockstep` None (auto): lockstep when the planner is `batch_invariant`. With `lockstep` the
    episodes that share their structure (`engine.lockstep_key`: dt, the obstacles' kinds in
    order, the robot's model and which limits it has) advance together through
    `engine.lockstep_metrics`, whose metrics equal `simulate`'s (tested); a row's `wall_s` is
    then its group's wall time divided by the group's size. A group that fails (a
    SimulationError) is run episode by episode, so only the episode at fault gets the `error`
    outcome. Logs are written from a per-episode rerun, which has the full record."""
    scns = [plan.scenario(ep, grid) for ep in eps]
    results: list[tuple[Any, str | None, float]] = [(None, None, 0.0)] * len(eps)
    shared = "planner" not in plan.drawn_sections  # one planner (one set of gains) for all
    planner = make_planner(scns[0].planner, name) if scns else None
    if lockstep is None:  # auto: together only where that is exactly the per-episode run
        lockstep = bool(planner is not None and planner.batch_invariant)
    groups: dict[tuple[Any, ...], list[int]] = {}
    for j, scn in enumerate(scns):
        groups.setdefault(lockstep_key(scn) if lockstep and shared else (j,), []).append(j)
    with warnings.catch_warnings():
        warnings.simplefilter("ignore", RuntimeWarning)
        for idx in groups.values():
            if not shared:
                planner = make_planner(scns[idx[0]].planner, name)
            t0 = time.perf_counter()
            if len(idx) > 1:
                try:
                    runs = lockstep_metrics([scns[j] for j in idx], planner)
                except SimulationError:
                    runs = None
                if runs is not None:
                    wall = (time.perf_counter() - t0) / len(idx)
                    for j, run in zip(idx, runs, strict=True):
                        results[j] = (run, None, wall)
                    continue
            for j in idx:
                t1 = time.perf_counter()
                run, error = _alone(scns[j], planner)
                results[j] = (run, error, time.perf_counter() - t1)
    rows = []
    for ep, scn, (run, error, wall) in zip(eps, scns, results, strict=True):
        rows.append(episode_row(plan, ep, grid, name, run, wall, error))
        failed = run is not None and run.outcome != "reached"
        if run is not None and log_dir is not None and (logs == "all" or
                                                         (logs == "failures" and failed)):
            from ..log import write_run

            full = simulate(scn, make_planner(scn.planner, name))
            path = log_path(log_dir, plan, ep.index, grid, name)
            path.parent.mkdir(parents=True, exist_ok=True)
            write_run(full, path)
    return rows


# --------------------------------------------------------------------------- workers

_WORKER: dict[str, Any] = {}


#: one thread per numeric library in a worker: the workers are the parallelism, and a
#: library's own thread pool per worker would oversubscribe the cores
ONE_THREAD = {k: "1" for k in ("OMP_NUM_THREADS", "OPENBLAS_NUM_THREADS", "MKL_NUM_THREADS",
                              "NUMEXPR_NUM_THREADS")}


def _init_worker(plan: Plan, logs: str, log_dir: Path | None, lockstep: bool | None) -> None:
    for k, v in ONE_THREAD.items():
        os.environ.setdefault(k, v)
    # the parent decides when to stop: Ctrl-C reaches the whole process group
    signal.signal(signal.SIGINT, signal.SIG_IGN)
    signal.signal(signal.SIGTERM, signal.SIG_DFL)
    _WORKER.update(plan=plan, logs=logs, log_dir=log_dir, lockstep=lockstep)


def _pool_task(task: Task) -> list[dict[str, Any]]:
    return run_task(_WORKER["plan"], task, _WORKER["logs"], _WORKER["log_dir"],
                    _WORKER["lockstep"])


@contextlib.contextmanager
def _frozen(forking: bool) -> Any:
    """The parent's objects out of the garbage collector's reach while it forks workers. A
    forked worker shares the parent's memory until it writes to a page, and its collector
    would write to every inherited object's header on its first full collection (copying the
    parent's whole heap, page by page); frozen objects are never collected there. The parent
    unfreezes at once, so its own collection is unchanged."""
    if forking:
        gc.freeze()
    try:
        yield
    finally:
        if forking:
            gc.unfreeze()


def _local(plan: Plan, tasks: list[Task], workers: int, logs: str, log_dir: Path | None,
           lockstep: bool | None, sink: Callable[[list[dict[str, Any]]], None]) -> None:
    if workers <= 1:
        for t in tasks:
            sink(run_task(plan, t, logs, log_dir, lockstep))
        return
    import multiprocessing as mp

    ctx = mp.get_context("fork") if "fork" in mp.get_all_start_methods() else None
    pool = ProcessPoolExecutor(workers, mp_context=ctx, initializer=_init_worker,
                               initargs=(plan, logs, log_dir, lockstep))
    pending: set[Future[list[dict[str, Any]]]] = set()
    try:
        queue = iter(tasks)
        # a few tasks in flight per worker: enough to stay busy, few to wait for on a stop
        with _frozen(ctx is not None):
            for t in queue:  # the first submit forks every worker
                pending.add(pool.submit(_pool_task, t))
                if len(pending) >= 2 * workers:
                    break
        while pending:
            done, pending = wait(pending, return_when=FIRST_COMPLETED)
            for f in done:
                sink(f.result())
                nxt = next(queue, None)
                if nxt is not None:
                    pending.add(pool.submit(_pool_task, nxt))
    except BaseException:
        for f in pending:
            f.cancel()
        # batches already running finish and are kept
        for f in pending:
            if not f.cancelled():
                with contextlib.suppress(BaseException):
                    sink(f.result())
        raise
    finally:
        pool.shutdown(wait=True, cancel_futures=True)


#: Dask settings of the cluster `--scheduler local` starts (a cluster of the user's keeps its
#: own): no statistical profiler (it samples each worker's stacks every 10 ms, for a dashboard
#: that is not started: ~15 % more CPU seconds per row than the task itself), and the event
#: loops' health tick, the system monitor and the memory monitor (the nannies' run in this
#: process) every second or two instead of every 20, 500 and 100 ms
QUIET_DASK = {"distributed.worker.profile.enabled": False,
              "distributed.admin.tick.interval": "1s",
              "distributed.admin.system-monitor.interval": "2s",
              "distributed.worker.memory.monitor-interval": "1s"}


def local_cluster(workers: int) -> Any:
    """The Dask LocalCluster of `--scheduler local`: `workers` processes of one thread each
    (`ONE_THREAD`), no dashboard, on the loopback interface, with `QUIET_DASK`."""
    import dask
    from distributed import LocalCluster

    with dask.config.set(QUIET_DASK):  # read by the scheduler, nannies and workers at start
        return LocalCluster(n_workers=workers, threads_per_worker=1, processes=True,
                            dashboard_address=None, host="127.0.0.1", env=ONE_THREAD)


def _dask(plan: Plan, tasks: list[Task], workers: int, scheduler: str, logs: str,
          log_dir: Path | None, lockstep: bool | None,
          sink: Callable[[list[dict[str, Any]]], None]) -> None:
    try:
        from distributed import Client, as_completed
    except ImportError:
        raise RuntimeError("--scheduler needs Dask: pip install 'fuzzapf[dask]'") from None
    cluster = None
    if scheduler == "local":
        cluster = local_cluster(workers)
        client = Client(cluster)
    else:
        client = Client(scheduler, timeout=30)
    futures: list[Any] = []
    try:
        shared = client.scatter(plan, broadcast=True)
        futures = [client.submit(run_task, shared, t, logs, log_dir, lockstep, pure=False)
                   for t in tasks]
        for f in as_completed(futures):
            sink(f.result())
    except BaseException:
        client.cancel(futures)
        raise
    finally:
        client.close()
        if cluster is not None:
            cluster.close()


def run_sweep(plan: Plan, out: Path | None, *, workers: int = 1, scheduler: str | None = None,
              resume: bool = False, logs: str = "none", log_dir: Path | None = None,
              progress: Callable[[int, int], None] | None = None,
              lockstep: bool | None = None) -> SweepResult:
    """Run every missing row of `plan`; write `out` (CSV or Parquet) as batches finish.

    With `resume`, rows already in `out` (or in part files a killed run left) are kept and
    only the missing ones run; otherwise an existing `out` is replaced. Ctrl-C or SIGTERM
    stops it: the rows finished so far are written and the result says `interrupted`.
    """
    t0 = time.perf_counter()
    parts = Parts(out) if out is not None else None
    have: dict[tuple[int, int, str], dict[str, Any]] = {}
    if parts is not None and out is not None:
        if resume:
            old = (read_table(out) if out.exists() else []) + parts.read()
            for r in old:
                if r.get("sweep_id") == plan.sweep_id:
                    have[key(r)] = r
            if old and not have:
                raise TableError(f"{out}: its rows come from another sweep file (or another "
                                 "version of it); use another -o or drop --resume")
        else:
            parts.clear()
    wanted = all_keys(plan)
    wanted_set = set(wanted)
    have = {k: r for k, r in have.items() if k in wanted_set}
    todo = [k for k in wanted if k not in have]
    rows = dict(have)
    total = len(wanted)
    ran = 0
    last_flush = time.monotonic()
    flush_every = FLUSH_EVERY_S

    def flush() -> None:
        nonlocal flush_every
        if out is not None:
            t = time.monotonic()
            write_table(out, sort_rows(rows.values(), plan.spec.planners))
            if parts is not None:
                parts.clear()
            flush_every = max(FLUSH_EVERY_S, (time.monotonic() - t) / FLUSH_SHARE)

    def sink(batch: list[dict[str, Any]]) -> None:
        nonlocal ran, last_flush
        if parts is not None:
            parts.write(batch)
        for r in batch:
            rows[key(r)] = r
        ran += len(batch)
        if progress is not None:
            progress(len(rows), total)
        if time.monotonic() - last_flush > flush_every:
            flush()
            last_flush = time.monotonic()
        # a signal whose exception a library swallowed (logging's at-fork lock release, as
        # the pool starts a worker, prints "Exception ignored") still stops the sweep
        checkpoint()

    if parts is not None and todo:
        parts.ready()
    if resume and have:
        flush()  # the rows of a killed run's part files are in the output before any new work
    if progress is not None:
        progress(len(rows), total)
    tasks = make_tasks(plan, todo)
    workers = max(1, workers or (os.cpu_count() or 1))
    interrupted, code = False, 0
    try:
        with interrupts():
            if scheduler is None:
                _local(plan, tasks, workers, logs, log_dir, lockstep, sink)
            else:
                _dask(plan, tasks, workers, scheduler, logs, log_dir, lockstep, sink)
    except KeyboardInterrupt as exc:  # Interrupted for SIGINT and SIGTERM
        interrupted = True
        code = exc.exit_code if isinstance(exc, Interrupted) else 130
    flush()
    ordered = sort_rows(rows.values(), plan.spec.planners)
    redrawn = dict.fromkeys(REASONS, 0)
    seen: set[int] = set()
    for r in ordered:
        if r["episode"] not in seen:
            seen.add(r["episode"])
            for reason in REASONS:
                redrawn[reason] += int(r.get(f"redraws.{reason}") or 0)
    return SweepResult(ordered, out, time.perf_counter() - t0, ran, interrupted, code, redrawn)
