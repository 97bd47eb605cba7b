"""Cost of logging: (simulate + write the MCAP log) / (simulate only). Goal: <= 1.5x.

    python benchmarks/log_bench.py [SCENARIO] [--planner NAME] [--repeats N]

Default: the Fig. 6 scenario (fig6_moving) with its own planner, 7 repeats; each figure is
the median over the repeats, after one warm-up run (imports, caches). Exit status 1 when
the ratio is above the goal.
"""

from __future__ import annotations

import argparse
import statistics
import sys
import tempfile
import time
from pathlib import Path

from fuzzapf_cli.engine import simulate
from fuzzapf_cli.log import write_run
from fuzzapf_cli.scenario import load_scenario, resolve_scenario

GOAL = 1.5


def main(argv: list[str] | None = None) -> int:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("scenario", nargs="?", default="fig6_moving")
    ap.add_argument("--planner", default=None, help="default: the scenario's planner.kind")
    ap.add_argument("--repeats", type=int, default=7)
    args = ap.parse_args(argv)

    scn = load_scenario(resolve_scenario(args.scenario))
    planner = args.planner or scn.planner.kind
    with tempfile.TemporaryDirectory() as tmp:
        out = Path(tmp) / "bench.mcap"
        write_run(simulate(scn, planner), out)  # warm-up
        sim_s, log_s, both_s = [], [], []
        for _ in range(args.repeats):
            # Interleaved, so a busy machine slows both sides alike.
            t0 = time.perf_counter()
            run = simulate(scn, planner)
            t1 = time.perf_counter()
            write_run(run, out)
            t2 = time.perf_counter()
            sim_s.append(t1 - t0)
            log_s.append(t2 - t1)
            both_s.append(t2 - t0)
        size = out.stat().st_size
    sim, log, both = (statistics.median(v) for v in (sim_s, log_s, both_s))
    ratio = both / sim
    print(f"scenario {args.scenario}, planner {planner}: {len(run.record)} steps, "
          f"{args.repeats} repeats (median)")
    print(f"  simulate only         {sim * 1e3:8.1f} ms")
    per_step = log / len(run.record) * 1e6
    print(f"  write log             {log * 1e3:8.1f} ms   ({per_step:.0f} µs/step)")
    print(f"  simulate + write log  {both * 1e3:8.1f} ms")
    print(f"  ratio                 {ratio:8.2f} x    (goal <= {GOAL} x)")
    print(f"  log size              {size / 1024:8.1f} KiB")
    return 0 if ratio <= GOAL else 1


if __name__ == "__main__":
    sys.exit(main())
