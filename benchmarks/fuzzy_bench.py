"""Benchmark of the compiled Mamdani controllers (paper section 3.2) against scikit-fuzzy.

Times, on the same controller and the same random points, in one run:

* scikit-fuzzy 0.5 ``ControlSystemSimulation``, point by point (the reference);
* ``fuzzapf_cli.fuzzy.Controller.evaluate`` on one batch of all points;
* ``Controller.evaluate`` called once per point with a single value (the engine's k = 1 case);

and prints per-point times, the speed-ups and the largest difference on the points both
evaluated. It also measures the centroid discretisation error (trapezoidal and plain Σyμ/Σμ
at N = 101 and 1001) against a reference at N = 200,001. Run from the repository root:

    python benchmarks/fuzzy_bench.py [--controller eta|k_v_rep] [--points 10000]
"""

from __future__ import annotations

import argparse
import math
import sys
import time
import warnings
from collections.abc import Callable
from pathlib import Path

import numpy as np

from fuzzapf_cli.fuzzy import Controller, paper_controllers

# the same scikit-fuzzy reference the tests use
sys.path.insert(0, str(Path(__file__).resolve().parents[1] / "tests"))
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

    def run_batch() -> None:
        out[:] = ctl.evaluate(x1, x2)

    t_batch = best_of(run_batch, 5) / args.points
    singles = [np.array([v]) for v in x1[:n_single]], [np.array([v]) for v in x2[:n_single]]

    def run_single() -> None:
        for a, b in zip(*singles, strict=True):
            ctl.evaluate(a, b)

    t_single = best_of(run_single, 3) / n_single
    diff = np.abs(out[:n_sk] - ref).max()

    print(f"scikit-fuzzy {skfuzzy.__version__} point by point ({n_sk} points): "
          f"{t_sk * 1e6:10.1f} µs/point")
    print(f"fuzzapf batched ({args.points} points):        {t_batch * 1e6:10.3f} µs/point   "
          f"speed-up {t_sk / t_batch:,.0f}x")
    print(f"fuzzapf single-point calls ({n_single}):      {t_single * 1e6:10.1f} µs/call    "
          f"speed-up {t_sk / t_single:,.0f}x")
    lo, hi = spec.output.universe
    print(f"max |fuzzapf - skfuzzy| on {n_sk} points: {diff:.2e} "
          f"({diff / (hi - lo):.1e} of the output range)")
    centroid_errors(ctl, 400, rng)


if __name__ == "__main__":
    main()
