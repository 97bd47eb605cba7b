"""Sweep speed, as ratios against baselines measured in the same run (the machine is noisy).

- batched floor: a bare numpy loop of the traditional force sum and a position update for
  E episodes × K obstacles at once (no records, no detectors); the lockstep engine's
  episode-steps/s against it, traditional and fuzzy, with every obstacle acting;
- local parallelism: the same sweep with 2 workers against 1, interleaved, best of --reps
  after a warm-up, and the CPU seconds each spent (parent and workers): on a machine others
  load, the wall ratio shows the cores we got, the CPU ratio what parallelism itself costs;
- Dask: a started 2-worker LocalCluster against 1 local worker (in the same interleaving),
  and once `--scheduler local` with the cluster's start-up (needs the `dask` extra);
- end to end: N random 10-obstacle worlds × {traditional, fuzzy}: wall time, episode-steps.

Goals (issue 13): lockstep traditional >= 0.5x the floor, fuzzy >= 0.25x, at 1000 episodes x
10 obstacles; 2 workers >= 1.8x one; Dask 2 workers >= 1.5x one; 10,000 worlds x 2 planners
in under 20 s on a 2-core machine.

    python benchmarks/sweep_bench.py [--episodes 1000] [--worlds 10000] [--skip-dask]
        [--reps 3] [--only lockstep|parallel|e2e] [--base REF]
"""

from __future__ import annotations

import argparse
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
    """Episode-steps/s of the bare batched traditional force sum (eqs 3, 4)."""
    rng = np.random.default_rng(0)
    x = np.zeros((episodes, 2))
    goal = np.tile([250.0, 0.0], (episodes, 1))
    ang = rng.uniform(0, 2 * np.pi, (episodes, k))
    obs = np.stack([50 + 12 * np.cos(ang), 12 * np.sin(ang)], axis=-1)
    r, rho0, xi, eta, speed = 0.25, 1e4, 100.0, 50.0, 0.125
    t0 = time.perf_counter()
    for _ in range(steps):
        d = x[:, None, :] - obs
        dist = np.hypot(d[..., 0], d[..., 1])
        rho = dist - r
        mag = eta * (1 / rho - 1 / rho0) / rho**2
        rep = (mag / dist)[..., None] * d
        f = -xi * (x - goal) + rep.sum(axis=1)
        x = x + f * (speed / np.hypot(f[:, 0], f[:, 1]))[:, None]
    return episodes * steps / (time.perf_counter() - t0)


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
    """Episode-steps/s of `engine.lockstep_metrics` (of `eng`: this package's engine or a
    base revision's), as sweeps call it."""
    t0 = time.perf_counter()
    runs = eng.lockstep_metrics(scns, planner)
    wall = time.perf_counter() - t0
    return sum(m.steps for m in runs) / wall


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


def parallel(plan: Plan, d: Path, reps: int, dask: bool) -> None:
    """1 worker against 2, interleaved, best of `reps` each, after a warm-up run (first
    calls: imports, controllers); then a started 2-worker Dask LocalCluster, best of `reps`,
    against that one-worker figure. The cluster is not alive during the local runs: its
    scheduler runs in this process, and the one-worker sweep runs in this process too, so
    sharing it with the scheduler's thread slowed it by up to 2x (and inflated every ratio)."""
    sweep_rate(plan, d / "warm.csv", workers=1)
    machine = machine_scaling()
    best: dict[str, tuple[float, float]] = {}

    def measure(label: str, **kw: object) -> None:
        rate, _, _, cpu = sweep_rate(plan, d / "p.csv", **kw)
        if rate > best.get(label, (0.0, 0.0))[0]:
            best[label] = (rate, cpu)

    for _ in range(reps):
        measure("1 worker", workers=1)
        measure("2 workers", workers=2)
    one, cpu1 = best["1 worker"]
    two, cpu2 = best["2 workers"]
    print(f"local: 1 worker {one:,.1f} runs/s, 2 workers {two:,.1f} runs/s = {two / one:.2f}x "
          f"(goal >= 1.8x; best of {reps}); CPU s 1 worker {cpu1:.2f}, 2 workers (parent + "
          f"workers) {cpu2:.2f}: parallel overhead {cpu2 / cpu1 - 1:+.0%}")
    print(f"the machine, same run: 2 processes of a pure-Python loop {machine:.2f}x one (2.0 "
          "on two idle cores)")
    if not dask:
        return
    from distributed import LocalCluster

    from fuzzapf_cli.sweep.run import ONE_THREAD

    t0 = time.perf_counter()
    cluster = LocalCluster(n_workers=2, threads_per_worker=1, processes=True,
                           dashboard_address=None, host="127.0.0.1", env=ONE_THREAD)
    start = time.perf_counter() - t0
    try:
        sweep_rate(plan, d / "dwarm.csv", workers=2, scheduler=cluster.scheduler_address)
        for _ in range(reps):
            measure("dask", workers=2, scheduler=cluster.scheduler_address)
    finally:
        cluster.close()
    dk, _ = best["dask"]
    print(f"dask LocalCluster, 2 workers, started: {dk:,.1f} runs/s = {dk / one:.2f}x one "
          f"local worker (goal >= 1.5x; best of {reps}); the cluster's start-up: "
          f"{start:.1f} s")
    rate, _, wall, _ = sweep_rate(plan, d / "dl.csv", workers=2, scheduler="local")
    print(f"dask --scheduler local (its start-up included): {rate:,.1f} runs/s = "
          f"{rate / one:.2f}x one local worker, {wall:.1f} s")


def lockstep_against(ref: str, tmp: str, episodes: int, steps: int, k: int) -> None:
    """The lockstep figures of this package and of the package at git `ref`, each world set
    run by both alternately, twice, best of each, against the floor (best of the run)."""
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
            for _ in range(2):
                b = max(b, lockstep(planner, old, pkg.engine))
                n = max(n, lockstep(planner, scns))
                fl = max(fl, floor(episodes, k, steps))
            rows.append((planner, label, b, n))
    print(f"batched floor ({episodes} episodes x {k} obstacles), best of the run: {fl:,.0f} "
          "episode-steps/s")
    for planner, label, b, n in rows:
        print(f"lockstep {planner}, {label}: {ref} {b / fl:.2f}x -> now {n / fl:.2f}x the "
              f"floor ({b:,.0f} -> {n:,.0f} episode-steps/s; goal >= "
              f"{0.5 if planner == 'traditional' else 0.25}x)")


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
        print(f"batched floor ({a.episodes} episodes x {k} obstacles): {base:,.0f} "
              "episode-steps/s")
        worlds = {"all acting": [acting(k, a.steps, i) for i in range(a.episodes)],
                  "typical clutter": clutter(a.episodes)}
        for label, scns in worlds.items():
            for planner, goal in (("traditional", 0.5), ("fuzzy", 0.25)):
                lockstep(planner, scns[:50])  # warm-up
                rate = max(lockstep(planner, scns) for _ in range(2))
                base = max(base, floor(a.episodes, k, a.steps))  # the floor, best of all too
                print(f"lockstep {planner}, {label}: {rate:,.0f} episode-steps/s = "
                      f"{rate / base:.2f}x the floor (goal >= {goal}x)")
            rate = lockstep("fuzzy", with_tables(scns))
            print(f"lockstep fuzzy (planner.fuzzy.evaluation: table, an approximation), "
                  f"{label}: {rate:,.0f} episode-steps/s = {rate / base:.2f}x the floor")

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
