"""Engine speed: steps/s of each planner against a bare numpy floor, measured in one run.

The floor is a loop doing only the traditional force sum and a position update with plain
numpy (no records, no detectors). Goals at 10 obstacles: traditional >= 0.5x the floor, fuzzy
>= 0.25x; cost growing linearly with the number of obstacles. The baseline planners beside
the traditional one, same run: DWA >= 0.25x its single-episode steps/s and >= 0.5x its
episode-steps/s in lockstep, ORCA >= 0.5x per step (its lockstep episode-steps/s, as
sweeps run it, are printed beside DWA's). Walls, polygons and maps
beside discs: a polygon of 8 vertices costs no more than 2 discs, a 384 × 384 map no more
than 10 discs, and loading (distance field of) a 2000 × 2000 map takes at most 1 s.

    python benchmarks/engine_bench.py [--steps 2000] [--base REF] [--rounds 3] [--shapes-only]
    python benchmarks/engine_bench.py --only baselines

`--base REF` also measures the package as it is at git revision REF (extracted with
`git archive` into a temporary directory and imported beside this one as `fuzzapf_cli_base`)
and prints every figure as `base -> now (now/base)`, each pair measured alternately
`--rounds` times and the best of each kept, so a busy machine slows both alike. Use it to
show a change made nothing slower.
"""

from __future__ import annotations

import argparse
import importlib
import io
import math
import subprocess
import sys
import tarfile
import tempfile
import time
import timeit
from collections.abc import Callable
from pathlib import Path
from types import SimpleNamespace
from typing import Any

import numpy as np

ROOT = Path(__file__).resolve().parents[1]


def load(package: str) -> SimpleNamespace:
    """The parts of a fuzzapf_cli package (this one or the base's copy) the benchmark uses."""
    mods = {name: importlib.import_module(f"{package}.{name}")
            for name in ("engine", "scenario", "planners", "fields")}
    try:
        mods["geometry"] = importlib.import_module(f"{package}.geometry")
    except ImportError:  # before shapes had their own module
        mods["geometry"] = None
    return SimpleNamespace(**mods)


def base_package(ref: str, tmp: str) -> SimpleNamespace:
    """fuzzapf_cli as of git revision `ref`, importable as `fuzzapf_cli_base`."""
    tar = subprocess.run(["git", "-C", str(ROOT), "archive", ref, "fuzzapf_cli"], check=True,
                         capture_output=True).stdout
    with tarfile.open(fileobj=io.BytesIO(tar)) as tf:
        tf.extractall(tmp, filter="data")
    pkg = Path(tmp, "fuzzapf_cli_base")
    Path(tmp, "fuzzapf_cli").rename(pkg)
    for py in pkg.rglob("*.py"):  # its own data files (resources.files("fuzzapf_cli"))
        py.write_text(py.read_text(encoding="utf-8").replace('"fuzzapf_cli"',
                                                              '"fuzzapf_cli_base"'),
                      encoding="utf-8")
    sys.path.insert(0, tmp)
    return load("fuzzapf_cli_base")


def world(pkg: SimpleNamespace, x, v, goal, v_goal, obs, obs_vel, radius, rho0, robot_r):  # type: ignore[no-untyped-def]
    """A planners.World in either API (radii before the geometry module, a Disc after)."""
    body = radius if pkg.geometry is None else pkg.geometry.Disc(radius)
    return pkg.planners.World(x, v, goal, v_goal, obs, obs_vel, body, rho0, robot_r)


def geometry_call(pkg: SimpleNamespace, w: Any) -> Callable[[], object]:
    if pkg.geometry is None:
        return lambda: (pkg.fields.obstacle_geometry(w.x, w.obs_pos, w.obs_radius,
                                                     w.robot_radius), None)
    return lambda: w.shape.distance(w.x[..., None, :] - w.obs_pos, w.robot_radius)


def scenario(pkg: SimpleNamespace, k: int, steps: int, near: bool = False) -> Any:
    """k static obstacles on a ring beside the path, so every run lasts `steps` steps.

    near=False: all outside their influence (the engine skips their repulsion, as it may).
    near=True: influence so large that every obstacle acts at every step (the worst case).
    """
    ang = np.linspace(0, 2 * np.pi, k, endpoint=False)
    influence = 10_000.0 if near else 5.0
    obs = [{"position": [float(200 + 50 * np.cos(a)), float(200 + 50 * np.sin(a))],
            "influence": influence} for a in ang]
    return pkg.scenario.Scenario.model_validate({
        "robot": {"start": [0, 0], "velocity": [0.01, 0.0]},
        "goal": {"position": [1000, 0]},
        "obstacles": obs,
        "sim": {"max_steps": steps},
    })


def corridor(pkg: SimpleNamespace) -> Any:
    """A typical scene: 10 obstacles alternating 3 units either side of the straight path,
    8 units apart, so one or two act on the robot at a time. The run ends at the goal."""
    obs = [{"position": [10.0 + 8.0 * i, 3.0 if i % 2 else -3.0]} for i in range(10)]
    return pkg.scenario.Scenario.model_validate({
        "robot": {"start": [0, 0], "velocity": [0.5, 0.0]},
        "goal": {"position": [100.0, 0.0]},
        "obstacles": obs,
        "sim": {"max_steps": 100_000},
    })


def run_rate(pkg: SimpleNamespace, scn: Any, planner: str, repeats: int) -> float:
    """Best steps/s of `simulate` over `repeats` runs."""
    best = 0.0
    for _ in range(repeats):
        t0 = time.perf_counter()
        run = pkg.engine.simulate(scn, planner)
        best = max(best, run.metrics.steps / (time.perf_counter() - t0))
    return best


def typical(pkg: SimpleNamespace, planner: str, repeats: int = 5) -> float:
    return run_rate(pkg, corridor(pkg), planner, repeats)


def engine(pkg: SimpleNamespace, planner: str, k: int, steps: int, repeats: int = 3,
           near: bool = False) -> float:
    return run_rate(pkg, scenario(pkg, k, steps, near), planner, repeats)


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


def batched(pkg: SimpleNamespace, planner_name: str, episodes: int, k: int,
            repeats: int = 20) -> float:
    """Episode-steps/s of one planner evaluating `episodes` worlds in lockstep (the leading
    batch dimension a sweep will use), obstacles inside their influence (worst case)."""
    rng = np.random.default_rng(1)
    planner = pkg.planners.make_planner(scenario(pkg, k, 10).planner, planner_name)
    e = episodes
    x = rng.uniform(0, 1, (e, 2))
    w = world(pkg, x, rng.uniform(-0.1, 0.1, (e, 2)), np.tile([40.0, 0.0], (e, 1)),
              np.zeros((e, 2)), x[:, None, :] + rng.uniform(-1.5, 1.5, (e, k, 2)),
              rng.uniform(-0.1, 0.1, (e, k, 2)), np.full(k, 0.2), np.full(k, 2.0), 0.2)
    planner.resultant(w)
    t0 = time.perf_counter()
    for _ in range(repeats):
        planner.resultant(w)
    return e * repeats / (time.perf_counter() - t0)


def parts(pkg: SimpleNamespace, k: int = 10) -> list[tuple[str, float]]:
    """Cost of each part of a step (µs), k obstacles all inside their influence."""
    P = pkg.planners
    rng = np.random.default_rng(1)
    cfg = scenario(pkg, k, 10, near=True).planner
    tr, im, fz = (P.make_planner(cfg, n) for n in ("traditional", "improved", "fuzzy"))
    x = np.array([0.3, 0.2])
    w = world(pkg, x, np.array([0.1, 0.0]), np.array([40.0, 0.0]), np.zeros(2),
              x + rng.uniform(-1.5, 1.5, (k, 2)), rng.uniform(-0.1, 0.1, (k, 2)),
              np.full(k, 0.2), np.full(k, 2.0), 0.2)
    geo = geometry_call(pkg, w)
    rho, n_hat = geo()[0] if pkg.geometry is None else geo()
    h = P.reference_direction(w, cfg.theta_reference)
    d, theta, dv = P.fuzzy_inputs(w, rho * cfg.length_unit, h)

    def cost(f: object, n: int = 5000) -> float:
        return min(timeit.repeat(f, number=n, repeat=3)) / n * 1e6  # type: ignore[arg-type]

    return [
        ("geometry + active test", cost(lambda: (geo(), (rho < w.rho0).any()))),
        ("attraction with velocity term (eqs 3, 9)", cost(lambda: im.attraction(w))),
        ("classic repulsion (eq 4)", cost(lambda: tr.repulsion(w, rho, n_hat, 5.0, 0.0))),
        ("goal-factor + velocity repulsion (eqs 7, 8, 10)",
         cost(lambda: im.repulsion(w, rho, n_hat, 5.0, 20.0))),
        ("fuzzy inputs d, theta, dV", cost(lambda: P.fuzzy_inputs(
            w, rho * cfg.length_unit, P.reference_direction(w, cfg.theta_reference)))),
        (f"controller eta on {k} points", cost(lambda: fz.eta_ctl.evaluate(d, theta))),
        (f"controller K'_v on {k} points", cost(lambda: fz.k_v_ctl.evaluate(dv, theta))),
        ("planner step: traditional", cost(lambda: tr.resultant(w))),
        ("planner step: improved", cost(lambda: im.resultant(w))),
        ("planner step: fuzzy", cost(lambda: fz.resultant(w))),
    ]


class Table:
    """Prints each figure, or `base -> now (ratio)` when a base package is measured."""

    def __init__(self, now: SimpleNamespace, base: SimpleNamespace | None,
                 rounds: int = 3) -> None:
        self.now, self.base, self.rounds = now, base, rounds
        self.worst: tuple[float, str] = (float("inf"), "")

    def pair(self, label: str, f: Callable[[SimpleNamespace], float], higher_is_better: bool
             ) -> tuple[float, float | None]:
        """Measure `f` on both packages alternately (base first), `rounds` times each, and
        keep each one's best: a busy spell on the shared machine then slows one round of
        both, not one package's only measurement."""
        if self.base is None:
            return f(self.now), None
        pick = max if higher_is_better else min
        old = new = None
        for _ in range(self.rounds):
            o, n = f(self.base), f(self.now)
            old, new = (o, n) if old is None else (pick(old, o), pick(new, n))
        assert old is not None and new is not None
        if old is not None:
            ratio = new / old if higher_is_better else old / new
            self.worst = min(self.worst, (ratio, label))
        return new, old

    @staticmethod
    def cell(new: float, old: float | None, fmt: str, higher_is_better: bool = True) -> str:
        if old is None:
            return format(new, fmt)
        ratio = new / old if higher_is_better else old / new
        return f"{format(old, fmt)} -> {format(new, fmt)} ({ratio:.2f})"


def main() -> None:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--steps", type=int, default=2000)
    ap.add_argument("--base", metavar="REF", help="also measure the package at git REF")
    ap.add_argument("--rounds", type=int, default=3,
                    help="with --base: alternations of base and now per figure (best of each);"
                    " the shapes section: best of this many, with or without --base")
    ap.add_argument("--shapes-only", action="store_true",
                    help="only the walls/polygons/maps section")
    ap.add_argument("--only", choices=["baselines"],
                    help="measure only this part (the baseline planners)")
    args = ap.parse_args()
    steps = args.steps
    now = load("fuzzapf_cli")
    if args.only == "baselines":
        baselines_report(now, steps)
        return
    with tempfile.TemporaryDirectory() as tmp:
        base = base_package(args.base, tmp) if args.base else None
        table = Table(now, base, args.rounds)
        if not args.shapes_only:
            report(table, steps)
        shapes_report(now, steps, base, args.rounds)
        if not args.shapes_only:
            robots_report(now, steps)
            baselines_report(now, steps)
    if base is not None and table.worst[1]:
        ratio, label = table.worst
        print(f"speed now/base: worst {ratio:.2f} ({label}); above 1 is faster")


def report(table: Table, steps: int) -> None:
    both = table.base is not None
    width = 44 if both else 28
    reps = 1 if both else 3  # runs per measurement (alternated `rounds` times with a base)
    floor10 = max(floor(10, steps) for _ in range(3))
    print(f"floor (bare numpy traditional force sum), 10 obstacles: {floor10:,.0f} steps/s")
    print("steps/s" + (" (base -> now, now/base)" if both else " (x floor@10, us/step)")
          + "; 'far': no obstacle within its influence, 'near': every obstacle within it at "
          "every step")
    print(f"{'obstacles':>9} {'planner':>12} {'far':>{width}} {'near':>{width}}")
    for k in (1, 10, 100, 1000):
        n = steps if k < 1000 else steps // 4
        for planner in ("traditional", "improved", "fuzzy"):
            cells = []
            for near in (False, True):
                label = f"{planner} k={k} {'near' if near else 'far'}"
                new, old = table.pair(label, lambda p, pl=planner, kk=k, nn=n, ne=near:
                                      engine(p, pl, kk, nn, reps, near=ne), True)
                cells.append(table.cell(new, old, ",.0f") if both else
                             f"{new:>10,.0f} ({new / floor10:4.2f}x, {1e6 / new:6.1f})")
            print(f"{k:>9} {planner:>12} {cells[0]:>{width}} {cells[1]:>{width}}")
    print("lockstep batch of 1000 episodes x 10 obstacles, all inside influence "
          "(planner forces only), episode-steps/s:")
    for planner in ("traditional", "improved", "fuzzy"):
        new, old = table.pair(f"{planner} batch", lambda p, pl=planner: batched(p, pl, 1000, 10),
                              True)
        print(f"{'':>9} {planner:>12} {table.cell(new, old, ',.0f')} "
              f"({new / floor10:.1f}x floor@10)")
    print("typical scene (10 obstacles beside the path, 1-2 acting at a time, run to the "
          "goal), steps/s:")
    rates = {}
    for planner in ("traditional", "improved", "fuzzy"):
        new, old = table.pair(f"{planner} typical",
                              lambda p, pl=planner: typical(p, pl, 2 if both else 5), True)
        rates[planner] = new
        print(f"{'':>9} {planner:>12} {table.cell(new, old, ',.0f')} "
              f"({new / floor10:.2f}x floor@10)")
    print(f"goals at 10 obstacles (typical): traditional {rates['traditional'] / floor10:.2f}x "
          f"(>= 0.5), fuzzy {rates['fuzzy'] / floor10:.2f}x (>= 0.25)")
    floor_us = 1e6 / floor10
    print(f"parts of a step, 10 obstacles all inside their influence "
          f"(us, and in floor steps of {floor_us:.1f} us):")
    new_parts = parts(table.now)
    old_parts = parts(table.base) if table.base is not None else [(n, None) for n, _ in new_parts]
    for _ in range(table.rounds - 1 if table.base is not None else 0):  # alternately, best
        new_parts = [(n, min(a, b)) for (n, a), (_, b) in zip(new_parts, parts(table.now),
                                                               strict=True)]
        old_parts = [(n, min(a, b)) for (n, a), (_, b) in zip(old_parts, parts(table.base),
                                                               strict=True)]
    for (name, us), (_, old_us) in zip(new_parts, old_parts, strict=True):
        if old_us is not None:
            table.worst = min(table.worst, (old_us / us, name))
        print(f"  {name:<48} {table.cell(us, old_us, '7.1f', False)} us "
              f"{us / floor_us:6.2f}")


DIFF_DRIVE = {"model": "diff_drive", "max_omega": 0.5, "max_accel": 0.5, "max_alpha": 1.0}


def with_robot(pkg: SimpleNamespace, scn: Any, kinematics: dict[str, Any]) -> Any:
    """`scn` with the robot's kinematic model replaced."""
    data = scn.model_dump()
    data["robot"]["kinematics"] = kinematics
    return pkg.scenario.Scenario.model_validate(data)


def robots_report(pkg: SimpleNamespace, steps: int) -> None:
    """The differential-drive robot's steps/s beside the point robot's, same scenes, measured
    back to back (this package only: a base revision may have no kinematic models)."""
    print("robot models, steps/s: point (the paper's) vs diff_drive (heading controller, "
          "all four limits set)")
    print(f"{'scene':>24} {'planner':>12} {'point':>10} {'diff_drive':>10} {'dd/point':>8}")
    scenes = {"10 far": scenario(pkg, 10, steps), "10 near": scenario(pkg, 10, steps, True),
              "typical (corridor)": corridor(pkg)}
    for name, scn in scenes.items():
        dd = with_robot(pkg, scn, DIFF_DRIVE)
        for planner in ("traditional", "fuzzy"):
            point, diff = 0.0, 0.0
            for _ in range(3):  # alternate, so a busy spell slows both alike
                point = max(point, run_rate(pkg, scn, planner, 1))
                diff = max(diff, run_rate(pkg, dd, planner, 1))
            print(f"{name:>24} {planner:>12} {point:>10,.0f} {diff:>10,.0f} "
                  f"{diff / point:>8.2f}")


def polygon_scene(pkg: SimpleNamespace, k: int, steps: int) -> Any:
    """k octagons (8 vertices, 4 units across) on the ring of `scenario`, every one inside its
    influence at every step (the worst case)."""
    ang = np.linspace(0, 2 * np.pi, k, endpoint=False)
    octagon = np.stack([np.cos(np.arange(8) * np.pi / 4), np.sin(np.arange(8) * np.pi / 4)], 1)
    obs = [{"polygon": (np.array([200 + 50 * np.cos(a), 200 + 50 * np.sin(a)])
                        + 2.0 * octagon).tolist(), "influence": 10_000.0} for a in ang]
    return pkg.scenario.Scenario.model_validate({
        "robot": {"start": [0, 0], "velocity": [0.01, 0.0]},
        "goal": {"position": [1000, 0]}, "obstacles": obs, "sim": {"max_steps": steps}})


def map_scene(pkg: SimpleNamespace, steps: int) -> Any:
    """The bundled 384 × 384 turtlebot3_world map, the robot crawling along a corridor of
    it with the map inside its (large) influence at every step."""
    text = (f"units: {{meters_per_unit: 0.1}}\nsim: {{max_steps: {steps}}}\n"
            "robot: {start: [-18, -6], velocity: [0.001, 0.0]}\ngoal: {position: [18, -6]}\n"
            f"map: {{yaml: {ROOT / 'scenarios' / 'maps' / 'turtlebot3_world' / 'map.yaml'}, "
            "influence: 1000.0}\n")
    return pkg.scenario.parse_scenario(text, "bench.yaml")


def map_load_seconds(pkg: SimpleNamespace, size: int = 2000) -> float:
    """Best of 3: read a size × size PGM map (walls every 100 cells) and build its field."""
    from fuzzapf_cli.geometry import Grid
    from fuzzapf_cli.scenario.rosmap import load_map

    with tempfile.TemporaryDirectory() as tmp:
        px = np.full((size, size), 254, dtype=np.uint8)
        px[::100, :] = 0
        px[:, ::100] = 0
        Path(tmp, "m.pgm").write_bytes(b"P5\n%d %d\n255\n" % (size, size) + px.tobytes())
        Path(tmp, "m.yaml").write_text("image: m.pgm\nresolution: 0.05\norigin: [0, 0, 0]\n"
                                       "negate: 0\noccupied_thresh: 0.65\nfree_thresh: 0.196\n")
        best = float("inf")
        for _ in range(3):
            t0 = time.perf_counter()
            m = load_map(Path(tmp, "m.yaml"))
            Grid.from_cells(m.cells, m.resolution, m.origin[:2])
            best = min(best, time.perf_counter() - t0)
    return best


def cpu_rate(pkg: SimpleNamespace, scn: Any, planner: str) -> float:
    """Steps/s of one `simulate` in this process's CPU time: on a machine shared with other
    work, wall time counts their turns too (the shapes section's ratios, in one run)."""
    t0 = time.process_time()
    run = pkg.engine.simulate(scn, planner)
    return run.metrics.steps / (time.process_time() - t0)


def shape_geometry_us(pkg: SimpleNamespace, repeats: int) -> tuple[float, float]:
    """CPU µs per call of ρ and ∂ρ/∂X (`clearance` then `gradient`, one robot, each call at
    a new position so nothing is remembered) for the 10 octagons and the 20 discs of the
    shapes scenes, best of `repeats`: the geometry's part of their steps."""
    out = []
    for scn in (polygon_scene(pkg, 10, 10), scenario(pkg, 20, 10, True)):
        shape = pkg.geometry.stack([o.shape() for o in scn.obstacles]).scaled(np.array([1.0]))
        obs = np.array([o.position for o in scn.obstacles], dtype=float)
        xs = iter([np.array([[0.3 + 1e-4 * i, 0.1]]) for i in range(5000 * repeats)])
        radius = np.array([scn.robot.radius])

        def call(shape: Any = shape, obs: np.ndarray = obs, xs: Any = xs,
                 radius: np.ndarray = radius) -> None:
            rel = next(xs)[:, None, :] - obs
            shape.gradient(rel, shape.clearance(rel, radius)[1])

        out.append(min(timeit.repeat(call, number=5000, repeat=repeats,
                                     timer=time.process_time)) / 5000 * 1e6)
    return out[0], out[1]


def shapes_report(pkg: SimpleNamespace, steps: int, base: SimpleNamespace | None = None,
                  repeats: int = 3) -> None:
    """Walls, polygons and maps beside discs: steps/s with every body acting at every step;
    with a `base` package that has shapes, its figures too, each scene measured base then
    now, best of `repeats` alternating (a busy spell slows both alike), in CPU time
    (`cpu_rate`); and the geometry alone (`shape_geometry_us`)."""
    if not hasattr(pkg.geometry, "Polygon"):
        return
    if base is not None and not hasattr(base.geometry, "Polygon"):
        base = None
    print("shapes, every body inside its influence at every step, steps/s (us/step) in CPU "
          f"time, best of {repeats}:")
    print(f"{'planner':>12} {'':>4} {'10 discs':>20} {'20 discs':>20} {'10 octagons':>20} "
          f"{'384x384 map':>20}  10 oct/20 discs  map/10 discs (step-time ratios)")
    pkgs = {"now": pkg} if base is None else {"base": base, "now": pkg}
    scenes = {name: (scenario(p, 10, steps, True), scenario(p, 20, steps, True),
                     polygon_scene(p, 10, steps), map_scene(p, steps))
              for name, p in pkgs.items()}
    for planner in ("traditional", "improved", "fuzzy"):
        best = {name: [0.0] * 4 for name in pkgs}
        for _ in range(repeats):
            for name, p in pkgs.items():
                for n, scn in enumerate(scenes[name]):
                    best[name][n] = max(best[name][n], cpu_rate(p, scn, planner))
        for name in pkgs:
            d10, d20, p10, mp = best[name]
            cells = [f"{r:>10,.0f} ({1e6 / r:6.1f})" for r in (d10, d20, p10, mp)]
            print(f"{planner:>12} {name if base is not None else '':>4} {cells[0]:>20} "
                  f"{cells[1]:>20} {cells[2]:>20} {cells[3]:>20}  {d20 / p10:15.2f}  "
                  f"{d10 / mp:12.2f}")
    print("goals: a polygon costs <= 2 discs (10 oct/20 discs <= 1), a map <= 10 discs "
          "(map/10 discs <= 1)")
    for name, p in pkgs.items():
        oct_us, disc_us = shape_geometry_us(p, repeats)
        which = f" ({name})" if base is not None else ""
        print(f"rho and its gradient alone, one robot, CPU us per step{which}: "
              f"10 octagons {oct_us:.1f}, 20 discs {disc_us:.1f}")
    print(f"map loading (2000 x 2000 PGM, read + distance field), best of 3: "
          f"{map_load_seconds(pkg):.2f} s (goal <= 1 s)")


def lockstep_scenes(pkg: SimpleNamespace, n: int) -> list[Any]:
    """n corridors like `corridor`'s, each obstacle moved by up to 2 units along the path and
    4 across it and drifting at up to 0.3 units/s (seeded): the episodes of a sweep."""
    rng = np.random.default_rng(5)
    out = []
    for _ in range(n):
        obs = [{"position": [10.0 + 8.0 * i + float(rng.uniform(-2, 2)),
                             float(rng.uniform(-4, 4))],
                "velocity": [float(rng.uniform(-0.3, 0.3)), float(rng.uniform(-0.3, 0.3))]}
               for i in range(10)]
        out.append(pkg.scenario.Scenario.model_validate({
            "robot": {"start": [0, 0], "velocity": [0.5, 0.0]},
            "goal": {"position": [100.0, 0.0]}, "obstacles": obs,
            "sim": {"max_steps": 3000}}))
    return out


def lockstep_rate(pkg: SimpleNamespace, scns: list[Any], planner: str) -> float:
    """Episode-steps/s of the whole engine advancing `scns` in lockstep as a sweep does
    (metrics only: `breakdown=False`)."""
    t0 = time.perf_counter()
    runs = pkg.engine.simulate_lockstep(scns, planner, breakdown=False)
    return sum(r.metrics.steps for r in runs) / (time.perf_counter() - t0)


def baselines_report(pkg: SimpleNamespace, steps: int) -> None:
    """ORCA and DWA beside the APF planners at 10 obstacles (this package only), measured
    alternately in the same run, and DWA in lockstep beside the traditional planner."""
    try:
        import pyrvo  # type: ignore[import-not-found]  # noqa: F401
        planners = ("traditional", "improved", "fuzzy", "orca", "dwa")
    except ImportError:
        print("(pyrvo not installed: orca left out; pip install '.[baselines]')")
        planners = ("traditional", "improved", "fuzzy", "dwa")
    print("baseline planners, 10 obstacles, one episode, steps/s (x traditional, best of 3, "
          "alternated):")
    print(f"{'scene':>24} " + " ".join(f"{p:>18}" for p in planners))
    scenes = {"10 far": scenario(pkg, 10, steps), "10 near": scenario(pkg, 10, steps, True),
              "typical (corridor)": corridor(pkg)}
    worst: dict[str, float] = {}
    for name, scn in scenes.items():
        best = dict.fromkeys(planners, 0.0)
        for _ in range(3):
            for p in planners:
                best[p] = max(best[p], run_rate(pkg, scn, p, 1))
        tr = best["traditional"]
        cells = [f"{best[p]:>9,.0f} ({best[p] / tr:4.2f}x)" for p in planners]
        print(f"{name:>24} " + " ".join(f"{c:>18}" for c in cells))
        for p in ("orca", "dwa"):
            if p in best:
                worst[p] = min(worst.get(p, math.inf), best[p] / tr)
    n = 200
    scns = lockstep_scenes(pkg, n)
    lock = {"traditional": 0.0, "dwa": 0.0}
    if "orca" in planners:
        lock["orca"] = 0.0
    for _ in range(2):
        for p in lock:
            lock[p] = max(lock[p], lockstep_rate(pkg, scns, p))
    ratio = lock["dwa"] / lock["traditional"]
    others = ", ".join(f"{p} {lock[p]:,.0f} ({lock[p] / lock['traditional']:.2f}x)"
                       for p in lock if p != "traditional")
    print(f"lockstep, {n} drifting corridors of 10 obstacles (whole engine, metrics only), "
          f"episode-steps/s: traditional {lock['traditional']:,.0f}, {others}")
    goals = [f"dwa single episode worst {worst['dwa']:.2f}x (>= 0.25)",
             f"dwa lockstep {ratio:.2f}x (>= 0.5)"]
    if "orca" in worst:
        goals.append(f"orca worst {worst['orca']:.2f}x (>= 0.5)")
    print("goals against traditional: " + ", ".join(goals))


if __name__ == "__main__":
    main()
