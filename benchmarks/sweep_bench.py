"""Sweep speed, as ratios against baselines measured in the same run (the machine is noisy).

- batched floor: a bare numpy loop of the traditional force sum and a position update for
  E episodes × K obstacles at once (no records, no detectors); the lockstep engine's
  episode-steps/s against it, traditional and fuzzy, with every obstacle acting and in a
  typical clutter sweep, both in CPU time (best of 3; other processes' load slows a wall
  clock far more), and where the clutter sweep's time goes (`explain_clutter`);
- local parallelism: the same sweep with 2 workers against 1, interleaved, best of --reps
  after a warm-up, and the CPU seconds per 1,000 rows each spent (parent and workers): on a
  machine others load, the wall ratio shows the cores we got, the CPU ratio what parallelism
  itself costs; the machine's own two-process scaling in the same rounds (a pure-Python loop,
  and two processes each computing all of the sweep's tasks with no pool and no parent);
- Dask: a started 2-worker cluster as `--scheduler local` starts it, and one at Dask's
  defaults, against 1 local worker, interleaved round by round, with the CPU seconds of the
  parent (scheduler, nannies) and of the cluster's workers; once `--scheduler local` with
  the cluster's start-up (needs the `dask` extra);
- end to end: N random 10-obstacle worlds × {traditional, fuzzy}: wall time, episode-steps.

Goals (issue 13): lockstep traditional >= 0.5x the floor, fuzzy >= 0.25x, at 1000 episodes x
10 obstacles; 2 workers >= 1.8x one; Dask 2 workers >= 1.5x one; 10,000 worlds x 2 planners
in under 20 s on a 2-core machine.

    python benchmarks/sweep_bench.py [--episodes 1000] [--worlds 10000] [--skip-dask]
        [--reps 3] [--only lockstep|parallel|e2e] [--base REF]
"""

from __future__ import annotations

import argparse
import contextlib
import math
import os
import tempfile
import textwrap
import time
from pathlib import Path
from typing import Any

import numpy as np

from fuzzapf_cli import engine
from fuzzapf_cli.scenario import Scenario
from fuzzapf_cli.sweep import Plan, run_sweep, summarize


def floor(episodes: int, k: int, steps: int) -> float:
    """Episode-steps/s of the bare batched traditional force sum (eqs 3, 4): `floor_on` with
    every episode live at every step."""
    return floor_on([episodes] * steps, k)


def floor_on(live: list[int], k: int) -> float:
    """Episode-steps/s of the same bare loop as `floor` on a live-episode profile: step i
    advances the first live[i] episodes only (views: no compaction cost). The work shrinks
    as episodes end, the numpy calls per step do not: what the floor itself would make of a
    sweep whose episodes last different numbers of steps."""
    rng = np.random.default_rng(0)
    n = live[0]
    x0 = np.zeros((n, 2))
    goal0 = np.tile([250.0, 0.0], (n, 1))
    ang = rng.uniform(0, 2 * np.pi, (n, k))
    obs0 = np.stack([50 + 12 * np.cos(ang), 12 * np.sin(ang)], axis=-1)
    r, rho0, xi, eta, speed = 0.25, 1e4, 100.0, 50.0, 0.125
    x = x0
    t0 = time.process_time()
    for e in live:
        x, goal, obs = x[:e], goal0[:e], obs0[:e]
        d = x[:, None, :] - obs
        dist = np.hypot(d[..., 0], d[..., 1])
        rho = dist - r
        mag = eta * (1 / rho - 1 / rho0) / rho**2
        rep = (mag / dist)[..., None] * d
        f = -xi * (x - goal) + rep.sum(axis=1)
        x = x + f * (speed / np.hypot(f[:, 0], f[:, 1]))[:, None]
    return sum(live) / (time.process_time() - t0)


def live_profile(scns: list[Scenario]) -> list[int]:
    """How many of `scns` are live at each row of their lockstep run (traditional)."""
    rows = np.array([m.steps + 1 for m in engine.lockstep_metrics(scns, "traditional")])
    return [int((rows > i).sum()) for i in range(int(rows.max()))]


def explain_clutter(scns: list[Scenario], k: int, full: float) -> None:
    """Where a clutter sweep's lockstep time goes beside the forces: the floor on the same
    live-episode profile, and the set-up from the scenario objects (CPU time, best of 5)."""
    from fuzzapf_cli.engine.state import _setup

    live = live_profile(scns)
    on = max(floor_on(live, k) for _ in range(3))
    setup = run = math.inf
    rows: list[float] = []
    for _ in range(5):
        c0 = time.process_time()
        _setup(scns, True, [], recorded=False)
        setup = min(setup, time.process_time() - c0)
        marks: list[float] = []
        c0 = time.process_time()
        engine.lockstep_metrics(scns, "traditional", progress=lambda i, n, at=marks:
                                at.append(time.process_time()))
        if time.process_time() - c0 < run:
            run, rows = time.process_time() - c0, list(np.diff(marks))  # row i-1 -> row i
    few = [i for i in range(1, len(live)) if live[i] < live[0] / 10]
    tail = sum(rows[i - 1] for i in few)
    print(f"typical clutter: {live[0]:,} episodes live at first, {len(live)} rows for the "
          f"longest, {sum(live) / live[0]:.1f} on average; the floor on that live profile "
          f"{on:,.0f} episode-steps/s = {on / full:.2f}x the full floor. Lockstep "
          f"(traditional, CPU, best of 5): {run * 1e3:.1f} ms, of which set-up "
          f"{setup * 1e3:.1f} ms ({setup / run:.0%}) and the {len(few)} rows with under a "
          f"tenth of the episodes live {tail * 1e3:.1f} ms ({tail / run:.0%}: "
          f"{tail / max(len(few), 1) * 1e6:.0f} us a row for "
          f"{sum(live[i] for i in few) / max(len(few), 1):.0f} episodes on average)")


def acting(k: int, steps: int, seed: int) -> Scenario:
    """k static obstacles beside the path, influence so large that all act at every step."""
    rng = np.random.default_rng(seed)
    ang = rng.uniform(0, 2 * np.pi, k)
    obs = [{"position": [float(200 + 50 * np.cos(a)), float(200 + 50 * np.sin(a))],
            "influence": 10_000.0} for a in ang]
    return Scenario.model_validate({
        "robot": {"start": [0, 0], "velocity": [0.5, 0.0]}, "goal": {"position": [1000, 0]},
        "obstacles": obs, "sim": {"max_steps": steps}})


def with_tables(scns: list[Scenario]) -> list[Scenario]:
    """The same worlds with the fuzzy controllers read from lookup tables."""
    return [s.model_copy(update={"planner": s.planner.model_copy(update={
        "fuzzy": s.planner.fuzzy.model_copy(update={"evaluation": "table"})})}) for s in scns]


def lockstep(planner: str, scns: list[Scenario], eng: Any = engine) -> float:
    """Episode-steps/s (CPU time) of `engine.lockstep_metrics` (of `eng`: this package's
    engine or a base revision's), as sweeps call it."""
    t0 = time.process_time()
    runs = eng.lockstep_metrics(scns, planner)
    cpu = time.process_time() - t0
    return sum(m.steps for m in runs) / cpu


def clutter(episodes: int) -> list[Scenario]:
    """A typical clutter sweep's worlds with 10 obstacles (some moving, most out of reach)."""
    with tempfile.TemporaryDirectory() as tmp:
        f = Path(tmp) / "c.yaml"
        f.write_text(textwrap.dedent(SWEEP.format(episodes=episodes, batch=200, count=10)))
        plan = Plan.load(f)
        return [plan.scenario(plan.episode(i), 0) for i in range(episodes)]


SWEEP = """\
name: bench
episodes: {episodes}
seed: 3
planners: [traditional, fuzzy]
batch: {batch}
random:
  obstacles: {{count: {count}, radius: [0.3, 1.0], speed: [0.0, 0.5],
              region: [[0, 0], [40, 40]], influence: [3, 6]}}
  goal.position: [[30, 30], [40, 40]]
  robot.start: [[0, 0], [5, 5]]
"""


def sweep_rate(plan: Plan, out: Path, **kw: object) -> tuple[float, int, float, float]:
    """(rows/s, episode-steps, wall s, CPU s of this process and its finished children)."""
    c0 = os.times()
    t0 = time.perf_counter()
    res = run_sweep(plan, out, **kw)  # type: ignore[arg-type]
    wall = time.perf_counter() - t0
    c1 = os.times()
    cpu = sum(c1[:4]) - sum(c0[:4])
    steps = summarize(res.rows)["episode_steps"]
    return len(res.rows) / wall, steps, wall, cpu


def _burn(n: int) -> float:
    s = 0
    for i in range(n):
        s += i * i
    return float(s)


def machine_scaling(n: int = 3_000_000, reps: int = 3) -> float:
    """Throughput of two forked processes each running a pure-Python loop against one doing
    it alone, best of `reps`: what the machine gives two workers right now (2.0 on two idle
    cores; less while other work shares them)."""
    import multiprocessing as mp

    one = two = math.inf
    with mp.get_context("fork").Pool(2) as pool:
        for _ in range(reps):
            t0 = time.perf_counter()
            _burn(n)
            one = min(one, time.perf_counter() - t0)
            t0 = time.perf_counter()
            pool.map(_burn, [n, n])
            two = min(two, time.perf_counter() - t0)
    return 2 * one / two


def _cpu() -> tuple[float, float]:
    """CPU seconds (user + system) of this process and of its finished children."""
    t = os.times()
    return t[0] + t[1], t[2] + t[3]


def _tasks_alone(plan: Plan, copies: int) -> tuple[float, float]:
    """Wall and CPU seconds of `copies` forked processes each computing every task of `plan`
    (no pool, no results sent, nothing written), started together: the machine's own
    scaling for this very work, with nothing of the sweep's machinery."""
    import multiprocessing as mp

    from fuzzapf_cli.sweep.run import all_keys, make_tasks, run_task

    tasks = make_tasks(plan, all_keys(plan))

    def work() -> None:
        for t in tasks:
            run_task(plan, t)

    ctx = mp.get_context("fork")
    procs = [ctx.Process(target=work) for _ in range(copies)]
    c0 = _cpu()[1]
    t0 = time.perf_counter()
    for p in procs:
        p.start()
    for p in procs:
        p.join()
    return time.perf_counter() - t0, _cpu()[1] - c0


class Tree:
    """CPU seconds of this process and of every process below it (Dask's workers are alive
    across a measurement, so `os.times`' children do not have them): psutil, per pid."""

    def __init__(self) -> None:
        import psutil

        self.me = psutil.Process()
        self.start = self._now()

    def _now(self) -> dict[int, float]:
        import psutil

        out = {}
        for p in [self.me, *self.me.children(recursive=True)]:
            with contextlib.suppress(psutil.Error):
                c = p.cpu_times()
                out[p.pid] = c.user + c.system
        return out

    def since(self) -> tuple[float, float]:
        """(this process, the processes below it alive at both ends) since construction."""
        now = self._now()
        me = self.me.pid
        return (now[me] - self.start[me],
                sum(now[k] - self.start[k] for k in now if k in self.start and k != me))


def parallel(plan: Plan, d: Path, reps: int, dask: bool) -> None:
    """1 worker against 2, interleaved, best of `reps` each, after a warm-up run (first
    calls: imports, controllers), with the CPU seconds per 1,000 rows of the parent and of
    the workers; against them, in the same rounds, what the machine gives: two forked
    processes each computing all of the sweep's tasks (no pool, no parent) against one.

    Then Dask: each round runs 1 local worker, starts the cluster `--scheduler local` starts
    (`sweep.run.local_cluster`) and, for reference, one with Dask's default settings, warms
    each up (fresh worker processes import everything) and times a sweep on it. A cluster is
    never alive during a local run: its scheduler runs in this process, where the one-worker
    sweep runs too, and sharing the process with the scheduler's thread slowed it by up to
    2x (and inflated every ratio)."""
    n_rows = plan.spec.episodes * len(plan.spec.planners) * len(plan.spec.grid_points)
    per = 1000 / n_rows
    sweep_rate(plan, d / "warm.csv", workers=1)
    machine = machine_scaling()
    best: dict[str, float] = {}  # the least wall seconds of each label's runs
    cpu: dict[str, tuple[float, float]] = {}  # the least CPU seconds (parent, workers)

    def keep(label: str, wall: float, parent: float, workers: float) -> None:
        best[label] = min(wall, best.get(label, math.inf))
        if parent + workers < sum(cpu.get(label, (math.inf, 0.0))):
            cpu[label] = (parent, workers)

    def measure(label: str, **kw: object) -> None:
        c0 = _cpu()
        t0 = time.perf_counter()
        run_sweep(plan, d / "p.csv", **kw)  # type: ignore[arg-type]
        wall = time.perf_counter() - t0
        c1 = _cpu()
        keep(label, wall, c1[0] - c0[0], c1[1] - c0[1])

    for _ in range(reps):
        measure("1 worker", workers=1)
        measure("2 workers", workers=2)
        keep("alone", *_tasks_alone(plan, 1), 0.0)
        wall2, cpu2 = _tasks_alone(plan, 2)
        keep("two alone", wall2, cpu2 / 2, 0.0)  # per copy: the same rows as one
    w1, w2 = best["1 worker"], best["2 workers"]
    wall = w1 / w2
    (p1, _), (p2, k2) = cpu["1 worker"], cpu["2 workers"]
    cpu1, cpu2 = p1 * per, (p2 + k2) * per
    control = 2 * best["alone"] / best["two alone"]
    alone, two_alone = cpu["alone"][0] * per, cpu["two alone"][0] * per
    print(f"local: 1 worker {n_rows / w1:,.1f} rows/s, 2 workers {n_rows / w2:,.1f} rows/s = "
          f"{wall:.2f}x wall (goal >= 1.8x; best of {reps}, interleaved); CPU s per 1,000 "
          f"rows (least of {reps}): 1 worker {cpu1:.3f}, 2 workers {cpu2:.3f} (parent "
          f"{p2 * per:.3f} + workers {k2 * per:.3f}) = {cpu2 / cpu1:.3f}x CPU (parallel "
          f"overhead {cpu2 / cpu1 - 1:+.1%})")
    print(f"the machine, same run: 2 processes of a pure-Python loop {machine:.2f}x one; 2 "
          f"processes each computing all of this sweep's tasks (no pool, no parent) "
          f"{control:.2f}x one (2.0 on two idle cores): the pool gets {wall / control:.0%} of "
          f"what the machine gives this work; their CPU s per 1,000 rows (least of {reps}): "
          f"one alone {alone:.3f}, two at once {two_alone:.3f} ({two_alone / alone - 1:+.1%}: "
          f"what running two at once costs per row here now); the 2-worker sweep (pool, parent, "
          f"its writing) {cpu2 / two_alone - 1:+.1%} CPU over two bare processes")
    if not dask:
        return
    from distributed import LocalCluster

    from fuzzapf_cli.sweep.run import ONE_THREAD, local_cluster

    def default_cluster() -> Any:
        return LocalCluster(n_workers=2, threads_per_worker=1, processes=True,
                            dashboard_address=None, host="127.0.0.1", env=ONE_THREAD)

    start = math.inf
    for _ in range(reps):
        measure("1 worker, dask rounds", workers=1)
        for label, make in (("dask", lambda: local_cluster(2)), ("dask defaults",
                                                                  default_cluster)):
            t0 = time.perf_counter()
            cluster = make()
            if label == "dask":
                start = min(start, time.perf_counter() - t0)
            try:
                address = cluster.scheduler_address
                sweep_rate(plan, d / "dwarm.csv", workers=2, scheduler=address)
                tree = Tree()
                t0 = time.perf_counter()
                run_sweep(plan, d / "p.csv", workers=2, scheduler=address)
                keep(label, time.perf_counter() - t0, *tree.since())
            finally:
                cluster.close()
    one = best["1 worker, dask rounds"]
    p1 = cpu["1 worker, dask rounds"][0]
    for label, name in (("dask", "the --scheduler local cluster (sweep.run.local_cluster)"),
                        ("dask defaults", "for reference, a LocalCluster at Dask's defaults")):
        w = best[label]
        p, k = cpu[label]
        print(f"dask, {name}, 2 workers, started: {n_rows / w:,.1f} rows/s = {one / w:.2f}x "
              f"one local worker wall (goal >= 1.5x; best of {reps}, interleaved); CPU s per "
              f"1,000 rows (least of {reps}) {(p + k) * per:.3f} (parent with scheduler and "
              f"nannies {p * per:.3f} + workers {k * per:.3f}) = {(p + k) / p1:.3f}x one local "
              "worker's")
    print(f"the --scheduler local cluster's start-up: {start:.1f} s (best of {reps})")
    rate, _, wall_s, _ = sweep_rate(plan, d / "dl.csv", workers=2, scheduler="local")
    print(f"dask --scheduler local (its start-up and cold workers included): {rate:,.1f} "
          f"rows/s = {rate * one / n_rows:.2f}x one local worker, {wall_s:.1f} s")


def lockstep_against(ref: str, tmp: str, episodes: int, steps: int, k: int) -> None:
    """The lockstep figures of this package and of the package at git `ref`, each world set
    run by both alternately, three times, best of each, against the floor (best of the
    run)."""
    from engine_bench import base_package  # the same directory

    pkg = base_package(ref, tmp)
    worlds = {"all acting": [acting(k, steps, i) for i in range(episodes)],
              "typical clutter": clutter(episodes)}
    fl = floor(episodes, k, steps)
    rows = []
    for label, scns in worlds.items():
        old = [pkg.scenario.Scenario.model_validate(s.model_dump()) for s in scns]
        for planner in ("traditional", "fuzzy"):
            lockstep(planner, scns[:50])
            lockstep(planner, old[:50], pkg.engine)
            b = n = 0.0
            for _ in range(3):
                b = max(b, lockstep(planner, old, pkg.engine))
                n = max(n, lockstep(planner, scns))
                fl = max(fl, floor(episodes, k, steps))
            rows.append((planner, label, b, n))
    print(f"batched floor ({episodes} episodes x {k} obstacles), best of the run, CPU time: "
          f"{fl:,.0f} episode-steps/s")
    for planner, label, b, n in rows:
        print(f"lockstep {planner}, {label}: {ref} {b / fl:.2f}x -> now {n / fl:.2f}x the "
              f"floor ({b:,.0f} -> {n:,.0f} episode-steps/s; goal >= "
              f"{0.5 if planner == 'traditional' else 0.25}x)")
    explain_clutter(worlds["typical clutter"], k, fl)


def main() -> None:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--episodes", type=int, default=1000, help="lockstep episodes")
    ap.add_argument("--steps", type=int, default=200, help="steps per lockstep episode")
    ap.add_argument("--parallel", type=int, default=1000, help="episodes of the worker runs")
    ap.add_argument("--reps", type=int, default=3, help="repetitions of the worker runs")
    ap.add_argument("--worlds", type=int, default=10_000, help="end-to-end worlds")
    ap.add_argument("--skip-dask", action="store_true")
    ap.add_argument("--only", choices=("lockstep", "parallel", "e2e"), default=None)
    ap.add_argument("--base", metavar="REF", help="lockstep figures also for the package at "
                    "git REF (engine_bench.py's copy), measured alternately: base -> now")
    a = ap.parse_args()
    k = 10
    print(f"load average at start: {os.getloadavg()[0]:.2f} ({os.cpu_count()} cores)")

    if a.only in (None, "lockstep") and a.base:
        with tempfile.TemporaryDirectory() as tmp:
            lockstep_against(a.base, tmp, a.episodes, a.steps, k)
    elif a.only in (None, "lockstep"):
        base = floor(a.episodes, k, a.steps)
        print(f"batched floor ({a.episodes} episodes x {k} obstacles, CPU time): {base:,.0f} "
              "episode-steps/s")
        worlds = {"all acting": [acting(k, a.steps, i) for i in range(a.episodes)],
                  "typical clutter": clutter(a.episodes)}
        for label, scns in worlds.items():
            for planner, goal in (("traditional", 0.5), ("fuzzy", 0.25)):
                lockstep(planner, scns[:50])  # warm-up
                rate = max(lockstep(planner, scns) for _ in range(3))
                base = max(base, floor(a.episodes, k, a.steps))  # the floor, best of all too
                print(f"lockstep {planner}, {label}: {rate:,.0f} episode-steps/s = "
                      f"{rate / base:.2f}x the floor (goal >= {goal}x)")
            rate = lockstep("fuzzy", with_tables(scns))
            print(f"lockstep fuzzy (planner.fuzzy.evaluation: table, an approximation), "
                  f"{label}: {rate:,.0f} episode-steps/s = {rate / base:.2f}x the floor")
        explain_clutter(worlds["typical clutter"], k, base)

    with tempfile.TemporaryDirectory() as tmp:
        d = Path(tmp)
        f = d / "bench.yaml"
        if a.only in (None, "parallel"):
            f.write_text(textwrap.dedent(SWEEP.format(episodes=a.parallel, batch=50,
                                                      count="[5, 10]")))
            dask = not a.skip_dask
            if dask:
                try:
                    import distributed  # noqa: F401
                except ImportError:
                    print("dask: not installed (pip install 'fuzzapf[dask]')")
                    dask = False
            parallel(Plan.load(f), d, a.reps, dask)

        if a.only in (None, "e2e"):
            f.write_text(textwrap.dedent(SWEEP.format(episodes=a.worlds, batch=500, count=10)))
            plan = Plan.load(f)
            rate, steps, wall, _ = sweep_rate(plan, d / "e2e.csv", workers=2)
            print(f"end to end: {a.worlds:,} worlds x 10 obstacles x {{traditional, fuzzy}}, "
                  f"2 workers, in {wall:.1f} s ({steps:,} episode-steps, {steps / wall:,.0f}/s; "
                  "goal < 20 s)")


if __name__ == "__main__":
    main()
