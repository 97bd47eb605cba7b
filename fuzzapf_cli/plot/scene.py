"""The path axes: obstacles, goal, robot tracks, legend and the metre axes."""

from __future__ import annotations

from collections.abc import Sequence
from typing import TYPE_CHECKING, Any

import numpy as np

from ..scenario import Scenario

if TYPE_CHECKING:  # matplotlib is optional: only the type checker imports it up front
    from matplotlib.axes import Axes


from ..engine import Run
from .declutter import Label, Spot, box_spots, planned_legend, time_stamp_spots
from .layout import (
    is_backdrop,
    is_moving,
    longest_run,
    marker_indices,
    nice_step,
    obstacle_name,
    run_label,
)
from .runs import run_name
from .style import COLLISION_COLOUR, GOAL_COLOUR, MAX_NAMED, OBSTACLE_GREY, FloatArray

# the goal is drawn above the robot's end square (a run that reaches the goal ends on it),
# smaller than the square, so both stay visible
GOAL_MS, GOAL_Z = 7.5, 8.5


def _draw_body(ax: Axes, scn: Scenario, j: int, centre: Sequence[float], colour: str, *,
               faint: bool = False) -> None:
    """Obstacle j at `centre`, drawn by its shape (geometry `Shape.draw`); a backdrop (a
    map) only once, under everything."""
    shape = scn.obstacles[j].shape()
    if shape.backdrop and faint:
        return
    shape.draw(ax, 0, centre, scn.obstacles[j].influence, colour,
               alpha=0.35 if faint else 1.0, zorder=2)


def draw_scene(ax: Axes, runs: Sequence[Run], colours: Sequence[str],
                obstacle_colours: Sequence[str], frozen: int | None, *,
                window: tuple[int, int] | None = None, closest: bool = False) -> list[Label]:
    """Obstacles, goal, robot paths and time markers on a path axes.

    `window` (row range) sets the time-marker spacing (the zoom inset uses the stretch it
    shows); `closest` also draws each obstacle where it was when the robot came closest.
    Returns the obstacle names and time stamps, for `declutter.place_labels` to move off
    the data once the figure is laid out.
    """
    longest = longest_run(runs)
    rec, scn = longest.record, longest.scenario
    t = rec.t
    lo, hi = window if window is not None else (0, len(t) - 1)
    step = nice_step(float(t[hi] - t[lo]) if hi > lo else float(t[-1]))
    marks = marker_indices(t, step)
    n_runs = len(runs)
    names: list[Label] = []
    stamps: list[Label] = []

    def stamp(where: FloatArray, when: float, colour: str, side: str) -> None:
        spots = time_stamp_spots(where, side)
        s0 = spots[0]
        art = ax.annotate(f"{round(when, 6):g} s", s0.xy, xytext=s0.offset,
                          textcoords="offset points", fontsize=6, color=colour, ha=s0.ha,
                          va=s0.va, zorder=6)
        stamps.append(Label(art, spots))

    # obstacles: body + dashed influence at the start (or the frozen time), track, end
    first = frozen if frozen is not None else 0
    for j, ob in enumerate(scn.obstacles):
        c = obstacle_colours[j]
        track = rec.obstacles[:, j]
        _draw_body(ax, scn, j, track[first], c)
        if is_backdrop(ob):
            continue
        if len(scn.obstacles) > MAX_NAMED:
            # crowded: names below the influence circles would overlap; the index (as in
            # "obstacle 3" of the panels) fits on the body, where its reference point is on
            # it (a disc's centre); else (a room's walls) just outside the body
            shape = ob.shape()
            on_body = float(np.ravel(shape.clearance(np.zeros((1, 2)))[0])[0]) <= 0
            spots = box_spots(track[first], shape.bounds(0))
            where = Spot(tuple(track[first]), (0, 0), "center", "center") if on_body \
                else spots[0]
            art = ax.annotate(str(j), where.xy, xytext=where.offset,
                              textcoords="offset points", ha=where.ha, va=where.va,
                              fontsize=5.5, color="black" if on_body else c, zorder=6)
            names.append(Label(art, [] if on_body else spots, droppable=False,
                               fixed=on_body))
        elif len(scn.obstacles) > 1 or ob.name:
            pad = ob.influence * np.array([-1.0, -1.0, 1.0, 1.0])
            spots = box_spots(track[first], ob.shape().bounds(0) + pad)
            art = ax.annotate(obstacle_name(scn, j), spots[0].xy, xytext=spots[0].offset,
                              textcoords="offset points", fontsize=7, color=c,
                              ha=spots[0].ha, va=spots[0].va, zorder=6)
            names.append(Label(art, spots, droppable=False))
        if not is_moving(track):
            continue
        ax.plot(track[:, 0], track[:, 1], color=c, lw=0.9, alpha=0.7, zorder=2)
        ax.plot(track[marks, 0], track[marks, 1], "o", ms=3, color=c, zorder=4)
        for i in marks:
            stamp(track[i], float(t[i]), c, "right")
        last = len(track) - 1
        if last != first:
            _draw_body(ax, scn, j, track[last], c, faint=True)
        if closest:
            for run in runs:
                i = int(run.record.clearance[:, j].argmin())
                if run.record.clearance[i, j] < ob.influence and i not in (first, last):
                    _draw_body(ax, scn, j, run.record.obstacles[i, j], c, faint=True)

    # goal ▲ and its track
    g = rec.goal
    if is_moving(g):
        ax.plot(g[:, 0], g[:, 1], color=GOAL_COLOUR, lw=0.9, ls=(0, (1, 2)), zorder=3)
        ax.plot(*g[0], "^", ms=8, mfc="white", mec=GOAL_COLOUR, mew=1.3, zorder=7)
        ax.plot(g[marks, 0], g[marks, 1], "^", ms=3.5, color=GOAL_COLOUR, zorder=4)
        ax.plot(*g[-1], "^", ms=GOAL_MS, color=GOAL_COLOUR, mec="white", mew=0.7,
                zorder=GOAL_Z)
        if frozen is not None:
            ax.plot(*g[frozen], "^", ms=9, color=GOAL_COLOUR, mec="black", zorder=7)
    else:
        from matplotlib.patches import Circle

        ax.plot(*g[0], "^", ms=GOAL_MS, color=GOAL_COLOUR, mec="white", mew=0.7,
                zorder=GOAL_Z)
        ax.add_patch(Circle(g[0], scn.goal.tolerance, fill=False, ec=GOAL_COLOUR, lw=0.7,
                            ls=":", zorder=3))

    # robot paths: line, □ at start and end, time markers, ✕ on collision. Earlier runs are
    # drawn wider underneath so overlapping stretches of an overlay stay visible.
    for n, (run, c) in enumerate(zip(runs, colours, strict=True)):
        r, rt = run.record.robot, run.record.t
        ax.plot(r[:, 0], r[:, 1], color=c, lw=1.5 + 1.3 * (n_runs - 1 - n), zorder=5,
                solid_capstyle="round")
        rm = marker_indices(rt, step)
        ax.plot(r[rm, 0], r[rm, 1], "o", ms=3.2, color=c, mec="white", mew=0.4, zorder=6)
        h = run.record.heading
        if h is not None:  # a robot with a heading (diff_drive): arrows along it
            hm = marker_indices(rt, step / 4)
            ax.quiver(r[hm, 0], r[hm, 1], np.cos(h[hm]), np.sin(h[hm]), color=c,
                      angles="uv", pivot="tail", scale=40, width=0.003, headwidth=4,
                      headlength=4.5, headaxislength=4, zorder=6, label="_heading")
        if n_runs == 1:
            for i in rm:
                stamp(r[i], float(rt[i]), c, "left")
        ax.plot(*r[-1], "s", ms=8.5, color=c, mec="black", mew=0.8, zorder=8)
        if frozen is not None and frozen < len(r):
            ax.plot(*r[frozen], "o", ms=7, mfc="white", mec=c, mew=1.8, zorder=9)
        if run.metrics.outcome == "collision":
            ax.plot(*r[-1], "X", ms=12, color=COLLISION_COLOUR, mec="white", mew=0.8,
                    zorder=9)
    ax.plot(*runs[0].record.robot[0], "s", ms=8, mfc="white", mec="black", mew=1.2, zorder=8)
    return names + stamps  # names first: they get the better spots


def legend(ax: Axes, runs: Sequence[Run], colours: Sequence[str],
            moving: bool, field_on: bool, locs: Sequence[str], axes_h: float) -> None:
    """Runs and symbols; inside the first of the corners `locs` that hides no data, or
    below the axes when none is free."""
    from matplotlib.lines import Line2D

    with_scn = len({run_name(r) for r in runs}) > 1
    handles: list[Any] = [Line2D([], [], color=c, lw=1.8, label=run_label(r, with_scn))
                          for r, c in zip(runs, colours, strict=True)]
    handles += [
        Line2D([], [], ls="none", marker="s", ms=7, mfc="white", mec="black",
               label="robot start / end (□)"),
        Line2D([], [], ls="none", marker="^", ms=8, color=GOAL_COLOUR,
               label="goal (▲)" + (" and its track" if moving else "")),
        Line2D([], [], ls="none", marker="o", ms=9, mfc="#bbbbbb", mec=OBSTACLE_GREY,
               label="obstacle (○)"),
        Line2D([], [], color=OBSTACLE_GREY, lw=0.9, ls=(0, (4, 3)), label="influence ρ0"),
        Line2D([], [], ls="none", marker="o", ms=3.5, color=OBSTACLE_GREY,
               label="time markers (s)"),
    ]
    if any(r.metrics.outcome == "collision" for r in runs):
        handles.append(Line2D([], [], ls="none", marker="X", ms=10, color=COLLISION_COLOUR,
                              label="collision (✕)"))
    if field_on:
        handles.append(Line2D([], [], ls="none", marker="o", ms=7, mfc="white",
                              mec="black", label="robot at field time"))
    # below the tick labels and x label (~34 pt), whatever the axes' height
    below = {"loc": "upper center", "bbox_to_anchor": (0.5, 0.0), "ncol": 2,
             "borderaxespad": 34 / 7}
    # a legend taller than half the axes would run into the inset or the path: go below;
    # else the free corners, emptiest first (declutter.place_legends checks the pixels)
    fits = 0.2 + 0.16 * len(handles) < 0.48 * (axes_h - 0.9)
    planned_legend(ax, locs if fits else (), outside=below, handles=handles, fontsize=7,
                   framealpha=0.9)


def metre_axes(ax: Axes, scn: Scenario) -> None:
    mpu = scn.units.meters_per_unit
    ax.set_xlabel(f"x [units]  (1 unit = {mpu:g} m)")
    ax.set_ylabel("y [units]")
    fwd = (lambda v: v * mpu, lambda v: v / mpu)
    ax.secondary_xaxis("top", functions=fwd).set_xlabel("x [m]", fontsize=8)
    ax.secondary_yaxis("right", functions=fwd).set_ylabel("y [m]", fontsize=8)
