"""Hostile scenario files: every one is a located problem (exit 2), never a traceback, exit 1
or minutes of parsing; the limits are documented (README "Limits and errors") and can be
raised."""

from __future__ import annotations

import time
from collections.abc import Callable
from pathlib import Path

import pytest

from fuzzapf_cli.scenario import Limits, ScenarioError, load_scenario
from fuzzapf_cli.scenario.limits import STEP_BYTES_FIXED, STEP_BYTES_PER_OBSTACLE

MINIMAL = "robot: {start: [0, 0]}\ngoal: {position: [10, 0]}\n"


def _problem(path: Path, limits: Limits | None = None) -> str:
    with pytest.raises(ScenarioError) as info:
        load_scenario(path, limits=limits)
    return str(info.value)


def _write(tmp_path: Path, text: str | bytes, name: str = "s.yaml") -> Path:
    p = tmp_path / name
    if isinstance(text, str):
        p.write_text(text, encoding="utf-8")
    else:
        p.write_bytes(text)
    return p


def test_a_nul_byte_is_a_located_problem(tmp_path: Path, cli: Callable) -> None:
    p = _write(tmp_path, "robot: {start: [0, 0]}\ngoal: {posi\x00tion: [1, 0]}\n")
    assert _problem(p) == (f"{p}:2:12: the control character U+0000 (NUL) is not allowed in "
                           "YAML text (a binary file, or a stray byte?)")
    result = cli("validate", p)
    assert result.exit_code == 2 and "internal error" not in result.output


def _bomb(levels: int) -> str:
    lines = ['a0: &a0 ["lol", "lol", "lol", "lol", "lol", "lol", "lol", "lol", "lol"]']
    lines += [f"a{i}: &a{i} [{', '.join([f'*a{i - 1}'] * 9)}]" for i in range(1, levels + 1)]
    return "\n".join(lines) + "\n"


def test_a_billion_laughs_alias_bomb_stops_at_once(tmp_path: Path) -> None:
    p = _write(tmp_path, _bomb(9))
    start = time.perf_counter()
    msg = _problem(p)
    assert time.perf_counter() - start < 5
    assert "uses of aliases" in msg and "FUZZAPF_MAX_YAML_ALIASES" in msg
    assert msg.startswith(f"{p}:1:")


def test_expanded_nodes_have_their_own_limit(tmp_path: Path) -> None:
    p = _write(tmp_path, _bomb(3))  # 9^4 values from 4 lines, 91 alias uses
    msg = _problem(p, Limits(max_nodes=1000))
    assert "more than 1,000 values after expanding aliases" in msg
    assert "FUZZAPF_MAX_YAML_NODES" in msg


def test_five_thousand_nested_brackets_say_too_deep_with_a_line(tmp_path: Path) -> None:
    p = _write(tmp_path, "[" * 5000 + "\n")
    msg = _problem(p)
    assert msg.startswith(f"{p}:1:65: nested too deep (more than 64 levels")
    assert "recursive" not in msg


def test_a_recursive_anchor_is_located(tmp_path: Path) -> None:
    p = _write(tmp_path, MINIMAL + "obstacles: &o [*o]\n")
    assert "a recursive anchor" in _problem(p)
    assert _problem(p).startswith(f"{p}:3:")


@pytest.mark.parametrize("text", [
    "robot: !!python/object:os.system {start: [0, 0]}\ngoal: {position: [1, 0]}\n",
    "!!python/object/apply:os.system [ls]\n",
    MINIMAL + "name: !!python/name:os.system ''\n",
    MINIMAL + "sim: !custom {dt: 1}\n",
])
def test_unknown_tags_get_their_own_message(tmp_path: Path, text: str) -> None:
    msg = _problem(_write(tmp_path, text))
    assert "unknown tag" in msg and "must be a mapping" not in msg


def test_a_large_file_is_refused_before_parsing(tmp_path: Path) -> None:
    p = _write(tmp_path, MINIMAL + "#" * 5000 + "\n")
    msg = _problem(p, Limits(max_file_bytes=4096))
    assert msg == (f"{p}: larger than the limit of 4.0 KiB for a scenario file; raise it "
                   "with FUZZAPF_MAX_FILE_BYTES=SIZE (e.g. 64M)")


OBSTACLES = MINIMAL + "obstacles:\n" + "  - {position: [5, 3]}\n" * 12


def test_too_many_obstacles_and_the_override(tmp_path: Path, cli: Callable,
                                             monkeypatch: pytest.MonkeyPatch) -> None:
    p = _write(tmp_path, OBSTACLES)
    monkeypatch.setenv("FUZZAPF_MAX_OBSTACLES", "10")
    assert _problem(p).startswith(f"{p}:4:3: obstacles: 12 obstacles, more than the limit "
                                  "of 10; raise it with --max-obstacles N")
    assert cli("validate", p).exit_code == 2
    assert cli("validate", p, "--max-obstacles", "12").exit_code == 0
    monkeypatch.setenv("FUZZAPF_MAX_OBSTACLES", "12")
    assert load_scenario(p).obstacles[11].position == (5, 3)


def test_max_steps_times_bodies_against_memory(tmp_path: Path) -> None:
    p = _write(tmp_path, MINIMAL + "sim: {max_steps: 100000000}\nobstacles:\n"
               "  - {position: [5, 3]}\n")
    msg = _problem(p, Limits(max_memory_bytes=1024 ** 3))
    assert msg.startswith(f"{p}:3:18: sim.max_steps: 100,000,000 steps × 2 bodies would hold")
    assert "more than the limit of 1.0 GiB" in msg and "FUZZAPF_MAX_MEMORY" in msg


def test_the_memory_estimate_covers_the_record() -> None:
    """The estimate (limits.py) holds at least the engine's Record per step."""
    from fuzzapf_cli.engine import simulate
    from fuzzapf_cli.scenario import parse_scenario

    k = 3
    scn = parse_scenario(MINIMAL + "obstacles:\n" + "  - {position: [5, 30]}\n" * k)
    rec = simulate(scn, "fuzzy").record
    per_step = sum(a.nbytes for a in rec.arrays().values()) / len(rec)
    assert per_step * 2 <= STEP_BYTES_FIXED + k * STEP_BYTES_PER_OBSTACLE


def test_a_bad_limit_setting_is_a_user_error(cli: Callable, tmp_path: Path,
                                             monkeypatch: pytest.MonkeyPatch) -> None:
    monkeypatch.setenv("FUZZAPF_MAX_MEMORY", "lots")
    result = cli("validate", _write(tmp_path, MINIMAL))
    assert result.exit_code == 2
    assert "FUZZAPF_MAX_MEMORY='lots': expected a positive whole number" in result.stderr


def test_sizes_take_binary_suffixes(monkeypatch: pytest.MonkeyPatch) -> None:
    monkeypatch.setenv("FUZZAPF_MAX_MEMORY", "4G")
    monkeypatch.setenv("FUZZAPF_MAX_FILE_BYTES", "64k")
    lim = Limits.from_env(max_obstacles=7)
    assert (lim.max_memory_bytes, lim.max_file_bytes, lim.max_obstacles) == (4 << 30, 65536, 7)


def test_a_bundled_name_with_yaml_suffix_gets_a_hint(cli: Callable, tmp_path: Path,
                                                     monkeypatch: pytest.MonkeyPatch) -> None:
    monkeypatch.chdir(tmp_path)
    result = cli("run", "fig4_goal_near_obstacle.yaml", "--no-log")
    assert result.exit_code == 2
    assert "'fig4_goal_near_obstacle' (without .yaml) is a bundled scenario" in result.stderr


def test_a_scenario_from_standard_input(cli: Callable) -> None:
    from typer.testing import CliRunner

    from fuzzapf_cli.cli import app

    result = CliRunner().invoke(app, ["run", "-", "--no-log", "--json"], input=MINIMAL)
    assert result.exit_code == 0, result.output
    assert '"scenario": "stdin"' in result.stdout
    bad = CliRunner().invoke(app, ["validate", "-"], input="robot: [\n")
    assert bad.exit_code == 2 and "<stdin>:" in bad.stdout


def test_a_streamed_run_is_not_held_to_the_memory_estimate(cli: Callable, tmp_path: Path,
                                                           monkeypatch: pytest.MonkeyPatch
                                                           ) -> None:
    """`run` streams its record (a chunk of steps in memory), so max_steps × bodies does not
    refuse it; `validate` (for the library's in-memory `simulate`) still says so."""
    p = _write(tmp_path, MINIMAL + "sim: {max_steps: 100000000}\n")
    monkeypatch.setenv("FUZZAPF_MAX_MEMORY", "1G")
    assert cli("validate", p).exit_code == 2
    result = cli("run", p, "-o", tmp_path / "run.mcap", "--json")
    assert result.exit_code == 0, result.output
    assert '"outcome": "reached"' in result.stdout
