"""Figures of runs: path plots in the style of the paper's Figs 4–6, time-series panels,
potential-field backgrounds, GIF animations and the fuzzy controllers' surfaces (Fig 3).

Every figure is built on a bare :class:`matplotlib.figure.Figure` with an Agg canvas, never
through pyplot: nothing needs a display, no global figure list fills up, and the caller's
own matplotlib backend (a notebook's, say) is left alone.

Inputs are engine runs (:class:`fuzzapf_cli.engine.Run`: scenario, record, metrics, planner
name), from ``simulate`` or read back from an MCAP log (:func:`load_for_plot`).
Positions are drawn in scenario units with a metre axis alongside; forces are in the
planner's own units (lengths in ``planner.length_unit``), as the engine records them.

matplotlib is an optional dependency (the ``plot`` extra); without it every entry point
raises :class:`PlotDependencyError` naming the extra.
"""

from __future__ import annotations

from ..engine import Run
from .entry import plot_compare_dir, plot_runs
from .field import field_at
from .gif import animate_runs
from .path import path_figure
from .runs import load_for_plot
from .style import (
    ANIMATION_SUFFIXES,
    MAX_OBSTACLE_LINES,
    OBSTACLE_GREY,
    PANELS,
    STILL_SUFFIXES,
    PlotDependencyError,
    PlotError,
)
from .surfaces import fuzzy_surface_figure, plot_fuzzy_surfaces

__all__ = [
    "ANIMATION_SUFFIXES",
    "MAX_OBSTACLE_LINES",
    "OBSTACLE_GREY",
    "PANELS",
    "STILL_SUFFIXES",
    "PlotDependencyError",
    "PlotError",
    "Run",
    "animate_runs",
    "field_at",
    "fuzzy_surface_figure",
    "load_for_plot",
    "path_figure",
    "plot_compare_dir",
    "plot_fuzzy_surfaces",
    "plot_runs",
]
