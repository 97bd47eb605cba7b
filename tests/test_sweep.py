"""Sweeps: the file's validation, episode draws, the runner (workers, resume, stop), the
statistics against hand-computed values, and export / replay of single worlds."""

from __future__ import annotations

import json
import math
import signal
import subprocess
import sys
import textwrap
import time
from collections.abc import Callable
from pathlib import Path
from typing import Any

import numpy as np
import pytest
from hypothesis import given, settings
from hypothesis import strategies as st

from fuzzapf_cli.planners import planner_names
from fuzzapf_cli.scenario import ScenarioError
from fuzzapf_cli.sweep import (
    Plan,
    SweepSpec,
    TableError,
    mcnemar_exact,
    parse_sweep,
    read_table,
    run_sweep,
    summarize,
    wilson,
    write_table,
)

ROOT = Path(__file__).resolve().parent.parent
PLANNERS = list(planner_names())[:2]

CLUTTER = f"""\
name: clutter
base: fig4_goal_near_obstacle
episodes: 8
seed: 7
planners: {json.dumps(PLANNERS)}
batch: 2
random:
  obstacles: {{count: [3, 6], radius: [0.3, 1.0], speed: [0.0, 0.5],
              region: [[0, 0], [40, 40]], influence: [3, 6]}}
  goal.position: [[30, 30], [40, 40]]
  robot.start: [[0, 0], [5, 5]]
grid:
  planner.xi: [50, 100]
"""


@pytest.fixture
def write(write_scenario: Callable[[str, str], Path]) -> Callable[..., Path]:
    """conftest's writer, files named sweep.yaml unless told."""
    return lambda text, name="sweep": write_scenario(text, name)


def _strip(rows: list[dict[str, Any]]) -> list[dict[str, Any]]:
    """Rows without their timing (the only column that differs between runs)."""
    return [{k: v for k, v in r.items() if k != "wall_s"} for r in rows]


# --------------------------------------------------------------------------- the file


def _problems(text: str) -> list[str]:
    with pytest.raises(ScenarioError) as info:
        parse_sweep(textwrap.dedent(text), "s.yaml")
    return [p.format() for p in info.value.problems]


def test_located_errors() -> None:
    got = _problems("""\
        base: fig4_goal_near_obstacle
        episods: 10
        planners: [traditional, fuzy]
        random:
          obstacles: {count: [5, 2], region: [[0, 0], [40, 40]], radius: [-1, 1]}
          goal.positon: [[30, 30], [40, 40]]
          robot.start: [[5, 5], [0, 0]]
        grid:
          planner.xi: [50, -1]
        """)
    text = "\n".join(got)
    assert "s.yaml:2:1: episods: unknown key 'episods'; did you mean 'episodes'?" in text
    assert "s.yaml:1:1: episodes: required key is missing" in text
    assert "s.yaml:3:25: planners[1]: unknown planner 'fuzy'" in text
    assert "did you mean 'fuzzy'?" in text
    assert "random.obstacles.count: needs lo <= hi" in text
    assert "random.obstacles.radius: must be > 0" in text
    assert "s.yaml:6:17: random.goal.positon: 'goal.positon' is not a scenario key" in text
    assert "did you mean 'position'?" in text
    assert "s.yaml:7:16: random.robot.start: needs lo <= hi" in text
    assert "s.yaml:9:20: grid.planner.xi[1]: must be > 0.0, got -1" in text


def test_unknown_obstacle_draw_key_and_kinds() -> None:
    got = "\n".join(_problems("""\
        episodes: 3
        planners: [traditional]
        kinds: [goal_near_obstacle]
        random:
          obstacles: {count: 3, region: [[0, 0], [9, 9]], radious: 1}
        """))
    assert "kinds[0]: unknown kind 'goal_near_obstacle' (one of: " in got
    assert "did you mean 'goal_near_obstacles'?" in got
    assert "random.obstacles.radious: unknown key 'radious'; did you mean 'radius'?" in got


def test_base_required_without_a_world() -> None:
    got = _problems("episodes: 3\nplanners: [traditional]\n")
    assert any("base: required unless" in p for p in got)


def test_cli_bad_sweep_exits_2(cli: Callable[..., Any], write: Callable[..., Path]) -> None:
    p = write("episodes: 0\nplanners: [traditional]\nbase: fig4_goal_near_obstacle\n")
    res = cli("sweep", p)
    assert res.exit_code == 2
    assert f"{p}:1:11: episodes: must be > 0" in res.stderr
    assert "Traceback" not in res.stderr


def test_schema_is_committed(cli: Callable[..., Any]) -> None:
    """docs/sweep.schema.json is what `fuzzapf sweep schema` prints."""
    committed = json.loads((ROOT / "docs" / "sweep.schema.json").read_text())
    assert committed == SweepSpec.model_json_schema(), \
        "run: fuzzapf sweep schema -o docs/sweep.schema.json"
    assert json.loads(cli("sweep", "schema").stdout) == committed


def test_both_schema_commands_say_what_they_wrote(cli: Callable[..., Any],
                                                  tmp_path: Path) -> None:
    for args in (("schema",), ("sweep", "schema")):
        target = tmp_path / f"{len(args)}.json"
        res = cli(*args, "-o", str(target))
        assert res.exit_code == 0 and res.stdout == ""
        assert res.stderr.strip() == f"wrote {target}", args
        assert json.loads(target.read_text())["type"] == "object"


# --------------------------------------------------------------------------- draws


def test_episode_is_a_pure_function_of_file_seed_and_index(write: Callable[..., Path]) -> None:
    p = write(CLUTTER)
    a, b = Plan.load(p), Plan.load(p)
    forward = [a.episode(i).data for i in range(8)]
    backward = [b.episode(i).data for i in reversed(range(8))][::-1]
    assert forward == backward
    assert forward[0] != forward[1]
    other = Plan.load(write(CLUTTER.replace("seed: 7", "seed: 8"), "other"))
    assert other.episode(0).data != forward[0]


def test_redraws_counted_and_worlds_valid(write: Callable[..., Path]) -> None:
    """Crowded draws: many worlds overlap at the start and are redrawn, none kept."""
    p = write("""\
        name: crowded
        episodes: 30
        seed: 1
        planners: [traditional]
        random:
          obstacles: {count: [6, 8], radius: 1.0, region: [[0, 0], [8, 8]]}
          robot.start: [[0, 0], [8, 8]]
          goal.position: [[0, 0], [8, 8]]
        """)
    plan = Plan.load(p)
    total = {"overlap": 0, "goal_in_obstacle": 0}
    for i in range(30):
        ep = plan.episode(i)
        for k in total:
            total[k] += ep.redraws[k]
        scn = plan.scenario(ep, 0)
        pos = np.array([o.position for o in scn.obstacles])
        rad = np.array([o.radius for o in scn.obstacles])
        assert (np.hypot(*(pos - scn.robot.start).T) > rad + scn.robot.radius).all()
        assert (np.hypot(*(pos - scn.goal.position).T) > rad).all()
        gap = np.hypot(*(pos[:, None] - pos[None]).transpose(2, 0, 1))
        np.fill_diagonal(gap, np.inf)
        assert (gap > rad[:, None] + rad[None]).all()
    assert total["overlap"] > 0 and total["goal_in_obstacle"] > 0


def test_kinds_use_randomized_generators(write: Callable[..., Path]) -> None:
    p = write("""\
        episodes: 4
        planners: [traditional]
        kinds: [goal_near_obstacles, offset_channel]
        """)
    plan = Plan.load(p)
    eps = [plan.episode(i) for i in range(4)]
    assert [e.drawn["kind"] for e in eps] == ["goal_near_obstacles", "offset_channel"] * 2
    assert all(len(e.data["obstacles"]) in (1, 2) for e in eps[::2])
    assert all(len(e.data["obstacles"]) >= 4 for e in eps[1::2])


# --------------------------------------------------------------------------- running


def test_rows_columns_and_workers(write: Callable[..., Path], tmp_path: Path) -> None:
    plan = Plan.load(write(CLUTTER))
    one = run_sweep(plan, tmp_path / "one.csv", workers=1)
    two = run_sweep(plan, tmp_path / "two.csv", workers=2)
    assert len(one.rows) == 8 * 2 * len(PLANNERS)
    assert _strip(one.rows) == _strip(two.rows)
    assert _strip(read_table(tmp_path / "one.csv")) == _strip(one.rows)
    row = one.rows[0]
    for c in ("episode", "grid", "planner", "outcome", "steps", "sim_time", "path_length",
              "min_clearance", "collisions", "oscillations", "time_to_goal", "wall_s",
              "planner.xi", "goal.position[0]", "robot.start[1]", "obstacles.count"):
        assert c in row
    assert {r["planner.xi"] for r in one.rows} == {50.0, 100.0}
    assert not (tmp_path / "one.csv.parts").exists()


def test_resume_gives_the_uninterrupted_table(write: Callable[..., Path],
                                              tmp_path: Path) -> None:
    plan = Plan.load(write(CLUTTER))
    full = run_sweep(plan, tmp_path / "full.csv")
    calls = {"n": 0}

    def stop_after_some(done: int, total: int) -> None:
        calls["n"] += 1
        if calls["n"] == 4:
            raise KeyboardInterrupt

    part = run_sweep(plan, tmp_path / "part.csv", progress=stop_after_some)
    assert part.interrupted and 0 < len(part.rows) < len(full.rows)
    assert len(read_table(tmp_path / "part.csv")) == len(part.rows)
    rest = run_sweep(plan, tmp_path / "part.csv", resume=True)
    assert rest.ran == len(full.rows) - len(part.rows)
    assert _strip(read_table(tmp_path / "part.csv")) == _strip(full.rows)


def test_resume_reads_part_files_of_a_killed_run(write: Callable[..., Path],
                                                 tmp_path: Path) -> None:
    from fuzzapf_cli.sweep.run import make_tasks, run_task
    from fuzzapf_cli.sweep.table import Parts

    plan = Plan.load(write(CLUTTER))
    out = tmp_path / "r.csv"
    task = make_tasks(plan, [(0, 0, PLANNERS[0]), (1, 0, PLANNERS[0])])[0]
    Parts(out).write(run_task(plan, task))  # as a killed run leaves it
    res = run_sweep(plan, out, resume=True)
    assert res.ran == len(res.rows) - 2
    assert _strip(res.rows) == _strip(run_sweep(plan, tmp_path / "fresh.csv").rows)


def test_an_unwritable_output_folder_stops_before_any_batch(write: Callable[..., Path],
                                                            tmp_path: Path) -> None:
    from fuzzapf_cli.io_safety import OutputError

    (tmp_path / "file").write_text("")
    out = tmp_path / "file" / "r.csv"  # its folder is a file: OUT.parts/ cannot be made
    seen: list[int] = []
    with pytest.raises(OutputError, match=r"cannot write .*r\.csv\.parts"):
        run_sweep(Plan.load(write(CLUTTER)), out, progress=lambda done, total: seen.append(done))
    assert seen == []


def test_sweep_id_is_hashed_once(write: Callable[..., Path], tmp_path: Path,
                                 monkeypatch: pytest.MonkeyPatch) -> None:
    """Every row carries the sweep's id; hashing the file and base per row cost ~0.25 ms a
    row with a base scenario."""
    import hashlib

    from fuzzapf_cli.sweep import draw

    calls = []
    real = hashlib.sha256

    def counted(*args: Any) -> Any:
        calls.append(1)
        return real(*args)

    plan = Plan.load(write(CLUTTER))
    monkeypatch.setattr(draw.hashlib, "sha256", counted)
    rows = run_sweep(plan, tmp_path / "r.csv", workers=1).rows
    assert len(calls) == 1 and {r["sweep_id"] for r in rows} == {plan.sweep_id}
    h = real(plan.text.encode())
    h.update(json.dumps(plan.base, sort_keys=True).encode())
    assert plan.sweep_id == h.hexdigest()[:12]


def test_resume_refuses_another_sweep(write: Callable[..., Path], tmp_path: Path) -> None:
    out = tmp_path / "r.csv"
    run_sweep(Plan.load(write(CLUTTER)), out)
    with pytest.raises(TableError, match="another sweep"):
        run_sweep(Plan.load(write(CLUTTER.replace("seed: 7", "seed: 9"), "b")), out,
                  resume=True)


def test_sigterm_stops_cleanly_with_rows(write: Callable[..., Path], tmp_path: Path) -> None:
    p = write(CLUTTER.replace("episodes: 8", "episodes: 400").replace("batch: 3", "batch: 2"))
    out = tmp_path / "r.csv"
    proc = subprocess.Popen([sys.executable, "-m", "fuzzapf_cli.cli", "sweep", str(p), "-o",
                             str(out), "--workers", "2"], stdout=subprocess.PIPE,
                            stderr=subprocess.PIPE, text=True)
    deadline = time.monotonic() + 60
    # a finished batch's part file, not the folder: the sweep makes the folder before
    # any batch runs, and a signal then would leave no rows
    while not (any(out.with_name("r.csv.parts").glob("*.jsonl")) or out.exists()):
        assert time.monotonic() < deadline and proc.poll() is None, proc.stderr
        time.sleep(0.05)
    proc.send_signal(signal.SIGTERM)
    _, stderr = proc.communicate(timeout=60)
    assert proc.returncode == 143, stderr
    assert "--resume" in stderr and "Traceback" not in stderr
    rows = read_table(out)
    assert 0 < len(rows) < 400 * 4


def test_logs_of_failures(write: Callable[..., Path], tmp_path: Path) -> None:
    plan = Plan.load(write(CLUTTER))
    res = run_sweep(plan, tmp_path / "r.csv", logs="failures", log_dir=tmp_path / "logs")
    failed = sum(r["outcome"] != "reached" for r in res.rows)
    logs = list((tmp_path / "logs").glob("*.mcap")) if (tmp_path / "logs").exists() else []
    assert len(logs) == failed


_TEXT = st.text(st.sampled_from(list('ab ,"\n\r\t;\'é{}[]:0.5-')), min_size=1, max_size=30)


@settings(max_examples=60, deadline=None)
@given(st.lists(st.tuples(_TEXT, st.floats(allow_nan=False, allow_infinity=False),
                          st.integers(-10**6, 10**6), st.none() | _TEXT), min_size=1,
                max_size=5))
def test_csv_cells_as_the_csv_module_writes_them(tmp_path_factory: pytest.TempPathFactory,
                                                 cells: list[tuple[Any, ...]]) -> None:
    """The table's own CSV writer: the csv module's bytes (minimal quoting, quotes doubled)
    wherever that reads back, and every table read back as written (the csv module leaves a
    lone carriage return unquoted, which does not read back; ours quotes it)."""
    import csv
    import io

    rows = [{"episode": i, "grid": 0, "planner": "p", "reason": text, "min_clearance": x,
             "steps": n, "obstacles": other} for i, (text, x, n, other) in enumerate(cells)]
    path = tmp_path_factory.mktemp("csv") / "t.csv"
    write_table(path, rows)
    cols = list(rows[0])
    back = read_table(path)
    assert [{c: r[c] for c in cols} for r in back] == rows
    if not any("\r" in str(v) for r in rows for v in r.values()):
        buf = io.StringIO()
        w = csv.DictWriter(buf, fieldnames=list(back[0]), lineterminator="\n")
        w.writeheader()
        for r in rows:
            w.writerow({c: "" if r.get(c) is None else repr(r[c]) if isinstance(r[c], float)
                        else r[c] for c in back[0]})
        assert path.read_text(encoding="utf-8") == buf.getvalue()


def test_parquet_roundtrip(write: Callable[..., Path], tmp_path: Path) -> None:
    pytest.importorskip("pyarrow")
    plan = Plan.load(write(CLUTTER))
    res = run_sweep(plan, tmp_path / "r.parquet")
    assert read_table(tmp_path / "r.parquet") == res.rows
    write_table(tmp_path / "r.csv", res.rows)
    assert read_table(tmp_path / "r.csv") == res.rows


def test_dask_local_cluster_gives_the_same_rows(write: Callable[..., Path],
                                                tmp_path: Path) -> None:
    pytest.importorskip("distributed")
    plan = Plan.load(write(CLUTTER))
    local = run_sweep(plan, tmp_path / "local.csv", workers=1)
    dask = run_sweep(plan, tmp_path / "dask.csv", workers=2, scheduler="local")
    assert _strip(dask.rows) == _strip(local.rows)


def test_local_cluster_runs_without_the_profiler() -> None:
    """`--scheduler local`'s cluster takes `QUIET_DASK`: its workers sample no stacks (the
    statistical profiler cost ~15 % CPU per row) and tick once a second."""
    pytest.importorskip("distributed")
    from distributed import Client

    from fuzzapf_cli.sweep.run import local_cluster

    with local_cluster(1) as cluster, Client(cluster) as client:
        calls = client.run(lambda dask_worker: {k: pc.callback_time for k, pc in
                                                dask_worker.periodic_callbacks.items()})
    (callbacks,) = calls.values()
    assert "profile" not in callbacks and callbacks["tick"] == 1000


def test_tasks_biggest_first(write: Callable[..., Path]) -> None:
    """A resume's leftovers and a short last batch run last (so no worker waits long at the
    end); tasks of equal size stay in episode order."""
    from fuzzapf_cli.sweep.run import all_keys, make_tasks

    plan = Plan.load(write(CLUTTER.replace("episodes: 8", "episodes: 7")))  # batch: 2
    todo = [k for k in all_keys(plan) if not (k[0] == 2 and k[2] == PLANNERS[0])]
    sizes = [(t.episodes, sum(len(eps) for _, _, eps in t.runs)) for t in make_tasks(plan, todo)]
    assert sizes == [((0, 1), 8), ((4, 5), 8), ((2, 3), 6), ((6,), 4)]


def test_forked_workers_inherit_the_parent_frozen(write: Callable[..., Path], tmp_path: Path,
                                                  monkeypatch: pytest.MonkeyPatch) -> None:
    """The pool forks its workers with the parent's objects frozen (their collector never
    touches, hence never copies, the inherited heap); the parent is unfrozen after."""
    import gc

    from fuzzapf_cli.sweep import run

    real = run.run_task

    def tagged(*args: Any) -> list[dict[str, Any]]:
        return [{**r, "frozen": gc.get_freeze_count()} for r in real(*args)]

    monkeypatch.setattr(run, "run_task", tagged)  # forked workers see it too
    res = run_sweep(Plan.load(write(CLUTTER)), tmp_path / "r.csv", workers=2)
    assert min(r["frozen"] for r in res.rows) > 1000
    assert gc.get_freeze_count() == 0


def test_part_files_keep_exact_floats_and_refuse_non_numbers(tmp_path: Path) -> None:
    from fuzzapf_cli.sweep.table import Parts

    floats = [0.1, 1e-7, 5e-324, 1.7976931348623157e308, -0.0, 2.0 / 3.0,
              float(np.float64(np.pi))]
    rows = [{"episode": i, "grid": 0, "planner": "p", "x": x, "n": None, "s": 'a "b"',
             "y": np.float64(x)} for i, x in enumerate(floats)]
    parts = Parts(tmp_path / "r.csv")
    parts.write(rows)
    back = parts.read()
    assert back == [{**r, "y": float(r["y"])} for r in rows]
    assert [math.copysign(1, r["x"]) for r in back] == [math.copysign(1, x) for x in floats]
    for bad in (math.inf, -math.inf, math.nan):
        with pytest.raises(ValueError, match="not a JSON number"):
            parts.write([{"episode": 0, "grid": 0, "planner": "p", "x": bad}])


# --------------------------------------------------------------------------- statistics


def test_wilson_hand_computed() -> None:
    # k = 8, n = 10, z = 1.959964: centre (0.8 + z²/20)/(1 + z²/10) = 0.71752...,
    # half-width z·sqrt(0.016 + z²/400)/(1 + z²/10) = 0.22681...
    lo, hi = wilson(8, 10)
    assert lo == pytest.approx(0.490162, abs=1e-6)
    assert hi == pytest.approx(0.943318, abs=1e-6)
    assert wilson(0, 10) == (0.0, pytest.approx(0.277533, abs=1e-6))
    assert wilson(10, 10)[1] == 1.0
    assert wilson(0, 0) == (0.0, 1.0)


def test_mcnemar_hand_computed() -> None:
    assert mcnemar_exact(0, 0) == 1.0
    assert mcnemar_exact(1, 6) == pytest.approx(2 * (1 + 7) / 2**7)  # 0.125
    assert mcnemar_exact(0, 5) == pytest.approx(2 / 32)
    assert mcnemar_exact(3, 3) == 1.0
    assert mcnemar_exact(5000, 5300) < 0.01


@settings(max_examples=60, deadline=None)
@given(st.integers(0, 300), st.integers(0, 300))
def test_mcnemar_equals_scipy_binomtest(b: int, c: int) -> None:
    from scipy.stats import binomtest

    if b + c == 0:
        return
    assert mcnemar_exact(b, c) == pytest.approx(binomtest(b, b + c, 0.5).pvalue, rel=1e-9)


@settings(max_examples=60, deadline=None)
@given(st.integers(0, 200), st.integers(1, 200))
def test_wilson_equals_scipy(k: int, n: int) -> None:
    from scipy.stats import binomtest

    k = min(k, n)
    ci = binomtest(k, n).proportion_ci(0.95, method="wilson")
    assert wilson(k, n) == pytest.approx((ci.low, ci.high), abs=1e-12)


def test_summary_on_a_hand_made_table() -> None:
    # 6 worlds; A reaches 0-3, B reaches 2-5; both reach 2 and 3
    outcomes = {"A": ["reached"] * 4 + ["stuck", "collision"],
                "B": ["timeout", "stuck"] + ["reached"] * 4}
    rows = [{"episode": i, "grid": 0, "planner": p, "outcome": o, "steps": 10,
             "time_to_goal": 10.0 + i if o == "reached" else None,
             "path_length": 5.0 * i if o == "reached" else None}
            for p, os_ in outcomes.items() for i, o in enumerate(os_)]
    s = summarize(rows, ["A", "B"])
    a, b = s["planners"]["A"], s["planners"]["B"]
    assert (a["episodes"], a["successes"], a["stuck"], a["collisions"]) == (6, 4, 1, 1)
    assert (b["successes"], b["timeout"], b["stuck"]) == (4, 1, 1)
    assert a["success_rate"] == pytest.approx(4 / 6)
    assert s["all_reached"] == 2
    assert a["median_time_to_goal"] == 12.5 and a["iqr_time_to_goal"] == 0.5
    assert b["median_path_length"] == 12.5
    assert s["pairs"] == [{"a": "A", "b": "B", "a_only": 2, "b_only": 2, "p_value": 1.0}]
    assert s["episode_steps"] == 120


# --------------------------------------------------------------------------- commands


def test_cli_sweep_json_keys(cli: Callable[..., Any], write: Callable[..., Path],
                             tmp_path: Path) -> None:
    out = tmp_path / "r.csv"
    res = cli("sweep", write(CLUTTER), "-o", out, "--workers", "1", "--json")
    assert res.exit_code == 0, res.stderr
    s = json.loads(res.stdout)
    for k in ("planners", "pairs", "episodes", "episode_steps", "redrawn", "wall_s", "results"):
        assert k in s
    p = s["planners"][PLANNERS[0]]
    for k in ("episodes", "successes", "success_rate", "wilson95", "collisions", "stuck",
              "timeout", "median_time_to_goal"):
        assert k in p
    assert {"a", "b", "a_only", "b_only", "p_value"} <= set(s["pairs"][0])
    assert s["episodes"] == 8 and s["results"] == str(out)
    assert [g["grid_point"] for g in s["groups"]] == [{"planner.xi": 50}, {"planner.xi": 100}]
    rep = cli("sweep", "report", out, "--by", "planner.xi", "--json", "--plot",
              tmp_path / "p.png")
    assert rep.exit_code == 0, rep.stderr
    again = json.loads(rep.stdout)
    assert again["planners"] == s["planners"] and again["pairs"] == s["pairs"]
    assert (tmp_path / "p.png").stat().st_size > 10_000
    text = cli("sweep", "report", out)
    assert "McNemar" in text.stdout and "Wilson" in text.stdout


def test_export_reproduces_rows(cli: Callable[..., Any], write: Callable[..., Path],
                                tmp_path: Path) -> None:
    """`sweep export` + `run` gives the sweep's row: outcome, steps, metrics to 1e-9."""
    p = write(CLUTTER.replace("episodes: 8", "episodes: 40"))
    plan = Plan.load(p)
    rng = np.random.default_rng(0)
    picks = [(int(rng.integers(40)), int(rng.integers(2)), str(rng.choice(PLANNERS)))
             for _ in range(6)]
    from fuzzapf_cli.sweep.run import Task, run_task

    for i, g, planner in picks:
        row = run_task(plan, Task.one(planner, g, (i,)))[0]
        ep = tmp_path / f"ep{i}.yaml"
        res = cli("sweep", "export", p, "--episode", i, "--grid", g, "--planner", planner,
                  "-o", ep)
        assert res.exit_code == 0, res.stderr
        got = json.loads(cli("run", ep, "--json", "--no-log").stdout)
        assert got["outcome"] == row["outcome"] and got["steps"] == row["steps"]
        for k in ("sim_time", "path_length", "min_clearance", "time_to_goal"):
            if row[k] is None:
                assert got[k] is None
            else:
                assert math.isclose(got[k], row[k], rel_tol=0, abs_tol=1e-9), k
        assert (got["collisions"], got["oscillations"]) == (row["collisions"],
                                                            row["oscillations"])


def test_cli_sweep_errors(cli: Callable[..., Any], write: Callable[..., Path],
                          tmp_path: Path) -> None:
    p = write(CLUTTER)
    assert cli("sweep", p, "--logs", "some").exit_code == 2
    assert cli("sweep", p, "--scheduler", "nowhere").exit_code == 2
    assert cli("sweep", p, "-o", tmp_path / "r.txt").exit_code == 2
    assert cli("sweep", "export", p, "--episode", 99, "-o", tmp_path / "e.yaml").exit_code == 2
    assert cli("sweep", "report", tmp_path / "missing.csv").exit_code == 2
    (tmp_path / "bad.csv").write_text("a,b\n1,2\n")
    res = cli("sweep", "report", tmp_path / "bad.csv")
    assert res.exit_code == 2 and "not a sweep results file" in res.stderr


@pytest.mark.parametrize("path", sorted((ROOT / "sweeps").glob("*.yaml")), ids=lambda p: p.stem)
def test_example_sweeps_load(path: Path) -> None:
    plan = Plan.load(path)
    assert plan.spec.planners and plan.episode(0).data["obstacles"]


@pytest.mark.parametrize("drawn", ["", "  planner.xi: [90, 110]\n"])
def test_grid_reading_sets_its_keys(write: Callable[..., Path], drawn: str) -> None:
    """`grid: {planner.reading: [...]}` runs each world under each reading, although the base
    (a resolved scenario) writes out its own reading's keys; also when a planner key is drawn
    per episode."""
    from fuzzapf_cli.scenario import READING_KEYS, READINGS

    p = write("name: r\nbase: fig4_goal_near_obstacle\nepisodes: 2\nplanners: [fuzzy]\n"
              "kinds: [goal_near_obstacles]\nrandom:\n  robot.start: [[0, 0], [1, 1]]\n"
              + drawn + "grid:\n  planner.reading: [paper, robust]\n")
    plan = Plan.load(p)
    for g, reading in enumerate(["paper", "robust"]):
        planner = plan.scenario(plan.episode(0), g).planner
        assert planner.reading == reading
        assert {k: getattr(planner, k) for k in READING_KEYS} == READINGS[reading]


def test_progress_bar_shows_rate_and_eta() -> None:
    import io

    from rich.console import Console

    from fuzzapf_cli.report import SweepProgress

    buf = io.StringIO()
    console = Console(file=buf, force_terminal=True, width=120)
    with SweepProgress(console, "demo") as bar:
        for done in range(0, 101, 10):
            bar(done, 100)
            time.sleep(0.01)
        assert bar._bar is not None and bar._bar.live.refresh_per_second <= 2  # a cheap parent
    text = buf.getvalue()
    assert "episodes/s" in text and "ETA" in text and "demo" in text


LOCKSTEP = """\
name: lock
episodes: 200
seed: 21
planners: {planners}
batch: 200
random:
  obstacles: {{count: [2, 5], radius: [0.3, 1.0], speed: [0.0, 0.5],
              region: [[0, 0], [30, 30]], influence: [3, 6]}}
  goal.position: [[22, 22], [30, 30]]
  robot.start: [[0, 0], [4, 4]]
"""


@pytest.mark.parametrize("planner", list(planner_names()))
def test_lockstep_equals_per_episode_runs(write: Callable[..., Path], planner: str) -> None:
    """200 random episodes per planner, grouped by structure and advanced in lockstep: for a
    batch-invariant planner each record and each metric equals the episode's own run bit for
    bit (that is what lets a sweep use lockstep and stay replayable by `run`); so do the
    metrics `lockstep_metrics` tallies without a record (what sweeps call)."""
    from fuzzapf_cli.engine import lockstep_metrics, simulate, simulate_lockstep
    from fuzzapf_cli.planners import make_planner

    plan = Plan.load(write(LOCKSTEP.format(planners=json.dumps([planner]))))
    scns = [plan.scenario(plan.episode(i), 0) for i in range(200)]
    pl = make_planner(scns[0].planner, planner)
    if not pl.batch_invariant:
        pytest.skip(f"{planner} is not batch-invariant: sweeps run it episode by episode")
    groups: dict[int, list[int]] = {}
    for j, s in enumerate(scns):
        groups.setdefault(len(s.obstacles), []).append(j)
    assert len(groups) > 1 and all(len(g) > 10 for g in groups.values())
    for idx in groups.values():
        together = simulate_lockstep([scns[j] for j in idx], pl)
        tallied = lockstep_metrics([scns[j] for j in idx], pl)
        for j, run, metrics in zip(idx, together, tallied, strict=True):
            alone = simulate(scns[j], pl)
            for got in (run.metrics, metrics):
                a, b = alone.metrics.to_dict(), got.to_dict()
                if got is metrics:  # no potentials without a record
                    assert b.pop("att_dominance") is None
                    a.pop("att_dominance")
                assert (a.pop("outcome"), a.pop("steps"), a.pop("reason")) == \
                    (b.pop("outcome"), b.pop("steps"), b.pop("reason"))
                assert a == b
            for name, want in alone.record.arrays().items():
                np.testing.assert_array_equal(getattr(run.record, name), want, err_msg=name)


def test_sweep_rows_equal_per_episode_rows(write: Callable[..., Path], tmp_path: Path) -> None:
    """The default engine (lockstep for the batch-invariant planners, fuzzy included) gives
    the rows of per-episode runs, bit for bit."""
    plan = Plan.load(write(LOCKSTEP.format(planners=json.dumps(list(planner_names())))
                           .replace("episodes: 200", "episodes: 40")))
    auto = run_sweep(plan, tmp_path / "auto.csv")
    alone = run_sweep(plan, tmp_path / "alone.csv", lockstep=False)
    assert _strip(auto.rows) == _strip(alone.rows)


def test_cli_unusable_draws_and_base(cli: Callable[..., Any], write: Callable[..., Path],
                                     tmp_path: Path) -> None:
    p = write("base: nosuch\nepisodes: 2\nplanners: [fuzzy]\n", "b1")
    res = cli("sweep", p)
    assert res.exit_code == 2
    assert f"{p}:1:7: base: no such file, and no bundled scenario" in res.stderr
    p = write("episodes: 3\nplanners: [traditional]\nredraw_limit: 20\nrandom:\n"
              "  obstacles: {count: 30, radius: 2, region: [[0, 0], [6, 6]]}\n"
              "  robot.start: [[0, 0], [6, 6]]\n  goal.position: [[0, 0], [6, 6]]\n", "b2")
    res = cli("sweep", p, "-o", tmp_path / "r.csv", "--workers", "1")
    assert res.exit_code == 2 and "no valid world in 20 draws" in res.stderr


def test_lockstep_escapes_end_mid_engagement(write: Callable[..., Path]) -> None:
    """Episodes that end while their escape strategy steers drop out of the lockstep batch
    (they used to stay engaged and crash the next step); rows equal their own runs."""
    from fuzzapf_cli.engine import lockstep_metrics, simulate

    plan = Plan.load(write("name: esc\nepisodes: 60\nseed: 1\n"
                           "planners: [traditional+random_walk]\nkinds: [random_walls]\n"))
    scns = [plan.scenario(plan.episode(i), 0) for i in range(60)]
    groups: dict[int, list[int]] = {}
    for j, s in enumerate(scns):
        groups.setdefault(len(s.obstacles), []).append(j)
    for idx in groups.values():
        tallied = lockstep_metrics([scns[j] for j in idx], "traditional+random_walk")
        for j, got in zip(idx, tallied, strict=True):
            want = simulate(scns[j], "traditional+random_walk").metrics
            assert (got.outcome, got.steps, got.reason) == (want.outcome, want.steps,
                                                             want.reason)
            assert got.path_length == pytest.approx(want.path_length, rel=1e-9)
