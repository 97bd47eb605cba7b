"""The extension points used the way the README's "Architecture" says: a planner defined in
another distribution (found through the `fuzzapf.planners` entry-point group), a new
obstacle shape (a subclass in `geometry`'s registry plus its spelling in the schema), a new
escape strategy and a new fuzzy file format (one registration each)."""

from __future__ import annotations

import json
import textwrap
from collections.abc import Iterator
from pathlib import Path

import numpy as np
import pytest

from fuzzapf_cli import escapes, geometry
from fuzzapf_cli.engine import simulate
from fuzzapf_cli.fuzzy import Controller, FuzzySystem, formats, paper_controllers
from fuzzapf_cli.geometry.base import _inflate
from fuzzapf_cli.log import read_log
from fuzzapf_cli.planners import registry
from fuzzapf_cli.plot import path_figure
from fuzzapf_cli.scenario import (
    ScenarioError,
    bundled_dir,
    load_scenario,
    parse_scenario,
    resolve_scenario,
)

PLUGIN = '''
"""A planner outside fuzzapf: the traditional APF with twice the repulsion gain, recording a
channel of its own."""

from dataclasses import replace

import numpy as np

from fuzzapf_cli.planners import Channel, Forces, TraditionalPlanner
from fuzzapf_cli.planners.apf import APF_CHANNELS


def _shown(c):
    if c.name == "eta":
        return replace(c, label="cautious η", trace="max")
    return replace(c, panel=False) if c.name == "k_v_rep" else c  # K'_v is 0: not shown


class CautiousPlanner(TraditionalPlanner):
    colour = "#7b3294"
    # its own channel, beside the APF ones: how deep in each obstacle's influence it is
    channels = (*(_shown(c) for c in APF_CHANNELS),
                Channel("depth", "obstacle", label="depth", unit="m", panel=True,
                        trace="max"))

    def gains(self, d, theta, dv):
        return np.full_like(d, 2 * self.cfg.eta), np.zeros_like(d)

    def fixed_gains(self):
        return 2 * self.cfg.eta, 0.0

    def forces(self, w):
        f = super().forces(w)
        depth = np.maximum(w.rho0 - f.rho, 0.0) * self.cfg.length_unit
        return Forces(f.total, f.rho, {**f.channels, "depth": depth})
'''


@pytest.fixture
def cautious(tmp_path: Path, monkeypatch: pytest.MonkeyPatch) -> Iterator[str]:
    """An installed distribution `fuzzapf-demo` (a module and its dist-info on sys.path)
    declaring `cautious = fuzzapf_demo_planner:CautiousPlanner` in `fuzzapf.planners`."""
    site = tmp_path / "site"
    info = site / "fuzzapf_demo-0.1.dist-info"
    info.mkdir(parents=True)
    (site / "fuzzapf_demo_planner.py").write_text(PLUGIN, encoding="utf-8")
    (info / "METADATA").write_text("Metadata-Version: 2.1\nName: fuzzapf-demo\nVersion: 0.1\n",
                                   encoding="utf-8")
    (info / "entry_points.txt").write_text(
        f"[{registry.ENTRY_POINT_GROUP}]\ncautious = fuzzapf_demo_planner:CautiousPlanner\n",
        encoding="utf-8")
    monkeypatch.syspath_prepend(str(site))
    monkeypatch.setattr(registry.PLANNERS, "discovered", False)
    yield "cautious"
    registry.PLANNERS.pop("cautious", None)


def test_an_entry_point_planner_is_registered_lazily(cautious):
    assert cautious in registry.planner_names()
    assert registry.planner_class(cautious).name == cautious
    scn = parse_scenario(textwrap.dedent("""
        robot: {start: [0, 0], velocity: [0.5, 0]}
        goal: {position: [20, 0]}
        obstacles: [{position: [10, 2]}]
        planner: {kind: cautious}
        expect: {cautious: reached}
    """))
    run = simulate(scn)
    assert run.planner == cautious and run.metrics.outcome == "reached"
    inside = run.record.clearance[:, 0] < scn.obstacles[0].influence
    assert (run.record.eta[inside] == 2 * scn.planner.eta).all()


def test_an_unknown_planner_kind_names_the_registered_ones(cautious, tmp_path):
    bad = tmp_path / "bad.yaml"
    bad.write_text("robot: {start: [0, 0]}\ngoal: {position: [5, 0]}\nplanner: {kind: nope}\n")
    with pytest.raises(ScenarioError, match=r"unknown planner 'nope' \(registered: .*cautious"):
        load_scenario(bad)


def test_an_entry_point_planner_runs_in_run_compare_log_report_and_plot(cautious, cli,
                                                                       tmp_path):
    log = tmp_path / "c.mcap"
    res = cli("run", "fig4_goal_near_obstacle", "--planner", cautious, "--out", log)
    assert res.exit_code == 0, res.stdout
    assert "max cautious η" in res.stdout  # the report shows the channels it declares,
    assert "max depth" in res.stdout  # its own too
    summary = json.loads(cli("run", "fig4_goal_near_obstacle", "--planner", cautious,
                             "--no-log", "--json").stdout)
    assert summary["planner"] == cautious
    both = json.loads(cli("compare", "traditional", "vs", cautious, "--scenario",
                          "fig4_goal_near_obstacle", "--json").stdout)
    assert [r["planner"] for r in both["results"]] == ["traditional", cautious]
    logged = read_log(log)
    assert logged.planner == cautious
    scn = load_scenario(resolve_scenario("fig4_goal_near_obstacle"))
    assert logged.record.eta.max() == 2 * scn.planner.eta
    # its own channel: logged on /planner as it declares it, read back exactly
    run = simulate(scn, cautious)
    assert "/planner" in logged.source.topics and run.record.channels["depth"].max() > 0
    np.testing.assert_array_equal(logged.record.channels["depth"],
                                  run.record.channels["depth"])
    png = tmp_path / "c.png"
    res = cli("plot", log, "-o", png, "--field")
    assert res.exit_code == 0, res.stdout
    assert png.stat().st_size > 10_000
    titles = [a.get_title(loc="left") for a in path_figure([logged]).axes]
    assert "depth per obstacle (bold: robot within ρ0)" in titles
    assert "cautious η per obstacle (bold: robot within ρ0)" in titles


def test_a_log_of_a_planner_not_installed_shows_what_it_recorded(cautious, tmp_path):
    """A log written by a plugin planner, read where the plugin is not installed: the report
    traces |F_total| (not the commanded speed) and the channels the planner declared, the
    plot has the forces panel and its channel panels, from what the log recorded."""
    from rich.console import Console

    from fuzzapf_cli.log import recorded_planner, write_run
    from fuzzapf_cli.planners import declared
    from fuzzapf_cli.planners.base import Planner
    from fuzzapf_cli.report import trace

    scn = load_scenario(resolve_scenario("fig4_goal_near_obstacle"))
    log = tmp_path / "c.mcap"
    write_run(simulate(scn, cautious), log)
    registry.PLANNERS.pop(cautious)  # (discovered already: it stays unregistered)
    assert declared(cautious) is Planner
    logged = read_log(log)
    cls = recorded_planner(logged)
    assert cls.records_forces() and cls.colour == "#7b3294"
    assert [c.name for c in cls.channels] == ["f_att", "f_rep", "eta", "k_v_rep", "d", "theta",
                                             "dv", "depth"]
    console = Console(width=120, record=True)
    console.print(trace(logged))
    text = console.export_text()
    assert "|F_total|" in text and "|v| commanded" not in text
    assert "max cautious η" in text and "max depth" in text
    titles = [a.get_title(loc="left") for a in path_figure([logged]).axes]
    assert any(t.startswith("forces on the robot") for t in titles), titles
    assert "depth per obstacle (bold: robot within ρ0)" in titles
    assert "cautious η per obstacle (bold: robot within ρ0)" in titles


def test_an_older_log_of_a_planner_not_installed_shows_its_arrays(cautious, tmp_path):
    """A log without the planner's declarations (written before they were logged): the
    channel fields and own channels its record holds, unlabelled."""
    from mcap.reader import make_reader

    from fuzzapf_cli.log import LogSource, recorded_planner, write_run

    scn = load_scenario(resolve_scenario("fig4_goal_near_obstacle"))
    log = tmp_path / "c.mcap"
    write_run(simulate(scn, cautious), log)
    registry.PLANNERS.pop(cautious)
    logged = read_log(log)
    with log.open("rb") as f:
        meta = {m.name: dict(m.metadata) for m in make_reader(f).iter_metadata()}
    del meta["fuzzapf"]["planner_declares"]
    source = logged.source
    assert isinstance(source, LogSource)
    logged.source = LogSource(source.path, source.scenario_name, source.scenario_yaml, meta,
                              source.topics)
    cls = recorded_planner(logged)
    assert cls.records_forces()
    assert "depth" in [c.name for c in cls.channels]


# --------------------------------------------------------------------------- a new shape


class Square(geometry.Shape):
    """An axis-aligned square of half-side h around the reference point, written the way the
    README says a shape is added (this one lives in a test, not in geometry.py)."""

    def __init__(self, half: np.ndarray) -> None:
        self.half = np.asarray(half, dtype=float)

    def clearance(self, rel, inflate=0.0):  # type: ignore[no-untyped-def]
        q = np.abs(rel) - self.half[..., None]
        outside = np.maximum(q, 0.0)
        dist = np.hypot(outside[..., 0], outside[..., 1]) + np.minimum(q.max(axis=-1), 0.0)
        return dist - _inflate(inflate), q

    def gradient(self, rel, partial):  # type: ignore[no-untyped-def]
        q = partial
        outside = np.maximum(q, 0.0)
        norm = np.hypot(outside[..., 0], outside[..., 1])
        inside_axis = np.where(q[..., :1] >= q[..., 1:], [1.0, 0.0], [0.0, 1.0])
        g = np.where((norm > 0)[..., None], outside / np.maximum(norm, 1e-300)[..., None],
                     inside_axis)
        return g * np.sign(rel + (rel == 0))

    def swept_gap(self, rel, disp, inflate=0.0, ends=None):  # type: ignore[no-untyped-def]
        s = np.linspace(0.0, 1.0, 65)  # sampled: a test shape need not be exact
        path = rel[..., None, :] + s[:, None] * disp[..., None, :]
        gaps = self.clearance(np.moveaxis(path, -2, 0), inflate)[0]
        i = gaps.argmin(axis=0)
        return gaps.min(axis=0), s[i]

    def first_contact(self, rel, disp, inflate=0.0):  # type: ignore[no-untyped-def]
        s = np.linspace(0.0, 1.0, 65)
        path = rel[..., None, :] + s[:, None] * disp[..., None, :]
        gaps = self.clearance(np.moveaxis(path, -2, 0), inflate)[0]
        return s[np.argmax(gaps <= 0.0, axis=0)]

    def reach(self):  # type: ignore[no-untyped-def]
        return self.half * np.sqrt(2.0)

    def take(self, index):  # type: ignore[no-untyped-def]
        return Square(self.half[..., index])

    def scaled(self, factor):  # type: ignore[no-untyped-def]
        return Square(self.half * np.asarray(factor)[:, None])

    def take_episodes(self, keep):  # type: ignore[no-untyped-def]
        return Square(self.half[keep])

    @classmethod
    def stack(cls, shapes):  # type: ignore[no-untyped-def]
        return Square(np.concatenate([np.atleast_1d(s.half) for s in shapes]))


@pytest.fixture
def square_world() -> Iterator[type]:
    """The shape registered, and the schema's part: an obstacle key that selects the shape
    (`square: HALF_SIDE`; without it an obstacle is a disc) and `Obstacle.shape()` returning
    it. The registration is undone however the test ends."""
    from pydantic import Field

    from fuzzapf_cli.scenario import Obstacle, Positive, Scenario

    class SquareObstacle(Obstacle):
        square: Positive | None = Field(None, description="Half side of a square body.")

        def shape(self) -> geometry.Shape:
            return super().shape() if self.square is None else Square(self.square)

    class SquareScenario(Scenario):
        obstacles: list[SquareObstacle] = Field(default_factory=list)

    geometry.register_shape("square")(Square)
    yield SquareScenario
    geometry.SHAPES.pop("square", None)


def test_a_new_shape_moves_the_robot_around_it(square_world):
    """A square in the way: the robot never enters it, ρ is the square's own distance."""
    scn = square_world.model_validate({
        "robot": {"start": [0, 0], "velocity": [0.5, 0.0], "radius": 0.5},
        "goal": {"position": [20, 0]},
        "obstacles": [{"square": 1.5, "position": [10, 2.2], "influence": 4}],
        "planner": {"kind": "fuzzy"},
    })
    assert geometry.SHAPES["square"] is Square
    run = simulate(scn)
    rec = run.record
    gap = np.abs(rec.robot - rec.obstacles[:, 0]) - 1.5
    outside = np.hypot(*np.maximum(gap, 0.0).T)
    np.testing.assert_allclose(rec.clearance[:, 0], outside - 0.5, atol=1e-9)
    assert (rec.clearance[:, 0] < 4).any()  # it acted: its ρ and ∂ρ/∂X moved the robot
    assert run.metrics.min_clearance > 0
    assert run.metrics.outcome == "reached", run.metrics.reason


# --------------------------------------------------------------------------- a new escape


class SideStep(escapes.Escape):
    """Forty steps straight up (+y), then back to the planner: an escape written the way the
    README says one is added."""

    steered = 0

    def engage(self, x, goal, rho, n_hat, rho0):  # type: ignore[no-untyped-def]
        self.left = 40

    def command(self, x, goal, rho, n_hat, rho0, toward):  # type: ignore[no-untyped-def]
        self.left -= 1
        if self.left < 0:
            return None
        type(self).steered += 1
        return np.array([0.0, 1.0])


@pytest.fixture
def side_step() -> Iterator[str]:
    escapes.register_escape("side_step")(SideStep)
    SideStep.steered = 0
    yield "side_step"
    escapes.ESCAPES.pop("side_step")


def test_a_new_escape_takes_over_when_stuck(side_step, cli):
    """local_minimum leaves the paper's fuzzy planner stuck; the new strategy, named in
    `planner.escape` or as PLANNER+STRATEGY (run, compare, expect:), steps it out."""
    text = (bundled_dir() / "local_minimum.yaml").read_text()
    by_key = simulate(parse_scenario(text.replace(
        "planner: {kind: fuzzy}", f"planner: {{kind: fuzzy, escape: {side_step}}}"), "l.yaml"))
    assert by_key.metrics.outcome == "reached" and SideStep.steered == 40
    v = by_key.record.robot_vel
    # its direction, its steps, except where the escape guard turned it off the upper disc
    # (escapes.safe_direction: a step within ρ0 may not come closer to any body)
    up = ((np.abs(v[:, 0]) < 1e-12) & (v[:, 1] > 0)).sum()
    assert 30 <= up < 40
    by_name = simulate(parse_scenario(text, "l.yaml"), f"fuzzy+{side_step}")
    np.testing.assert_array_equal(by_name.record.robot, by_key.record.robot)
    scn = parse_scenario(text.replace("fuzzy+wall_follow: reached",
                                      f"fuzzy+{side_step}: reached"), "l.yaml")
    assert scn.expect.outcomes()[f"fuzzy+{side_step}"] == "reached"
    res = cli("compare", "fuzzy", f"fuzzy+{side_step}", "--scenario", "local_minimum",
              "--no-log", "--json")
    assert res.exit_code == 0, res.stdout
    assert [r["outcome"] for r in json.loads(res.stdout)["results"]] == ["stuck", "reached"]


# --------------------------------------------------------------------------- a new file format


def _parse_json(text: str, path: str) -> tuple[dict, dict]:
    try:
        return json.loads(text), {}
    except json.JSONDecodeError as exc:
        raise formats.FuzzyFileError(path, exc.lineno, exc.msg) from None


def _dump_json(system: FuzzySystem) -> tuple[str, list[str]]:
    return json.dumps(system.model_dump(mode="json"), indent=1) + "\n", []


@pytest.fixture
def json_format() -> Iterator[str]:
    formats.register(formats.Format("fuzzy system as JSON", ".fzj", _parse_json, _dump_json))
    yield ".fzj"
    formats.FORMATS.pop(".fzj")


def test_a_new_fuzzy_file_format_is_found_by_suffix(json_format, cli, tmp_path):
    """Written the way the README says: `fuzzy convert`, `eval` and `show` and a scenario's
    controller reference find it by its suffix; errors in it are located."""
    eta = tmp_path / f"eta{json_format}"
    res = cli("fuzzy", "convert", "eta", eta)
    assert res.exit_code == 0, res.stdout + res.stderr
    assert (Controller(formats.read_system(eta)).to_dict()
            == {"name": "eta", **paper_controllers()["eta"].to_dict()})  # convert names it
    got = json.loads(cli("fuzzy", "eval", eta, "--input", "d=0.3", "--input", "theta=1",
                         "--json").stdout)
    want = paper_controllers()["eta"].evaluate(np.array(0.3), np.array(1.0))
    assert list(got["outputs"].values()) == [float(want)]
    scn = parse_scenario(textwrap.dedent(f"""
        robot: {{start: [0, 0], velocity: [0.5, 0]}}
        goal: {{position: [20, 0]}}
        obstacles: [{{position: [10, 1]}}]
        planner: {{kind: fuzzy, fuzzy: {{eta: {{file: {eta}}}}}}}
    """))
    default = parse_scenario(textwrap.dedent("""
        robot: {start: [0, 0], velocity: [0.5, 0]}
        goal: {position: [20, 0]}
        obstacles: [{position: [10, 1]}]
        planner: {kind: fuzzy}
    """))
    np.testing.assert_array_equal(simulate(scn).record.eta, simulate(default).record.eta)
    bad = tmp_path / f"bad{json_format}"
    bad.write_text('{"inputs": [\n  oops]}\n')
    res = cli("fuzzy", "show", bad)
    assert res.exit_code == 2 and f"{bad}:2:" in res.stderr
