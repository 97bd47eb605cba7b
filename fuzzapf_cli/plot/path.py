"""The path figure in the style of the paper's Figs 4-6, with panels and a zoom inset."""

from __future__ import annotations

from collections.abc import Sequence
from typing import TYPE_CHECKING

import numpy as np
from numpy.typing import NDArray

if TYPE_CHECKING:  # matplotlib is optional: only the type checker imports it up front
    from matplotlib.axes import Axes
    from matplotlib.figure import Figure


from ..engine import Run
from .canvas import new_figure
from .declutter import Label, declutter
from .field import draw_field, field_colourbar
from .layout import (
    CORNERS,
    Box,
    check_panels,
    check_same_world,
    corners_by_emptiness,
    extent,
    is_moving,
    longest_run,
    obstacle_colours_for,
    run_colours,
    static,
    time_index,
    zoom_frozen,
    zoom_region,
)
from .panels import (
    no_obstacles,
    nothing,
    panel_channel,
    panel_channels,
    panel_clearance,
    panel_forces,
    undeclared,
)
from .runs import end_time, run_name
from .scene import draw_scene, legend, metre_axes
from .style import EMPTY_CORNER, PANELS, FloatArray, PlotError

INSET_SIZE = 0.42  # zoom inset, fraction of the path axes


def path_figure(runs: Sequence[Run], *, panels: Sequence[str] = PANELS,
                field: bool = False, at: float | None = None, zoom: bool = True) -> Figure:
    """The path figure of one run or an overlay of several (same scenario, one colour each).

    `panels` below the path: "forces", "gains" (η and K'_v side by side), "clearance".
    `field`: the first run's potential as a grey log-scaled contour with force directions,
    obstacles and goal frozen at time `at` (seconds, default 0). `zoom`: when the stretches
    within some obstacle's influence are small at full scale, add an inset magnifying them.
    Returns the Figure (the path axes is ``fig.axes[0]``) without saving it.
    """
    if not runs:
        raise PlotError("nothing to plot: no runs given")
    check_same_world(runs)
    panels = check_panels(panels)
    if at is not None and not field:
        raise PlotError("--at picks the time of the --field background; pass --field too")
    scn = runs[0].scenario
    k = len(scn.obstacles)
    colours = run_colours(runs)
    obstacle_colours = obstacle_colours_for(runs)
    try:
        frozen = time_index(runs[0], at) if field else None
    except PlotError as exc:
        if len(runs) == 1:
            raise
        raise PlotError(f"{exc}; the field is drawn for the first log given, so give first a "
                        "log that lasts until --at") from None

    view = extent(runs, frozen)
    x0, x1, y0, y1 = view
    width = 7.5
    aspect = (y1 - y0) / (x1 - x0)
    path_h = float(np.clip((width - (2.6 if field else 1.6)) * aspect, 3.2, 8.0))
    heights = [path_h] + [1.9] * len(panels)
    fig = new_figure(width, sum(heights) + 0.7)
    gs = fig.add_gridspec(len(heights), 2, height_ratios=heights)
    ax = fig.add_subplot(gs[0, :])

    limits = None
    if field:
        cs, what = draw_field(ax, runs[0], frozen or 0, view)
        if cs is not None:
            limits = (float(cs.norm.vmin), float(cs.norm.vmax))
            field_colourbar(fig, ax, cs, what)
    labels = draw_scene(ax, runs, colours, obstacle_colours, frozen)
    ax.set_xlim(x0, x1)
    ax.set_ylim(y0, y1)
    ax.set_aspect("equal", adjustable="box")
    ax.grid(True, lw=0.4, alpha=0.4)
    metre_axes(ax, scn)

    box = None
    if zoom:
        box = (zoom_region(runs, view) if frozen is None or static(runs[0])
               else zoom_frozen(runs[0], frozen, view))
    corners = corners_by_emptiness(runs, view, avoid=box)
    if box is not None and corners[0][1] <= EMPTY_CORNER:  # an inset must not hide anything
        loc = corners.pop(0)[0]
        labels += _zoom_inset(ax, runs, colours, obstacle_colours, frozen, box, loc, field,
                              limits)
    legend(ax, runs, colours, is_moving(longest_run(runs).record.goal), field,
            [c for c, score in corners if score <= EMPTY_CORNER], path_h)
    planners = " vs ".join(dict.fromkeys(r.planner for r in runs))
    title = f"{run_name(runs[0])} — {planners}"
    if field and frozen is not None:
        title += (f"\nfield of {runs[0].planner} at t = {runs[0].record.t[frozen]:g} s "
                  "(arrows: force direction)")
    ax.set_title(title, fontsize=10)

    first_t: Axes | None = None
    for row, name in enumerate(panels, start=1):
        share = {"sharex": first_t} if first_t is not None else {}
        if name == "gains":
            a1 = fig.add_subplot(gs[row, 0], **share)
            a2 = fig.add_subplot(gs[row, 1], sharex=a1)
            shown = panel_channels(runs)
            for a, ch in zip((a1, a2), shown, strict=False):
                if ch.per == "obstacle" and not k:
                    no_obstacles(a, ch.label or ch.name)
                else:
                    panel_channel(a, runs, colours, obstacle_colours, ch)
            if not shown:
                nothing(a1, "gains", undeclared(runs, "no planner channels to show"))
            if len(shown) < 2:
                a2.set_visible(False)
            axes = [a1, a2]
        else:
            a = fig.add_subplot(gs[row, :], **share)
            if name == "forces":
                panel_forces(a, runs, colours)
            elif k:
                panel_clearance(a, runs, colours, obstacle_colours)
            else:
                no_obstacles(a, "clearance")
            axes = [a]
        for a in axes:
            a.grid(True, lw=0.4, alpha=0.4)
            a.tick_params(labelsize=7)
            for line in a.get_lines():  # a one-sample series is an invisible line: mark it
                if len(line.get_xdata()) == 1:
                    line.set_marker("o")
            if row == len(panels):
                a.set_xlabel("t [s]", fontsize=8)
        first_t = first_t or axes[0]
    if first_t is not None:
        first_t.set_xlim(0, max(end_time(r) for r in runs) or 1.0)
    # legends and labels off the data and off each other, measured on the laid-out figure
    declutter(fig, labels)
    return fig


def _zoom_inset(ax: Axes, runs: Sequence[Run], colours: Sequence[str],
                obstacle_colours: Sequence[str], frozen: int | None, box: Box, loc: str,
                field: bool, limits: tuple[float, float] | None) -> list[Label]:
    # Same fractions of the equal-aspect main axes: give the box the view's aspect so the
    # inset shows all of it at equal scale.
    vx0, vx1, vy0, vy1 = ax.get_xlim() + ax.get_ylim()
    want = (vy1 - vy0) / (vx1 - vx0)
    x0, x1, y0, y1 = box
    w, h = x1 - x0, y1 - y0
    if h / w < want:
        h = w * want
    else:
        w = h / want
    box = ((x0 + x1 - w) / 2, (x0 + x1 + w) / 2, (y0 + y1 - h) / 2, (y0 + y1 + h) / 2)
    cx, cy = CORNERS[loc]
    gap = 0.025
    left, lower = cx == 0, cy == 0
    ins = ax.inset_axes((gap if left else 1 - gap - INSET_SIZE,
                         gap if lower else 1 - gap - INSET_SIZE, INSET_SIZE, INSET_SIZE))
    # tick labels on the inner sides, so they do not cover the main axes' own labels
    if left:
        ins.yaxis.tick_right()
    if lower:
        ins.xaxis.tick_top()
    if field:
        draw_field(ins, runs[0], frozen or 0, box, limits)
    # time markers spaced for the stretch the inset shows, not for the whole run
    rows = np.flatnonzero(_inside(longest_run(runs).record.robot, box))
    window = (int(rows[0]), int(rows[-1])) if rows.size > 1 else None
    labels = draw_scene(ins, runs, colours, obstacle_colours, frozen, window=window,
                        closest=True)
    ins.set_xlim(box[0], box[1])
    ins.set_ylim(box[2], box[3])
    ins.set_aspect("equal", adjustable="box")
    ins.tick_params(labelsize=6)
    ins.grid(True, lw=0.4, alpha=0.4)
    ins.set_facecolor("white")
    note = ins.text(0.03 if not left else 0.97, 0.97 if lower else 0.03, "zoom: within ρ0",
             transform=ins.transAxes, fontsize=7, ha="left" if not left else "right",
             va="top" if lower else "bottom", color="#333333",
             bbox={"fc": "white", "ec": "none", "alpha": 0.7, "pad": 1})
    ax.indicate_inset_zoom(ins, edgecolor="#333333", alpha=0.8, lw=0.8)
    return [Label(note, [], droppable=False, fixed=True), *labels]


def _inside(points: FloatArray, box: Box) -> NDArray[np.bool_]:
    return ((points[:, 0] >= box[0]) & (points[:, 0] <= box[1])
            & (points[:, 1] >= box[2]) & (points[:, 1] <= box[3]))
