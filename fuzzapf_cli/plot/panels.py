"""Time-series panels under the path axes: forces, gains, clearance."""

from __future__ import annotations

import math
from collections.abc import Sequence
from typing import TYPE_CHECKING, Any

import numpy as np

if TYPE_CHECKING:  # matplotlib is optional: only the type checker imports it up front
    from matplotlib.axes import Axes


from ..engine import Run
from ..planners import Channel, Planner, declared
from .declutter import REFERENCE, planned_legend
from .layout import (
    log_if_wide,
    obstacle_name,
    shown_obstacles,
)
from .style import COLLISION_COLOUR, FORCE_SERIES, OBSTACLE_GREY, OBSTACLE_STYLES, WIDE_RANGE


def panel_forces(ax: Axes, runs: Sequence[Run], colours: Sequence[str]) -> None:
    from matplotlib.lines import Line2D

    from ..log import recorded_planner  # (mcap: imported only where a figure is drawn)

    pairs = [(r, c) for r, c in zip(runs, colours, strict=True)
             if recorded_planner(r).records_forces()]
    if not pairs:  # only planners that command a velocity: no forces to show
        panel_commanded_speed(ax, runs, colours)
        return
    runs, colours = [r for r, _ in pairs], [c for _, c in pairs]
    series = []
    for run in runs:
        rec = run.record
        rep = rec.f_rep.sum(axis=1) if rec.f_rep.shape[1] else np.zeros((len(rec), 2))
        series.append({
            "att": np.hypot(rec.f_att[:, 0], rec.f_att[:, 1]),
            "rep": np.hypot(rep[:, 0], rep[:, 1]),
            "total": np.hypot(rec.f_total[:, 0], rec.f_total[:, 1]),
        })
    values = np.concatenate([v for s in series for v in s.values()])
    log = log_if_wide(ax, values)
    single = len(runs) == 1
    for run, c, s in zip(runs, colours, series, strict=True):
        for key, _, sc, ls in FORCE_SERIES:
            y = np.where(s[key] > 0, s[key], np.nan) if log else s[key]  # 0 = outside ρ0
            if single and key == "total":
                # a wide pale band: |F_total| ≈ |F_att| away from obstacles would hide one
                ax.plot(run.record.t, y, color=sc, lw=3.0, alpha=0.3, zorder=1)
            else:
                ax.plot(run.record.t, y, color=sc if single else c, ls="-" if single else ls,
                        lw=1.1, zorder=2)
    if log:
        # floor: a repulsion fading to ~0 at ρ0 would otherwise stretch the axis over many
        # empty decades; the attraction (what drives the robot) must always stay in view
        top = float(np.nanmax(values)) * 2
        pos = values[values > 0]
        att = np.concatenate([s["att"] for s in series])
        floor = max(float(pos.min()) / 2, top * 1e-9)
        if (att > 0).any():
            floor = min(floor, float(att[att > 0].min()) / 3)
        ax.set_ylim(floor, top)
    if single:
        handles = [Line2D([], [], color=sc, lw=3.0 if key == "total" else 1.2,
                          alpha=0.4 if key == "total" else 1.0, label=lab)
                   for key, lab, sc, _ in FORCE_SERIES]
    else:
        handles = [Line2D([], [], color="#444444", ls=ls, label=lab)
                   for _, lab, _, ls in FORCE_SERIES]
    planned_legend(ax, handles=handles, fontsize=7, ncol=3, framealpha=0.85)
    ax.set_ylabel("|F| [planner units]", fontsize=8)
    ax.set_title("forces on the robot" + (" (log scale)" if log else ""), fontsize=8,
                 loc="left")


def _per_obstacle(ax: Axes, runs: Sequence[Run], colours: Sequence[str],
                  obstacle_colours: Sequence[str], key: str, thick_inside: bool) -> list[Any]:
    """One line per obstacle (and run); bold where the robot is within that obstacle's ρ0.

    Returns legend handles naming the obstacles (colour for one run, line style for several).
    """
    from matplotlib.lines import Line2D

    shown, omitted = shown_obstacles(runs)
    single = len(runs) == 1
    scn = runs[0].scenario
    rho0 = np.array([o.influence for o in scn.obstacles], dtype=float)
    for run, c in zip(runs, colours, strict=True):
        rec = run.record
        vals = rec.channel(key)
        if vals is None:  # a planner that does not record this channel
            continue
        for n, j in enumerate(shown):
            col = obstacle_colours[j] if single else c
            ls = "-" if single else OBSTACLE_STYLES[n % len(OBSTACLE_STYLES)]
            y = vals[:, j]
            if thick_inside:
                inside = rec.clearance[:, j] < rho0[j]
                ax.plot(rec.t, y, color=col, ls=ls, lw=0.8, alpha=0.35)
                ax.plot(rec.t, np.where(inside, y, np.nan), color=col, ls=ls, lw=1.7)
            else:
                ax.plot(rec.t, y, color=col, ls=ls, lw=1.1)
    handles: list[Any] = []
    # a lone unnamed obstacle in a single run needs no legend entry
    if shown and (len(shown) > 1 or not single or scn.obstacles[shown[0]].name):
        handles = [Line2D([], [], color=obstacle_colours[j] if single else "#444444",
                          ls="-" if single else OBSTACLE_STYLES[n % len(OBSTACLE_STYLES)],
                          label=obstacle_name(scn, j)) for n, j in enumerate(shown)]
    if omitted:
        handles.append(Line2D([], [], ls="none", label=f"+{omitted} farther, not shown"))
    return handles


def panel_commanded_speed(ax: Axes, runs: Sequence[Run], colours: Sequence[str]
                          ) -> None:
    """|v| the planner commanded per step (its `velocity` channel, m/s); a note instead when
    no run has one (a planner not registered here declares neither forces nor velocity)."""
    title = "speed the planner commands"
    shown = [(run, c, v) for run, c in zip(runs, colours, strict=True)
             if (v := run.record.channel("velocity")) is not None]
    if not shown:
        nothing(ax, title, undeclared(runs, "no forces or commanded speed recorded"))
        return
    for run, c, v in shown:
        ax.plot(run.record.t, np.hypot(v[:, 0], v[:, 1]), color=c, lw=1.1)
    ax.set_ylabel("|v| [m/s]", fontsize=8)
    ax.set_title(title, fontsize=8, loc="left")


def panel_channel(ax: Axes, runs: Sequence[Run], colours: Sequence[str],
                  obstacle_colours: Sequence[str], channel: Channel) -> None:
    """A planner's declared channel over time: one line per obstacle (and run), bold where
    the robot is within that obstacle's ρ0 (the APF gains η and K'_v), or one line per run;
    runs whose planner does not record it are left out."""
    title = channel.label or channel.name
    unit = f" [{channel.unit}]" if channel.unit else ""
    if channel.per == "obstacle":
        # no legend: obstacles keep the colours / styles of the clearance panel's legend
        # (and, for one run, of their bodies on the path), and a legend would cover the lines
        _per_obstacle(ax, runs, colours, obstacle_colours, channel.name, thick_inside=True)
        ax.set_title(f"{title} per obstacle (bold: robot within ρ0)", fontsize=8, loc="left")
    else:
        for run, c in zip(runs, colours, strict=True):
            y = run.record.channel(channel.name)
            if y is not None:
                ax.plot(run.record.t, np.hypot(y[:, 0], y[:, 1]) if y.ndim == 2 else y,
                        color=c, lw=1.1)
        ax.set_title(title, fontsize=8, loc="left")
    ax.set_ylabel(title + unit, fontsize=8)


def panel_clearance(ax: Axes, runs: Sequence[Run], colours: Sequence[str],
                     obstacle_colours: Sequence[str]) -> None:
    from matplotlib.lines import Line2D
    from matplotlib.ticker import FixedLocator, NullLocator, ScalarFormatter

    scn = runs[0].scenario
    handles = _per_obstacle(ax, runs, colours, obstacle_colours, "clearance",
                            thick_inside=False)
    r = scn.robot.radius
    top = max(float(np.nanmax(run.record.clearance)) for run in runs)
    ax.axhline(0.0, color=COLLISION_COLOUR, lw=0.9, gid=REFERENCE)
    ax.axhline(r, color="black", lw=0.9, ls="--", gid=REFERENCE)
    handles += [Line2D([], [], color=COLLISION_COLOUR, lw=0.9, label="contact"),
                Line2D([], [], color="black", lw=0.9, ls="--", label=f"robot radius {r:g}")]
    # the influence distances of the obstacles drawn (a few distinct values at most)
    shown, _ = shown_obstacles(runs)
    rho0 = sorted({scn.obstacles[j].influence for j in shown})
    if len(rho0) <= 4:
        for value in rho0:
            ax.axhline(value, color=OBSTACLE_GREY, lw=0.8, ls=(0, (4, 3)), gid=REFERENCE)
        handles.append(Line2D([], [], color=OBSTACLE_GREY, lw=0.8, ls=(0, (4, 3)),
                              label="ρ0 " + ", ".join(f"{v:g}" for v in rho0)))
    if top > WIDE_RANGE * r / 2:
        # far obstacles would squash the near misses onto the axis; symlog keeps 0 (contact)
        # and the linear stretch below one robot radius
        ax.set_yscale("symlog", linthresh=r, linscale=0.5)
        decades = 10.0 ** np.arange(math.ceil(math.log10(r)), math.ceil(math.log10(top)) + 1)
        ax.yaxis.set_major_locator(FixedLocator([0.0, *decades[decades > r * 1.5]]))
        ax.yaxis.set_major_formatter(ScalarFormatter())
        ax.yaxis.set_minor_locator(NullLocator())
        ax.set_ylim(min(-0.1 * r, float(np.nanmin([run.record.clearance.min()
                                                  for run in runs]))), top * 1.5)
    planned_legend(ax, handles=handles, fontsize=6.5, framealpha=0.85,
                   ncol=min(4, len(handles)))
    ax.set_ylabel("clearance [units]", fontsize=8)
    ax.set_title("clearance per obstacle (surface to surface)"
                 + (", symlog scale" if ax.get_yscale() == "symlog" else ""),
                 fontsize=8, loc="left")


def undeclared(runs: Sequence[Run], what: str) -> str:
    """`what`, and why when a run's planner is not registered here (it declares nothing)."""
    unknown = sorted({r.planner for r in runs if declared(r.planner) is Planner})
    return what + (f"\n({', '.join(unknown)} is not a planner registered here)" if unknown
                   else "")


def nothing(ax: Axes, title: str, text: str) -> None:
    """A panel with nothing to draw: `text` in its middle saying why."""
    ax.text(0.5, 0.5, text, ha="center", va="center", transform=ax.transAxes, fontsize=8,
            color="#777777")
    ax.set_title(title, fontsize=8, loc="left")


def no_obstacles(ax: Axes, title: str) -> None:
    nothing(ax, title, "no obstacles")


def panel_channels(runs: Sequence[Run]) -> list[Any]:
    """The channels the `gains` row shows: the per-obstacle ones the first run's planner
    marks for a panel (APF planners: η and K'_v), then, up to two, the per-step ones it
    marks for the trace; none for a planner not registered here."""
    from ..log import recorded_planner

    channels = recorded_planner(runs[0]).channels
    rec = runs[0].record
    shown = [c for c in channels if c.panel and c.per == "obstacle"
             and rec.channel(c.name) is not None]
    if len(shown) < 2:  # then what it traces per step (orca, dwa: one panel channel each)
        shown += [c for c in channels if c.trace and c.per == "step"
                  and rec.channel(c.name) is not None][:2 - len(shown)]
    return shown
