"""Cost of logging, against baselines measured in the same run.

    python benchmarks/log_bench.py [SCENARIO] [--planner NAME] [--repeats N]
                                   [--long-repeats M | --no-long] [--base REF]

For SCENARIO (default fig6_moving, with its own planner) and for a 20,000-step scenario with
two obstacles acting throughout (a robot chasing a slightly slower goal between two
escorts), it prints:

* (simulate + write the MCAP log) / (simulate only). Goal: <= 1.5x.
* ours / library: our whole `write_log` against the mcap library alone writing the same
  file (the same schemas, channels, metadata, attachment and the same message bytes, read
  back from our log, with the same writer options: chunk size, zstd, indexes) through its
  public `Writer.add_message`, one call per message. Goal: <= 1.3x.
* ours / container: the same against those pre-encoded messages written through our bulk
  path (`log.container.LogWriter.add_messages`, the one `write_log` uses): what encoding
  the messages (JSON texts, scene, path, YAML) costs on top of the container. Not a goal;
  it shows where the rest of our time goes.

`--base REF` also writes the same run with the log writer of the package as it is at git
revision REF (imported beside this one as `fuzzapf_cli_base`, as `engine_bench.py --base`
does), interleaved with ours and the library's, and prints both ratios (`base -> now`) and
whether the two logs have the same bytes.

Figures are CPU times of this process (`time.process_time`: on a shared machine wall time
would count other processes' work), medians over the repeats (`--best`: the fastest of
them, best-of-N), interleaved so a busy machine slows all sides alike, after one warm-up run
(imports, caches). Exit status 1 when a ratio
is above its goal.
"""

from __future__ import annotations

import argparse
import importlib
import statistics
import sys
import tempfile
import time
from pathlib import Path
from typing import Any

from mcap.reader import make_reader
from mcap.writer import CompressionType, IndexType, Writer

from fuzzapf_cli.engine import Run, simulate
from fuzzapf_cli.log import write_log
from fuzzapf_cli.log.container import new_writer
from fuzzapf_cli.scenario import Scenario, load_scenario, parse_scenario, resolve_scenario

GOAL_RUN = 1.5
GOAL_LIBRARY = 1.3

LONG = """
name: log_bench_long
description: A robot chases a slightly slower goal between two escorts for 20,000 steps.
sim: {dt: 1.0, max_steps: 20000}
robot: {start: [0, 0], velocity: [1.0, 0], radius: 0.5, max_speed: 1.0}
goal: {position: [300, 0], velocity: [0.99, 0], tolerance: 0.5}
obstacles:
  - {name: left, position: [0, 3], velocity: [1.0, 0], radius: 0.5, influence: 5.0}
  - {name: right, position: [0, -3], velocity: [1.0, 0], radius: 0.5, influence: 5.0}
# robust: under the paper reading the raw goal factor (300 units away, squared) lets the
# escorts' repulsion stop the robot within a minute
planner: {kind: fuzzy, reading: robust}
"""


class Recorded:
    """Every record of a finished log, decoded once, to be written again by the library."""

    def __init__(self, path: Path) -> None:
        with path.open("rb") as f:
            reader = make_reader(f)
            summary = reader.get_summary()
            assert summary is not None
            self.header = reader.get_header()
            self.schemas = [summary.schemas[k] for k in sorted(summary.schemas)]
            self.channels = [summary.channels[k] for k in sorted(summary.channels)]
            self.metadata = [(m.name, dict(m.metadata)) for m in reader.iter_metadata()]
            self.attachments = list(reader.iter_attachments())
            # file order, as written (our writer emits them in log-time order already)
            self.messages = [(ch.id, m.log_time, m.data, m.publish_time, m.sequence)
                             for _, ch, m in reader.iter_messages(log_time_order=False)]
        assert all(m[1] == m[3] for m in self.messages)
        self.columns = ([m[0] for m in self.messages], [m[1] for m in self.messages],
                        [m[2] for m in self.messages], [m[4] for m in self.messages])

    def write(self, path: Path, bulk: bool = False) -> None:
        """The mcap library alone: the same file from pre-encoded messages, through
        `Writer.add_message` (bulk: through our `LogWriter.add_messages`)."""
        with path.open("wb") as out:
            writer = (new_writer(out) if bulk else
                      Writer(out, compression=CompressionType.ZSTD, index_types=IndexType.ALL))
            writer.start(profile=self.header.profile, library=self.header.library)
            for s in self.schemas:
                writer.register_schema(name=s.name, encoding=s.encoding, data=s.data)
            for c in self.channels:
                writer.register_channel(topic=c.topic, message_encoding=c.message_encoding,
                                        schema_id=c.schema_id)
            for name, data in self.metadata:
                writer.add_metadata(name, data)
            for a in self.attachments:
                writer.add_attachment(create_time=a.create_time, log_time=a.log_time,
                                      name=a.name, media_type=a.media_type, data=a.data)
            if bulk:  # every publish time is its log time in our logs
                writer.add_messages(*self.columns)
            else:
                add = writer.add_message
                for cid, log_time, data, publish_time, sequence in self.messages:
                    add(cid, log_time, data, publish_time, sequence)
            writer.finish()


def _timed(fn: Any, *args: Any) -> tuple[float, Any]:
    t0 = time.process_time()
    result = fn(*args)
    return time.process_time() - t0, result


def bench(scn: Scenario, planner: str, repeats: int, tmp: Path, *,
          steps: int | None = None, base: Any = None, best: bool = False) -> bool:
    ours_path, lib_path, base_path = tmp / "ours.mcap", tmp / "library.mcap", tmp / "base.mcap"
    bulk_path = tmp / "bulk.mcap"
    run: Run = simulate(scn, planner)
    if steps is not None and len(run.record) != steps + 1:
        raise SystemExit(f"{scn.name} ran {len(run.record) - 1} steps, not {steps} "
                         f"({run.metrics.outcome}): the benchmark's scenario needs updating")
    if steps is not None:
        reach = [ob.influence for ob in scn.obstacles]
        if not (run.record.clearance < reach).all():
            raise SystemExit(f"{scn.name}: an obstacle leaves its influence during the run")
    write_log(run, ours_path)  # warm-up
    recorded = Recorded(ours_path)
    recorded.write(lib_path)
    recorded.write(bulk_path, bulk=True)
    if bulk_path.read_bytes() != lib_path.read_bytes():
        raise SystemExit("the bulk message path wrote other bytes than the library's")
    if base is not None:
        base.log.write_log(run, base_path)  # warm-up
    sim_s, log_s, lib_s, bulk_s, base_s = [], [], [], [], []
    for _ in range(repeats):
        t_sim, run = _timed(simulate, scn, planner)
        if base is not None:
            base_s.append(_timed(base.log.write_log, run, base_path)[0])
        t_log, _ = _timed(write_log, run, ours_path)
        t_lib, _ = _timed(recorded.write, lib_path)
        bulk_s.append(_timed(recorded.write, bulk_path, True)[0])
        sim_s.append(t_sim)
        log_s.append(t_log)
        lib_s.append(t_lib)
    stat = min if best else statistics.median
    sim, log, lib, bulk = (stat(v) for v in (sim_s, log_s, lib_s, bulk_s))
    n, msgs = len(run.record), len(recorded.messages)
    run_ratio, lib_ratio = (sim + log) / sim, log / lib
    print(f"scenario {scn.name}, planner {planner}: {n} steps, {msgs} messages, "
          f"{repeats} repeats ({'best' if best else 'median'})")
    print(f"  simulate only            {sim * 1e3:9.1f} ms")
    print(f"  write log (ours)         {log * 1e3:9.1f} ms   ({log / n * 1e6:.1f} µs/step, "
          f"{log / msgs * 1e6:.1f} µs/message)")
    print(f"  mcap library alone       {lib * 1e3:9.1f} ms   ({lib / msgs * 1e6:.1f} µs/message)")
    print(f"  container alone (bulk)   {bulk * 1e3:9.1f} ms   ({bulk / msgs * 1e6:.1f} µs/message)")
    print(f"  (simulate + log) / sim   {run_ratio:9.2f} x    (goal <= {GOAL_RUN} x)")
    print(f"  ours / library           {lib_ratio:9.2f} x    (goal <= {GOAL_LIBRARY} x)")
    print(f"  ours / container         {log / bulk:9.2f} x    (encoding on top of the container)")
    if base is not None:
        old = stat(base_s)
        same = base_path.read_bytes() == ours_path.read_bytes()
        print(f"  write log (base)         {old * 1e3:9.1f} ms   ours / library: base "
              f"{old / lib:.2f} x -> now {lib_ratio:.2f} x; log bytes "
              f"{'identical' if same else 'DIFFER'}")
    print(f"  log size                 {ours_path.stat().st_size / 1024:9.1f} KiB "
          f"(library's: {lib_path.stat().st_size / 1024:.1f} KiB)")
    return run_ratio <= GOAL_RUN and lib_ratio <= GOAL_LIBRARY


def main(argv: list[str] | None = None) -> int:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("scenario", nargs="?", default="fig6_moving")
    ap.add_argument("--planner", default=None, help="default: the scenario's planner.kind")
    ap.add_argument("--repeats", type=int, default=7)
    ap.add_argument("--long-repeats", type=int, default=3)
    ap.add_argument("--no-long", action="store_true", help="skip the 20,000-step scenario")
    ap.add_argument("--base", metavar="REF", help="also write the logs with the package at REF")
    ap.add_argument("--best", action="store_true", help="the fastest repeat, not the median")
    args = ap.parse_args(argv)

    scn = load_scenario(resolve_scenario(args.scenario))
    ok = True
    with tempfile.TemporaryDirectory() as tmp, tempfile.TemporaryDirectory() as src:
        base = None
        if args.base:
            from engine_bench import base_package

            base = base_package(args.base, src)
            base.log = importlib.import_module("fuzzapf_cli_base.log")
        ok &= bench(scn, args.planner or scn.planner.kind, args.repeats, Path(tmp), base=base,
                    best=args.best)
        if not args.no_long:
            print()
            long = parse_scenario(LONG, "log_bench_long")
            ok &= bench(long, long.planner.kind, args.long_repeats, Path(tmp),
                        steps=long.sim.max_steps, base=base, best=args.best)
    return 0 if ok else 1


if __name__ == "__main__":
    sys.exit(main())
