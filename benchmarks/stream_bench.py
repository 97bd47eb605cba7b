"""Peak memory and speed of long logged runs: streaming keeps memory flat.

    python benchmarks/stream_bench.py [--steps 10000,100000,1000000] [--planner NAME]
                                      [--memory-up-to STEPS] [--repeats N]

For each step count it builds a scenario that keeps running that long (a robot heading
for a goal far away, ten obstacles escorting it, five on each side within their
influence, max_steps the cap) and runs `fuzzapf run SCENARIO -o LOG.mcap --json` in a
fresh process, measuring that process's peak RSS (`resource.getrusage(RUSAGE_CHILDREN)
.ru_maxrss` of a fresh parent per case) and its wall time. It prints RSS, RSS against the
first (smallest) case and steps/s (simulation and log together).

For comparison, up to --memory-up-to steps (default 100,000) the same run also goes
through the in-memory library path, `simulate(scn)` + `write_log(run, path)` (the whole
record held, as `fuzzapf run` did before streaming), in a fresh process too: its RSS and
steps/s, and the ratio streamed/in-memory of steps/s. Cases are interleaved per repeat;
the best of the repeats is shown (the machine is shared).

Goal: the largest streamed run's RSS <= 1.5x the smallest's (exit status 1 otherwise).
"""

from __future__ import annotations

import argparse
import json
import resource
import subprocess
import sys
import tempfile
import time
from pathlib import Path

GOAL = 1.5

SCENARIO = """\
name: stream_bench
description: A robot heads for a goal far away with ten escorts; runs until max_steps.
units: {{meters_per_unit: 0.1}}
sim: {{dt: 0.1, max_steps: {steps}}}
robot: {{start: [0, 0], velocity: [1.0, 0], radius: 0.5, speed: 1.0, max_speed: 1.0}}
goal: {{position: [{far}, 0], tolerance: 0.5}}
obstacles:
{obstacles}
planner: {{kind: {planner}}}
"""


def scenario(steps: int, planner: str) -> str:
    """Ten escorts moving with the robot, beside and behind it, within their influence."""
    rows = [f"  - {{position: [{-2.0 * (i // 2)}, {3.0 if i % 2 else -3.0}], "
            f"velocity: [1.0, 0], radius: 0.5, influence: 3.0}}" for i in range(10)]
    # the robot covers 0.1 units a step: the goal stays ahead of it for the whole run
    return SCENARIO.format(steps=steps, far=0.2 * steps + 1000.0, obstacles="\n".join(rows),
                           planner=planner)


IN_MEMORY = """
import sys, warnings
from fuzzapf_cli.engine import simulate
from fuzzapf_cli.log import write_log
from fuzzapf_cli.scenario import load_scenario
warnings.simplefilter("ignore")
run = simulate(load_scenario(sys.argv[1]))
write_log(run, sys.argv[2])
print(run.metrics.outcome, run.metrics.steps)
"""


def child(argv: list[str]) -> None:
    """Run `argv` as a child of this fresh process; print its peak RSS (kB) and wall time."""
    t0 = time.perf_counter()
    done = subprocess.run(argv, capture_output=True, text=True, check=False)
    wall = time.perf_counter() - t0
    if done.returncode:
        sys.exit(f"{argv} failed ({done.returncode}): {done.stderr[-2000:]}")
    rss = resource.getrusage(resource.RUSAGE_CHILDREN).ru_maxrss  # kB on Linux
    print(json.dumps({"rss_kb": rss, "wall": wall, "stdout": done.stdout}))


def measure(argv: list[str]) -> dict[str, float]:
    out = subprocess.run([sys.executable, __file__, "--child", "--", *argv],
                         capture_output=True, text=True, check=True)
    return json.loads(out.stdout.strip().splitlines()[-1])


def main() -> int:
    ap = argparse.ArgumentParser(description=__doc__.split("\n\n")[0])
    ap.add_argument("--steps", default="10000,100000,1000000")
    ap.add_argument("--planner", default="traditional")
    ap.add_argument("--memory-up-to", type=int, default=100_000)
    ap.add_argument("--repeats", type=int, default=1)
    ap.add_argument("--child", action="store_true", help=argparse.SUPPRESS)
    ap.add_argument("rest", nargs="*", help=argparse.SUPPRESS)
    args = ap.parse_args()
    if args.child:
        child(args.rest)
        return 0
    counts = [int(s) for s in args.steps.split(",")]
    fuzzapf = str(Path(sys.executable).with_name("fuzzapf"))
    best: dict[tuple[str, int], dict[str, float]] = {}
    with tempfile.TemporaryDirectory() as tmp:
        d = Path(tmp)
        for n in counts:
            (d / f"s{n}.yaml").write_text(scenario(n, args.planner))
        for _ in range(args.repeats):
            for n in counts:
                cases = [("streamed", [fuzzapf, "run", str(d / f"s{n}.yaml"), "-o",
                                       str(d / f"s{n}.mcap"), "--json"])]
                if n <= args.memory_up_to:
                    cases.append(("in memory", [sys.executable, "-c", IN_MEMORY,
                                                str(d / f"s{n}.yaml"), str(d / f"m{n}.mcap")]))
                for how, argv in cases:
                    got = measure(argv)
                    if how == "streamed":  # the run must last: no early end
                        summary = json.loads(got.pop("stdout"))
                        if (summary["outcome"], summary["steps"]) != ("timeout", n):
                            print(f"error: the {n}-step scenario ended early: {summary}")
                            return 1
                    key = (how, n)
                    if key not in best or got["wall"] < best[key]["wall"]:
                        best[key] = {**got, "rss_kb": min(got["rss_kb"], best.get(
                            key, got)["rss_kb"])}
                if n <= args.memory_up_to:
                    same = (d / f"s{n}.mcap").read_bytes() == (d / f"m{n}.mcap").read_bytes()
                    if not same:
                        print(f"error: the streamed and in-memory logs of {n} steps differ")
                        return 1
    base = best[("streamed", counts[0])]["rss_kb"]
    print(f"fuzzapf run -o LOG.mcap, {args.planner}, 10 obstacles (best of {args.repeats})")
    print(f"{'steps':>10} {'how':>10} {'peak RSS':>10} {'x first':>8} {'steps/s':>9} "
          f"{'streamed/in-memory steps/s':>27}")
    for n in counts:
        for how in ("streamed", "in memory"):
            r = best.get((how, n))
            if r is None:
                continue
            rate = (n + 1) / r["wall"]
            ratio = ""
            if how == "streamed" and ("in memory", n) in best:
                ratio = f"{((n + 1) / r['wall']) / ((n + 1) / best[('in memory', n)]['wall']):.2f}"
            print(f"{n:>10,} {how:>10} {r['rss_kb'] / 1024:>8.0f} MB "
                  f"{r['rss_kb'] / base:>7.2f}x {rate:>9,.0f} {ratio:>27}")
    top = best[("streamed", counts[-1])]["rss_kb"] / base
    verdict = "meets" if top <= GOAL else "misses"
    same = ("; the logs streamed and in memory are identical byte for byte"
            if any(how == "in memory" for how, _ in best) else "")
    print(f"largest streamed run: {top:.2f}x the smallest's RSS ({verdict} the goal "
          f"<= {GOAL}x){same}")
    return 0 if top <= GOAL else 1


if __name__ == "__main__":
    sys.exit(main())
