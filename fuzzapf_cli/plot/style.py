"""Figure sizes, colours and limits shared by every figure; the plot errors."""

from __future__ import annotations

import numpy as np
from numpy.typing import NDArray

from ..errors import FuzzapfError

FloatArray = NDArray[np.float64]

PANELS: tuple[str, ...] = ("forces", "gains", "clearance")
STILL_SUFFIXES: tuple[str, ...] = (".png", ".svg", ".pdf")
ANIMATION_SUFFIXES: tuple[str, ...] = (".gif",)

DPI = 120  # still images: ~900 px wide at the default 7.5 in
SURFACE_DPI = 100  # the surface figure is 12 in wide: 1200 px
GIF_DPI = 72  # animations: ~430 px wide, so a few hundred frames stay well under 2 MB
GIF_FPS = 15
GIF_HOLD_S = 1.5  # the last frame stays this long before the loop restarts

# One colour per planner keeps figures comparable; runs beyond these cycle the palette.


def planner_colour(name: str) -> str | None:
    """The colour a planner declares for itself (`Planner.colour`; `name` may carry a
    reading, `fuzzy@robust`); None for a planner without one or not registered."""
    from ..planners import declared

    return declared(name).colour
RUN_PALETTE = ("#2c7bb6", "#e66101", "#1a9850", "#762a83", "#b2182b", "#4d4d4d", "#8c510a")
# Per-obstacle colours in single-run figures (ColorBrewer Dark2: distinct, print-safe).
OBSTACLE_PALETTE = ("#7570b3", "#d95f02", "#1b9e77", "#e7298a", "#66a61e", "#e6ab02",
                    "#a6761d", "#666666")
OBSTACLE_STYLES = ("-", "--", ":", "-.")
FORCE_SERIES = (  # (key, label, single-run colour, multi-run line style)
    ("att", "|F_att|", "#1a9850", ":"),
    ("rep", "|ΣF_rep|", "#d73027", "--"),
    ("total", "|F_total|", "#222222", "-"),
)
COLLISION_COLOUR = "#d7191c"
GOAL_COLOUR = "#c51b7d"
OBSTACLE_GREY = "#555555"
MAX_OBSTACLE_LINES = 6  # more obstacles than this in the panels: keep the closest ones
MAX_NAMED = 4  # more obstacles than this: label them by index on the body
EMPTY_CORNER = 0.25  # clutter score up to which a corner counts as free
WIDE_RANGE = 100.0  # max/min above this: logarithmic axis


class PlotDependencyError(FuzzapfError, RuntimeError):
    """matplotlib (or pillow for GIFs) is not installed."""


class PlotError(FuzzapfError, ValueError):
    """A plot request that cannot be honoured (unknown suffix or panel, --at past the end)."""
