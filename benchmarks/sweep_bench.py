"""Sweep speed, as ratios against baselines measured in the same run (the machine is noisy).

- batched floor: a bare numpy loop of the traditional force sum and a position update for
  E episodes × K obstacles at once (no records, no detectors); the lockstep engine's
  episode-steps/s against it, traditional and fuzzy, with every obstacle acting;
- local parallelism: the same sweep with 2 workers against 1;
- Dask: a 2-worker LocalCluster against 1 local worker (needs the `dask` extra);
- end to end: N random 10-obstacle worlds × {traditional, fuzzy}: wall time, episode-steps.

Goals (issue 13): lockstep traditional >= 0.5x the floor, fuzzy >= 0.25x, at 1000 episodes x
10 obstacles; 2 workers >= 1.8x one; Dask 2 workers >= 1.5x one; 10,000 worlds x 2 planners
in under 20 s on a 2-core machine.

    python benchmarks/sweep_bench.py [--episodes 1000] [--worlds 10000] [--skip-dask]
"""

from __future__ import annotations

import argparse
import tempfile
import textwrap
import time
from pathlib import Path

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


def lockstep(planner: str, scns: list[Scenario]) -> float:
    """Episode-steps/s of `engine.lockstep_metrics`, as sweeps call it."""
    t0 = time.perf_counter()
    runs = engine.lockstep_metrics(scns, planner)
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


def sweep_rate(plan: Plan, out: Path, **kw: object) -> tuple[float, int, float]:
    t0 = time.perf_counter()
    res = run_sweep(plan, out, **kw)  # type: ignore[arg-type]
    wall = time.perf_counter() - t0
    steps = summarize(res.rows)["episode_steps"]
    return len(res.rows) / wall, steps, wall


def main() -> None:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--episodes", type=int, default=1000, help="lockstep episodes")
    ap.add_argument("--steps", type=int, default=200, help="steps per lockstep episode")
    ap.add_argument("--parallel", type=int, default=400, help="episodes of the worker runs")
    ap.add_argument("--worlds", type=int, default=10_000, help="end-to-end worlds")
    ap.add_argument("--skip-dask", action="store_true")
    a = ap.parse_args()
    k = 10

    base = floor(a.episodes, k, a.steps)
    print(f"batched floor ({a.episodes} episodes x {k} obstacles): {base:,.0f} episode-steps/s")
    worlds = {"all acting": [acting(k, a.steps, i) for i in range(a.episodes)],
              "typical clutter": clutter(a.episodes)}
    for label, scns in worlds.items():
        for planner, goal in (("traditional", 0.5), ("fuzzy", 0.25)):
            rate = lockstep(planner, scns)
            print(f"lockstep {planner}, {label}: {rate:,.0f} episode-steps/s = "
                  f"{rate / base:.2f}x the floor (goal >= {goal}x)")
        rate = lockstep("fuzzy", with_tables(scns))
        print(f"lockstep fuzzy (planner.fuzzy.evaluation: table, an approximation), {label}: "
              f"{rate:,.0f} episode-steps/s = {rate / base:.2f}x the floor")

    with tempfile.TemporaryDirectory() as tmp:
        d = Path(tmp)
        f = d / "bench.yaml"
        f.write_text(textwrap.dedent(SWEEP.format(episodes=a.parallel, batch=25,
                                                  count="[5, 10]")))  # 2x16 tasks
        plan = Plan.load(f)
        one, _, _ = sweep_rate(plan, d / "one.csv", workers=1)
        two, _, _ = sweep_rate(plan, d / "two.csv", workers=2)
        print(f"local: 1 worker {one:,.1f} runs/s, 2 workers {two:,.1f} runs/s = "
              f"{two / one:.2f}x (goal >= 1.8x)")
        if not a.skip_dask:
            try:
                import distributed  # noqa: F401
            except ImportError:
                print("dask: not installed (pip install 'fuzzapf[dask]')")
            else:
                dask, _, _ = sweep_rate(plan, d / "dask.csv", workers=2, scheduler="local")
                print(f"dask LocalCluster, 2 workers: {dask:,.1f} runs/s = {dask / one:.2f}x "
                      "one local worker (goal >= 1.5x; includes the cluster's start-up)")

        f.write_text(textwrap.dedent(SWEEP.format(episodes=a.worlds, batch=500, count=10)))
        plan = Plan.load(f)
        for label, mode in (("auto: fuzzy in lockstep too", None), ("--engine lockstep", True)):
            rate, steps, wall = sweep_rate(plan, d / "e2e.csv", workers=2, lockstep=mode)
            print(f"end to end ({label}): {a.worlds:,} worlds x 10 obstacles x "
                  f"{{traditional, fuzzy}}, 2 workers, in {wall:.1f} s ({steps:,} "
                  f"episode-steps, {steps / wall:,.0f}/s; goal < 20 s)")


if __name__ == "__main__":
    main()
