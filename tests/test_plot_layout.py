"""Figure layout, measured with matplotlib's renderer on bundled scenarios: legends, labels and
the colour bar keep off each other and off the data; the goal and the robot's end stay
visible; the field's colour bar sits beside its axes."""

from __future__ import annotations

from pathlib import Path
from typing import Any

import numpy as np
import pytest
from matplotlib.colors import to_rgb

from fuzzapf_cli.engine import Run, simulate
from fuzzapf_cli.plot import path_figure
from fuzzapf_cli.plot.style import GOAL_COLOUR
from fuzzapf_cli.scenario import load_scenario, resolve_scenario

Box = tuple[float, float, float, float]

SCENES: dict[str, tuple[str, tuple[str, ...], dict[str, Any]]] = {
    "fig4": ("fig4_goal_near_obstacle", ("fuzzy",), {}),
    "fig5-overlay": ("fig5_narrow_channel", ("traditional", "fuzzy"), {}),
    "fig6-field": ("fig6_moving", ("fuzzy",), {"field": True, "at": 20.0}),
    "fig6-stages": ("fig6_stages", ("fuzzy",), {}),
    "room": ("room_furniture", ("fuzzy",), {"panels": ("clearance",)}),
    "turtlebot3": ("turtlebot3_world", ("traditional", "fuzzy"), {"panels": ("clearance",)}),
    "corridor": ("corridor_side_door", ("fuzzy",), {"panels": ()}),
}
MAX_COVERED = 0.005  # share of a path's (or a panel's) points a box may hide


@pytest.fixture(scope="module", params=list(SCENES))
def scene(request: pytest.FixtureRequest) -> tuple[str, list[Run], Any]:
    name, planners, kw = SCENES[request.param]
    scn = load_scenario(resolve_scenario(name))
    runs = [simulate(scn, p) for p in planners]
    fig = path_figure(runs, **kw)
    fig.canvas.draw()
    return request.param, runs, fig


def _box(bb: Any) -> Box:
    return (float(bb.x0), float(bb.y0), float(bb.x1), float(bb.y1))


def _overlap(a: Box, b: Box) -> bool:
    return a[0] < b[2] and b[0] < a[2] and a[1] < b[3] and b[1] < a[3]


def _all_axes(fig: Any) -> list[Any]:
    return [a for ax in fig.axes for a in (ax, *ax.child_axes)]


def _boxes(fig: Any) -> list[tuple[str, Any, Box]]:
    """(what, axes, display box) of every visible legend and text label drawn in axes."""
    r = fig.canvas.get_renderer()
    out = []
    for ax in _all_axes(fig):
        leg = ax.get_legend()
        if leg is not None and leg.get_visible():
            out.append(("legend", ax, _box(leg.get_window_extent(r))))
        for t in ax.texts:
            if t.get_visible() and t.get_text().strip():
                out.append((f"label {t.get_text()!r}", ax, _box(t.get_window_extent(r))))
    return out


def _inside(pts: np.ndarray, box: Box) -> np.ndarray:
    return ((pts[:, 0] > box[0]) & (pts[:, 0] < box[2])
            & (pts[:, 1] > box[1]) & (pts[:, 1] < box[3]))


def _path_axes(fig: Any) -> list[Any]:
    """The path axes and its zoom inset (equal aspect, drawn in scenario units)."""
    main = fig.axes[0]
    return [main, *(c for c in main.child_axes if c.get_aspect() == 1.0)]


def test_no_two_labels_or_legends_overlap(scene: tuple[str, list[Run], Any]) -> None:
    name, _, fig = scene
    boxes = _boxes(fig)
    assert len(boxes) >= 2, name
    for i, (wa, _, a) in enumerate(boxes):
        for wb, _, b in boxes[i + 1:]:
            assert not _overlap(a, b), f"{name}: {wa} overlaps {wb}"


def test_labels_and_legends_keep_off_the_paths(scene: tuple[str, list[Run], Any]) -> None:
    name, runs, fig = scene
    boxes = _boxes(fig)
    for ax in _path_axes(fig):
        bb = _box(ax.bbox)
        for run in runs:
            pts = ax.transData.transform(run.record.robot)
            pts = pts[_inside(pts, bb)]
            for what, _, box in boxes:
                hidden = int(_inside(pts, box).sum())
                assert hidden <= max(1, MAX_COVERED * len(pts)), (
                    f"{name}: {what} hides {hidden} of {len(pts)} points of {run.planner}")


def test_panel_legends_keep_off_the_series(scene: tuple[str, list[Run], Any]) -> None:
    name, _, fig = scene
    r = fig.canvas.get_renderer()
    for ax in fig.axes[1:]:
        leg = ax.get_legend()
        if leg is None:
            continue
        box = _box(leg.get_window_extent(r))
        bb = _box(ax.bbox)
        pts = [ax.transData.transform(ln.get_xydata()) for ln in ax.get_lines()
               if ln.get_gid() != "reference"]
        allp = np.concatenate(pts)
        allp = allp[np.isfinite(allp).all(axis=1) & _inside(allp, bb)]
        hidden = int(_inside(allp, box).sum())
        assert hidden <= MAX_COVERED * len(allp), (
            f"{name}: the legend of {ax.get_title()!r} hides {hidden} of {len(allp)} points")


def test_goal_and_end_markers_are_uncovered_and_visible(
        scene: tuple[str, list[Run], Any]) -> None:
    name, runs, fig = scene
    ax = fig.axes[0]
    px = fig.dpi / 72
    marks = [("goal", runs[0].record.goal[-1])]
    marks += [(f"end of {r.planner}", r.record.robot[-1]) for r in runs]
    marks.append(("start", runs[0].record.robot[0]))
    for what, xy in marks:
        x, y = ax.transData.transform(xy)
        if not _overlap((x, y, x, y), _box(ax.bbox)):
            continue
        marker = (x - 4 * px, y - 4 * px, x + 4 * px, y + 4 * px)
        for label, _, box in _boxes(fig):
            assert not _overlap(marker, box), f"{name}: {label} covers the {what} marker"
    # a run that reaches the goal ends on it: the goal is drawn above the end square
    if np.ptp(runs[0].record.goal, axis=0).max() == 0:  # a static goal
        goal = runs[0].record.goal[-1]
        (line,) = [ln for ln in ax.get_lines() if ln.get_marker() == "^"
                   and np.allclose(ln.get_xydata(), [goal])]
        shown = _goal_pixels(fig, ax.transData.transform(goal))
        alone = _goal_pixels(*_marker_alone(line, fig.dpi))
        assert shown >= 0.9 * alone, f"{name}: {shown} of the goal's {alone} px show"


def _goal_pixels(fig: Any, xy: np.ndarray) -> int:
    """Pixels of the goal colour within 8 pt of display point `xy`."""
    img = np.asarray(fig.canvas.buffer_rgba())[..., :3] / 255
    row, col, k = round(img.shape[0] - xy[1]), round(xy[0]), round(8 * fig.dpi / 72)
    near = img[row - k: row + k + 1, col - k: col + k + 1]
    return int((np.abs(near - to_rgb(GOAL_COLOUR)).max(axis=-1) < 0.08).sum())


def _marker_alone(line: Any, dpi: float) -> tuple[Any, np.ndarray]:
    """The same marker drawn alone on a blank figure, and where."""
    from matplotlib.backends.backend_agg import FigureCanvasAgg
    from matplotlib.figure import Figure

    fig = Figure(figsize=(1, 1), dpi=dpi)
    FigureCanvasAgg(fig)
    ax = fig.add_axes((0, 0, 1, 1))
    ax.set_axis_off()
    ax.plot([0], [0], "^", ms=line.get_markersize(), color=line.get_markerfacecolor(),
            mec=line.get_markeredgecolor(), mew=line.get_markeredgewidth())
    ax.set_xlim(-1, 1)
    ax.set_ylim(-1, 1)
    fig.canvas.draw()
    return fig, ax.transData.transform((0, 0))


def test_field_colour_bar_sits_beside_its_axes(scene: tuple[str, list[Run], Any]) -> None:
    name, _, fig = scene
    ax = fig.axes[0]
    bars = [c for c in ax.child_axes if c.get_label() == "<colorbar>"]
    if "field" not in name:
        assert not bars
        return
    (cbar,) = bars
    r = fig.canvas.get_renderer()
    bar = _box(cbar.get_window_extent(r))
    # the path axes and its metre axis on the right (a child axes), not the bar or the inset
    right = max([float(ax.bbox.x1)] + [_box(a.get_tightbbox(r))[2] for a in ax.child_axes
                                       if a is not cbar and a.get_aspect() != 1.0])
    gap = bar[0] - right
    assert 0 <= gap < 0.35 * fig.dpi, f"{name}: colour bar {gap / fig.dpi:.2f} in from its axes"
    for label, _, box in _boxes(fig):
        assert not _overlap(bar, box), f"{name}: {label} covers the colour bar"


def test_obstacle_names_sit_next_to_their_bodies(scene: tuple[str, list[Run], Any]) -> None:
    """A name touches its body's box grown by the influence, give or take a line of text,
    whatever the shape: a long wall's name is not half a wall's length away."""
    name, runs, fig = scene
    scn, rec = runs[0].scenario, runs[0].record
    ax = fig.axes[0]
    r = fig.canvas.get_renderer()
    px_per_pt = fig.dpi / 72
    crowded = len(scn.obstacles) > 4
    seen = 0
    for j, ob in enumerate(scn.obstacles):
        label = str(j) if crowded else (ob.name or f"obstacle {j}")
        texts = [t for t in ax.texts if t.get_text() == label and t.get_visible()]
        shape = ob.shape()
        if not texts or shape.backdrop:
            continue
        lb = texts[0].get_window_extent(r)
        x0, y0, x1, y1 = shape.bounds(0) + np.tile(rec.obstacles[0, j], 2)
        grow = ob.influence
        (bx0, by0), (bx1, by1) = ax.transData.transform([(x0 - grow, y0 - grow),
                                                         (x1 + grow, y1 + grow)])
        dx = max(0.0, lb.x0 - bx1, bx0 - lb.x1)
        dy = max(0.0, lb.y0 - by1, by0 - lb.y1)
        assert np.hypot(dx, dy) <= 14 * px_per_pt, (name, label, dx, dy)
        seen += 1
    assert seen or len(scn.obstacles) < 2, name


@pytest.mark.parametrize("name", ["fig6_moving", "room_furniture", "accelerating_crossing"])
def test_the_gif_legend_keeps_off_the_whole_paths(name: str, tmp_path: Path,
                                                 monkeypatch: pytest.MonkeyPatch) -> None:
    from fuzzapf_cli.plot import animate_runs
    from fuzzapf_cli.plot import gif as plot_gif

    seen: dict[str, Any] = {}
    real = plot_gif._write_gif

    def spy(fig, *args, **kwargs):  # type: ignore[no-untyped-def]
        seen["fig"] = fig
        return real(fig, *args, **kwargs)

    monkeypatch.setattr(plot_gif, "_write_gif", spy)
    run = simulate(load_scenario(resolve_scenario(name)), "fuzzy")
    animate_runs([run], tmp_path / "a.gif", stride=200)
    fig = seen["fig"]
    ax = fig.axes[0]
    box = _box(ax.get_legend().get_window_extent(fig.canvas.get_renderer()))
    pts = ax.transData.transform(run.record.robot)
    pts = pts[_inside(pts, _box(ax.bbox))]
    hidden = int(_inside(pts, box).sum())
    assert hidden <= MAX_COVERED * len(pts), f"{name}: the legend hides {hidden} points"
