"""CLI polish a new user asked for: help screens, starter scenarios, figure resolution."""

from __future__ import annotations

import subprocess
import sys
from collections.abc import Callable
from pathlib import Path

import pytest
from PIL import Image

from fuzzapf_cli.scenario import load_scenario

SCREENS = ["run", "compare", "validate", "plot", "inspect", "diff", "init", "schema",
           "fuzzy", "fuzzy eval", "fuzzy show", "fuzzy surface"]


@pytest.mark.parametrize("screen", SCREENS)
def test_help_shows_no_bool_type_for_flags(cli: Callable, screen: str) -> None:
    result = cli(*screen.split(), "--help")
    assert result.exit_code == 0
    assert "<bool>" not in result.stdout


def test_help_paragraphs_have_no_hard_line_breaks() -> None:
    """Every command's help text: paragraphs are single lines that rich wraps itself."""
    import typer.main

    from fuzzapf_cli.cli import app

    def walk(cmd: object, name: str) -> list[tuple[str, str]]:
        found = [(name, getattr(cmd, "help", None) or "")]
        for sub_name, sub in getattr(cmd, "commands", {}).items():
            found += walk(sub, f"{name} {sub_name}")
        return found

    for name, text in walk(typer.main.get_command(app), "fuzzapf"):
        for par in text.split("\n\n"):
            assert "\n" not in par.strip(), f"{name}: {par!r}"


def test_piped_output_keeps_long_lines_whole(tmp_path: Path) -> None:
    deep = tmp_path / ("a_rather_long_folder_name_" * 3) / "and_a_long_log_name.mcap"
    proc = subprocess.run([sys.executable, "-m", "fuzzapf_cli.cli", "run",
                           "fig4_goal_near_obstacle", "-p", "fuzzy", "-o", str(deep), "--check"],
                          capture_output=True, text=True, timeout=120, check=False)
    assert proc.returncode == 0, proc.stderr
    lines = proc.stdout.splitlines()
    assert any(str(deep) in line for line in lines), proc.stdout
    assert any(line.startswith("✓ check passed: ") and line.endswith("outcome reached")
               for line in lines), proc.stdout


def test_init_writes_a_starter_that_validates_and_runs(cli: Callable, tmp_path: Path) -> None:
    target = tmp_path / "new" / "world.yaml"
    result = cli("init", target)
    assert result.exit_code == 0 and f"wrote {target}" in result.stderr
    text = target.read_text()
    assert text.count("#") > 10  # commented
    scn = load_scenario(target)
    assert len(scn.obstacles) == 2 and scn.obstacles[1].velocity_schedule
    assert cli("validate", target).exit_code == 0
    assert cli("run", target, "--no-log").exit_code == 0
    again = cli("init", target)
    assert again.exit_code == 2 and "--force" in again.stderr
    assert cli("init", target, "--force").exit_code == 0
    assert cli("init", "-").stdout == text


def test_dpi_sets_the_figure_resolution(cli: Callable, tmp_path: Path) -> None:
    log = tmp_path / "r.mcap"
    assert cli("run", "fig4_goal_near_obstacle", "-o", log).exit_code == 0
    sizes = {}
    for dpi in ("40", "80"):
        out = tmp_path / f"f{dpi}.png"
        assert cli("plot", log, "-o", out, "--dpi", dpi).exit_code == 0
        sizes[dpi] = Image.open(out).size
    assert sizes["80"][0] == pytest.approx(2 * sizes["40"][0], abs=2)
    gif = tmp_path / "a.gif"
    assert cli("plot", log, "-o", gif, "--dpi", "36", "--stride", "40").exit_code == 0
    assert Image.open(gif).size[0] < 250


def test_the_foxglove_layout_names_topics_and_fields_the_log_has() -> None:
    import json

    from fuzzapf_cli.log import CHANNELS, schema_bytes
    from fuzzapf_cli.log.topics import MAP_CHANNEL

    layout = json.loads((Path(__file__).parents[1] / "docs" / "foxglove-layout.json").read_text())
    panels = layout["configById"]
    assert {p.split("!")[0] for p in panels} == {"3D", "Plot"}
    assert set(panels["3D!fuzzapf"]["topics"]) <= {*CHANNELS, *MAP_CHANNEL}
    for name, cfg in panels.items():
        for path in cfg.get("paths", []):
            topic, key = path["value"].split(".", 1)
            props = json.loads(schema_bytes(topic))["properties"]
            assert key.split("[")[0] in props, (name, path["value"])

    def leaves(node: object) -> list[str]:
        return [node] if isinstance(node, str) else leaves(node["first"]) + leaves(node["second"])

    assert sorted(leaves(layout["layout"])) == sorted(panels)


def test_quiet_silences_notes_but_not_errors(tmp_path: Path) -> None:
    def fuzzapf(*args: str) -> subprocess.CompletedProcess[str]:
        return subprocess.run([sys.executable, "-m", "fuzzapf_cli.cli", *args],
                              capture_output=True, text=True, timeout=120, check=False)

    log = tmp_path / "r.mcap"
    loud = fuzzapf("run", "fig4_goal_near_obstacle", "-o", str(log), "--json")
    assert f"log: {log}" in loud.stderr
    quiet = fuzzapf("run", "fig4_goal_near_obstacle", "-o", str(log), "--json", "--quiet")
    assert quiet.returncode == 0 and quiet.stderr == "" and '"outcome"' in quiet.stdout
    bad = fuzzapf("--quiet", "inspect", str(tmp_path / "missing.mcap"))
    assert bad.returncode == 2 and "no such file" in bad.stderr


def _commands() -> list[tuple[str, object]]:
    import typer.main

    from fuzzapf_cli.cli import app

    def walk(cmd: object, name: str) -> list[tuple[str, object]]:
        found = [(name, cmd)]
        for sub_name, sub in getattr(cmd, "commands", {}).items():
            found += walk(sub, f"{name} {sub_name}".strip())
        return found

    return walk(typer.main.get_command(app), "")


def test_no_help_screen_shows_a_bool_type(cli: Callable) -> None:
    """Every command, including the ones added after SCREENS was written."""
    names = [name for name, _ in _commands()]
    assert set(SCREENS) <= set(names)
    for name in names:
        result = cli(*name.split(), "--help")
        assert result.exit_code == 0, name
        assert "<bool>" not in result.stdout, name


def test_option_help_has_no_hard_line_breaks() -> None:
    for name, cmd in _commands():
        for param in getattr(cmd, "params", []):
            text = getattr(param, "help", None) or ""
            assert "\n" not in text, f"fuzzapf {name} {param.name}: {text!r}"


def test_the_gif_shows_a_progress_bar_on_a_terminal(cli: Callable, tmp_path: Path,
                                                   monkeypatch: pytest.MonkeyPatch) -> None:
    import io

    from rich.console import Console

    from fuzzapf_cli.cli import log_cmds

    log = tmp_path / "r.mcap"
    assert cli("run", "fig4_goal_near_obstacle", "-o", log).exit_code == 0
    screen = io.StringIO()
    monkeypatch.setattr(log_cmds, "err", Console(file=screen, force_terminal=True, width=100))
    assert cli("plot", log, "-o", tmp_path / "a.gif", "--stride", "4").exit_code == 0
    assert "a.gif frames" in screen.getvalue()


def test_the_readme_points_to_the_layout_and_the_scenario_keys() -> None:
    readme = (Path(__file__).parents[1] / "README.md").read_text(encoding="utf-8")
    assert "docs/foxglove-layout.json" in readme
    for key in ("units.meters_per_unit", "sim.dt", "sim.max_steps", "sim.seed",
                "robot.speed", "robot.max_accel", "velocity_schedule"):
        assert f"`{key}" in readme or f".{key}`" in readme, key


def test_every_output_option_creates_missing_folders_and_says_so(cli: Callable,
                                                                 tmp_path: Path) -> None:
    outputs = {(name, p.name) for name, cmd in _commands() for p in getattr(cmd, "params", [])
               if {"-o", "--out"} & set(getattr(p, "opts", ())) or (name, p.name) == ("init",
                                                                                    "file")}
    assert len(outputs) >= 8, outputs
    for name, param in outputs:
        (help_text,) = [p.help for n, c in _commands() if n == name
                        for p in c.params if p.name == param]
        assert "missing folders are created" in (help_text or "").lower(), (name, param)
    csv_in = tmp_path / "in.csv"
    csv_in.write_text("d,theta\n0.3,0.2\n")
    new = tmp_path / "not" / "yet"
    for args in (("fuzzy", "eval", "eta", "--csv", csv_in, "-o", new / "eta.csv"),
                 ("schema", "-o", new / "s.json"), ("sweep", "schema", "-o", new / "w.json"),
                 ("init", new / "i.yaml")):
        result = cli(*args)
        assert result.exit_code == 0, (args, result.stdout, result.stderr)
        assert Path(args[-1]).is_file(), args
    assert (new / "eta.csv").read_text().splitlines()[0] == "d,theta,eta"
