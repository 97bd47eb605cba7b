"""The command line: `run`, `compare`, `inspect`, their JSON contract and exit codes.

Runs go through typer's CliRunner in-process (the `cli` fixture); stdout and stderr are
separate, so `--json` output is checked to be exactly one JSON document.
"""

from __future__ import annotations

import io
import json
import math
from collections.abc import Callable
from pathlib import Path
from typing import Any

import numpy as np
import pytest
from rich.console import Console

from fuzzapf_cli.planners import planner_names
from fuzzapf_cli.report import (
    CONTRACT_FIELDS,
    SPARK_CHARS,
    StepProgress,
    best_values,
    resample,
    sparkline,
)

OUTCOMES = {"reached", "collision", "stuck", "timeout"}
FAST = "fig4_goal_near_obstacle"  # a bundled scenario that runs in well under a second
FAST2 = "head_on"

# A straight run to the goal with no obstacles: reaches it in ten steps with any planner.
OPEN_FIELD = """\
robot: {{start: [0, 0], velocity: [1, 0]}}
goal: {{position: [10, 0]}}
planner: {{kind: fuzzy}}
{expect}
"""


def _json(result: Any) -> Any:
    """The single JSON document on stdout (fails if there is anything else there)."""
    return json.loads(result.stdout)


# --------------------------------------------------------------------------- run


def test_run_json_has_the_contract_fields_in_order_with_their_types(cli: Callable) -> None:
    result = cli("run", FAST, "--planner", "fuzzy", "--no-log", "--json")
    assert result.exit_code == 0, result.stderr
    s = _json(result)
    assert tuple(s)[: len(CONTRACT_FIELDS)] == CONTRACT_FIELDS
    assert s["scenario"] == FAST and s["planner"] == "fuzzy"
    assert s["outcome"] in OUTCOMES
    assert isinstance(s["steps"], int) and s["steps"] > 0
    for key in ("sim_time", "path_length", "min_clearance", "mean_force", "heading_smoothness"):
        assert isinstance(s[key], float) and math.isfinite(s[key]), key
    assert isinstance(s["collisions"], int) and isinstance(s["oscillations"], int)
    assert s["log"] is None
    assert s["collisions"] == int(s["outcome"] == "collision")
    assert s["time_to_goal"] == (s["sim_time"] if s["outcome"] == "reached" else None)
    assert isinstance(s["reason"], str) and s["reason"]
    assert "expected" in s


def test_run_without_a_scenario_runs_the_papers_fig6(cli: Callable) -> None:
    result = cli("run", "--no-log", "--json")
    assert result.exit_code == 0, result.stderr
    assert _json(result)["scenario"] == "fig6_moving"


def test_run_text_report_has_outcome_metrics_and_trace(cli: Callable) -> None:
    result = cli("run", FAST, "--planner", "fuzzy", "--no-log")
    assert result.exit_code == 0, result.stderr
    text = result.stdout
    for fragment in ("outcome:", "path length", "min clearance", "|F_total|", "mean fuzzy η",
                     "log: not written"):
        assert fragment in text, fragment
    assert any(ch in text for ch in SPARK_CHARS)


def test_run_traditional_trace_has_no_fuzzy_eta(cli: Callable) -> None:
    result = cli("run", FAST, "--planner", "traditional", "--no-log")
    assert result.exit_code == 0, result.stderr
    assert "mean fuzzy η" not in result.stdout


def test_run_writes_the_log_to_out_and_says_where(cli: Callable, tmp_path: Path) -> None:
    target = tmp_path / "sub" / "r.mcap"
    result = cli("run", FAST, "--out", target, "--json")
    assert result.exit_code == 0, result.stderr
    assert target.is_file() and target.stat().st_size > 0
    assert _json(result)["log"] == str(target)
    assert str(target) in result.stderr  # with --json the log line goes to stderr

    text = cli("run", FAST, "--out", target)
    assert text.exit_code == 0, text.stderr
    assert f"log: {target}" in text.stdout.replace("\n", "")


def test_run_default_log_path_is_runs_scenario_planner(
    cli: Callable, tmp_path: Path, monkeypatch: pytest.MonkeyPatch
) -> None:
    monkeypatch.chdir(tmp_path)
    result = cli("run", FAST, "--planner", "traditional", "--json")
    assert result.exit_code == 0, result.stderr
    assert _json(result)["log"] == f"runs/{FAST}-traditional.mcap"
    assert (tmp_path / "runs" / f"{FAST}-traditional.mcap").is_file()


def test_check_fails_with_exit_1_on_a_wrong_expectation(
    cli: Callable, write_scenario: Callable
) -> None:
    path = write_scenario(OPEN_FIELD.format(expect="expect: {fuzzy: stuck}"))
    result = cli("run", path, "--no-log", "--check")
    assert result.exit_code == 1
    assert "check failed" in result.stdout and "expect.fuzzy = stuck" in result.stdout
    assert "reached" in result.stdout

    as_json = cli("run", path, "--no-log", "--check", "--json")
    assert as_json.exit_code == 1
    s = _json(as_json)  # stdout stays one JSON document; the verdict is on stderr
    assert (s["expected"], s["outcome"]) == ("stuck", "reached")
    assert "check failed" in as_json.stderr


def test_check_passes_on_a_met_expectation_and_says_when_there_is_none(
    cli: Callable, write_scenario: Callable
) -> None:
    path = write_scenario(OPEN_FIELD.format(expect="expect: {fuzzy: reached}"))
    result = cli("run", path, "--no-log", "--check")
    assert result.exit_code == 0, result.stdout
    assert "check passed" in result.stdout

    # --planner traditional: the scenario sets no expectation for it
    other = cli("run", path, "--planner", "traditional", "--no-log", "--check")
    assert other.exit_code == 0
    assert "nothing to check" in other.stdout


def test_unknown_planner_exits_2_listing_the_choices(cli: Callable) -> None:
    result = cli("run", FAST, "--planner", "fuzy", "--no-log")
    assert result.exit_code == 2
    assert "unknown planner 'fuzy'" in result.stderr
    assert "did you mean 'fuzzy'" in result.stderr
    for name in planner_names():
        assert name in result.stderr
    assert "Traceback" not in result.stdout + result.stderr


@pytest.mark.parametrize("name", ["fuzy", "fuzzy+teleport", "teleport+wall_follow"])
def test_unknown_planner_is_worded_as_the_registry_everywhere(cli: Callable,
                                                              tmp_path: Path,
                                                              name: str) -> None:
    """run, compare, a scenario's planner.kind and a sweep's planners: one message, the
    registry's `unknown_planner` (run and compare had a wording of their own)."""
    from fuzzapf_cli.planners.registry import unknown_planner

    message = unknown_planner(name)
    assert message is not None
    for args in (("run", FAST, "--planner", name, "--no-log"), ("compare", name, "vs", "fuzzy")):
        result = cli(*args)
        assert result.exit_code == 2, args
        assert f"error: {message}" in result.stderr, args
    scn = tmp_path / "s.yaml"
    scn.write_text(f"robot: {{start: [0, 0]}}\ngoal: {{position: [5, 5]}}\n"
                   f"planner: {{kind: {name}}}\n")
    sweep = tmp_path / "w.yaml"
    sweep.write_text(f"base: {FAST}\nepisodes: 2\nplanners: [{name}]\n")
    # planner.kind names no variant (an escape is planner.escape)
    for args, said in ((("validate", scn), unknown_planner(name, variants=False)),
                       (("sweep", sweep), message)):
        result = cli(*args)
        assert result.exit_code == 2, args
        assert str(said) in result.stdout + result.stderr, args


def test_out_and_no_log_together_exit_2(cli: Callable, tmp_path: Path) -> None:
    result = cli("run", FAST, "--out", tmp_path / "x.mcap", "--no-log")
    assert result.exit_code == 2
    assert "--no-log" in result.stderr


def test_bad_scenario_and_bad_option_exit_2_without_traceback(
    cli: Callable, write_scenario: Callable
) -> None:
    bad = write_scenario("robot: {start: [0, 0]}\ngoal: {position: [1, 1]}\nobstacle: []\n")
    for args in (("run", bad, "--no-log"), ("run", "no_such_scenario"),
                 ("run", "--bogus"), ("compare", "fuzzy", "--bogus")):
        result = cli(*args)
        assert result.exit_code == 2, args
        assert "Traceback" not in result.stdout + result.stderr


@pytest.mark.parametrize("command", ["run", "compare", "inspect", "validate", "schema",
                                     "scenarios"])
def test_every_command_help_teaches_with_an_example(cli: Callable, command: str) -> None:
    result = cli(command, "--help")
    assert result.exit_code == 0
    assert "Example:" in result.stdout
    assert "Usage:" in result.stdout


# --------------------------------------------------------------------------- compare


def test_compare_vs_sugar_over_two_scenarios_json(cli: Callable) -> None:
    result = cli("compare", "traditional", "vs", "fuzzy", "--scenario", FAST,
                 "--scenario", FAST2, "--json", "--no-log")
    assert result.exit_code == 0, result.stderr
    results = _json(result)["results"]
    assert len(results) == 4
    assert [(r["scenario"], r["planner"]) for r in results] == [
        (FAST, "traditional"), (FAST, "fuzzy"), (FAST2, "traditional"), (FAST2, "fuzzy")]
    single = _json(cli("run", FAST, "--planner", "fuzzy", "--no-log", "--json"))
    assert list(results[1]) == list(single)  # the same summary objects as `run --json`
    assert results[1] == single


def test_compare_text_table_and_unknown_planner(cli: Callable) -> None:
    result = cli("compare", "traditional", "fuzzy", "-s", FAST, "--no-log")
    assert result.exit_code == 0, result.stderr
    for fragment in (FAST, "traditional", "fuzzy", "outcome", "clear."):
        assert fragment in result.stdout
    bad = cli("compare", "traditional", "vs", FAST)
    assert bad.exit_code == 2
    assert "--scenario" in bad.stderr  # a scenario given as a planner gets a hint


def test_compare_writes_one_log_per_run(
    cli: Callable, tmp_path: Path, monkeypatch: pytest.MonkeyPatch
) -> None:
    monkeypatch.chdir(tmp_path)
    result = cli("compare", "traditional", "vs", "fuzzy", "-s", FAST, "--json")
    assert result.exit_code == 0, result.stderr
    logs = [r["log"] for r in _json(result)["results"]]
    assert logs == [f"runs/{FAST}-traditional.mcap", f"runs/{FAST}-fuzzy.mcap"]
    assert all((tmp_path / p).is_file() for p in logs)


def test_compare_two_readings_side_by_side(
    cli: Callable, tmp_path: Path, monkeypatch: pytest.MonkeyPatch
) -> None:
    """`fuzzy@paper vs fuzzy@robust`: two rows, two logs, each run under its reading; the
    expect block (stated for the file's reading) checks only the run that matches it."""
    monkeypatch.chdir(tmp_path)
    result = cli("compare", "fuzzy@paper", "vs", "fuzzy@robust", "-s",
                 "narrow_channel_oscillation", "--json")
    assert result.exit_code == 0, result.stderr
    paper, robust = _json(result)["results"]
    assert (paper["planner"], robust["planner"]) == ("fuzzy@paper", "fuzzy@robust")
    # measured: the raw goal factor stops the robot before the corridor (docs/model.md)
    assert (paper["outcome"], robust["outcome"]) == ("stuck", "reached")
    assert (paper["expected"], robust["expected"]) == ("stuck", None)
    assert paper["log"] != robust["log"] and (tmp_path / robust["log"]).is_file()
    plain = _json(cli("run", "narrow_channel_oscillation", "-p", "fuzzy", "--no-log", "--json"))
    assert {k: v for k, v in plain.items() if k not in ("planner", "log")} == {
        k: v for k, v in paper.items() if k not in ("planner", "log")}
    bad = cli("compare", "fuzzy@robsut", "-s", FAST, "--no-log")
    assert bad.exit_code == 2 and "unknown reading 'robsut'" in bad.stderr


def test_best_values_prefer_runs_that_reached() -> None:
    rows = [
        {"outcome": "stuck", "steps": 10, "sim_time": 10.0, "path_length": 5.0,
         "min_clearance": 9.0, "oscillations": 0, "heading_smoothness": 0.1},
        {"outcome": "reached", "steps": 50, "sim_time": 50.0, "path_length": 40.0,
         "min_clearance": 1.0, "oscillations": 3, "heading_smoothness": 2.0},
        {"outcome": "reached", "steps": 60, "sim_time": 60.0, "path_length": 30.0,
         "min_clearance": 2.0, "oscillations": 1, "heading_smoothness": 1.0},
    ]
    best = best_values(rows)
    assert best["steps"] == 50 and best["sim_time"] == 50.0  # the stuck run does not count
    assert best["path_length"] == 30.0 and best["heading_smoothness"] == 1.0
    assert best["min_clearance"] == 9.0 and best["oscillations"] == 0  # all runs count
    assert "steps" not in best_values([rows[0]])  # nothing reached: no best time


# --------------------------------------------------------------------------- inspect


def test_inspect_a_written_log_json_and_text(cli: Callable, tmp_path: Path) -> None:
    log = tmp_path / "r.mcap"
    ran = _json(cli("run", FAST, "--planner", "fuzzy", "--out", log, "--json"))
    result = cli("inspect", log, "--json")
    assert result.exit_code == 0, result.stderr
    info = _json(result)
    assert info["scenario"] == FAST and info["planner"] == "fuzzy"
    assert info["outcome"] == ran["outcome"]
    assert info["metrics"]["steps"] == ran["steps"]
    assert info["topics"] and all(
        t["messages"] > 0 and t["schema"] for t in info["topics"].values())

    text = cli("inspect", log)
    assert text.exit_code == 0, text.stderr
    for fragment in (FAST, "fuzzy", ran["outcome"], "topics", "messages"):
        assert fragment in text.stdout
    assert next(iter(info["topics"])) in text.stdout


def test_inspect_bad_files_exit_2_with_a_message(cli: Callable, tmp_path: Path) -> None:
    not_mcap = tmp_path / "notes.mcap"
    not_mcap.write_text("hello, I am not an MCAP file\n", encoding="utf-8")
    log = tmp_path / "whole.mcap"
    assert cli("run", FAST, "--out", log, "--json").exit_code == 0
    truncated = tmp_path / "cut.mcap"
    truncated.write_bytes(log.read_bytes()[: log.stat().st_size // 2])
    for path in (tmp_path / "missing.mcap", not_mcap, truncated):
        result = cli("inspect", path)
        assert result.exit_code == 2, path
        assert path.name in result.stderr
        assert "Traceback" not in result.stdout + result.stderr
        assert result.stdout == ""


# --------------------------------------------------------------------------- sparklines


def test_sparkline_maps_lowest_and_highest_to_the_end_characters() -> None:
    assert sparkline([0, 1, 2, 3, 4, 5, 6, 7]) == SPARK_CHARS
    assert sparkline([5, 0, 10]) == SPARK_CHARS[4] + SPARK_CHARS[0] + SPARK_CHARS[-1]


def test_sparkline_edge_cases() -> None:
    assert sparkline([]) == ""
    assert sparkline([3.0, 3.0, 3.0]) == SPARK_CHARS[0] * 3  # constant: bottom row
    assert sparkline([1.0, math.nan, 2.0]) == SPARK_CHARS[0] + " " + SPARK_CHARS[-1]
    assert sparkline([math.inf, math.nan]) == "  "
    # fixed scale: values outside are clipped
    assert sparkline([-5.0, 0.5, 99.0], lo=0.0, hi=1.0) == (
        SPARK_CHARS[0] + SPARK_CHARS[4] + SPARK_CHARS[-1])


def test_sparkline_resamples_long_series_to_the_width() -> None:
    values = np.sin(np.linspace(0, 6 * math.pi, 1000))
    line = sparkline(values, width=60)
    assert len(line) == 60 and set(line) <= set(SPARK_CHARS)
    assert len(sparkline(range(10), width=60)) == 10  # short series: one column per sample
    with pytest.raises(ValueError):
        sparkline([1, 2], width=0)


def test_resample_reducers_keep_dips_and_peaks() -> None:
    series = np.ones(100)
    series[37] = -1.0  # one deep dip
    series[71] = 5.0  # one spike
    lows, highs, means = (resample(series, 10, r) for r in ("min", "max", "mean"))
    assert lows.shape == (10,) and lows[3] == -1.0 and lows.min() == -1.0
    assert highs[7] == 5.0
    assert means[3] == pytest.approx(0.8)
    assert np.array_equal(resample([1, 2, 3], 10), [1.0, 2.0, 3.0])


# --------------------------------------------------------------------------- progress


def test_progress_bar_only_on_a_terminal_and_only_for_long_runs() -> None:
    buf = io.StringIO()
    term = Console(file=buf, force_terminal=True, width=80)
    with StepProgress(term, "demo", after=300) as bar:
        for step in range(200):
            bar(step, 1000)
        assert not bar.shown  # a short run draws nothing
        for step in range(200, 400):
            bar(step, 1000)
        assert bar.shown
    assert not bar.shown  # removed on exit
    assert "demo" in buf.getvalue()

    # the label is a scenario name: text, not markup (a '[/x]' in it used to crash the bar)
    buf = io.StringIO()
    with StepProgress(Console(file=buf, force_terminal=True, width=80), "lab [/x]",
                      after=0) as bar:
        for step in range(20):
            bar(step, 1000)
    assert "lab [/x]" in buf.getvalue()

    quiet = io.StringIO()
    with StepProgress(Console(file=quiet, force_terminal=False), "demo", after=0) as bar:
        for step in range(500):
            bar(step, 1000)
        bar.describe("x")
        assert not bar.shown
    assert quiet.getvalue() == ""


# --------------------------------------------------------------------------- fuzzy and plot


def test_fuzzy_eval_matches_the_controller(cli):
    from fuzzapf_cli.fuzzy import paper_controllers

    result = cli("fuzzy", "eval", "eta", "--d", "0.3", "--theta", "0.2", "--json")
    assert result.exit_code == 0
    data = json.loads(result.stdout)
    expected = float(paper_controllers()["eta"].evaluate(0.3, 0.2))
    assert data == {"controller": "eta", "inputs": {"d": 0.3, "theta": 0.2}, "output": expected}
    text = cli("fuzzy", "eval", "k_v_rep", "--dv", "0.9", "--theta", "0")
    assert text.exit_code == 0 and text.stdout.startswith("k_v_rep = ")


@pytest.mark.parametrize("args", [
    ("eta", "--d", "0.3"),                       # missing theta
    ("eta", "--d", "0.3", "--theta", "0", "--dv", "1"),  # dv is not an input of eta
    ("zeta", "--d", "0.3", "--theta", "0"),      # unknown controller
])
def test_fuzzy_eval_bad_inputs_exit_2(cli, args):
    result = cli("fuzzy", "eval", *args)
    assert result.exit_code == 2
    assert "error:" in result.stderr


def test_fuzzy_show_json_is_to_dict_and_text_draws_tables(cli):
    from fuzzapf_cli.fuzzy import paper_controllers

    data = json.loads(cli("fuzzy", "show", "--json").stdout)
    assert data == json.loads(json.dumps({k: c.to_dict() for k, c in
                                          paper_controllers().items()}))
    text = cli("fuzzy", "show").stdout
    for word in ("ZD", "NH", "PBV", "LA", "rules: eta", "rules: k_v_rep", "█"):
        assert word in text


def test_fuzzy_show_uses_a_scenario_override(cli, write_scenario):
    rows = "".join("        - [SA, SA, SA, SA, SA, SA, SA, SA]\n" for _ in range(4))
    path = write_scenario("robot: {start: [0, 0]}\ngoal: {position: [5, 5]}\n"
                          "planner:\n  fuzzy:\n    eta:\n      rules:\n" + rows)
    data = json.loads(cli("fuzzy", "show", "--scenario", str(path), "--json").stdout)
    assert data["eta"]["rules"][0] == ["SA"] * 8


def test_plot_command_writes_png_and_gif(cli, tmp_path):
    log = tmp_path / "r.mcap"
    assert cli("run", "fig4_goal_near_obstacle", "--out", str(log), "--json").exit_code == 0
    png, gif = tmp_path / "p.png", tmp_path / "p.gif"
    assert cli("plot", str(log), "-o", str(png), "--panels", "forces").exit_code == 0
    assert cli("plot", str(log), "-o", str(gif), "--stride", "10").exit_code == 0
    from PIL import Image

    with Image.open(png) as im:
        assert im.width > 300 and im.height > 300
    with Image.open(gif) as im:
        assert im.n_frames > 1


def test_plot_bad_inputs_exit_2(cli, tmp_path):
    assert cli("plot", str(tmp_path / "missing.mcap"), "-o", str(tmp_path / "x.png")
               ).exit_code == 2
    bad = tmp_path / "bad.mcap"
    bad.write_text("not an mcap")
    result = cli("plot", str(bad), "-o", str(tmp_path / "x.png"))
    assert result.exit_code == 2 and "Traceback" not in result.stderr


def test_fuzzy_surface_and_compare_plot_dir(cli, tmp_path):
    out = tmp_path / "fig3.png"
    assert cli("fuzzy", "surface", "-o", str(out)).exit_code == 0 and out.stat().st_size > 10_000
    figs = tmp_path / "figs"
    result = cli("compare", "traditional", "vs", "fuzzy", "-s", "fig4_goal_near_obstacle",
                 "--no-log", "--json", "--plot", str(figs))
    assert result.exit_code == 0
    assert json.loads(result.stdout)["results"]  # stdout stays pure JSON
    assert (figs / "fig4_goal_near_obstacle.png").stat().st_size > 10_000


def test_compare_refuses_names_that_share_a_file(cli, write_scenario):
    a = write_scenario("name: a b\nrobot: {start: [0, 0]}\ngoal: {position: [3, 0]}\n", "a")
    b = write_scenario("name: a_b\nrobot: {start: [0, 0]}\ngoal: {position: [3, 0]}\n", "b")
    result = cli("compare", "fuzzy", "-s", str(a), "-s", str(b), "--no-log")
    assert result.exit_code == 2 and "same files" in result.stderr


def test_compare_runs_a_file_given_twice_once(cli):
    from fuzzapf_cli.scenario import bundled_scenarios

    path = str(bundled_scenarios()["head_on"])
    result = cli("compare", "fuzzy", "-s", "head_on", "-s", path, "--no-log", "--json")
    assert result.exit_code == 0
    assert len(json.loads(result.stdout)["results"]) == 1


def test_overflowing_scenario_names_the_file(cli, write_scenario):
    path = write_scenario("robot: {start: [0, 0], velocity: [0.5, 0]}\n"
                          "goal: {position: [1e200, 0]}\nplanner: {xi: 1e300}\n")
    result = cli("run", str(path), "--no-log")
    assert result.exit_code == 2
    assert str(path) in result.stderr and "overflow" in result.stderr


def test_names_with_square_brackets_are_printed_literally(cli, write_scenario, tmp_path):
    """Names are user text, never rich markup: '[/b]' used to crash every report (exit 1)
    and '[red]' vanished from it."""
    name = "lab [/b] [red]x"
    path = write_scenario(f"""\
        name: "{name}"
        robot: {{start: [0, 0], velocity: [0.5, 0]}}
        goal: {{position: [8, 0.3]}}
        obstacles:
          - {{position: [4, 0], name: "pillar [/2]"}}
        planner:
          fuzzy:
            eta:
              output:
                name: "gain[/x]"
                universe: [1, 100]
                sets:
                  - {{name: "[/]", mf: gauss, mean: 1, sigma: 14}}
              rules: [{", ".join(['["[/]"' + ', "[/]"' * 7 + "]"] * 4)}]
        """, "brackets")
    log = tmp_path / "b.mcap"
    for args in (("run", path, "-o", log), ("inspect", log),
                 ("compare", "traditional", "vs", "fuzzy", "-s", path, "--no-log"),
                 ("fuzzy", "show", "--scenario", path),
                 ("fuzzy", "eval", "eta", "--d", "0.3", "--theta", "0", "--scenario", path)):
        result = cli(*args)
        assert result.exit_code == 0, (args, result.stdout)
        text = " ".join(result.stdout.split())
        expected = {"run": [name, "pillar [/2]"], "inspect": [name], "compare": [name],
                    "fuzzy": ["gain[/x]"]}[args[0]]
        for fragment in expected:
            assert fragment in text, (args, fragment, text[:400])


def test_output_paths_that_are_not_files_are_refused_up_front(cli, tmp_path):
    """A trailing '/', a file as a parent folder, a FIFO: exit 2 before simulating, and the
    FIFO is left alone (the atomic rename used to replace it with a regular file)."""
    import os
    import stat

    afile = tmp_path / "afile"
    afile.write_text("x")
    fifo = tmp_path / "fifo"
    os.mkfifo(fifo)
    for target, fragment in ((f"{tmp_path}/newdir/", "names a folder"),
                             (f"{afile}/x.mcap", "is a file, not a folder"),
                             (str(fifo), "not a regular file"), (str(tmp_path), "is a folder")):
        result = cli("run", "fig4_goal_near_obstacle", "-o", target)
        assert result.exit_code == 2, target
        assert fragment in result.stderr, (target, result.stderr)
    assert stat.S_ISFIFO(os.stat(fifo).st_mode)
    assert not (tmp_path / "newdir").exists()


def test_log_written_through_a_symlink_keeps_the_link(cli, tmp_path):
    real, link = tmp_path / "real.mcap", tmp_path / "link.mcap"
    link.symlink_to(real)
    assert cli("run", "fig4_goal_near_obstacle", "-o", link).exit_code == 0
    assert link.is_symlink() and real.is_file() and real.stat().st_size > 0


def test_no_arguments_prints_the_help(cli):
    result = cli()
    assert "fuzzapf scenarios" in result.stdout and "Commands" in result.stdout
    assert "Traceback" not in result.stdout + result.stderr


def test_compare_plot_folder_is_checked_before_simulating(cli, tmp_path):
    afile = tmp_path / "afile"
    afile.write_text("x")
    result = cli("compare", "traditional", "vs", "fuzzy", "-s", "fig4_goal_near_obstacle",
                 "--no-log", "--plot", afile / "sub")
    assert result.exit_code == 2 and "cannot make this folder" in result.stderr
    assert "reached" not in result.stdout  # nothing was simulated
