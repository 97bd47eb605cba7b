"""Benchmark of the general fuzzy engine: the paper's controllers (section 3.2) against the
engine they had before (benchmarks/fuzzy_baseline.py) and scikit-fuzzy, and a general
3-input Mamdani system against pyfuzzylite when it is installed.

Times, on the same controllers and the same random points, in one run:

* scikit-fuzzy 0.5 ``ControlSystemSimulation``, point by point (the reference);
* ``fuzzapf_cli.fuzzy.Controller.evaluate`` on one batch of all points, and called once per
  point with a single value (the planners' k = 1 case) — old engine and new, side by side;
* ``planner.fuzzy.evaluation: table`` (bilinear lookup tables of 257², 513², 1025² nodes):
  build time, batched time against the exact evaluation, and the largest error;
* a 3-input, 1-output Mamdani system (5 triangular sets per input, 125 rules, min–max,
  centroid over 1001 samples) batched; and pyfuzzylite's array mode on the same system
  (``engine.input_values = …; engine.process()``) if pyfuzzylite is installed (it is not a
  dependency: the ratio is skipped otherwise);

and prints per-point times, the ratios and the largest difference on the points both
evaluated. It also measures the centroid discretisation error (trapezoidal and plain Σyμ/Σμ
at N = 101 and 1001) against a reference at N = 200,001. Run from the repository root:

    python benchmarks/fuzzy_bench.py [--controller eta|k_v_rep] [--points 10000]
"""

from __future__ import annotations

import argparse
import itertools
import math
import sys
import time
import warnings
from collections.abc import Callable
from pathlib import Path
from typing import Any

import numpy as np

from fuzzapf_cli.fuzzy import Controller, FuzzySystem, paper_controllers

# the same scikit-fuzzy reference the tests use, and the engine as it was
sys.path.insert(0, str(Path(__file__).resolve().parents[1] / "tests"))
sys.path.insert(0, str(Path(__file__).resolve().parent))
import fuzzy_baseline
from skfuzzy_reference import skfuzzy_simulation


def best_of(fn: Callable[[], object], repeat: int) -> float:
    """Smallest wall time of `repeat` runs (least disturbed by other load)."""
    times = []
    for _ in range(repeat):
        t0 = time.perf_counter()
        fn()
        times.append(time.perf_counter() - t0)
    return min(times)


def centroid_errors(ctl: Controller, n_points: int, rng: np.random.Generator) -> None:
    spec = ctl.spec
    lo1, hi1 = spec.inputs[0].universe
    g1, g2 = np.meshgrid(np.linspace(lo1, hi1, 17), np.linspace(-math.pi, math.pi, 25))
    x1 = np.r_[g1.ravel(), rng.uniform(lo1, hi1, n_points)]
    x2 = np.r_[g2.ravel(), rng.uniform(-math.pi, math.pi, n_points)]
    exact = Controller.from_spec(spec, 200_001).evaluate(x1, x2)
    print(f"centroid error vs N = 200,001 ({x1.size} points; grid + random):")
    for n in (101, 1001):
        c = Controller.from_spec(spec, n)
        y = c.output_samples
        agg = np.minimum(c.output_strengths(x1, x2)[:, None, :], c.output_membership(y))
        agg = agg.max(axis=2)
        plain = agg @ y / agg.sum(axis=1)
        print(f"  N = {n:>5}: trapezoidal {np.abs(c.evaluate(x1, x2) - exact).max():.2e}   "
              f"plain sum {np.abs(plain - exact).max():.3g}")


def three_input_spec() -> FuzzySystem:
    """3 inputs of 5 triangular sets on [0, 1], the full 125-rule grid as a rule list, one
    output of 5 sets; the output set of cell (i, j, k) is (i + j + k) mod 5."""
    centres = np.linspace(0.0, 1.0, 5)
    h = centres[1] - centres[0]

    def var(name: str) -> dict[str, Any]:
        return {"name": name, "universe": [0.0, 1.0], "sets": [
            {"name": f"s{i}", "mf": "trimf", "params": [float(c - h), float(c), float(c + h)]}
            for i, c in enumerate(centres)]}

    rules = [{"if": {"a": f"s{i}", "b": f"s{j}", "c": f"s{k}"},
              "then": {"y": f"s{(i + j + k) % 5}"}}
             for i, j, k in itertools.product(range(5), repeat=3)]
    return FuzzySystem.model_validate({"inputs": [var("a"), var("b"), var("c")],
                                       "output": var("y"), "rules": rules,
                                       "resolution": 1001, "name": "three_inputs"})


def general_system(n_points: int, rng: np.random.Generator) -> None:
    spec = three_input_spec()
    ctl = Controller(spec)
    x = rng.uniform(0.0, 1.0, (3, n_points))
    out = np.empty(n_points)

    def run() -> None:
        out[:] = ctl.evaluate(*x)

    t = best_of(run, 7) / n_points
    print(f"3-input Mamdani, 5 sets per input, 125 rules, N = 1001 ({n_points} points): "
          f"{t * 1e6:.3f} µs/point batched (goal <= 5)")
    try:
        import fuzzylite as fl
    except ImportError:
        print("pyfuzzylite is not installed: its array-mode ratio is skipped "
              "(pip install pyfuzzylite to measure it; not a dependency)")
        return
    from fuzzapf_cli.fuzzy.formats import dumps

    engine = fl.FllImporter().from_string(dumps(spec, ".fll")[0])
    engine.input_values = x.T.copy()

    def run_fl() -> None:
        engine.process()

    t_fl = best_of(run_fl, 3) / n_points
    got = np.asarray(engine.output_values).ravel()
    print(f"pyfuzzylite {fl.__version__} array mode: {t_fl * 1e6:.3f} µs/point; fuzzapf is "
          f"{t_fl / t:.0f}x faster (goal >= 40); max difference {np.abs(got - out).max():.2e} "
          "(fuzzylite's centroid is the midpoint rule over its resolution)")


def main() -> None:
    ap = argparse.ArgumentParser(description=__doc__.split("\n\n")[0])
    ap.add_argument("--controller", choices=["eta", "k_v_rep"], default="eta")
    ap.add_argument("--points", type=int, default=10_000, help="batch size")
    ap.add_argument("--sk-points", type=int, default=200, help="points for scikit-fuzzy")
    ap.add_argument("--single-calls", type=int, default=2_000)
    ap.add_argument("--seed", type=int, default=0)
    args = ap.parse_args()

    ctl = paper_controllers()[args.controller]
    spec = ctl.spec
    rng = np.random.default_rng(args.seed)
    x1 = rng.uniform(*spec.inputs[0].universe, args.points)
    x2 = rng.uniform(*spec.inputs[1].universe, args.points)
    n_sk = min(args.sk_points, args.points)
    n_single = min(args.single_calls, args.points)
    print(f"controller {args.controller}: {ctl!r}, {len(spec.inputs[0].sets)}x"
          f"{len(spec.inputs[1].sets)} rules")

    import skfuzzy

    sim = skfuzzy_simulation(spec, ctl.resolution)
    names = (spec.inputs[0].name, spec.inputs[1].name, spec.output.name)
    ref = np.empty(n_sk)

    def run_skfuzzy() -> None:
        for i in range(n_sk):
            sim.input[names[0]] = float(x1[i])
            sim.input[names[1]] = float(x2[i])
            sim.compute()
            ref[i] = sim.output[names[2]]

    with warnings.catch_warnings():
        warnings.simplefilter("ignore", DeprecationWarning)  # skfuzzy 0.5 on numpy 2
        t_sk = best_of(run_skfuzzy, 1) / n_sk

    out = np.empty(args.points)
    base = fuzzy_baseline.Controller.from_spec(spec, ctl.resolution)
    singles = [np.array([v]) for v in x1[:n_single]], [np.array([v]) for v in x2[:n_single]]
    times: dict[str, tuple[float, float]] = {}
    # interleaved, best of several rounds each: the machine is noisy
    for _ in range(3):
        for name, c in (("old", base), ("new", ctl)):
            def run_batch(c: Any = c) -> None:
                out[:] = c.evaluate(x1, x2)

            def run_single(c: Any = c) -> None:
                for a, b in zip(*singles, strict=True):
                    c.evaluate(a, b)

            tb = best_of(run_batch, 5) / args.points
            ts = best_of(run_single, 3) / n_single
            prev = times.get(name, (math.inf, math.inf))
            times[name] = (min(prev[0], tb), min(prev[1], ts))
    same = float(np.abs(base.evaluate(x1, x2) - ctl.evaluate(x1, x2)).max())
    diff = np.abs(out[:n_sk] - ref).max()

    print(f"scikit-fuzzy {skfuzzy.__version__} point by point ({n_sk} points): "
          f"{t_sk * 1e6:10.1f} µs/point")
    for name in ("old", "new"):
        tb, ts = times[name]
        print(f"fuzzapf {name} engine: batched ({args.points} points) {tb * 1e6:7.3f} µs/point "
              f"(speed-up {t_sk / tb:,.0f}x), single calls ({n_single}) {ts * 1e6:6.1f} µs/call")
    (ob, os_), (nb, ns) = times["old"], times["new"]
    print(f"new / old: batched {nb / ob:.2f}, single call {ns / os_:.2f}; max |new - old| "
          f"{same:.1e} (rounding: the old one's dense sums for < 3 points and rounded keys)")
    lo, hi = spec.output.universe
    print(f"max |fuzzapf - skfuzzy| on {n_sk} points: {diff:.2e} "
          f"({diff / (hi - lo):.1e} of the output range)")
    tables(ctl, x1, x2, nb)
    general_system(args.points, rng)
    centroid_errors(ctl, 400, rng)


def tables(ctl: Controller, x1: np.ndarray, x2: np.ndarray, exact_s: float) -> None:
    """`planner.fuzzy.evaluation: table`: build time, speed against the exact batched
    evaluation (`exact_s` s/point, this run) and the measured maximum error."""
    from fuzzapf_cli.fuzzy.table import TableController, table_error

    for n in (257, 513, 1025):
        t0 = time.perf_counter()
        tab = TableController(ctl, (n, n))
        build = time.perf_counter() - t0
        t = best_of(lambda tab=tab: tab.evaluate(x1, x2), 5) / x1.size
        print(f"table {n}x{n}: built in {build:.2f} s, {t * 1e9:5.0f} ns/point batched "
              f"({exact_s / t:4.1f}x the exact), max error {table_error(tab):.3f} "
              "(200,000 random points + every cell centre)")


if __name__ == "__main__":
    main()
