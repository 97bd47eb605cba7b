"""Streamed runs (engine.simulate(..., sink=), log.LogSink, spill): the same bytes and
metrics as in memory, and memory bounded by the chunk, not by the run's length."""

from __future__ import annotations

import tracemalloc

import numpy as np
import pytest
from hypothesis import given, settings
from hypothesis import strategies as st

from fuzzapf_cli import spill
from fuzzapf_cli.engine import simulate
from fuzzapf_cli.log import LogSink, write_log
from fuzzapf_cli.scenario import load_scenario, parse_scenario, resolve_scenario


def _column(values: np.ndarray, parts: int = 3) -> spill.Column:
    col = spill.Column()
    col.spill_at = 200  # to disk early
    for part in np.array_split(values, parts):
        col.add(part)
    return col


@settings(max_examples=40, deadline=None)
@given(n=st.integers(1, 3000), seed=st.integers(0, 2**32 - 1), ties=st.booleans())
def test_spilled_median_is_numpys_median(n, seed, ties, monkeypatch_read):
    rng = np.random.default_rng(seed)
    a = rng.exponential(size=n) * 10.0 ** rng.integers(-6, 6, n)
    if ties:  # many equal values (a robot at constant speed): one radix bucket
        a = np.round(a, 0)
    col = _column(a)
    mag = a[a > 0]
    want = float(np.median(mag)) if mag.size else None
    assert spill.median_above(col) == want
    col.close()


@pytest.fixture(scope="module")
def monkeypatch_read():
    """Read back in ranges of 128 values so small columns take every path of the on-disk
    selection."""
    old = spill.READ
    spill.READ = 128
    yield
    spill.READ = old


def test_a_spilled_column_leaves_no_file(tmp_path):
    col = spill.Column(tmp_path)
    col.spill_at = 10
    col.add(np.arange(100.0))
    assert not col.in_memory and list(tmp_path.iterdir()) == []  # anonymous
    assert col.read(95, 200).tolist() == [95.0, 96.0, 97.0, 98.0, 99.0]


def test_a_streamed_run_builds_its_bodies_once(monkeypatch):
    """Every chunk's record and the metrics share one build of the obstacles' bodies."""
    from fuzzapf_cli.engine import recorder

    calls = []
    build = recorder._bodies
    monkeypatch.setattr(recorder, "_bodies", lambda scn: calls.append(1) or build(scn))
    scn = load_scenario(resolve_scenario("fig6_moving"))
    chunks = []
    run = simulate(scn, "traditional", sink=chunks.append, chunk=37)
    assert len(chunks) > 3 and len(calls) == 1
    assert run.metrics == simulate(scn, "traditional").metrics


@pytest.mark.parametrize("name,planner", [
    ("fig6_moving", "fuzzy"), ("accelerating_crossing_predicted", "improved"),
    ("diff_drive_swerve_agile", "dwa"), ("u_trap", "traditional"), ("fig5_narrow_channel", "orca"),
])
def test_streamed_log_is_the_in_memory_log_byte_for_byte(tmp_path, name, planner):
    scn = load_scenario(resolve_scenario(name))
    whole = simulate(scn, planner)
    a = write_log(whole, tmp_path / "memory.mcap")
    chunks = []
    sink = LogSink(tmp_path / "streamed.mcap")

    def both(chunk):
        chunks.append(len(chunk))
        sink(chunk)

    run = simulate(scn, planner, sink=both, chunk=37)
    assert run.record is None and run.metrics == whole.metrics
    assert len(chunks) > 1 and max(chunks) <= 37 + 0  # the engine never hands on more
    b = sink.write(run)
    assert a.read_bytes() == b.read_bytes()
    assert sorted(p.name for p in tmp_path.iterdir()) == ["memory.mcap", "streamed.mcap"]


LONG = """
name: long
sim: {{dt: 1.0, max_steps: {steps}}}
robot: {{start: [0, 0], velocity: [1, 0], radius: 0.5, speed: 1.0, max_speed: 1.0}}
goal: {{position: [1.0e9, 0], tolerance: 0.5}}
obstacles:
  - {{position: [0, 12], velocity: [1, 0], radius: 0.5, influence: 3.0}}
  - {{position: [5, -12], velocity: [1, 0], radius: 0.5, influence: 3.0}}
planner: {{kind: traditional}}
"""


def _peak(steps: int) -> int:
    scn = parse_scenario(LONG.format(steps=steps))
    count = [0]

    def sink(chunk):
        count[0] += len(chunk)

    tracemalloc.start()
    run = simulate(scn, sink=sink, chunk=256)
    _, peak = tracemalloc.get_traced_memory()
    tracemalloc.stop()
    assert count[0] == steps + 1 and run.metrics.steps == steps
    return peak


def test_streamed_memory_does_not_grow_with_the_run(monkeypatch):
    """10x the steps, the same peak (in memory the record alone would grow from about
    0.4 MB to 4 MB)."""
    short, long = _peak(2_000), _peak(20_000)
    assert long < 1.1 * short, (short, long)


def test_an_interrupted_stream_hands_on_every_step_and_carries_the_run_so_far(tmp_path):
    scn = parse_scenario(LONG.format(steps=100_000))
    sink = LogSink(tmp_path / "never.mcap")

    def stop(step, _max_steps):
        if step == 1234:
            raise KeyboardInterrupt

    with pytest.raises(KeyboardInterrupt) as info:
        simulate(scn, sink=sink, chunk=100, progress=stop)
    part = info.value.partial_run
    # the progress callback runs after row 1234 is recorded
    assert part.record is None and part.metrics.steps == 1234 and sink.n == 1235
    assert part.metrics.outcome == "interrupted"
    assert part.metrics.reason == "interrupted at t = 1234 s"
    log = sink.write(part, tmp_path / "partial.mcap")
    from fuzzapf_cli.log import read_log

    back = read_log(log)
    assert len(back.record) == 1235 and back.metrics.outcome == "interrupted"
    assert not (tmp_path / "never.mcap").exists()
