"""MCAP logs (fuzzapf_cli/log/) and golden per-step records (tests/golden/).

Golden files are regenerated with `python tests/golden/regenerate.py` after an intended
change of the model; see that script and the README's "Golden-log tests".
"""

from __future__ import annotations

import dataclasses
import importlib.util
import json
import math
from collections.abc import Callable
from functools import cache
from pathlib import Path
from typing import Any

import jsonschema
import numpy as np
import pytest
from hypothesis import given, settings
from hypothesis import strategies as st
from mcap.reader import make_reader
from mcap.writer import Writer

from fuzzapf_cli import __version__
from fuzzapf_cli import log as fzlog
from fuzzapf_cli.engine import Record, Run, simulate
from fuzzapf_cli.log import (
    CHANNELS,
    FIELD_TOPICS,
    PLANNER_TOPIC,
    LogError,
    read_log,
    summarize_log,
    write_run,
)
from fuzzapf_cli.log.diff import ATOL as ATOL_DEFAULT
from fuzzapf_cli.log.diff import RTOL as RTOL_DEFAULT
from fuzzapf_cli.log.diff import compare_runs
from fuzzapf_cli.scenario import (
    ScenarioError,
    bundled_scenarios,
    load_scenario,
    parse_scenario,
    resolve_scenario,
)

GOLDEN_DIR = Path(__file__).parent / "golden"
RTOL, ATOL = RTOL_DEFAULT, ATOL_DEFAULT  # the same defaults as `fuzzapf diff`


def _load_regenerate() -> Any:
    spec = importlib.util.spec_from_file_location("golden_regenerate",
                                                  GOLDEN_DIR / "regenerate.py")
    assert spec and spec.loader
    mod = importlib.util.module_from_spec(spec)
    spec.loader.exec_module(mod)
    return mod


golden = _load_regenerate()


@cache
def _run(name: str, planner: str | None = None) -> Run:
    return simulate(load_scenario(resolve_scenario(name)), planner)


NO_OBSTACLES = """
name: open_field
sim: {dt: 0.5, max_steps: 200}
robot: {start: [0, 0], velocity: [1, 0]}
goal: {position: [10, 5]}
"""


@pytest.fixture(scope="module")
def runs() -> dict[str, Run]:
    return {
        "static": _run("fig4_goal_near_obstacle", "fuzzy"),
        "moving": _run("fig6_moving", "fuzzy"),
        "no_obstacles": simulate(parse_scenario(NO_OBSTACLES), "improved"),
    }


@pytest.fixture(scope="module")
def logs(runs: dict[str, Run], tmp_path_factory: pytest.TempPathFactory) -> dict[str, Path]:
    d = tmp_path_factory.mktemp("logs")
    return {key: write_run(run, d / f"{key}.mcap") for key, run in runs.items()}


def _messages(path: Path) -> list[tuple[str, str, bytes, bytes, int, int]]:
    """(topic, schema name, schema data, message data, log_time, sequence) in log order."""
    with path.open("rb") as f:
        return [(ch.topic, sc.name, sc.data, m.data, m.log_time, m.sequence)
                for sc, ch, m in make_reader(f).iter_messages()]


# --------------------------------------------------------------------------- round trip


def test_every_record_field_has_a_topic() -> None:
    # A field the lead adds to Record must get a place in the log (and in its schema).
    assert set(Record.FIELDS) - set(FIELD_TOPICS) == set(), "add it to log.FIELD_TOPICS"
    assert set(FIELD_TOPICS) - set(Record.FIELDS) == set(), "stale entry in FIELD_TOPICS"


@pytest.mark.parametrize("key", ["static", "moving", "no_obstacles"])
def test_round_trip_gives_the_engines_arrays(key: str, runs: dict[str, Run],
                                             logs: dict[str, Path]) -> None:
    run, logged = runs[key], read_log(logs[key])
    want, got = run.record.arrays(), logged.record.arrays()
    assert list(got) == [f for f in Record.FIELDS if f not in Record.PER_RUN or f in want]
    assert logged.source.missing_fields == ()
    for name in got:
        assert got[name].dtype == np.float64, name
        assert got[name].shape == want[name].shape, name
        assert np.array_equal(got[name], want[name]), name  # exact: repr round-trips
    assert logged.metrics == run.metrics
    assert logged.source.path == logs[key]
    assert logged.source.scenario_name == run.scenario.name
    assert logged.planner == run.planner
    assert logged.source.tool_version == __version__
    assert logged.scenario == run.scenario  # the logged YAML reproduces the run


@pytest.mark.parametrize("planner", ["traditional", "improved", "fuzzy", "orca", "dwa"])
@pytest.mark.parametrize("scenario", [NO_OBSTACLES, NO_OBSTACLES + """
obstacles:
  - {position: [4, 1], velocity: [0, 0.2]}
  - {position: [7, 4], radius: 0.8}
"""], ids=["0", "2"])
def test_read_log_gives_every_array_in_the_engines_shape(planner: str, scenario: str,
                                                         tmp_path: Path) -> None:
    """Every planner's record, Record fields and its own channels, with 0 obstacles too:
    read back with the engine's shapes and dtypes and values, the log as its source."""
    if planner == "orca":
        pytest.importorskip("pyrvo")
    run = simulate(parse_scenario(scenario), planner)
    back = read_log(write_run(run, tmp_path / "run.mcap"))
    want = {**run.record.arrays(), **run.record.channels}
    got = {**back.record.arrays(), **back.record.channels}
    assert list(got) == list(want)
    for name, a in want.items():
        assert got[name].shape == a.shape and got[name].dtype == a.dtype, name
        np.testing.assert_array_equal(got[name], a, err_msg=name)
    assert back.source is not None and back.source.path == tmp_path / "run.mcap"
    assert run.source is None and back.metrics == run.metrics


def test_planner_channels_declare_the_log_layout() -> None:
    """A channel a planner declares names where the log puts it: a Record field's topic and
    key are the log layout's (FIELD_TOPICS), a planner's own channels go on /planner."""
    from fuzzapf_cli.planners import planner_class, planner_names

    for name in planner_names():
        for c in planner_class(name).channels:
            if c.name in Record.FIELDS:
                assert FIELD_TOPICS[c.name][:2] == (c.topic, c.json_key), (name, c.name)
            else:
                assert c.topic == PLANNER_TOPIC, (name, c.name)


def test_moving_scenario_really_moves(runs: dict[str, Run]) -> None:
    obs = runs["moving"].record.obstacles
    assert not np.array_equal(obs[0], obs[-1])
    assert np.array_equal(runs["static"].record.obstacles[0], runs["static"].record.obstacles[-1])


def test_metadata_and_attachment(runs: dict[str, Run], logs: dict[str, Path]) -> None:
    run = runs["moving"]
    with logs["moving"].open("rb") as f:
        reader = make_reader(f)
        header = reader.get_header()
        meta = {m.name: m.metadata for m in reader.iter_metadata()}
        attachments = list(reader.iter_attachments())
    assert header.library == f"fuzzapf {__version__}"  # no mcap version string
    ours = meta["fuzzapf"]
    assert ours["scenario"] == "fig6_moving"
    assert ours["planner"] == "fuzzy"
    assert ours["tool_version"] == __version__
    assert ours["outcome"] == run.metrics.outcome
    assert ours["format"] == fzlog.FORMAT
    assert int(ours["steps"]) == run.metrics.steps
    [att] = attachments
    assert att.name == "scenario.yaml" and att.media_type == "application/yaml"
    assert (att.create_time, att.log_time) == (0, 0)  # no wall clock
    assert att.data.decode() == meta["scenario"]["yaml"]
    assert parse_scenario(att.data.decode()) == run.scenario


# --------------------------------------------------------------------------- determinism


def test_reruns_are_byte_identical(tmp_path: Path) -> None:
    scn = load_scenario(resolve_scenario("fig6_moving"))
    a = write_run(simulate(scn, "fuzzy"), tmp_path / "a.mcap")
    b = write_run(simulate(scn, "fuzzy"), tmp_path / "sub" / "b.mcap")  # creates the folder
    assert a.read_bytes() == b.read_bytes()


def test_block_size_does_not_change_the_bytes(runs: dict[str, Run], tmp_path: Path,
                                              monkeypatch: pytest.MonkeyPatch) -> None:
    # Long runs are converted to text in blocks of steps; the blocks must not show.
    a = write_run(runs["static"], tmp_path / "a.mcap")
    monkeypatch.setattr(fzlog.writer, "BLOCK", 7)
    b = write_run(runs["static"], tmp_path / "b.mcap")
    assert a.read_bytes() == b.read_bytes()


def test_times_are_the_simulation_clock(runs: dict[str, Run], logs: dict[str, Path]) -> None:
    run = runs["no_obstacles"]  # dt = 0.5: fractional seconds
    ns = {round(t * 1e9) for t in run.record.t}
    for topic, _, _, data, log_time, seq in _messages(logs["no_obstacles"]):
        assert log_time in ns
        if topic == "/state":
            assert log_time == round(run.record.t[seq] * 1e9)
            assert json.loads(data)["t"] == run.record.t[seq]
        if topic == "/robot/pose":
            ts = json.loads(data)["timestamp"]
            assert ts["sec"] * 10**9 + ts["nsec"] == log_time


# --------------------------------------------------------------------------- atomicity


def _failing_add_message(monkeypatch: pytest.MonkeyPatch, after: int) -> None:
    """The disk fails after `after` messages, written one by one or in bulk."""
    from fuzzapf_cli.log.container import LogWriter

    real, real_bulk = Writer.add_message, LogWriter.add_messages
    calls = {"n": 0}

    def add_message(self: Writer, *args: Any, **kwargs: Any) -> None:
        calls["n"] += 1
        if calls["n"] > after:
            raise RuntimeError("disk on fire")
        real(self, *args, **kwargs)

    def add_messages(self: LogWriter, *columns: Any) -> None:
        room = max(0, after - calls["n"])
        real_bulk(self, *(c[:room] for c in columns))
        calls["n"] += len(columns[2])
        if calls["n"] > after:
            raise RuntimeError("disk on fire")

    monkeypatch.setattr(Writer, "add_message", add_message)
    monkeypatch.setattr(LogWriter, "add_messages", add_messages)


def test_failed_write_leaves_nothing(runs: dict[str, Run], tmp_path: Path,
                                     monkeypatch: pytest.MonkeyPatch) -> None:
    _failing_add_message(monkeypatch, after=100)
    target = tmp_path / "out" / "run.mcap"
    with pytest.raises(RuntimeError, match="disk on fire"):
        write_run(runs["static"], target)
    assert not target.exists()
    assert list(target.parent.iterdir()) == []  # no temp file either


def test_failed_write_keeps_the_old_log(runs: dict[str, Run], tmp_path: Path,
                                        monkeypatch: pytest.MonkeyPatch) -> None:
    target = write_run(runs["static"], tmp_path / "run.mcap")
    before = target.read_bytes()
    _failing_add_message(monkeypatch, after=10)
    with pytest.raises(RuntimeError):
        write_run(runs["moving"], target)
    assert target.read_bytes() == before
    assert sorted(p.name for p in tmp_path.iterdir()) == ["run.mcap"]


def test_interrupt_leaves_no_temp_file(runs: dict[str, Run], tmp_path: Path,
                                       monkeypatch: pytest.MonkeyPatch) -> None:
    def interrupted(*args: Any, **kwargs: Any) -> None:
        raise KeyboardInterrupt

    monkeypatch.setattr(Writer, "finish", interrupted)
    with pytest.raises(KeyboardInterrupt):
        write_run(runs["static"], tmp_path / "run.mcap")
    assert list(tmp_path.iterdir()) == []


def test_non_finite_record_is_refused_before_writing(runs: dict[str, Run],
                                                     tmp_path: Path) -> None:
    run = runs["static"]
    arrays = {k: v.copy() for k, v in run.record.arrays().items()}
    arrays["eta"][7, 0] = math.nan
    bad = Run(run.scenario, run.planner, Record(**arrays), run.metrics)
    with pytest.raises(ValueError, match=r"Record\.eta is not finite at step 7"):
        write_run(bad, tmp_path / "bad.mcap")
    assert list(tmp_path.iterdir()) == []


# --------------------------------------------------------------------------- content


@cache
def _validator(schema_data: bytes) -> jsonschema.protocols.Validator:
    schema = json.loads(schema_data)
    cls = jsonschema.validators.validator_for(schema, default=jsonschema.Draft202012Validator)
    cls.check_schema(schema)
    return cls(schema)


@pytest.mark.parametrize("key", ["static", "no_obstacles"])
def test_every_message_matches_its_schema(key: str, logs: dict[str, Path]) -> None:
    seen = set()
    for topic, schema_name, schema_data, data, _, _ in _messages(logs[key]):
        seen.add(topic)
        assert schema_name == CHANNELS[topic][0]
        text = data.decode()
        msg = json.loads(text)
        errors = sorted(_validator(schema_data).iter_errors(msg), key=str)
        assert not errors, f"{topic}: {errors[0].message} at {list(errors[0].absolute_path)}"
        # Canonical JSON: sorted keys, no spaces (the hand-built templates must agree).
        assert text == json.dumps(msg, sort_keys=True, separators=(",", ":")), topic
    assert seen == set(CHANNELS) - {PLANNER_TOPIC}  # /planner: planners with own channels


#: Keys a message may lack: the potentials of a planner that has none; the heading of a
#: robot without one; the forces and gains of a planner that commands a velocity (orca, dwa).
OPTIONAL_KEYS = {"fuzzapf.Forces": {"u_att", "u_rep_sum", "att", "rep", "rep_sum"},
                 "fuzzapf.Fuzzy": {"eta", "k_v_rep", "d", "theta", "dv"},
                 "fuzzapf.State": {"heading"}}


def test_shipped_schemas() -> None:
    for topic, (name, _) in CHANNELS.items():
        schema = json.loads(fzlog.schema_bytes(topic))
        assert schema["title"] == name
        if name.startswith("fuzzapf."):
            jsonschema.Draft202012Validator.check_schema(schema)
            # /planner carries whatever channels a planner declares
            assert (schema["additionalProperties"] is False) == (name != "fuzzapf.Planner")
            optional = OPTIONAL_KEYS.get(name, set())
            assert set(schema["required"]) == set(schema["properties"]) - optional
    shared = Path(__file__).parents[2] / "shared" / "foxglove-jsonschema"
    pkg = Path(fzlog.__file__).parents[1] / "schemas" / "foxglove"
    assert (pkg / "LICENSE").is_file()
    if shared.is_dir():  # copied unchanged; Grid.json is written here (its README says so)
        for f in pkg.glob("*.json"):
            if f.name != "Grid.json":
                assert f.read_bytes() == (shared / f.name).read_bytes(), f.name
    grid = json.loads((pkg / "Grid.json").read_bytes())
    jsonschema.Draft202012Validator.check_schema(grid)
    assert grid["title"] == "foxglove.Grid"


def test_plot_paths_address_numbers(runs: dict[str, Run], logs: dict[str, Path]) -> None:
    run = runs["moving"]
    by_topic: dict[str, list[dict[str, Any]]] = {}
    for topic, _, _, data, _, _ in _messages(logs["moving"]):
        by_topic.setdefault(topic, []).append(json.loads(data))
    i = 42
    assert by_topic["/forces"][i]["total"]["x"] == run.record.f_total[i, 0]  # /forces.total.x
    assert by_topic["/fuzzy"][i]["eta"][0] == run.record.eta[i, 0]  # /fuzzy.eta[0]
    assert by_topic["/state"][i]["clearance"][0] == run.record.clearance[i, 0]
    rep_sum = by_topic["/forces"][i]["rep_sum"]
    assert rep_sum["x"] == pytest.approx(run.record.f_rep[i, :, 0].sum())
    [summary] = by_topic["/summary"]
    assert summary["metrics"] == run.metrics.to_dict()


def test_scene_content(runs: dict[str, Run], logs: dict[str, Path]) -> None:
    run = runs["moving"]
    scenes = [json.loads(d) for t, _, _, d, _, _ in _messages(logs["moving"]) if t == "/scene"]
    assert len(scenes) == len(run.record)
    ids = [e["id"] for e in scenes[0]["entities"]]
    assert ids == ["robot", "goal", "obstacle/0", "obstacle/1", "obstacle/2", "forces"]
    last = {e["id"]: e for e in scenes[-1]["entities"]}
    assert {e["frame_id"] for e in last.values()} == {fzlog.FRAME}
    pos = last["robot"]["cylinders"][0]["pose"]["position"]
    assert (pos["x"], pos["y"]) == tuple(run.record.robot[-1])
    body = last["obstacle/1"]["cylinders"][1]
    assert body["size"]["x"] == 2 * run.scenario.obstacles[1].radius
    assert body["pose"]["position"]["x"] == run.record.obstacles[-1, 1, 0]
    influence = last["obstacle/1"]["cylinders"][0]
    assert influence["color"]["a"] < 0.5  # translucent
    ob = run.scenario.obstacles[1]
    assert influence["size"]["x"] == 2 * (ob.radius + ob.influence)
    scale, max_len = fzlog.force_arrow_scale(run)
    rec = run.record
    forces = (rec.f_att[-1], rec.f_rep[-1].sum(axis=0), rec.f_total[-1])
    for arrow, f in zip(last["forces"]["arrows"], forces, strict=True):
        length = arrow["shaft_length"] + arrow["head_length"]
        assert length == pytest.approx(min(math.hypot(*f) * scale, max_len), abs=1e-5)
        assert arrow["shaft_length"] >= 0.0
        q = arrow["pose"]["orientation"]
        yaw = 2 * math.atan2(q["z"], q["w"])
        assert math.cos(yaw - math.atan2(f[1], f[0])) == pytest.approx(1.0, abs=1e-6)


def test_path_topic_is_decimated(runs: dict[str, Run], logs: dict[str, Path]) -> None:
    run = runs["moving"]
    n = len(run.record)
    paths = [(seq, json.loads(d)) for t, _, _, d, _, seq in _messages(logs["moving"])
             if t == "/robot/path"]
    assert len(paths) <= n / 10 + 2  # far fewer than steps
    assert paths[-1][0] == n - 1  # the last step has the whole trail
    for _, p in paths:
        assert len(p["poses"]) <= fzlog.PATH_MAX_POSES + 1
    end = paths[-1][1]["poses"][-1]["position"]
    assert (end["x"], end["y"]) == tuple(run.record.robot[-1])
    start = paths[-1][1]["poses"][0]["position"]
    assert (start["x"], start["y"]) == tuple(run.record.robot[0])


def test_path_steps_bounds() -> None:
    for n in (1, 2, 9, 11, 571, 2001, 100_001):
        steps, stride = fzlog.path_steps(n)
        assert steps[0] == 0 and steps[-1] == n - 1
        assert len(steps) <= max(fzlog.PATH_MESSAGES, n / fzlog.PATH_MIN_EVERY) + 2
        assert math.ceil(n / stride) <= fzlog.PATH_MAX_POSES


# --------------------------------------------------------------------------- inspect


def test_summarize_log(runs: dict[str, Run], logs: dict[str, Path]) -> None:
    run = runs["moving"]
    s = summarize_log(logs["moving"])
    assert set(s) == {"path", "scenario", "planner", "outcome", "metrics", "topics",
                      "tool_version", "start_time", "end_time", "fuzzapf_log", "library",
                      "note"}
    assert s["fuzzapf_log"] is True and s["note"] is None
    assert s["path"] == str(logs["moving"])
    assert (s["scenario"], s["planner"], s["outcome"]) == ("fig6_moving", "fuzzy",
                                                           run.metrics.outcome)
    assert s["metrics"] == run.metrics.to_dict()
    assert s["tool_version"] == __version__
    assert s["start_time"] == 0.0 and s["end_time"] == run.metrics.sim_time
    assert list(s["topics"]) == [t for t in CHANNELS if t != PLANNER_TOPIC]
    n = len(run.record)
    for topic in ("/scene", "/tf", "/robot/pose", "/state", "/forces", "/fuzzy"):
        assert s["topics"][topic]["messages"] == n
    assert s["topics"]["/summary"] == {"messages": 1, "schema": "fuzzapf.Summary"}
    assert s["topics"]["/scene"]["schema"] == "foxglove.SceneUpdate"
    json.dumps(s, allow_nan=False)  # `inspect --json` prints it as is
    assert read_log(logs["moving"]).source.topics["/scene"] == {"message_count": n,
                                                         "schema": "foxglove.SceneUpdate"}


# --------------------------------------------------------------------------- bad files

READERS: list[Callable[[Path], object]] = [read_log, summarize_log]


@pytest.mark.parametrize("reader", READERS, ids=["read_log", "summarize_log"])
def test_missing_file(reader: Callable[[Path], object], tmp_path: Path) -> None:
    p = tmp_path / "nope.mcap"
    with pytest.raises(LogError, match="no such file") as err:
        reader(p)
    assert str(p) in str(err.value)


@pytest.mark.parametrize("reader", READERS, ids=["read_log", "summarize_log"])
def test_directory(reader: Callable[[Path], object], tmp_path: Path) -> None:
    with pytest.raises(LogError, match="is a directory"):
        reader(tmp_path)


@pytest.mark.parametrize("reader", READERS, ids=["read_log", "summarize_log"])
@pytest.mark.parametrize("content", [b"name: not a log\n", b"", b"\x89MCAP"])
def test_not_mcap(reader: Callable[[Path], object], content: bytes, tmp_path: Path) -> None:
    p = tmp_path / "scenario.yaml"
    p.write_bytes(content)
    with pytest.raises(LogError, match="not an MCAP file") as err:
        reader(p)
    assert str(p) in str(err.value)


@pytest.mark.parametrize("reader", READERS, ids=["read_log", "summarize_log"])
def test_truncated(reader: Callable[[Path], object], logs: dict[str, Path],
                   tmp_path: Path) -> None:
    data = logs["static"].read_bytes()
    p = tmp_path / "cut.mcap"
    p.write_bytes(data[: len(data) // 2])
    with pytest.raises(LogError, match="truncated") as err:
        reader(p)
    assert str(p) in str(err.value)


def test_corrupt_chunk(logs: dict[str, Path], tmp_path: Path) -> None:
    with logs["static"].open("rb") as f:
        chunk = make_reader(f).get_summary().chunk_indexes[0]
    data = bytearray(logs["static"].read_bytes())
    mid = chunk.chunk_start_offset + chunk.chunk_length // 2
    data[mid:mid + 64] = bytes(64)  # zero a stretch inside the compressed messages
    p = tmp_path / "corrupt.mcap"
    p.write_bytes(bytes(data))
    with pytest.raises(LogError, match="corrupt") as err:
        read_log(p)
    assert str(p) in str(err.value)


def test_foreign_mcap(tmp_path: Path) -> None:
    p = tmp_path / "other.mcap"
    with p.open("wb") as f:
        w = Writer(f)
        w.start(library="someone else")
        sid = w.register_schema("x", "jsonschema", b"{}")
        cid = w.register_channel("/x", "json", sid)
        w.add_message(cid, 5, b"{}", 5)
        w.finish()
    with pytest.raises(LogError, match="not a fuzzapf log"):
        read_log(p)
    s = summarize_log(p)  # inspect still lists what is there
    assert s["scenario"] is None and s["metrics"] is None
    assert s["topics"] == {"/x": {"messages": 1, "schema": "x"}}


# --------------------------------------------------------------------------- golden


def golden_failure(meta: dict[str, Any], want: dict[str, np.ndarray], run: Run,
                   tmp_dir: Path | None = None) -> str | None:
    """Through the log: write `run` as MCAP, read it back and compare it with the golden
    record using `fuzzapf diff`'s comparison (log.diff.compare_runs)."""
    import tempfile

    with tempfile.TemporaryDirectory(dir=tmp_dir) as d:
        logged = read_log(write_run(run, Path(d) / "run.mcap"))
    got = logged.record.arrays()
    result = compare_runs(want, got, (str(meta["outcome"]), logged.metrics.outcome),
                          rtol=RTOL, atol=ATOL, names=("golden", "now"))
    if result.same:
        return None
    problems = list(result.problems)
    if meta.get("scenario_sha256") != golden.scenario_hash(run.scenario):
        problems.append("note: the scenario itself changed since the golden file was written")
    return "; ".join(problems)


# every planner that runs the scenario (its expect is null where it refuses it: orca on
# maps), and the escape variants its expect: names
GOLDEN_CASES = [(s, p) for s, f in bundled_scenarios().items()
                for p in golden.golden_planners(load_scenario(f))]


@pytest.mark.parametrize(("scenario", "planner"), GOLDEN_CASES,
                         ids=[f"{s}-{p}" for s, p in GOLDEN_CASES])
def test_golden(scenario: str, planner: str) -> None:
    path = golden.golden_path(scenario, planner)
    assert path.exists(), f"no golden file {path.name}; run `{golden.COMMAND}`"
    meta, want = golden.load(path)
    failure = golden_failure(meta, want, _run(scenario, planner))
    assert failure is None, (
        f"{scenario}/{planner}: {failure}.\nIf this change of the model is intended, "
        f"regenerate the golden files with `{golden.COMMAND}` and commit them with it.")


def test_golden_comparison_reports_first_step_and_field() -> None:
    run = _run("head_on", "fuzzy")
    want = {k: v.copy() for k, v in run.record.arrays().items()}
    meta = golden.meta_of(run)
    assert golden_failure(meta, want, run) is None
    want["theta"][12, 0] *= 1 + 1e-6
    want["robot"][30, 1] += 1.0
    msg = golden_failure(meta, want, run)
    assert msg is not None and "step 12" in msg and "theta[0]" in msg
    want["theta"][12, 0] = run.record.theta[12, 0] * (1 + 1e-11)  # within tolerance
    msg = golden_failure(meta, want, run)
    assert msg is not None and "step 30" in msg and "robot[1]" in msg
    short = {k: v[:20] for k, v in run.record.arrays().items()}
    msg = golden_failure(meta, short, run)
    assert msg is not None and "step counts differ: golden 19 steps" in msg
    assert "topic /state" in golden_failure(meta, {**want, "robot": want["robot"] + 1}, run)


def test_no_stale_golden_files_and_small_total() -> None:
    wanted = {golden.golden_path(s, p).name for s, p in GOLDEN_CASES}
    present = {p.name for p in GOLDEN_DIR.glob("*.npz")}
    assert present - wanted == set(), f"stale golden files; run `{golden.COMMAND}`"
    # five planners (orca and dwa added 0.34 MB) on every bundled scenario, and the escape
    # variants expect: names (0.33 MB for u_trap, local_minimum and dead_end_map)
    assert sum(p.stat().st_size for p in GOLDEN_DIR.glob("*.npz")) < 3_000_000


def _foreign_log(path: Path, fmt: str, summary: bytes) -> Path:
    """A valid MCAP with a 'fuzzapf' metadata record and a /summary of our choosing."""
    with path.open("wb") as f:
        w = Writer(f)
        w.start()
        w.add_metadata("fuzzapf", {"format": fmt, "scenario": "a", "planner": "fuzzy"})
        sid = w.register_schema(name="fuzzapf.Summary", encoding="jsonschema", data=b"{}")
        cid = w.register_channel(topic="/summary", message_encoding="json", schema_id=sid)
        w.add_message(cid, log_time=0, data=summary, publish_time=0)
        w.finish()
    return path


def test_another_tools_summary_is_not_taken_for_ours(tmp_path: Path) -> None:
    """/summary whose metrics are not a mapping: inspect shows no metrics (it used to crash
    with AttributeError, exit 1); JSON that is not JSON is a LogError."""
    info = summarize_log(_foreign_log(tmp_path / "a.mcap", "x", b'{"metrics": 5}'))
    assert info["metrics"] is None and info["outcome"] is None
    with pytest.raises(LogError, match="not JSON"):
        summarize_log(_foreign_log(tmp_path / "b.mcap", "x", b"{nope"))


def test_read_log_names_a_foreign_format(tmp_path: Path) -> None:
    with pytest.raises(LogError, match="says format 'x'"):
        read_log(_foreign_log(tmp_path / "a.mcap", "x", b"{}"))


def test_inspect_ignores_other_tools_summaries(tmp_path: Path) -> None:
    """Without our metadata record /summary is not read (it may be binary); with it, metric
    values of the wrong type are dropped rather than crash the report."""
    path = tmp_path / "bin.mcap"
    with path.open("wb") as f:
        w = Writer(f)
        w.start()
        sid = w.register_schema(name="x.Summary", encoding="protobuf", data=b"\x00")
        cid = w.register_channel(topic="/summary", message_encoding="protobuf", schema_id=sid)
        w.add_message(cid, log_time=0, data=b"\x08\x96\x01", publish_time=0)
        w.finish()
    assert summarize_log(path)["metrics"] is None
    odd = _foreign_log(tmp_path / "odd.mcap", "x", b'{"metrics": {"steps": "many", '
                       b'"outcome": 3, "path_length": 2.5}}')
    assert summarize_log(odd)["metrics"] == {"path_length": 2.5}


# Float texts: the fast converter must write exactly what json.dumps (float.__repr__) writes,
# or logs would change bytes with the converter and the reader's round trip could break.
_EDGES = [0.0, -0.0, 1e-4, np.nextafter(1e-4, 0.0), -np.nextafter(1e-4, 0.0), 5e-324, 1e16,
          np.nextafter(1e16, 0.0), 1e15, 2.0**53, 1.7976931348623157e308, 0.1, 1e-17,
          1e-5, -1e-5, np.nextafter(1e-5, 0.0), 1e-9, np.nextafter(1e-9, 0.0), 1.5e-7, 1e-6,
          -2.5e-8, 1.2345e-5]


@given(st.lists(st.floats(allow_nan=False, allow_infinity=False), max_size=50))
@settings(max_examples=300, deadline=None)
def test_float_texts_are_python_reprs(values: list[float]) -> None:
    from fuzzapf_cli.log.serializer import float_texts

    values = values + _EDGES
    texts = float_texts(np.array(values, dtype=np.float64))
    assert texts == [repr(float(v)).encode() for v in values]
    assert [float(t) for t in texts] == values  # and they round-trip


def test_float_texts_of_random_bits() -> None:
    from fuzzapf_cli.log.serializer import float_texts

    rng = np.random.default_rng(7)
    bits = rng.integers(0, 2**64 - 1, 200_000, dtype=np.uint64, endpoint=True)
    values = bits.view(np.float64)
    values = values[np.isfinite(values)]
    scaled = rng.normal(size=100_000) * 10.0 ** rng.integers(-25, 25, 100_000)
    for v in (values, scaled):
        assert float_texts(v) == [repr(x).encode() for x in v.tolist()]


_JSONISH = st.recursive(
    st.none() | st.booleans() | st.integers() | st.floats() | st.text(max_size=120),
    lambda inner: st.lists(inner, max_size=4) | st.dictionaries(st.text(max_size=8), inner,
                                                                max_size=4),
    max_leaves=30)


@given(_JSONISH)
@settings(max_examples=300, deadline=None)
def test_yaml_text_is_pyyamls(data: Any) -> None:
    """The scenario YAML of a log: the fast dumper writes PyYAML's exact text."""
    import yaml

    from fuzzapf_cli.log.serializer import yaml_text

    dumper = getattr(yaml, "CSafeDumper", yaml.SafeDumper)
    assert yaml_text(data) == yaml.dump(data, Dumper=dumper, sort_keys=False,
                                        allow_unicode=True, width=100)


def test_yaml_text_of_every_bundled_scenario_is_pyyamls() -> None:
    import yaml

    from fuzzapf_cli.log.serializer import yaml_text

    dumper = getattr(yaml, "CSafeDumper", yaml.SafeDumper)
    for name in bundled_scenarios():
        data = load_scenario(resolve_scenario(name)).model_dump(mode="json")
        assert yaml_text(data) == yaml.dump(data, Dumper=dumper, sort_keys=False,
                                            allow_unicode=True, width=100), name


def test_numbers_share_texts_of_constant_and_equal_columns() -> None:
    """A column constant over the block is converted once and columns equal bit for bit
    share texts; -0.0 and 0.0 stay apart (their texts differ)."""
    from fuzzapf_cli.log.serializer import Numbers

    rng = np.random.default_rng(3)
    rows = 50
    varying = rng.normal(size=rows) * 1e-5
    cols = [varying, np.full(rows, 2.5), varying.copy(), np.zeros(rows),
            np.where(np.arange(rows) % 2 == 0, 0.0, -0.0), np.full(rows, -0.0),
            rng.normal(size=rows)]
    numbers = Numbers()
    keys = [numbers.add(c) for c in cols]
    for lo, hi in ((0, rows), (10, 11), (5, 5), (0, 30)):
        numbers.block(lo, hi)
        for key, c in zip(keys, cols, strict=True):
            assert numbers.text(key) == [repr(x).encode() for x in c[lo:hi].tolist()]


def _foreign_mcap(path: Path) -> Path:
    from mcap.writer import Writer

    with path.open("wb") as f:
        w = Writer(f)
        w.start(profile="ros2", library="other-writer 1.0")
        sid = w.register_schema(name="geometry_msgs/Pose", encoding="jsonschema", data=b"{}")
        cid = w.register_channel(topic="/pose", message_encoding="json", schema_id=sid)
        for i in range(3):
            w.add_message(channel_id=cid, log_time=i, publish_time=i, data=b"{}")
        w.finish()
    return path


def test_inspect_and_plot_agree_on_a_foreign_mcap(cli: Callable, tmp_path: Path) -> None:
    log = _foreign_mcap(tmp_path / "other.mcap")
    shown = cli("inspect", log)
    assert shown.exit_code == 0
    assert "not a fuzzapf log" in shown.stdout and "other-writer 1.0" in shown.stdout
    assert "/pose" in shown.stdout and "geometry_msgs/Pose" in shown.stdout
    assert "fuzzapf ?" not in shown.stdout
    info = json.loads(cli("inspect", log, "--json").stdout)
    assert info["fuzzapf_log"] is False and info["library"] == "other-writer 1.0"
    plotted = cli("plot", log, "-o", tmp_path / "x.png")
    assert plotted.exit_code == 2
    assert "not a fuzzapf log" in plotted.stderr
    assert "its topics: /pose (geometry_msgs/Pose, 3 messages)" in plotted.stderr
    assert info["note"] in plotted.stderr.replace("\n", " ")


def test_diff_exit_codes_first_difference_and_json(cli: Callable, tmp_path: Path) -> None:
    run = _run("head_on", "fuzzy")
    a = write_run(run, tmp_path / "a.mcap")
    same = write_run(_run("head_on", "fuzzy"), tmp_path / "same.mcap")
    theta = run.record.theta.copy()
    theta[12, 0] *= 1 + 1e-6
    b = write_run(dataclasses.replace(run, record=dataclasses.replace(run.record, theta=theta)),
                  tmp_path / "b.mcap")
    ok = cli("diff", a, same)
    assert ok.exit_code == 0 and ok.stdout.startswith("same:"), ok.output
    bad = cli("diff", a, b)
    assert bad.exit_code == 1
    assert "first difference at step 12 (t = 12 s), topic /fuzzy, field theta[0]" in bad.stdout
    assert cli("diff", a, b, "--rtol", "1e-5").exit_code == 0
    js = json.loads(cli("diff", a, b, "--json").stdout)
    assert js["same"] is False and js["first"]["step"] == 12 and js["first"]["topic"] == "/fuzzy"
    assert js["first"]["field"] == "theta[0]"
    (tmp_path / "junk.mcap").write_bytes(b"not a log")
    for args in ((a, tmp_path / "junk.mcap"), (a, tmp_path / "missing.mcap"),
                 (a, b, "--atol", "-1"), (a, b, "--rtol", "nan")):
        result = cli("diff", *args)
        assert result.exit_code == 2 and result.stderr.startswith("error:"), args


def test_a_log_whose_scenario_no_longer_validates_still_reads_and_diffs(
        cli: Callable, tmp_path: Path) -> None:
    """read_log parses the logged scenario only when asked (Run.scenario), so a log whose
    scenario a later schema refuses (here: a negative robot radius) still gives its record
    and compares with `diff`; asking for the scenario, or plotting it, is a located error."""
    run = _run("head_on", "fuzzy")
    bad = run.scenario.model_copy(
        update={"robot": run.scenario.robot.model_copy(update={"radius": -0.5})})
    log = write_run(dataclasses.replace(run, scenario=bad), tmp_path / "old.mcap")
    back = read_log(log)
    np.testing.assert_array_equal(back.record.robot, run.record.robot)
    assert back.metrics == run.metrics and back.source.scenario_name == run.scenario.name
    assert cli("diff", log, log).exit_code == 0
    assert repr(back) == (f"Run('<not parsed>', 'fuzzy', {len(run.record)} rows, outcome "
                          f"{run.metrics.outcome!r}, source={str(log)!r})")
    with pytest.raises(ScenarioError, match=r"old\.mcap:scenario\.yaml.*robot\.radius"):
        back.scenario  # noqa: B018
    plotted = cli("plot", log, "-o", tmp_path / "old.png")
    assert plotted.exit_code == 2 and "scenario.yaml" in plotted.stderr, plotted.output


def test_a_field_the_log_lacks_comes_back_in_its_own_shape(logs: dict[str, Path],
                                                           monkeypatch: pytest.MonkeyPatch
                                                           ) -> None:
    """A Record field added after a log was written reads back as NaN of the field's shape
    ((N, k) here), so plots and reports need no repair."""
    from fuzzapf_cli.log import reader

    topics = dict(reader.FIELD_TOPICS)
    topics["eta"] = ("/fuzzy", "eta_from_a_later_version", "list")
    monkeypatch.setattr(reader, "FIELD_TOPICS", topics)
    name = next(iter(logs))
    logged = read_log(logs[name])
    n, k = len(logged.record), logged.record.obstacles.shape[1]
    assert logged.source.missing_fields == ("eta",)
    assert logged.record.eta.shape == (n, k) and np.isnan(logged.record.eta).all()


_MESSAGES = st.lists(st.tuples(st.integers(1, 3), st.integers(0, 50), st.binary(max_size=300),
                               st.integers(0, 2**32 - 1)), max_size=80)


@given(st.lists(_MESSAGES, min_size=1, max_size=4), st.integers(1, 3000), st.booleans())
@settings(max_examples=200, deadline=None)
def test_bulk_messages_write_the_librarys_bytes(batches: list[list[tuple[int, int, bytes,
                                                                           int]]],
                                                chunk_size: int, map_between: bool) -> None:
    """LogWriter.add_messages: the file add_message for each message writes, byte for byte,
    across chunk boundaries (small chunks: many), out-of-order times, and a channel
    registered between batches (its records land in the open chunk)."""
    import io

    from mcap.writer import CompressionType, IndexType

    from fuzzapf_cli.log import container
    from fuzzapf_cli.log.container import LogWriter

    def write(bulk: bool) -> bytes:
        out = io.BytesIO()
        w = LogWriter(out, chunk_size=chunk_size, compression=CompressionType.ZSTD,
                      index_types=IndexType.ALL)
        w.start(profile="", library="test")
        sid = w.register_schema(name="s", encoding="jsonschema", data=b"{}")
        for topic in ("/a", "/b", "/c"):
            w.register_channel(topic=topic, message_encoding="json", schema_id=sid)
        for k, batch in enumerate(batches):
            if map_between and k == 1:
                w.register_channel(topic="/late", message_encoding="json", schema_id=sid)
            if bulk:
                w.add_messages([m[0] for m in batch], [m[1] for m in batch],
                               [m[2] for m in batch], [m[3] for m in batch])
            else:
                for c, t, d, s in batch:
                    w.add_message(c, t, d, t, s)
        w.finish()
        return out.getvalue()

    bulk = write(True)
    # checked on the first block written; else the test compares the fallback with itself
    assert container._BULK or not any(batches)
    assert bulk == write(False)


def test_bulk_state_is_checked_once_when_a_log_is_first_written() -> None:
    """Importing the log container builds no mcap Writer (it used to build a throwaway one
    at import, to probe the library's private state); the first block written checks it."""
    import subprocess
    import sys

    code = """if True:
        import io
        import mcap.writer
        built = []
        init = mcap.writer.Writer.__init__
        def counting(self, *a, **k):
            built.append(1)
            init(self, *a, **k)
        mcap.writer.Writer.__init__ = counting
        from fuzzapf_cli.log import container
        assert not built and container._BULK is None, (built, container._BULK)
        w = container.new_writer(io.BytesIO())
        w.start(profile="", library="test")
        sid = w.register_schema(name="s", encoding="jsonschema", data=b"{}")
        c = w.register_channel(topic="/a", message_encoding="json", schema_id=sid)
        w.add_messages([c] * 2, [1, 2], [b"x", b"y"], [0, 1])
        assert container._BULK is True and built == [1], (built, container._BULK)
    """
    res = subprocess.run([sys.executable, "-c", code], capture_output=True, text=True)
    assert res.returncode == 0, res.stderr


def test_bulk_messages_fallback_writes_the_same_bytes(monkeypatch: pytest.MonkeyPatch) -> None:
    """Without the library's private state (`_BULK` false) add_messages is add_message per
    message: the same file."""
    import io

    from fuzzapf_cli.log import container

    def write() -> bytes:
        out = io.BytesIO()
        w = container.new_writer(out)
        w.start(profile="", library="test")
        sid = w.register_schema(name="s", encoding="jsonschema", data=b"{}")
        c = w.register_channel(topic="/a", message_encoding="json", schema_id=sid)
        w.add_messages([c] * 3, [5, 3, 9], [b"x", b"", b"yz"], [0, 1, 2])
        w.finish()
        return out.getvalue()

    fast = write()
    monkeypatch.setattr(container, "_BULK", False)
    assert write() == fast
