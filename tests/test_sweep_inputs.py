"""Sweeps on inputs beyond the shipped examples: bad draws worded as scenario problems,
integer keys, unreachable grid points, map bases, escape variants exported and replayed, and
the summary against independent references (math.comb, scipy.stats.binomtest)."""

from __future__ import annotations

import csv
import json
import math
import textwrap
from collections.abc import Callable
from pathlib import Path
from typing import Any

import pytest

from fuzzapf_cli.scenario import ScenarioError, load_scenario
from fuzzapf_cli.sweep import DrawError, Plan, parse_sweep
from fuzzapf_cli.sweep.run import Task, run_task

ROOT = Path(__file__).resolve().parent.parent
FIG4 = ROOT / "scenarios" / "fig4_goal_near_obstacle.yaml"
DEAD_END = ROOT / "scenarios" / "dead_end_map.yaml"


@pytest.fixture
def write(write_scenario: Callable[[str, str], Path]) -> Callable[..., Path]:
    """conftest's writer, files named sweep.yaml unless told."""
    return lambda text, name="sweep": write_scenario(text, name)


def _problems(text: str) -> str:
    with pytest.raises(ScenarioError) as info:
        parse_sweep(textwrap.dedent(text), "s.yaml")
    return "\n".join(p.format() for p in info.value.problems)


def _replays(cli: Callable[..., Any], sweep: Path, row: dict[str, Any], out: Path) -> None:
    """`sweep export` of the row's world, then `run` on it, gives the row (metrics to 1e-9)."""
    res = cli("sweep", "export", sweep, "--episode", row["episode"], "--grid", row["grid"],
              "--planner", row["planner"], "-o", out)
    assert res.exit_code == 0, res.stderr
    load_scenario(out)  # the exported world is a valid scenario
    got = json.loads(cli("run", out, "--json", "--no-log").stdout)
    assert (got["outcome"], got["steps"]) == (row["outcome"], row["steps"])
    assert (got["collisions"], got["oscillations"]) == (row["collisions"], row["oscillations"])
    for k in ("sim_time", "path_length", "min_clearance", "time_to_goal"):
        if row[k] is None:
            assert got[k] is None, k
        else:
            assert math.isclose(got[k], row[k], rel_tol=0, abs_tol=1e-9), k


# --------------------------------------------------------------------------- the file


def test_obstacle_draw_problems_are_worded_as_the_scenarios() -> None:
    """A draw is a number or a [lo, hi] range: only the branch the value took is reported,
    without pydantic's branch names ('count.tuple[int, int][0]')."""
    got = _problems("""\
        episodes: 3
        planners: [traditional]
        kinds: [crossing]
        random:
          obstacles: {count: [1.5, 3], radius: [0.5, x], influence: [1, 2, 3]}
          robot.max_speed: [1, fast]
        """)
    assert "tuple[" not in got and "Input should" not in got, got
    assert "s.yaml:5:23: random.obstacles.count[0]: must be an integer, got 1.5" in got
    assert "random.obstacles.radius[1]: must be a number, got 'x'" in got
    assert "random.obstacles.influence: must have exactly 2 numbers, got 3" in got
    assert "s.yaml:5:14: random.obstacles.region: required key is missing" in got
    assert "random.robot.max_speed" in got
    got = _problems("""\
        episodes: 3
        planners: [traditional]
        kinds: [crossing]
        random:
          obstacles: {count: many, region: [[0, 0], [9, 9]]}
        """)
    assert got == ("s.yaml:5:22: random.obstacles.count: must be an integer or a range "
                   "[lo, hi], got 'many'")


def test_grid_values_are_worded_as_the_scenarios() -> None:
    got = _problems(f"""\
        base: {FIG4}
        episodes: 3
        planners: [traditional]
        grid:
          robot.max_speed: [fast]
          sim.max_steps: [100.5]
        """)
    assert "grid.robot.max_speed[0]: must be a number, got 'fast'" in got
    assert "grid.sim.max_steps[0]: must be an integer, got 100.5" in got


def test_grid_values_of_a_union_and_of_a_models_own_checks(write: Callable[..., Path]) -> None:
    """robot.kinematics.model is a key of every kinematic model ('point' in one, 'diff_drive'
    in another): a grid over it takes any of them; planner.escape is checked by its model's
    validator: a bad value is located at itself, worded without pydantic's prefix."""
    plan = Plan.load(write(f"""\
        base: {FIG4}
        episodes: 2
        planners: [traditional]
        grid:
          robot.kinematics.model: [point, diff_drive]
        """))
    models = [plan.scenario(plan.episode(0), g).robot.kinematics.model for g in (0, 1)]
    assert models == ["point", "diff_drive"]
    got = _problems(f"""\
        base: {FIG4}
        episodes: 2
        planners: [traditional]
        grid:
          robot.kinematics.model: [point, car]
        """)
    assert got == ("s.yaml:5:35: grid.robot.kinematics.model[1]: must be one of 'point', "
                   "'diff_drive', got 'car'")
    p = write(f"""\
        base: {FIG4}
        episodes: 2
        planners: [traditional]
        grid:
          planner.escape: [wall_follow, teleport]
        """, "escape")
    with pytest.raises(ScenarioError) as info:
        Plan.load(p)
    got = str(info.value)
    assert got.startswith(f"{p}:5:33: grid.planner.escape[1]: must be one of none, wall_follow")
    assert got.endswith(", got 'teleport'") and "Value error" not in got


def test_an_unreadable_base_is_located_in_the_sweep_file(cli: Callable[..., Any],
                                                        write: Callable[..., Path],
                                                        tmp_path: Path) -> None:
    p = write(f"base: {tmp_path}\nepisodes: 3\nplanners: [traditional]\n")
    res = cli("sweep", p, "-o", tmp_path / "r.csv")
    assert res.exit_code == 2 and "Traceback" not in res.stderr
    assert f"{p}:1:7: base: is a directory, not a scenario file" in res.stderr


def test_integer_keys_are_drawn_as_integers(write: Callable[..., Path]) -> None:
    """`sim.max_steps: [lo, hi]` draws integers in [lo, hi] (floats would make every world
    invalid); a float end of an integer key's range is refused where it stands."""
    plan = Plan.load(write(f"""\
        base: {FIG4}
        episodes: 12
        planners: [traditional]
        random:
          sim.max_steps: [100, 104]
        """))
    steps = [plan.scenario(plan.episode(i), 0).sim.max_steps for i in range(12)]
    assert all(isinstance(s, int) and 100 <= s <= 104 for s in steps)
    assert len(set(steps)) > 1
    assert all(plan.episode(i).redraws["invalid"] == 0 for i in range(12))
    got = _problems(f"""\
        base: {FIG4}
        episodes: 3
        planners: [traditional]
        random:
          sim.max_steps: [100.5, 200]
        """)
    assert "s.yaml:5:19: random.sim.max_steps[0]: must be an integer, got 100.5" in got


def test_a_grid_point_without_valid_worlds_says_why(write: Callable[..., Path]) -> None:
    plan = Plan.load(write(f"""\
        base: {FIG4}
        episodes: 3
        planners: [traditional]
        redraw_limit: 5
        grid:
          robot.radius: [0.5, 50]
        """))
    with pytest.raises(DrawError) as info:
        plan.episode(0)
    msg = str(info.value)
    assert "no valid world in 5 draws (invalid: 5; the last invalid one: robot.start: robot " \
        "starts inside" in msg
    assert "(grid point {'robot.radius': 50})" in msg


# --------------------------------------------------------------------------- worlds


def test_discs_drawn_onto_walls_and_polygons_are_redrawn(write: Callable[..., Path]) -> None:
    """`random.obstacles` added to a kind's walls and polygons: a disc that touches one of
    them at the start is an overlap (redrawn, counted), as between two discs."""
    import numpy as np

    plan = Plan.load(write("""\
        episodes: 40
        seed: 3
        planners: [traditional]
        kinds: [random_polygons, random_walls]
        random:
          obstacles: {count: [4, 8], radius: [0.5, 1.5], region: [[0, 0], [40, 40]]}
        """))
    redrawn = 0
    for i in range(40):
        ep = plan.episode(i)
        redrawn += ep.redraws["overlap"]
        scn = plan.scenario(ep, 0)
        discs = [o for o in scn.obstacles if o.kind == "disc"]
        for body in (o for o in scn.obstacles if o.kind != "disc"):
            for d in discs:
                rel = np.subtract(d.position, body.position)[None]
                assert body.shape().clearance(rel, d.radius)[0][0] > 0, (i, d, body)
    assert redrawn > 0


def test_mixed_bodies_in_another_order_are_not_stacked(cli: Callable[..., Any],
                                                      write: Callable[..., Path],
                                                      tmp_path: Path) -> None:
    """Worlds of walls, polygons and drawn discs: episodes with as many obstacles but their
    kinds in another order advance in separate lockstep groups (stacking them failed: an
    internal error), and their rows are their own runs'."""
    p = write("""\
        episodes: 24
        seed: 4
        planners: [traditional]
        kinds: [random_walls, random_polygons]
        random:
          obstacles: {count: [0, 3], radius: [0.3, 0.8], region: [[0, 0], [40, 40]],
                      influence: [1, 3]}
          sim.max_steps: [20, 40]
        """)
    plan = Plan.load(p)
    layouts = {}
    for i in range(24):
        scn = plan.scenario(plan.episode(i), 0)
        layouts.setdefault(len(scn.obstacles), set()).add(tuple(o.kind for o in scn.obstacles))
    assert any(len(v) > 1 for v in layouts.values())  # the input that failed
    rows = run_task(plan, Task.one("traditional", 0, tuple(range(24))))
    assert all(r["outcome"] != "error" for r in rows)
    for r in rows[:3]:
        _replays(cli, p, r, tmp_path / f"ep{r['episode']}.yaml")


def test_a_map_base_sweeps_and_replays(cli: Callable[..., Any], write: Callable[..., Path],
                                       tmp_path: Path) -> None:
    """A base with a ROS map (`map:`): its walls are read for every drawn world, a start
    drawn inside a wall is redrawn (`invalid`), and an exported world replays its row."""
    p = write(f"""\
        base: {DEAD_END}
        episodes: 12
        seed: 2
        planners: [traditional]
        random:
          robot.start: [[0, 0], [100, 60]]
          sim.max_steps: [40, 60]
        """)
    plan = Plan.load(p)
    eps = [plan.episode(i) for i in range(12)]
    assert sum(e.redraws["invalid"] for e in eps) > 0
    for e in eps:
        assert plan.scenario(e, 0).obstacles[-1].kind == "map"
    rows = run_task(plan, Task.one("traditional", 0, (2, 7)))
    assert {r["outcome"] for r in rows} <= {"reached", "stuck", "timeout", "collision"}
    for r in rows:
        _replays(cli, p, r, tmp_path / f"ep{r['episode']}.yaml")


def test_escape_variants_export_and_replay(cli: Callable[..., Any], write: Callable[..., Path],
                                           tmp_path: Path) -> None:
    """`sweep export --planner fuzzy+wall_follow` writes planner.kind fuzzy with
    planner.escape wall_follow (a variant name is not a planner.kind), and `run` replays."""
    p = write("""\
        episodes: 6
        seed: 1
        planners: [traditional+random_walk, fuzzy+wall_follow]
        kinds: [random_walls]
        """)
    plan = Plan.load(p)
    rows = run_task(plan, Task((0, 1), tuple((0, name, (0, 1)) for name in plan.spec.planners)))
    for r in rows:
        out = tmp_path / f"ep{r['episode']}-{r['planner']}.yaml"
        _replays(cli, p, r, out)
        planner = load_scenario(out).planner
        assert f"{planner.kind}+{planner.escape}" == r["planner"]


# --------------------------------------------------------------------------- statistics


def _reference(rows: list[dict[str, str]]) -> dict[str, Any]:
    """The summary's counts, Wilson intervals and exact McNemar p-values, from the CSV text
    alone: math.comb for the binomial tail, the Wilson formula written out again."""
    units: dict[tuple[str, str], dict[str, str]] = {}
    for r in rows:
        units.setdefault((r["episode"], r["grid"]), {})[r["planner"]] = r["outcome"]
    names = list(dict.fromkeys(r["planner"] for r in rows))
    z = 1.959963984540054
    out: dict[str, Any] = {"planners": {}, "pairs": []}
    for p in names:
        n = len(units)
        k = sum(u[p] == "reached" for u in units.values())
        phat = k / n
        centre = (phat + z * z / (2 * n)) / (1 + z * z / n)
        half = z * math.sqrt(phat * (1 - phat) / n + z * z / (4 * n * n)) / (1 + z * z / n)
        out["planners"][p] = (k, n, centre - half, centre + half)
    for i, a in enumerate(names):
        for b in names[i + 1:]:
            ao = sum(u[a] == "reached" != u[b] for u in units.values())
            bo = sum(u[b] == "reached" != u[a] for u in units.values())
            m = ao + bo
            p_value = 1.0 if m == 0 else min(
                1.0, 2 * sum(math.comb(m, j) for j in range(min(ao, bo) + 1)) / 2**m)
            out["pairs"].append((a, b, ao, bo, p_value))
    return out


def test_summary_equals_independent_references(cli: Callable[..., Any],
                                               write: Callable[..., Path],
                                               tmp_path: Path) -> None:
    """`sweep --json` on a real sweep (three planners, two grid points) against the CSV it
    wrote, recomputed from scratch, and the p-values against scipy.stats.binomtest."""
    stats = pytest.importorskip("scipy.stats")
    p = write(f"""\
        base: {FIG4}
        episodes: 10
        seed: 3
        planners: [traditional, improved, fuzzy]
        random:
          obstacles: {{count: [2, 5], radius: [0.3, 1.0], speed: [0.0, 0.5],
                      region: [[0, 0], [40, 40]], influence: [3, 6]}}
          goal.position: [[30, 30], [40, 40]]
          robot.start: [[0, 0], [5, 5]]
          sim.max_steps: [50, 110]
        grid:
          planner.xi: [50, 200]
        """)
    out = tmp_path / "r.csv"
    res = cli("sweep", p, "-o", out, "--workers", 1, "--json")
    assert res.exit_code == 0, res.stderr
    s = json.loads(res.stdout)
    for key in ("planners", "pairs", "episodes", "episode_steps", "redrawn", "wall_s",
                "results"):
        assert key in s, key
    with out.open(newline="") as f:
        rows = list(csv.DictReader(f))
    ref = _reference(rows)
    assert s["episodes"] == 10 and s["results"] == str(out)
    for name, (k, n, lo, hi) in ref["planners"].items():
        got = s["planners"][name]
        assert (got["successes"], got["episodes"]) == (k, n) == (k, 20)
        assert got["success_rate"] == k / n
        for a, b in zip(got["wilson95"], (lo, hi), strict=True):
            assert math.isclose(a, b, rel_tol=0, abs_tol=1e-12)
        for outcome, key in (("collision", "collisions"), ("stuck", "stuck"),
                             ("timeout", "timeout")):
            assert got[key] == sum(r["outcome"] == outcome for r in rows
                                   if r["planner"] == name)
    # short runs time some planners out: they differ on some worlds
    assert any(a_only + b_only for *_, a_only, b_only, _ in ref["pairs"])
    for (a, b, ao, bo, p_value), got in zip(ref["pairs"], s["pairs"], strict=True):
        assert (got["a"], got["b"], got["a_only"], got["b_only"]) == (a, b, ao, bo)
        assert math.isclose(got["p_value"], p_value, rel_tol=1e-12)
        if ao + bo:
            assert math.isclose(got["p_value"], stats.binomtest(ao, ao + bo).pvalue,
                                rel_tol=1e-9)


def test_one_episode_one_planner_summary_reads_right(cli: Callable[..., Any],
                                                     write: Callable[..., Path],
                                                     tmp_path: Path) -> None:
    """The smallest sweep: one world, one planner (all successes, no pairs): the interval
    is Wilson's for 1 of 1 and the tables say '1 world (1 episode)'."""
    p = write(f"base: {FIG4}\nepisodes: 1\nplanners: [fuzzy]\n", "one")
    res = cli("sweep", p, "-o", tmp_path / "one.csv", "--workers", 1)
    assert res.exit_code == 0, res.stderr
    assert "one: 1 world (1 episode)" in res.stdout
    assert "medians over the 1 world the planner reached" in res.stdout
    assert "0 worlds redrawn" in res.stdout and "McNemar" not in res.stdout
    s = json.loads(cli("sweep", "report", tmp_path / "one.csv", "--json").stdout)
    z2 = 1.959963984540054 ** 2
    assert s["pairs"] == [] and s["planners"]["fuzzy"]["successes"] == 1
    assert math.isclose(s["planners"]["fuzzy"]["wilson95"][0], 1 / (1 + z2),
                        rel_tol=1e-12)


def test_a_swallowed_interrupt_still_stops_the_sweep(write: Callable[..., Path],
                                                     tmp_path: Path) -> None:
    """SIGTERM whose exception a library swallowed (it landed in logging's at-fork lock
    release as the pool started a worker: the sweep ran on and exited 0) stops the sweep
    after the batch that finishes next, with the rows so far."""
    import contextlib
    import signal

    from fuzzapf_cli.io_safety import Interrupted
    from fuzzapf_cli.sweep import read_table, run_sweep

    plan = Plan.load(write(f"""\
        base: {FIG4}
        episodes: 6
        planners: [traditional]
        batch: 1
        random:
          sim.max_steps: [5, 10]
        """))
    seen: list[int] = []

    def progress(done: int, total: int) -> None:
        seen.append(done)
        if len(seen) == 2:
            with contextlib.suppress(Interrupted):  # as "Exception ignored in ..." does
                signal.raise_signal(signal.SIGTERM)

    out = tmp_path / "r.csv"
    result = run_sweep(plan, out, workers=1, progress=progress)
    assert result.interrupted and result.exit_code == 143
    assert len(result.rows) == len(read_table(out)) == 1 < 6
