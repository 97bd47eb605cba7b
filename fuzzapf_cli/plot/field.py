"""The potential-field background of a path figure (`--field`)."""

from __future__ import annotations

from typing import TYPE_CHECKING, Any

import numpy as np

if TYPE_CHECKING:  # matplotlib is optional: only the type checker imports it up front
    from matplotlib.axes import Axes
    from matplotlib.figure import Figure


from ..engine import Run
from .layout import (
    Box,
)
from .style import FloatArray


def field_at(
    run: Run, index: int, extent: Box, n: int = 160
) -> tuple[FloatArray, FloatArray, FloatArray, FloatArray, str]:
    """The planner's potential and force on an n×n grid over `extent`, at record row `index`.

    Obstacles, goal and their velocities are frozen at that row; the robot is assumed to move
    with its recorded velocity there (the fuzzy gains and velocity terms depend on it).
    Returns X, Y (n, n) grid in scenario units, U (n, n) (NaN where the robot would touch an
    obstacle), F (n, n, 2) force, and a description of what U is. Planners without a known
    potential get |F_total| as U.
    """
    from ..engine import world_at
    from ..planners import make_planner
    from ..scenario import planner_kind

    scn, rec = run.scenario, run.record
    planner = make_planner(scn.planner, planner_kind(run.planner))
    x0, x1, y0, y1 = extent
    X, Y = np.meshgrid(np.linspace(x0, x1, n), np.linspace(y0, y1, n))
    world = world_at(scn, rec, index, robot=np.stack([X.ravel(), Y.ravel()], axis=1),
                     predicts=planner.predicts)
    f = planner.forces(world)
    potential = planner.potential(world, f)
    if potential is None:
        u, what = np.hypot(f.total[:, 0], f.total[:, 1]), "|F_total|"
    else:
        u, what = potential
    k = len(scn.obstacles)
    if k:
        u = np.where((f.rho <= 0).any(axis=-1), np.nan, u)  # robot centre inside contact
    return X, Y, u.reshape(n, n), f.total.reshape(n, n, 2), what


def draw_field(ax: Axes, run: Run, index: int, extent: Box,
                limits: tuple[float, float] | None = None, n: int = 160) -> tuple[Any, str]:
    """Grey log-scaled contour of the potential plus force-direction arrows.

    Returns the contour set (None if the field is all zero) and what it shows, for the
    colour bar. `limits` reuses another drawing's colour range, so the zoom inset shades
    like the main view.
    """
    from matplotlib.colors import LogNorm

    X, Y, U, F, what = field_at(run, index, extent, n)
    pos = U[np.isfinite(U) & (U > 0)]
    cs = None
    if pos.size:
        if limits is None:
            hi = float(pos.max())
            limits = (max(float(pos.min()), hi * 1e-6), hi)  # six decades: readable
        lo, hi = limits
        cs = ax.contourf(X, Y, np.clip(U, lo, hi), levels=np.geomspace(lo, hi, 25),
                         norm=LogNorm(lo, hi), cmap=_field_cmap(), zorder=0)
    # direction-only arrows: magnitudes span decades and would hide all but the largest
    s = max(1, X.shape[0] // 22)
    Xs, Ys, Fs = X[::s, ::s], Y[::s, ::s], F[::s, ::s]
    mag = np.hypot(Fs[..., 0], Fs[..., 1])
    ok = np.isfinite(U[::s, ::s]) & (mag > 0)
    safe = np.where(mag > 0, mag, 1.0)
    ax.quiver(Xs, Ys, np.where(ok, Fs[..., 0] / safe, np.nan),
              np.where(ok, Fs[..., 1] / safe, np.nan), angles="xy", pivot="mid",
              color="#333333", alpha=0.6, width=0.0025, headwidth=3.5, scale=30, zorder=1)
    return cs, what


def _field_cmap() -> Any:
    """Light greys only: obstacles, paths and labels must stay readable on top."""
    from matplotlib import colormaps
    from matplotlib.colors import ListedColormap

    return ListedColormap(colormaps["Greys"](np.linspace(0.02, 0.5, 256)), name="field")


COLOURBAR_GAP_IN = 0.62  # the right metre axis' tick labels and label, in inches


def field_colourbar(fig: Figure, ax: Axes, cs: Any, what: str) -> None:
    from matplotlib.ticker import LogFormatterSciNotation, LogLocator
    from matplotlib.transforms import ScaledTranslation

    # beside the axes, just clear of the metre axis on the right: a colorbar that takes
    # its space from the gridspec cell is stranded far from an equal-aspect axes
    beside = ax.transAxes + ScaledTranslation(COLOURBAR_GAP_IN, 0, fig.dpi_scale_trans)
    cax = ax.inset_axes((1.0, 0.2, 0.03, 0.6), transform=beside, label="<colorbar>")
    cb = fig.colorbar(cs, cax=cax, ticks=LogLocator(numticks=8),
                      format=LogFormatterSciNotation())
    cb.minorticks_off()
    cb.set_label(f"potential {what}, log scale", fontsize=7)
    cb.ax.tick_params(labelsize=6)
