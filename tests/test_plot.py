"""Figures: every kind renders from real runs into a valid image that shows the run's data."""

from __future__ import annotations

import builtins
import textwrap
import xml.etree.ElementTree as ET
from collections.abc import Iterator
from pathlib import Path

import matplotlib
import numpy as np
import pytest
from PIL import Image

from fuzzapf_cli import plot
from fuzzapf_cli.engine import Run, simulate
from fuzzapf_cli.plot import PlotError
from fuzzapf_cli.plot import layout as plot_layout
from fuzzapf_cli.scenario import load_scenario, parse_scenario, resolve_scenario

MIN_PX = 300


@pytest.fixture(autouse=True)
def _headless() -> Iterator[None]:
    """Agg for anything that reaches pyplot, and no figures left open between tests."""
    matplotlib.use("Agg")
    import matplotlib.pyplot as plt

    yield
    plt.close("all")


def _run(name: str, planner: str) -> Run:
    return simulate(load_scenario(resolve_scenario(name)), planner)


@pytest.fixture(scope="module")
def fig4() -> list[Run]:
    return [_run("fig4_goal_near_obstacle", p) for p in ("traditional", "fuzzy")]


@pytest.fixture(scope="module")
def fig6() -> Run:
    return _run("fig6_moving", "fuzzy")


def _image(path: Path) -> Image.Image:
    assert path.is_file() and path.stat().st_size > 1000
    im = Image.open(path)
    im.verify()  # a truncated or corrupt file fails here
    im = Image.open(path)
    assert im.width > MIN_PX and im.height > MIN_PX, im.size
    return im


def _path_lines(fig: object, n: int) -> list[np.ndarray]:
    """(N, 2) data of every line on the path axes with n points."""
    ax = fig.axes[0]  # type: ignore[attr-defined]
    return [np.asarray(ln.get_xydata()) for ln in ax.get_lines() if len(ln.get_xdata()) == n]


# --------------------------------------------------------------------------- path figures


def test_path_png_draws_the_logged_path(fig4: list[Run], tmp_path: Path) -> None:
    run = fig4[1]
    out = plot.plot_runs([run], tmp_path / "fig4.png")
    assert out == tmp_path / "fig4.png"
    _image(out)

    fig = plot.path_figure([run])
    ax = fig.axes[0]
    robot = run.record.robot
    (x0, x1), (y0, y1) = ax.get_xlim(), ax.get_ylim()
    assert x0 <= robot[:, 0].min() and x1 >= robot[:, 0].max()
    assert y0 <= robot[:, 1].min() and y1 >= robot[:, 1].max()
    assert any(np.array_equal(d, robot) for d in _path_lines(fig, len(robot)))
    assert ax.get_aspect() == 1.0  # equal axis scale
    assert "units" in ax.get_xlabel() and "0.1 m" in ax.get_xlabel()
    legend = " ".join(t.get_text() for t in ax.get_legend().get_texts())
    assert "fuzzy: reached" in legend


def test_panels_plot_the_recorded_series(fig4: list[Run]) -> None:
    run = fig4[1]
    fig = plot.path_figure([run], panels=("forces", "gains", "clearance"))
    assert len(fig.axes) >= 5  # path + forces + η + K'_v + clearance (+ secondary axes)
    series = [np.asarray(ln.get_ydata(), dtype=float) for a in fig.axes[1:]
              for ln in a.get_lines() if len(ln.get_ydata()) == len(run.record)]
    f_total = np.hypot(*run.record.f_total.T)
    for expected in (f_total, run.record.eta[:, 0], run.record.k_v_rep[:, 0],
                     run.record.clearance[:, 0]):
        assert any(np.allclose(s, expected, equal_nan=True) for s in series)

    only = plot.path_figure([run], panels=("clearance",))
    assert len([a for a in only.axes if a.get_xlabel() == "t [s]"]) == 1


def test_svg_is_valid_and_deterministic(fig4: list[Run], tmp_path: Path) -> None:
    a = plot.plot_runs([fig4[0]], tmp_path / "a.svg")
    b = plot.plot_runs([fig4[0]], tmp_path / "b.svg")
    root = ET.parse(a).getroot()
    assert root.tag.endswith("svg")
    assert float(root.get("width", "0pt").removesuffix("pt")) > MIN_PX
    assert a.read_bytes() == b.read_bytes()


def test_overlay_has_one_path_and_legend_entry_per_run(fig4: list[Run],
                                                       tmp_path: Path) -> None:
    _image(plot.plot_runs(fig4, tmp_path / "cmp.png"))
    fig = plot.path_figure(fig4)
    for run in fig4:
        robot = run.record.robot
        assert any(np.array_equal(d, robot) for d in _path_lines(fig, len(robot)))
    legend = [t.get_text() for t in fig.axes[0].get_legend().get_texts()]
    assert any(t.startswith("traditional: stuck") for t in legend)
    assert any(t.startswith("fuzzy: reached") for t in legend)


def test_moving_obstacles_and_goal_tracks(fig6: Run) -> None:
    fig = plot.path_figure([fig6], panels=())
    tracks = _path_lines(fig, len(fig6.record))
    assert any(np.array_equal(d, fig6.record.goal) for d in tracks)
    for j in range(fig6.record.obstacles.shape[1]):
        assert any(np.array_equal(d, fig6.record.obstacles[:, j]) for d in tracks)


def test_collision_is_marked() -> None:
    scn = parse_scenario(textwrap.dedent("""
        name: rammed
        sim: {dt: 0.5, max_steps: 100}
        robot: {start: [0, 0], velocity: [0.4, 0.0]}
        goal: {position: [20, 0]}
        obstacles:
          - {position: [8, 0.2], velocity: [-3.0, 0], radius: 0.5, influence: 1.0}
    """))
    run = simulate(scn, "traditional")
    assert run.metrics.outcome == "collision"
    fig = plot.path_figure([run], panels=())
    crosses = [ln for ln in fig.axes[0].get_lines() if ln.get_marker() == "X"]
    assert crosses and np.allclose(crosses[0].get_xydata()[0], run.record.robot[-1])


# --------------------------------------------------------------------------- field


def test_field_png(fig4: list[Run], tmp_path: Path) -> None:
    _image(plot.plot_runs([fig4[1]], tmp_path / "field.png", field=True, at=50.0))


def test_field_force_matches_the_engine(fig4: list[Run]) -> None:
    """The field is the planner's own: at the robot's position it gives the logged force."""
    for run in fig4:
        i = 100
        x, y = run.record.robot[i]
        _, _, u, f, _ = plot.field_at(run, i, (x - 1, x + 1, y - 1, y + 1), n=3)
        np.testing.assert_allclose(f[1, 1], run.record.f_total[i], rtol=1e-9)
        assert np.isfinite(u[1, 1]) and u[1, 1] > 0


def test_at_outside_the_run_and_without_field(fig4: list[Run], tmp_path: Path) -> None:
    with pytest.raises(PlotError, match="outside the run"):
        plot.plot_runs([fig4[1]], tmp_path / "x.png", field=True, at=1e6)
    with pytest.raises(PlotError, match="--field"):
        plot.plot_runs([fig4[1]], tmp_path / "x.png", at=3.0)


# --------------------------------------------------------------------------- animation


def test_gif_animation(fig6: Run, tmp_path: Path) -> None:
    stride = 25
    out = plot.plot_runs([fig6], tmp_path / "fig6.gif", stride=stride)
    im = _image(out)
    expected = len(range(0, len(fig6.record), stride)) + (
        (len(fig6.record) - 1) % stride != 0)
    assert im.n_frames == expected > 1
    assert out.stat().st_size < 2_000_000
    im.seek(im.n_frames // 2)  # frames decode
    assert im.convert("RGB").getextrema() != ((255, 255),) * 3


def test_blitted_gif_frames_match_full_redraws(fig6: Run, tmp_path: Path) -> None:
    """Blitting (only moving artists redrawn) gives the pixels of a full redraw per frame,
    up to moving artists drawn above the static legend; and calls progress per frame."""
    from fuzzapf_cli.plot.gif import animate_runs

    seen: list[tuple[int, int]] = []
    fast = animate_runs([fig6], tmp_path / "fast.gif", stride=120,
                        progress=lambda k, n: seen.append((k, n)))
    full = animate_runs([fig6], tmp_path / "full.gif", stride=120, blit=False)
    a, b = _image(fast), _image(full)
    assert a.n_frames == b.n_frames == len(seen) and seen[-1] == (a.n_frames - 1, a.n_frames)
    for i in range(a.n_frames):
        a.seek(i)
        b.seek(i)
        x, y = np.asarray(a.convert("RGB")), np.asarray(b.convert("RGB"))
        assert np.any(x != y, axis=-1).mean() < 1e-3, i


def test_gif_rejects_field_and_bad_stride(fig6: Run, tmp_path: Path) -> None:
    with pytest.raises(PlotError):
        plot.plot_runs([fig6], tmp_path / "x.gif", field=True)
    with pytest.raises(PlotError, match="stride"):
        plot.plot_runs([fig6], tmp_path / "x.gif", stride=0)
    # options of the other kind are refused, not silently ignored
    with pytest.raises(PlotError, match="--panels applies to still images"):
        plot.plot_runs([fig6], tmp_path / "x.gif", panels=("forces",))
    with pytest.raises(PlotError, match="--stride applies to animations"):
        plot.plot_runs([fig6], tmp_path / "x.png", stride=3)


# --------------------------------------------------------------------------- fuzzy, compare


def test_fuzzy_surface_figure(tmp_path: Path) -> None:
    out = plot.plot_fuzzy_surfaces(tmp_path / "fig3.png")
    im = _image(out)
    assert im.width > 1000
    fig = plot.fuzzy_surface_figure()
    assert sum(a.name == "3d" for a in fig.axes) == 2
    # d, θ, ΔV and both outputs: 3 membership panels per controller, one line per set
    flat = [a for a in fig.axes if a.name != "3d"]
    assert [len(a.get_lines()) for a in flat] == [4, 8, 4, 7, 8, 4]


def test_compare_dir_writes_one_overlay_per_scenario(fig4: list[Run], fig6: Run,
                                                     tmp_path: Path) -> None:
    written = plot.plot_compare_dir(
        {"fig4_goal_near_obstacle": fig4, "fig6 moving/x": [fig6]}, tmp_path / "cmp")
    assert [p.name for p in written] == ["fig4_goal_near_obstacle.png", "fig6_moving_x.png"]
    for p in written:
        _image(p)


def test_plot_from_a_log_file(tmp_path: Path) -> None:
    from fuzzapf_cli.log import write_run

    run = simulate(load_scenario(resolve_scenario("fig4_goal_near_obstacle")), "fuzzy")
    write_run(run, tmp_path / "run.mcap")
    loaded = plot.load_for_plot(tmp_path / "run.mcap")
    assert loaded.planner == "fuzzy" and loaded.metrics == run.metrics
    assert loaded.source.path == tmp_path / "run.mcap"
    np.testing.assert_array_equal(loaded.record.robot, run.record.robot)
    assert loaded.scenario.obstacles == run.scenario.obstacles
    _image(plot.plot_runs([loaded], tmp_path / "from_log.png"))


def test_a_log_of_a_planner_not_registered_here_plots_what_it_recorded(
        tmp_path: Path) -> None:
    """A plugin planner's log read where the plugin is not installed (the planner declares
    nothing here, planners.declared): the figure shows what the log recorded (its forces and
    gains: `log.recorded_planner`), and where it recorded neither forces nor a commanded
    speed the forces panel says why it is empty instead of drawing an empty axes."""
    import dataclasses

    from fuzzapf_cli.log import write_run

    scn = load_scenario(resolve_scenario("fig4_goal_near_obstacle"))
    run = simulate(scn, "fuzzy")
    write_run(dataclasses.replace(run, planner="ghost"), tmp_path / "ghost.mcap")
    fig = plot.path_figure([plot.load_for_plot(tmp_path / "ghost.mcap")])
    titles = [a.get_title(loc="left") for a in fig.axes]
    assert any(t.startswith("forces on the robot") for t in titles), titles
    assert "η per obstacle (bold: robot within ρ0)" in titles
    # a planner that records no forces, and here no commanded velocity either
    bare = simulate(scn, "dwa")
    assert bare.record is not None and bare.record.f_att is None
    bare = dataclasses.replace(bare, planner="ghost",
                               record=dataclasses.replace(bare.record, channels={}))
    write_run(bare, tmp_path / "bare.mcap")
    fig = plot.path_figure([plot.load_for_plot(tmp_path / "bare.mcap")])
    texts = [t.get_text() for a in fig.axes for t in a.texts]
    why = "\n(ghost is not a planner registered here)"
    assert f"no forces or commanded speed recorded{why}" in texts
    assert f"no planner channels to show{why}" in texts


# --------------------------------------------------------------------------- errors


def test_unknown_suffix_and_panel(fig4: list[Run], tmp_path: Path) -> None:
    with pytest.raises(PlotError, match=r"\.png"):
        plot.plot_runs(fig4, tmp_path / "x.jpeg")
    with pytest.raises(PlotError, match="did you mean 'gains'"):
        plot.plot_runs(fig4, tmp_path / "x.png", panels=("gain",))
    with pytest.raises(PlotError, match="no runs"):
        plot.plot_runs([], tmp_path / "x.png")


def test_missing_matplotlib_names_the_extra(monkeypatch: pytest.MonkeyPatch,
                                            fig4: list[Run], tmp_path: Path) -> None:
    real_import = builtins.__import__

    def no_mpl(name: str, *args: object, **kwargs: object) -> object:
        if name == "matplotlib" or name.startswith("matplotlib."):
            raise ImportError(f"No module named {name!r}")
        return real_import(name, *args, **kwargs)

    monkeypatch.setattr(builtins, "__import__", no_mpl)
    with pytest.raises(plot.PlotDependencyError, match=r"pip install 'fuzzapf\[plot\]'"):
        plot.plot_runs(fig4, tmp_path / "x.png")
    with pytest.raises(plot.PlotDependencyError):
        plot.plot_fuzzy_surfaces(tmp_path / "s.png")


def test_overlay_of_different_worlds_is_refused(fig4: list[Run], fig6: Run,
                                                tmp_path: Path) -> None:
    with pytest.raises(PlotError, match="cannot overlay fig6_moving"):
        plot.plot_runs([fig4[0], fig6], tmp_path / "x.png")


def test_a_colour_names_one_obstacle() -> None:
    """Nine obstacles: the ones with their own panel lines get distinct colours (the palette
    used to repeat every 8, so obstacles 0 and 8 shared one); the rest are grey."""
    far = "".join(f"  - {{position: [{-30 + 2 * j}, 40]}}\n" for j in range(8))
    scn = parse_scenario("robot: {start: [0, 0], velocity: [0.3, 0.3]}\n"
                         "goal: {position: [30, 30]}\nobstacles:\n" + far
                         + "  - {position: [20, 18]}\n", "nine.yaml")
    (run,) = [simulate(scn, "fuzzy")]
    colours = plot_layout.obstacle_colours_for([run])
    shown, _ = plot_layout.shown_obstacles([run])
    assert 8 in shown and len(shown) == plot.MAX_OBSTACLE_LINES
    assert len({colours[j] for j in shown}) == len(shown)
    assert all(colours[j] == plot.OBSTACLE_GREY for j in range(9) if j not in shown)


def test_one_sample_run_is_drawn_with_markers(tmp_path: Path) -> None:
    """A run that ends at its first row (start inside the goal tolerance) still shows its
    single sample in every panel."""
    scn = parse_scenario("robot: {start: [10, 10]}\ngoal: {position: [10.2, 10.1]}\n"
                         "obstacles:\n  - {position: [15, 15], influence: 5}\n", "at_goal.yaml")
    run = simulate(scn, "fuzzy")
    assert len(run.record) == 1
    fig = plot.path_figure([run])
    lines = [ln for ax in fig.axes[1:] for ln in ax.get_lines() if len(ln.get_xdata()) == 1]
    assert lines and all(ln.get_marker() == "o" for ln in lines)


def test_a_diff_drive_path_draws_its_heading(tmp_path: Path) -> None:
    from matplotlib.quiver import Quiver

    run = _run("diff_drive_swerve_limited", "fuzzy")
    fig = plot.path_figure([run])
    arrows = [c for c in fig.axes[0].collections if isinstance(c, Quiver)]
    assert len(arrows) == 1
    h = run.record.heading
    got = np.arctan2(arrows[0].V, arrows[0].U)
    assert len(got) >= 10
    # each arrow points along the heading recorded at its own position
    xy = arrows[0].XY
    rows = [int(np.argmin(np.hypot(*(run.record.robot - p).T))) for p in xy]
    np.testing.assert_allclose(got, h[rows], atol=1e-12)
    assert not [c for c in plot.path_figure([_run("head_on", "fuzzy")]).axes[0].collections
                if isinstance(c, Quiver)]  # a point robot has no heading to draw
