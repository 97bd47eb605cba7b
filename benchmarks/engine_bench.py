"""Engine speed: steps/s of each planner against a bare numpy floor, measured in one run.

The floor is a loop doing only the traditional force sum and a position update with plain
numpy (no records, no detectors). Goals at 10 obstacles: traditional >= 0.5x the floor, fuzzy
>= 0.25x; cost growing linearly with the number of obstacles.

    python benchmarks/engine_bench.py [--steps 2000]
"""

from __future__ import annotations

import argparse
import time
import timeit

import numpy as np

from fuzzapf_cli.engine import simulate
from fuzzapf_cli.scenario import Scenario


def scenario(k: int, steps: int, near: bool = False) -> Scenario:
    """k static obstacles on a ring beside the path, so every run lasts `steps` steps.

    near=False: all outside their influence (the engine skips their repulsion, as it may).
    near=True: influence so large that every obstacle acts at every step (the worst case).
    """
    ang = np.linspace(0, 2 * np.pi, k, endpoint=False)
    influence = 10_000.0 if near else 5.0
    obs = [{"position": [float(200 + 50 * np.cos(a)), float(200 + 50 * np.sin(a))],
            "influence": influence} for a in ang]
    return Scenario.model_validate({
        "robot": {"start": [0, 0], "velocity": [0.01, 0.0]},
        "goal": {"position": [1000, 0]},
        "obstacles": obs,
        "sim": {"max_steps": steps},
    })


def corridor(repeat: int = 1) -> Scenario:
    """A typical scene: 10 obstacles alternating 3 units either side of the straight path,
    8 units apart, so one or two act on the robot at a time. The run ends at the goal."""
    obs = [{"position": [10.0 + 8.0 * i, 3.0 if i % 2 else -3.0]} for i in range(10)]
    return Scenario.model_validate({
        "robot": {"start": [0, 0], "velocity": [0.5, 0.0]},
        "goal": {"position": [100.0 * repeat, 0.0]},
        "obstacles": obs,
        "sim": {"max_steps": 100_000},
    })


def typical(planner: str, repeats: int = 5) -> float:
    scn = corridor()
    best = 0.0
    for _ in range(repeats):
        t0 = time.perf_counter()
        run = simulate(scn, planner)
        best = max(best, run.metrics.steps / (time.perf_counter() - t0))
    return best


def floor(k: int, steps: int) -> float:
    """Steps/s of the bare traditional force sum."""
    rng = np.random.default_rng(0)
    obs = rng.uniform(5, 50, (k, 2))
    r = np.full(k, 0.1)
    rho0 = np.full(k, 2.0)
    x, goal = np.zeros(2), np.array([100.0, 0.0])
    xi, eta = 100.0, 50.0
    t0 = time.perf_counter()
    for _ in range(steps):
        d = x - obs
        dist = np.hypot(d[:, 0], d[:, 1])
        rho = dist - r
        g = np.where(rho < rho0, 1.0 / rho - 1.0 / rho0, 0.0)
        f = (eta * g / (rho * rho * dist))[:, None] * d
        total = -xi * (x - goal) + f.sum(axis=0)
        x = x + 0.01 * total / np.hypot(total[0], total[1])
    return steps / (time.perf_counter() - t0)


def engine(planner: str, k: int, steps: int, repeats: int = 3, near: bool = False) -> float:
    scn = scenario(k, steps, near)
    best = 0.0
    for _ in range(repeats):
        t0 = time.perf_counter()
        run = simulate(scn, planner)
        rate = run.metrics.steps / (time.perf_counter() - t0)
        best = max(best, rate)
    return best


def batched(planner_name: str, episodes: int, k: int, repeats: int = 20) -> float:
    """Episode-steps/s of one planner evaluating `episodes` worlds in lockstep (the leading
    batch dimension a sweep will use), obstacles inside their influence (worst case)."""
    from fuzzapf_cli.planners import World, make_planner

    rng = np.random.default_rng(1)
    planner = make_planner(scenario(k, 10).planner, planner_name)
    e = episodes
    x = rng.uniform(0, 1, (e, 2))
    world = World(x, rng.uniform(-0.1, 0.1, (e, 2)), np.tile([40.0, 0.0], (e, 1)),
                  np.zeros((e, 2)), x[:, None, :] + rng.uniform(-1.5, 1.5, (e, k, 2)),
                  rng.uniform(-0.1, 0.1, (e, k, 2)), np.full(k, 0.2), np.full(k, 2.0), 0.2)
    planner.resultant(world)
    t0 = time.perf_counter()
    for _ in range(repeats):
        planner.resultant(world)
    return e * repeats / (time.perf_counter() - t0)


def parts(k: int = 10) -> list[tuple[str, float]]:
    """Cost of each part of a step (µs), k obstacles all inside their influence."""
    from fuzzapf_cli import fields
    from fuzzapf_cli.planners import World, fuzzy_inputs, make_planner, reference_direction

    rng = np.random.default_rng(1)
    cfg = scenario(k, 10, near=True).planner
    tr, im, fz = (make_planner(cfg, n) for n in ("traditional", "improved", "fuzzy"))
    x = np.array([0.3, 0.2])
    w = World(x, np.array([0.1, 0.0]), np.array([40.0, 0.0]), np.zeros(2),
              x + rng.uniform(-1.5, 1.5, (k, 2)), rng.uniform(-0.1, 0.1, (k, 2)),
              np.full(k, 0.2), np.full(k, 2.0), 0.2)
    rho, n_hat = fields.obstacle_geometry(w.x, w.obs_pos, w.obs_radius, w.robot_radius)
    h = reference_direction(w, cfg.theta_reference)
    d, theta, dv = fuzzy_inputs(w, rho * cfg.length_unit, h)

    def cost(f: object, n: int = 5000) -> float:
        return min(timeit.repeat(f, number=n, repeat=3)) / n * 1e6  # type: ignore[arg-type]

    return [
        ("geometry + active test", cost(lambda: (
            fields.obstacle_geometry(w.x, w.obs_pos, w.obs_radius, w.robot_radius),
            (rho < w.rho0).any()))),
        ("attraction with velocity term (eqs 3, 9)", cost(lambda: im.attraction(w))),
        ("classic repulsion (eq 4)", cost(lambda: tr.repulsion(w, rho, n_hat, 5.0, 0.0))),
        ("goal-factor + velocity repulsion (eqs 7, 8, 10)",
         cost(lambda: im.repulsion(w, rho, n_hat, 5.0, 20.0))),
        ("fuzzy inputs d, theta, dV", cost(lambda: fuzzy_inputs(
            w, rho * cfg.length_unit, reference_direction(w, cfg.theta_reference)))),
        (f"controller eta on {k} points", cost(lambda: fz.eta_ctl.evaluate(d, theta))),
        (f"controller K'_v on {k} points", cost(lambda: fz.k_v_ctl.evaluate(dv, theta))),
        ("planner step: traditional", cost(lambda: tr.resultant(w))),
        ("planner step: improved", cost(lambda: im.resultant(w))),
        ("planner step: fuzzy", cost(lambda: fz.resultant(w))),
    ]


def main() -> None:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--steps", type=int, default=2000)
    args = ap.parse_args()
    steps = args.steps
    floor10 = max(floor(10, steps) for _ in range(3))
    print(f"floor (bare numpy traditional force sum), 10 obstacles: {floor10:,.0f} steps/s")
    print("steps/s (x floor@10, us/step); 'far': no obstacle within its influence, "
          "'near': every obstacle within it at every step")
    print(f"{'obstacles':>9} {'planner':>12} {'far':>28} {'near':>28}")
    for k in (1, 10, 100, 1000):
        n = steps if k < 1000 else steps // 4
        for planner in ("traditional", "improved", "fuzzy"):
            cells = []
            for near in (False, True):
                rate = engine(planner, k, n, near=near)
                cells.append(f"{rate:>10,.0f} ({rate / floor10:4.2f}x, {1e6 / rate:6.1f})")
            print(f"{k:>9} {planner:>12} {cells[0]:>28} {cells[1]:>28}")
    print("lockstep batch of 1000 episodes x 10 obstacles, all inside influence "
          "(planner forces only):")
    for planner in ("traditional", "improved", "fuzzy"):
        rate = batched(planner, 1000, 10)
        print(f"{'':>9} {planner:>12} {rate:>10,.0f} episode-steps/s "
              f"({rate / floor10:.1f}x floor@10)")
    print("typical scene (10 obstacles beside the path, 1-2 acting at a time, run to the "
          "goal):")
    for planner in ("traditional", "improved", "fuzzy"):
        rate = typical(planner)
        print(f"{'':>9} {planner:>12} {rate:>10,.0f} steps/s ({rate / floor10:.2f}x floor@10)")
    t10, f10 = typical("traditional") / floor10, typical("fuzzy") / floor10
    print(f"goals at 10 obstacles (typical): traditional {t10:.2f}x (>= 0.5), fuzzy {f10:.2f}x "
          "(>= 0.25)")
    floor_us = 1e6 / floor10
    print(f"parts of a step, 10 obstacles all inside their influence "
          f"(us, and in floor steps of {floor_us:.1f} us):")
    for name, us in parts():
        print(f"  {name:<48} {us:7.1f} us {us / floor_us:6.2f}")
    for near in (False, True):
        t10 = engine("traditional", 10, steps, near=near) / floor10
        f10 = engine("fuzzy", 10, steps, near=near) / floor10
        print(f"goals at 10 obstacles ({'near' if near else 'far'}): traditional {t10:.2f}x "
              f"(>= 0.5), fuzzy {f10:.2f}x (>= 0.25)")


if __name__ == "__main__":
    main()
