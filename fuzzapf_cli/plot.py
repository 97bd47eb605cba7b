"""Figures of runs: path plots in the style of the paper's Figs 4–6, time-series panels,
potential-field backgrounds, GIF animations and the fuzzy controllers' surfaces (Fig 3).

Every figure is built on a bare :class:`matplotlib.figure.Figure` with an Agg canvas, never
through pyplot: nothing needs a display, no global figure list fills up, and the caller's
own matplotlib backend (a notebook's, say) is left alone.

Inputs are :class:`PlotRun` values (scenario + record + metrics + planner name), built from
an engine ``Run`` (:meth:`PlotRun.from_run`) or from an MCAP log (:func:`load_for_plot`).
Positions are drawn in scenario units with a metre axis alongside; forces are in the
planner's own units (lengths in ``planner.length_unit``), as the engine records them.

matplotlib is an optional dependency (the ``plot`` extra); without it every entry point
raises :class:`PlotDependencyError` naming the extra.
"""

from __future__ import annotations

import difflib
import math
from collections.abc import Mapping, Sequence
from dataclasses import dataclass, replace
from pathlib import Path
from typing import TYPE_CHECKING, Any

import numpy as np
from numpy.typing import NDArray

from .engine import Record, Run
from .scenario import Scenario, file_stem

if TYPE_CHECKING:  # matplotlib is optional: only the type checker imports it up front
    from matplotlib.axes import Axes
    from matplotlib.figure import Figure

    from .fuzzy import Controller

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
PLANNER_COLOURS = {"traditional": "#e66101", "improved": "#1a9850", "fuzzy": "#2c7bb6"}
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


class PlotDependencyError(RuntimeError):
    """matplotlib (or pillow for GIFs) is not installed."""


class PlotError(ValueError):
    """A plot request that cannot be honoured (unknown suffix or panel, --at past the end)."""


# --------------------------------------------------------------------------- inputs


@dataclass(frozen=True, eq=False)  # eq would compare numpy arrays: ambiguous
class PlotRun:
    """One run as the figures need it. ``label`` overrides the legend entry; ``source`` is
    the log it came from (for messages)."""

    scenario: Scenario
    record: Record
    metrics: Mapping[str, Any]
    planner: str
    label: str | None = None
    source: Path | None = None

    @classmethod
    def from_run(cls, run: Run, label: str | None = None) -> PlotRun:
        return cls(run.scenario, run.record, run.metrics.to_dict(), run.planner, label)

    @property
    def name(self) -> str:
        return self.scenario.name or (self.source.stem if self.source else "scenario")

    @property
    def outcome(self) -> str:
        return str(self.metrics.get("outcome", "?"))

    @property
    def end_time(self) -> float:
        return float(self.record.t[-1]) if len(self.record) else 0.0


def load_for_plot(path: str | Path) -> PlotRun:
    """Read an MCAP log written by `fuzzapf run` into a :class:`PlotRun`.

    The scenario is re-parsed from the YAML stored in the log, so radii, influence ranges
    and planner settings are exactly those of the run.
    """
    from .log import read_log  # log.py pulls in mcap; only needed when reading a file

    path = Path(path)
    logged = read_log(path)  # LogError (a ValueError) on a missing or damaged file
    scn = logged.scenario()
    record = logged.record
    if logged.missing_fields:
        # an older log without some field: the reader gives (N,) NaN; give it its real
        # shape so the panels show a gap instead of failing
        n, k = len(record), len(scn.obstacles)
        shapes = {"robot": (n, 2), "robot_vel": (n, 2), "goal": (n, 2), "goal_vel": (n, 2),
                  "f_att": (n, 2), "f_total": (n, 2), "obstacles": (n, k, 2),
                  "obstacle_vel": (n, k, 2), "f_rep": (n, k, 2)}
        record = replace(record, **{name: np.full(shapes.get(name, (n, k)), np.nan)
                                    for name in logged.missing_fields if name != "t"})
    return PlotRun(scn, record, dict(logged.metrics), logged.planner, source=path)


# --------------------------------------------------------------------------- matplotlib


def _require_mpl() -> None:
    try:
        import matplotlib  # noqa: F401
    except ImportError as exc:
        raise PlotDependencyError(
            "plotting needs matplotlib: pip install 'fuzzapf[plot]'"
        ) from exc


def _new_figure(width: float, height: float) -> Figure:
    _require_mpl()
    from matplotlib.backends.backend_agg import FigureCanvasAgg
    from matplotlib.figure import Figure

    fig = Figure(figsize=(width, height), layout="constrained")
    FigureCanvasAgg(fig)  # attaches itself: headless rendering whatever the rc backend
    return fig


def _save(fig: Figure, out: Path, dpi: int = DPI) -> Path:
    from matplotlib import rc_context

    out.parent.mkdir(parents=True, exist_ok=True)
    # Byte-stable output: fixed SVG id salt, no creation date in SVG/PDF metadata.
    meta: dict[str, Any] = {
        ".svg": {"Date": None}, ".pdf": {"CreationDate": None}, ".png": {"Software": None},
    }.get(out.suffix.lower(), {})
    with rc_context({"svg.hashsalt": "fuzzapf"}):
        fig.savefig(out, dpi=dpi, metadata=meta)
    return out


# --------------------------------------------------------------------------- helpers


def _check_panels(panels: Sequence[str]) -> tuple[str, ...]:
    out: list[str] = []
    for p in panels:
        if p not in PANELS:
            close = difflib.get_close_matches(p, PANELS, n=1)
            hint = f" (did you mean {close[0]!r}?)" if close else ""
            raise PlotError(f"unknown panel {p!r}{hint}; choose from: {', '.join(PANELS)}")
        if p not in out:
            out.append(p)
    return tuple(out)


def _world_key(scn: Scenario) -> Any:
    """What an overlay draws once for all runs: start, goal and obstacles (not gains)."""
    return (scn.robot.start, scn.robot.radius, scn.goal.model_dump(),
            [o.model_dump(exclude={"name"}) for o in scn.obstacles], scn.units)


def _check_same_world(runs: Sequence[PlotRun]) -> None:
    # An overlay draws the first run's obstacles and goal: with another world underneath,
    # the other paths would be shown among obstacles they never saw.
    first = _world_key(runs[0].scenario)
    for run in runs[1:]:
        if _world_key(run.scenario) != first:
            where = f" ({run.source})" if run.source else ""
            raise PlotError(
                f"cannot overlay {run.name}{where} on {runs[0].name}: their start, goal or "
                "obstacles differ; plot them separately")


def _run_colours(runs: Sequence[PlotRun]) -> list[str]:
    planners = [r.planner for r in runs]
    if len(set(planners)) == len(planners) and all(p in PLANNER_COLOURS for p in planners):
        return [PLANNER_COLOURS[p] for p in planners]
    return [RUN_PALETTE[i % len(RUN_PALETTE)] for i in range(len(runs))]


def _run_label(run: PlotRun, with_scenario: bool) -> str:
    if run.label:
        return run.label
    m = run.metrics
    outcome = run.outcome
    t = m.get("time_to_goal") if outcome == "reached" else m.get("sim_time")
    when = f" in {float(t):g} s" if outcome == "reached" and t is not None else (
        f" at {float(t):g} s" if t is not None else "")
    length = m.get("path_length")
    extra = f", path {float(length):.1f} units" if length is not None else ""
    head = f"{run.name} · " if with_scenario else ""
    return f"{head}{run.planner}: {outcome}{when}{extra}"


def _obstacle_name(scn: Scenario, j: int) -> str:
    ob = scn.obstacles[j]
    return ob.name or f"obstacle {j}"


def _longest(runs: Sequence[PlotRun]) -> PlotRun:
    return max(runs, key=lambda r: len(r.record))


def _is_moving(track: FloatArray) -> bool:
    """True if a (N, 2) track moves more than a hair."""
    return bool(len(track) > 1 and np.ptp(track, axis=0).max() > 1e-9)


def _nice_step(span: float, target: int = 5) -> float:
    """A 1-2-5 step that cuts `span` into about `target` intervals."""
    if span <= 0:
        return 1.0
    raw = span / target
    mag = 10 ** math.floor(math.log10(raw))
    for f in (1, 2, 5, 10):
        if raw <= f * mag:
            return f * mag
    return 10 * mag


def _marker_indices(t: FloatArray, step: float) -> NDArray[np.intp]:
    """Row indices nearest to t = step, 2·step, ... (not t = 0: the start is marked anyway)."""
    if len(t) < 2:
        return np.zeros(0, dtype=np.intp)
    marks = np.arange(step, t[-1] + 1e-9, step)
    idx = np.searchsorted(t, marks - 1e-9)
    return np.unique(idx[idx < len(t)])


Box = tuple[float, float, float, float]  # x0, x1, y0, y1 in scenario units


def _bbox(points: list[FloatArray], reach: list[float]) -> Box:
    xs = [float(p[..., 0].min()) - r for p, r in zip(points, reach, strict=True) if p.size]
    xs += [float(p[..., 0].max()) + r for p, r in zip(points, reach, strict=True) if p.size]
    ys = [float(p[..., 1].min()) - r for p, r in zip(points, reach, strict=True) if p.size]
    ys += [float(p[..., 1].max()) + r for p, r in zip(points, reach, strict=True) if p.size]
    return min(xs), max(xs), min(ys), max(ys)


def _padded(box: Box, pad: float, min_ratio: float = 0.3) -> Box:
    x0, x1, y0, y1 = box
    w, h = max(x1 - x0, 1e-6), max(y1 - y0, 1e-6)
    # keep both sides non-degenerate so a straight-line run still gets a usable view
    side = max(w, h)
    w, h = max(w, min_ratio * side), max(h, min_ratio * side)
    cx, cy = (x0 + x1) / 2, (y0 + y1) / 2
    return (cx - w / 2 - pad * w, cx + w / 2 + pad * w, cy - h / 2 - pad * h, cy + h / 2 + pad * h)


def _extent(runs: Sequence[PlotRun], frozen: int | None = None, pad: float = 0.06) -> Box:
    """View limits covering the robot paths, the goal track, and the obstacles (with their
    influence) at the start and at the frozen time.

    Moving obstacles' whole tracks are not included: in the paper's Fig 6 they travel
    hundreds of units away from where anything happens; their tracks leave the view.
    """
    pts: list[FloatArray] = []
    reach: list[float] = []
    for run in runs:
        rec, scn = run.record, run.scenario
        pts += [rec.robot, rec.goal]
        reach += [scn.robot.radius, scn.goal.tolerance]
        rows = [0] if frozen is None else [0, min(frozen, len(rec) - 1)]
        for j, ob in enumerate(scn.obstacles):
            pts.append(rec.obstacles[rows, j])
            reach.append(ob.radius + ob.influence)
    return _padded(_bbox(pts, reach), pad)


def _zoom_region(runs: Sequence[PlotRun], view: Box, max_share: float = 0.3) -> Box | None:
    """Where the robots were within some obstacle's ρ0, if that is a small part of the view.

    Those stretches are where the planners differ; at full-path scale they are a few pixels.
    """
    pts: list[FloatArray] = []
    reach: list[float] = []
    for run in runs:
        rec, scn = run.record, run.scenario
        if not scn.obstacles:
            continue
        rho0 = np.array([o.influence for o in scn.obstacles])
        near = rec.clearance < rho0  # (N, k)
        rows = near.any(axis=1)
        if rows.any():
            pts.append(rec.robot[rows])
            reach.append(scn.robot.radius)
            for j, ob in enumerate(scn.obstacles):
                if near[:, j].any():
                    pts.append(rec.obstacles[near[:, j], j])
                    reach.append(ob.radius)
    if not pts:
        return None
    zoom = _padded(_bbox(pts, reach), 0.12, min_ratio=0.6)
    span = max(zoom[1] - zoom[0], zoom[3] - zoom[2])
    view_span = max(view[1] - view[0], view[3] - view[2])
    return zoom if span < max_share * view_span else None


def _static(run: PlotRun) -> bool:
    rec = run.record
    return not any(_is_moving(rec.obstacles[:, j]) for j in range(rec.obstacles.shape[1]))


def _zoom_frozen(run: PlotRun, i: int, view: Box, max_share: float = 0.3) -> Box | None:
    """For a field over moving obstacles: the robot at row i and the obstacles near it then."""
    rec, scn = run.record, run.scenario
    pts, reach = [rec.robot[i : i + 1]], [scn.robot.radius]
    for j, ob in enumerate(scn.obstacles):
        if rec.clearance[i, j] < 2 * ob.influence:
            pts.append(rec.obstacles[i : i + 1, j])
            reach.append(ob.radius + ob.influence)
    if len(pts) == 1:
        return None
    zoom = _padded(_bbox(pts, reach), 0.12, min_ratio=0.6)
    span = max(zoom[1] - zoom[0], zoom[3] - zoom[2])
    return zoom if span < max_share * max(view[1] - view[0], view[3] - view[2]) else None


_CORNERS = {  # legend loc -> (x0, y0) of a 0.45 × 0.45 box in axes fraction
    "upper left": (0.0, 0.55), "upper right": (0.55, 0.55),
    "lower left": (0.0, 0.0), "lower right": (0.55, 0.0),
}


def _corners_by_emptiness(runs: Sequence[PlotRun], view: Box,
                          avoid: Box | None = None) -> list[tuple[str, float]]:
    """Axes corners (legend loc, clutter score) from emptiest to fullest, for the legend and
    the zoom inset. The score sums, per drawn track, the share of its points in the corner."""
    x0, x1, y0, y1 = view
    # (points, weight): what a legend or an inset may not hide; a moving obstacle's track
    # is faint and may pass under a legend, its body and influence circle may not
    pieces: list[tuple[FloatArray, float]] = []
    ring = np.stack([np.cos(np.linspace(0, 2 * np.pi, 24)),
                     np.sin(np.linspace(0, 2 * np.pi, 24))], axis=1)
    for run in runs:
        rec, scn = run.record, run.scenario
        pieces += [(rec.robot, 1.0), (rec.goal, 1.0)]
        for j, ob in enumerate(scn.obstacles):
            pieces.append((rec.obstacles[:, j], 0.2))
            pieces.append((rec.obstacles[0, j] + (ob.radius + ob.influence) * ring, 1.0))
    if avoid is not None:  # the zoomed box must stay visible next to its inset
        ax0, ax1, ay0, ay1 = avoid
        gx, gy = np.meshgrid(np.linspace(ax0, ax1, 12), np.linspace(ay0, ay1, 12))
        pieces.append((np.stack([gx.ravel(), gy.ravel()], axis=1), 4.0))
    scores = {}
    for loc, (cx, cy) in _CORNERS.items():
        total = 0.0
        for p, weight in pieces:
            u = (p[:, 0] - x0) / (x1 - x0)
            v = (p[:, 1] - y0) / (y1 - y0)
            inside = (u >= cx) & (u <= cx + 0.45) & (v >= cy) & (v <= cy + 0.45)
            total += weight * inside.mean() if len(p) else 0.0  # long runs weigh as 1
        scores[loc] = total
    order = sorted(scores, key=lambda k: (scores[k], list(_CORNERS).index(k)))
    return [(k, scores[k]) for k in order]


def _time_index(run: PlotRun, at: float | None) -> int:
    if at is None:
        return 0
    t = run.record.t
    if at < 0 or at > t[-1] + 1e-9:
        raise PlotError(f"--at {at:g} s is outside the run of {run.name} · {run.planner} "
                        f"(0 to {t[-1]:g} s)")
    return int(np.abs(t - at).argmin())


def _log_if_wide(ax: Axes, values: FloatArray) -> bool:
    v = values[np.isfinite(values) & (values > 0)]
    if v.size and v.max() / v.min() > WIDE_RANGE:
        ax.set_yscale("log")
        return True
    return False


def _obstacle_colours(runs: Sequence[PlotRun]) -> list[str]:
    """One colour per obstacle: for one run, distinct colours for the obstacles that get
    their own panel lines (`_shown_obstacles`) and grey for the rest, so a colour names one
    obstacle; for several runs all grey (the runs own the colours)."""
    k = len(runs[0].scenario.obstacles)
    out = [OBSTACLE_GREY] * k
    if len(runs) == 1:
        for n, j in enumerate(_shown_obstacles(runs)[0]):
            out[j] = OBSTACLE_PALETTE[n % len(OBSTACLE_PALETTE)]
    return out


def _shown_obstacles(runs: Sequence[PlotRun]) -> tuple[list[int], int]:
    """Obstacles to draw per-obstacle lines for (the closest ones), and how many were left out.

    One run tells obstacles apart by colour (MAX_OBSTACLE_LINES of them), several runs by
    line style (only len(OBSTACLE_STYLES) distinct ones).
    """
    k = len(runs[0].scenario.obstacles)
    limit = MAX_OBSTACLE_LINES if len(runs) == 1 else len(OBSTACLE_STYLES)
    if k <= limit:
        return list(range(k)), 0
    closest = np.min([run.record.clearance.min(axis=0) for run in runs], axis=0)
    keep = sorted(int(j) for j in np.argsort(closest, kind="stable")[:limit])
    return keep, k - len(keep)


# --------------------------------------------------------------------------- path axes


def _draw_disc(ax: Axes, centre: Sequence[float], radius: float, influence: float,
               colour: str, *, faint: bool = False) -> None:
    from matplotlib.patches import Circle

    alpha = 0.35 if faint else 1.0
    ax.add_patch(Circle(centre, radius, facecolor=colour, edgecolor=colour, alpha=0.3 * alpha,
                        lw=0, zorder=2))
    ax.add_patch(Circle(centre, radius, facecolor="none", edgecolor=colour, alpha=alpha,
                        lw=1.2, zorder=3))
    # ρ0 is measured from the obstacle's surface (scenario schema), hence radius + influence
    ax.add_patch(Circle(centre, radius + influence, facecolor="none", edgecolor=colour,
                        alpha=0.8 * alpha, lw=0.9, ls=(0, (4, 3)), zorder=2))


def _draw_scene(ax: Axes, runs: Sequence[PlotRun], colours: Sequence[str],
                obstacle_colours: Sequence[str], frozen: int | None, *,
                window: tuple[int, int] | None = None, closest: bool = False) -> None:
    """Obstacles, goal, robot paths and time markers on a path axes.

    `window` (row range) sets the time-marker spacing (the zoom inset uses the stretch it
    shows); `closest` also draws each obstacle where it was when the robot came closest.
    """
    longest = _longest(runs)
    rec, scn = longest.record, longest.scenario
    t = rec.t
    lo, hi = window if window is not None else (0, len(t) - 1)
    step = _nice_step(float(t[hi] - t[lo]) if hi > lo else float(t[-1]))
    marks = _marker_indices(t, step)
    n_runs = len(runs)

    def stamp(where: FloatArray, when: float, colour: str, dx: float, ha: str) -> None:
        ax.annotate(f"{round(when, 6):g} s", where, xytext=(dx, 3 if dx > 0 else -3),
                    textcoords="offset points", fontsize=6, color=colour, ha=ha,
                    va="bottom" if dx > 0 else "top", zorder=6)

    # obstacles: body + dashed influence at the start (or the frozen time), track, end
    first = frozen if frozen is not None else 0
    for j, ob in enumerate(scn.obstacles):
        c = obstacle_colours[j]
        track = rec.obstacles[:, j]
        _draw_disc(ax, track[first], ob.radius, ob.influence, c)
        if len(scn.obstacles) > MAX_NAMED:
            # crowded: names below the influence circles would overlap; the index (as in
            # "obstacle 3" of the panels) fits on the body
            ax.annotate(str(j), track[first], ha="center", va="center", fontsize=5.5,
                        color="black", zorder=6)
        elif len(scn.obstacles) > 1 or ob.name:
            below = (track[first][0], track[first][1] - ob.radius - ob.influence)
            ax.annotate(_obstacle_name(scn, j), below, xytext=(0, -2),
                        textcoords="offset points", fontsize=7, color=c, ha="center",
                        va="top", zorder=6)
        if not _is_moving(track):
            continue
        ax.plot(track[:, 0], track[:, 1], color=c, lw=0.9, alpha=0.7, zorder=2)
        ax.plot(track[marks, 0], track[marks, 1], "o", ms=3, color=c, zorder=4)
        for i in marks:
            stamp(track[i], float(t[i]), c, 3, "left")
        last = len(track) - 1
        if last != first:
            _draw_disc(ax, track[last], ob.radius, ob.influence, c, faint=True)
        if closest:
            for run in runs:
                i = int(run.record.clearance[:, j].argmin())
                if run.record.clearance[i, j] < ob.influence and i not in (first, last):
                    _draw_disc(ax, run.record.obstacles[i, j], ob.radius, ob.influence, c,
                               faint=True)

    # goal ▲ and its track
    g = rec.goal
    if _is_moving(g):
        ax.plot(g[:, 0], g[:, 1], color=GOAL_COLOUR, lw=0.9, ls=(0, (1, 2)), zorder=3)
        ax.plot(*g[0], "^", ms=8, mfc="white", mec=GOAL_COLOUR, mew=1.3, zorder=7)
        ax.plot(g[marks, 0], g[marks, 1], "^", ms=3.5, color=GOAL_COLOUR, zorder=4)
        ax.plot(*g[-1], "^", ms=9, color=GOAL_COLOUR, zorder=7)
        if frozen is not None:
            ax.plot(*g[frozen], "^", ms=9, color=GOAL_COLOUR, mec="black", zorder=7)
    else:
        from matplotlib.patches import Circle

        ax.plot(*g[0], "^", ms=9, color=GOAL_COLOUR, zorder=7)
        ax.add_patch(Circle(g[0], scn.goal.tolerance, fill=False, ec=GOAL_COLOUR, lw=0.7,
                            ls=":", zorder=3))

    # robot paths: line, □ at start and end, time markers, ✕ on collision. Earlier runs are
    # drawn wider underneath so overlapping stretches of an overlay stay visible.
    for n, (run, c) in enumerate(zip(runs, colours, strict=True)):
        r, rt = run.record.robot, run.record.t
        ax.plot(r[:, 0], r[:, 1], color=c, lw=1.5 + 1.3 * (n_runs - 1 - n), zorder=5,
                solid_capstyle="round")
        rm = _marker_indices(rt, step)
        ax.plot(r[rm, 0], r[rm, 1], "o", ms=3.2, color=c, mec="white", mew=0.4, zorder=6)
        if n_runs == 1:
            for i in rm:
                stamp(r[i], float(rt[i]), c, -3, "right")
        ax.plot(*r[-1], "s", ms=7, color=c, mec="black", mew=0.8, zorder=8)
        if frozen is not None and frozen < len(r):
            ax.plot(*r[frozen], "o", ms=7, mfc="white", mec=c, mew=1.8, zorder=9)
        if run.outcome == "collision":
            ax.plot(*r[-1], "X", ms=12, color=COLLISION_COLOUR, mec="white", mew=0.8,
                    zorder=9)
    ax.plot(*runs[0].record.robot[0], "s", ms=8, mfc="white", mec="black", mew=1.2, zorder=8)


def _legend(ax: Axes, runs: Sequence[PlotRun], colours: Sequence[str],
            moving: bool, field_on: bool, loc: str | None, axes_h: float) -> None:
    """Runs and symbols; inside the corner `loc`, or below the axes when no corner is free."""
    from matplotlib.lines import Line2D

    with_scn = len({r.name for r in runs}) > 1
    handles: list[Any] = [Line2D([], [], color=c, lw=1.8, label=_run_label(r, with_scn))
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
    if any(r.outcome == "collision" for r in runs):
        handles.append(Line2D([], [], ls="none", marker="X", ms=10, color=COLLISION_COLOUR,
                              label="collision (✕)"))
    if field_on:
        handles.append(Line2D([], [], ls="none", marker="o", ms=7, mfc="white",
                              mec="black", label="robot at field time"))
    # a legend taller than half the axes would run into the inset or the path: go below
    if loc is not None and 0.2 + 0.16 * len(handles) < 0.48 * (axes_h - 0.9):
        ax.legend(handles=handles, loc=loc, fontsize=7, framealpha=0.9)
    else:
        # below the tick labels and x label (~34 pt), whatever the axes' height
        ax.legend(handles=handles, loc="upper center", bbox_to_anchor=(0.5, 0.0), ncol=2,
                  fontsize=7, framealpha=0.9, borderaxespad=34 / 7)


def _metre_axes(ax: Axes, scn: Scenario) -> None:
    mpu = scn.units.meters_per_unit
    ax.set_xlabel(f"x [units]  (1 unit = {mpu:g} m)")
    ax.set_ylabel("y [units]")
    fwd = (lambda v: v * mpu, lambda v: v / mpu)
    ax.secondary_xaxis("top", functions=fwd).set_xlabel("x [m]", fontsize=8)
    ax.secondary_yaxis("right", functions=fwd).set_ylabel("y [m]", fontsize=8)


# --------------------------------------------------------------------------- field


def field_at(
    run: PlotRun, index: int, extent: Box, n: int = 160
) -> tuple[FloatArray, FloatArray, FloatArray, FloatArray, str]:
    """The planner's potential and force on an n×n grid over `extent`, at record row `index`.

    Obstacles, goal and their velocities are frozen at that row; the robot is assumed to move
    with its recorded velocity there (the fuzzy gains and velocity terms depend on it).
    Returns X, Y (n, n) grid in scenario units, U (n, n) (NaN where the robot would touch an
    obstacle), F (n, n, 2) force, and a description of what U is. Planners without a known
    potential get |F_total| as U.
    """
    from . import fields
    from .planners import ImprovedPlanner, TraditionalPlanner, World, make_planner

    scn, rec = run.scenario, run.record
    m = scn.units.meters_per_unit / scn.planner.length_unit  # same conversion as the engine
    planner = make_planner(scn.planner, run.planner)
    x0, x1, y0, y1 = extent
    X, Y = np.meshgrid(np.linspace(x0, x1, n), np.linspace(y0, y1, n))
    pts = np.stack([X.ravel(), Y.ravel()], axis=1) * m
    g = pts.shape[0]

    def rows(a: FloatArray) -> FloatArray:
        return np.broadcast_to(a * m, (g, 2)).copy()

    k = len(scn.obstacles)
    radius = np.array([o.radius for o in scn.obstacles], dtype=float) * m
    rho0 = np.array([o.influence for o in scn.obstacles], dtype=float) * m
    world = World(pts, rows(rec.robot_vel[index]), rows(rec.goal[index]),
                  rows(rec.goal_vel[index]), rec.obstacles[index].reshape(k, 2) * m,
                  rec.obstacle_vel[index].reshape(k, 2) * m, radius, rho0,
                  scn.robot.radius * m)
    f = planner.forces(world)
    cfg = scn.planner
    u = fields.attractive_potential(pts, world.goal, cfg.xi)
    what = "U_att + ΣU_rep"
    if isinstance(planner, TraditionalPlanner):
        u = u + fields.classic_repulsive_potential(f.rho, rho0, f.eta).sum(axis=-1)
    elif isinstance(planner, ImprovedPlanner):
        rho_g = np.hypot(*(pts - world.goal).T)
        law = (fields.saturated_repulsive_potential if cfg.goal_factor == "saturated"
               else fields.improved_repulsive_potential)
        u = u + law(f.rho, rho0, f.eta, rho_g, cfg.n).sum(axis=-1)
        if planner.name == "fuzzy":
            what += " (fuzzy η)"
    else:
        u = np.hypot(f.total[:, 0], f.total[:, 1])
        what = "|F_total|"
    if k:
        u = np.where((f.rho <= 0).any(axis=-1), np.nan, u)  # robot centre inside contact
    return X, Y, u.reshape(n, n), f.total.reshape(n, n, 2), what


def _draw_field(ax: Axes, run: PlotRun, index: int, extent: Box,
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


def _field_colourbar(fig: Figure, ax: Axes, cs: Any, what: str) -> None:
    from matplotlib.ticker import LogFormatterSciNotation, LogLocator

    cb = fig.colorbar(cs, ax=ax, shrink=0.6, pad=0.02, aspect=30,
                      ticks=LogLocator(numticks=8), format=LogFormatterSciNotation())
    cb.minorticks_off()
    cb.set_label(f"potential {what}, log scale", fontsize=7)
    cb.ax.tick_params(labelsize=6)


# --------------------------------------------------------------------------- panels


def _panel_forces(ax: Axes, runs: Sequence[PlotRun], colours: Sequence[str]) -> None:
    from matplotlib.lines import Line2D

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
    log = _log_if_wide(ax, values)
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
    ax.legend(handles=handles, fontsize=7, ncol=3, loc="best", framealpha=0.85)
    ax.set_ylabel("|F| [planner units]", fontsize=8)
    ax.set_title("forces on the robot" + (" (log scale)" if log else ""), fontsize=8,
                 loc="left")


def _per_obstacle(ax: Axes, runs: Sequence[PlotRun], colours: Sequence[str],
                  obstacle_colours: Sequence[str], key: str, thick_inside: bool) -> list[Any]:
    """One line per obstacle (and run); bold where the robot is within that obstacle's ρ0.

    Returns legend handles naming the obstacles (colour for one run, line style for several).
    """
    from matplotlib.lines import Line2D

    shown, omitted = _shown_obstacles(runs)
    single = len(runs) == 1
    scn = runs[0].scenario
    rho0 = np.array([o.influence for o in scn.obstacles], dtype=float)
    for run, c in zip(runs, colours, strict=True):
        rec = run.record
        vals = getattr(rec, key)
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
                          label=_obstacle_name(scn, j)) for n, j in enumerate(shown)]
    if omitted:
        handles.append(Line2D([], [], ls="none", label=f"+{omitted} farther, not shown"))
    return handles


def _panel_gain(ax: Axes, runs: Sequence[PlotRun], colours: Sequence[str],
                obstacle_colours: Sequence[str], key: str, title: str) -> None:
    # no legend here: obstacles keep the colours / styles of the clearance panel's legend
    # (and, for one run, of their circles on the path), and a legend would cover the lines
    _per_obstacle(ax, runs, colours, obstacle_colours, key, thick_inside=True)
    ax.set_ylabel(title, fontsize=8)
    ax.set_title(f"{title} per obstacle (bold: robot within ρ0)", fontsize=8, loc="left")


def _panel_clearance(ax: Axes, runs: Sequence[PlotRun], colours: Sequence[str],
                     obstacle_colours: Sequence[str]) -> None:
    from matplotlib.lines import Line2D
    from matplotlib.ticker import FixedLocator, NullLocator, ScalarFormatter

    scn = runs[0].scenario
    handles = _per_obstacle(ax, runs, colours, obstacle_colours, "clearance",
                            thick_inside=False)
    r = scn.robot.radius
    top = max(float(np.nanmax(run.record.clearance)) for run in runs)
    ax.axhline(0.0, color=COLLISION_COLOUR, lw=0.9)
    ax.axhline(r, color="black", lw=0.9, ls="--")
    handles += [Line2D([], [], color=COLLISION_COLOUR, lw=0.9, label="contact"),
                Line2D([], [], color="black", lw=0.9, ls="--", label=f"robot radius {r:g}")]
    # the influence distances of the obstacles drawn (a few distinct values at most)
    shown, _ = _shown_obstacles(runs)
    rho0 = sorted({scn.obstacles[j].influence for j in shown})
    if len(rho0) <= 4:
        for value in rho0:
            ax.axhline(value, color=OBSTACLE_GREY, lw=0.8, ls=(0, (4, 3)))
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
    ax.legend(handles=handles, fontsize=6.5, loc="best", framealpha=0.85,
              ncol=min(4, len(handles)))
    ax.set_ylabel("clearance [units]", fontsize=8)
    ax.set_title("clearance per obstacle (surface to surface)"
                 + (", symlog scale" if ax.get_yscale() == "symlog" else ""),
                 fontsize=8, loc="left")


def _no_obstacles(ax: Axes, title: str) -> None:
    ax.text(0.5, 0.5, "no obstacles", ha="center", va="center", transform=ax.transAxes,
            fontsize=8, color="#777777")
    ax.set_title(title, fontsize=8, loc="left")


# --------------------------------------------------------------------------- path figure

INSET_SIZE = 0.42  # zoom inset, fraction of the path axes


def path_figure(runs: Sequence[PlotRun], *, panels: Sequence[str] = PANELS,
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
    _check_same_world(runs)
    panels = _check_panels(panels)
    if at is not None and not field:
        raise PlotError("--at picks the time of the --field background; pass --field too")
    scn = runs[0].scenario
    k = len(scn.obstacles)
    colours = _run_colours(runs)
    obstacle_colours = _obstacle_colours(runs)
    try:
        frozen = _time_index(runs[0], at) if field else None
    except PlotError as exc:
        if len(runs) == 1:
            raise
        raise PlotError(f"{exc}; the field is drawn for the first log given, so give first a "
                        "log that lasts until --at") from None

    view = _extent(runs, frozen)
    x0, x1, y0, y1 = view
    width = 7.5
    aspect = (y1 - y0) / (x1 - x0)
    path_h = float(np.clip((width - (2.6 if field else 1.6)) * aspect, 3.2, 8.0))
    heights = [path_h] + [1.9] * len(panels)
    fig = _new_figure(width, sum(heights) + 0.7)
    gs = fig.add_gridspec(len(heights), 2, height_ratios=heights)
    ax = fig.add_subplot(gs[0, :])

    limits = None
    if field:
        cs, what = _draw_field(ax, runs[0], frozen or 0, view)
        if cs is not None:
            limits = (float(cs.norm.vmin), float(cs.norm.vmax))
            _field_colourbar(fig, ax, cs, what)
    _draw_scene(ax, runs, colours, obstacle_colours, frozen)
    ax.set_xlim(x0, x1)
    ax.set_ylim(y0, y1)
    ax.set_aspect("equal", adjustable="box")
    ax.grid(True, lw=0.4, alpha=0.4)
    _metre_axes(ax, scn)

    box = None
    if zoom:
        box = (_zoom_region(runs, view) if frozen is None or _static(runs[0])
               else _zoom_frozen(runs[0], frozen, view))
    corners = _corners_by_emptiness(runs, view, avoid=box)
    if box is not None and corners[0][1] <= EMPTY_CORNER:  # an inset must not hide anything
        loc = corners.pop(0)[0]
        _zoom_inset(ax, runs, colours, obstacle_colours, frozen, box, loc, field, limits)
    _legend(ax, runs, colours, _is_moving(_longest(runs).record.goal), field,
            corners[0][0] if corners[0][1] <= EMPTY_CORNER else None, path_h)
    planners = " vs ".join(dict.fromkeys(r.planner for r in runs))
    title = f"{runs[0].name} — {planners}"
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
            if k:
                _panel_gain(a1, runs, colours, obstacle_colours, "eta", "η")
                _panel_gain(a2, runs, colours, obstacle_colours, "k_v_rep", "K'_v")
            else:
                _no_obstacles(a1, "η")
                _no_obstacles(a2, "K'_v")
            axes = [a1, a2]
        else:
            a = fig.add_subplot(gs[row, :], **share)
            if name == "forces":
                _panel_forces(a, runs, colours)
            elif k:
                _panel_clearance(a, runs, colours, obstacle_colours)
            else:
                _no_obstacles(a, "clearance")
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
        first_t.set_xlim(0, max(r.end_time for r in runs) or 1.0)
    return fig


def _zoom_inset(ax: Axes, runs: Sequence[PlotRun], colours: Sequence[str],
                obstacle_colours: Sequence[str], frozen: int | None, box: Box, loc: str,
                field: bool, limits: tuple[float, float] | None) -> None:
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
    cx, cy = _CORNERS[loc]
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
        _draw_field(ins, runs[0], frozen or 0, box, limits)
    # time markers spaced for the stretch the inset shows, not for the whole run
    rows = np.flatnonzero(_inside(_longest(runs).record.robot, box))
    window = (int(rows[0]), int(rows[-1])) if rows.size > 1 else None
    _draw_scene(ins, runs, colours, obstacle_colours, frozen, window=window, closest=True)
    ins.set_xlim(box[0], box[1])
    ins.set_ylim(box[2], box[3])
    ins.set_aspect("equal", adjustable="box")
    ins.tick_params(labelsize=6)
    ins.grid(True, lw=0.4, alpha=0.4)
    ins.set_facecolor("white")
    ins.text(0.03 if not left else 0.97, 0.97 if lower else 0.03, "zoom: within ρ0",
             transform=ins.transAxes, fontsize=7, ha="left" if not left else "right",
             va="top" if lower else "bottom", color="#333333",
             bbox={"fc": "white", "ec": "none", "alpha": 0.7, "pad": 1})
    ax.indicate_inset_zoom(ins, edgecolor="#333333", alpha=0.8, lw=0.8)


def _inside(points: FloatArray, box: Box) -> NDArray[np.bool_]:
    return ((points[:, 0] >= box[0]) & (points[:, 0] <= box[1])
            & (points[:, 1] >= box[2]) & (points[:, 1] <= box[3]))


# --------------------------------------------------------------------------- animation


def animate_runs(runs: Sequence[PlotRun], out: Path, *, stride: int = 1,
                 fps: int = GIF_FPS) -> Path:
    """A GIF of the run(s): robot(s) with trail, obstacles with influence, goal, forces.

    Every `stride`-th record row becomes a frame (plus the last row). Force arrows: for one
    run F_att, ΣF_rep and F_total, scaled so the largest of the three at that instant is a
    fixed length (magnitudes span decades); for several runs each run's F_total.
    """
    _require_mpl()
    try:
        import PIL  # noqa: F401
    except ImportError as exc:
        raise PlotDependencyError("GIF output needs pillow: pip install 'fuzzapf[plot]'") \
            from exc
    from matplotlib.patches import Circle

    if stride < 1:
        raise PlotError(f"--stride must be >= 1, got {stride}")
    if not runs:
        raise PlotError("nothing to plot: no runs given")
    _check_same_world(runs)
    longest = _longest(runs)
    scn, rec = longest.scenario, longest.record
    colours = _run_colours(runs)
    single = len(runs) == 1
    x0, x1, y0, y1 = _extent(runs)
    aspect = (y1 - y0) / (x1 - x0)
    width = 6.0
    fig = _new_figure(width, float(np.clip(width * aspect, 3.5, 8.5)) + 0.5)
    ax = fig.add_subplot()
    ax.set_xlim(x0, x1)
    ax.set_ylim(y0, y1)
    ax.set_aspect("equal", adjustable="box")
    ax.grid(True, lw=0.4, alpha=0.4)
    ax.tick_params(labelsize=7)
    mpu = scn.units.meters_per_unit
    ax.set_xlabel(f"x [units]  (1 unit = {mpu:g} m)", fontsize=8)
    ax.set_ylabel("y [units]", fontsize=8)
    arrow_len = 0.08 * max(x1 - x0, y1 - y0)

    obs_patches = []
    obstacle_colours = _obstacle_colours(runs)
    for j, ob in enumerate(scn.obstacles):
        c = obstacle_colours[j]
        body = Circle(rec.obstacles[0, j], ob.radius, fc=c, ec=c, alpha=0.6, zorder=3)
        infl = Circle(rec.obstacles[0, j], ob.radius + ob.influence, fill=False, ec=c,
                      ls=(0, (4, 3)), lw=0.9, zorder=2)
        ax.add_patch(body)
        ax.add_patch(infl)
        if _is_moving(rec.obstacles[:, j]):
            ax.plot(*rec.obstacles[:, j].T, color=c, lw=0.6, alpha=0.35, zorder=1)
        obs_patches.append((body, infl))
    # a marker too: at full-path scale a true-size body can be a pixel wide
    obs_dots = ax.scatter(rec.obstacles[0, :, 0], rec.obstacles[0, :, 1], s=18, zorder=4,
                          c=obstacle_colours)
    if _is_moving(rec.goal):
        ax.plot(*rec.goal.T, color=GOAL_COLOUR, lw=0.7, ls=(0, (1, 2)), alpha=0.6)
    (goal,) = ax.plot([], [], "^", ms=9, color=GOAL_COLOUR, zorder=6)
    ax.plot(*runs[0].record.robot[0], "s", ms=7, mfc="white", mec="black", zorder=5)

    robots = []
    for run, c in zip(runs, colours, strict=True):
        (trail,) = ax.plot([], [], color=c, lw=1.4, zorder=4)
        (dot,) = ax.plot([], [], "s", ms=6, color=c, mec="black", mew=0.6, zorder=7)
        body = Circle((0, 0), run.scenario.robot.radius, fc=c, alpha=0.35, zorder=6)
        ax.add_patch(body)
        robots.append((run, trail, dot, body))

    arrow_cols = (["#1a9850", "#d73027", "#222222"] if single else list(colours))
    quiver = ax.quiver(np.zeros(len(arrow_cols)), np.zeros(len(arrow_cols)),
                       np.zeros(len(arrow_cols)), np.zeros(len(arrow_cols)),
                       color=arrow_cols, angles="xy", scale_units="xy", scale=1,
                       width=0.006, zorder=8)
    from matplotlib.lines import Line2D

    handles = [Line2D([], [], color=c, lw=1.8, label=_run_label(r, False))
               for r, c in zip(runs, colours, strict=True)]
    if single:
        handles += [Line2D([], [], color=col, lw=2, label=f"{lab} (arrow)")
                    for (_, lab, _, _), col in zip(FORCE_SERIES, arrow_cols, strict=True)]
    ax.legend(handles=handles, loc="upper left", fontsize=6.5, framealpha=0.85)
    stamp = ax.text(0.98, 0.02, "", transform=ax.transAxes, ha="right", va="bottom",
                    fontsize=8, family="monospace")
    ax.set_title(f"{longest.name} — {' vs '.join(dict.fromkeys(r.planner for r in runs))}",
                 fontsize=9)

    n = len(rec)
    frames = list(range(0, n, stride))
    if frames[-1] != n - 1:
        frames.append(n - 1)

    def update(i: int) -> list[Any]:
        for j, (body, infl) in enumerate(obs_patches):
            body.set_center(rec.obstacles[i, j])
            infl.set_center(rec.obstacles[i, j])
        obs_dots.set_offsets(rec.obstacles[i].reshape(-1, 2))
        goal.set_data([rec.goal[i, 0]], [rec.goal[i, 1]])
        offsets, vecs = [], []
        for run, trail, dot, body in robots:
            r = run.record
            ii = min(i, len(r) - 1)  # a run that ended earlier stays where it stopped
            trail.set_data(r.robot[: ii + 1, 0], r.robot[: ii + 1, 1])
            dot.set_data([r.robot[ii, 0]], [r.robot[ii, 1]])
            body.set_center(r.robot[ii])
            fs = [r.f_att[ii], r.f_rep[ii].sum(axis=0) if r.f_rep.shape[1] else
                  np.zeros(2), r.f_total[ii]] if single else [r.f_total[ii]]
            mags = [math.hypot(*f) for f in fs]
            # no arrows once a run has ended: those forces no longer act on anything
            big = (max(mags) or 1.0) if i < len(r) else math.inf
            for f in fs:
                offsets.append(r.robot[ii])
                vecs.append(np.asarray(f) / big * arrow_len)
        quiver.set_offsets(np.array(offsets))
        v = np.array(vecs)
        quiver.set_UVC(v[:, 0], v[:, 1])
        stamp.set_text(f"t = {rec.t[i]:7.1f} s")
        return []

    _write_gif(fig, update, frames, out, fps, colours)
    return out


_WHITE, _CLEAR = 0, 255  # palette slots: background, and "unchanged since last frame"


def _gif_palette(colours: Sequence[str]) -> Any:
    """A "P" image holding every colour the animation draws, with tints toward white.

    Built from the colours in use rather than fitted to one frame: a fitted palette drops
    small elements (an arrow, a marker) and repaints them in a neighbour's colour.
    """
    from matplotlib.colors import to_rgb
    from PIL import Image

    base = {*colours, *PLANNER_COLOURS.values(), *OBSTACLE_PALETTE, COLLISION_COLOUR,
            GOAL_COLOUR, OBSTACLE_GREY, *(c for _, _, c, _ in FORCE_SERIES)}
    rgb: list[tuple[float, float, float]] = []
    for c in sorted(base):
        r, g, b = to_rgb(c)
        rgb += [(r + (1 - r) * w, g + (1 - g) * w, b + (1 - b) * w)
                for w in (0.0, 0.3, 0.55, 0.8)]  # antialiased edges and alpha fills
    rgb += [(v, v, v) for v in np.linspace(0, 1, 24)]  # text, grid, frame
    rgb = [(1.0, 1.0, 1.0), *rgb[: _CLEAR - 1]]  # index 0 = _WHITE
    flat = [round(255 * x) for c in rgb for x in c]
    flat += [255, 0, 255] * (256 - len(rgb))  # unused slots and _CLEAR: never a drawn colour
    pal = Image.new("P", (1, 1))
    pal.putpalette(flat)
    return pal


def _write_gif(fig: Figure, update: Any, frames: Sequence[int], out: Path, fps: int,
               colours: Sequence[str]) -> None:
    """Render frames with Agg and write them with pillow, all in one shared palette.

    Rather than matplotlib's PillowWriter: the layout is computed once (not per frame), and
    one palette (no dithering) keeps unchanged pixels identical between frames, and those
    are written as transparent over the kept previous frame, which LZW packs into almost
    nothing (fig6 at stride 1: ~1 MB instead of ~3 MB).
    """
    from PIL import Image

    fig.set_dpi(GIF_DPI)
    canvas = fig.canvas
    canvas.draw()
    fig.set_layout_engine("none")  # freeze the constrained layout of that first draw

    def grab() -> Image.Image:
        canvas.draw()
        return Image.fromarray(np.asarray(canvas.buffer_rgba())[..., :3])

    palette = _gif_palette(colours)
    pal_data = palette.getpalette()
    images = []
    prev: NDArray[np.uint8] | None = None
    for i in frames:
        update(i)
        idx = np.asarray(grab().quantize(palette=palette, dither=Image.Dither.NONE))
        idx = np.where(idx == _CLEAR, _WHITE, idx).astype(np.uint8)  # _CLEAR is reserved
        shown = idx if prev is None else np.where(idx == prev, _CLEAR, idx).astype(np.uint8)
        prev = idx
        img = Image.fromarray(shown, mode="P")
        img.putpalette(pal_data)
        images.append(img)
    out.parent.mkdir(parents=True, exist_ok=True)
    # the last frame stays up a while before the loop restarts
    # GIF delays are whole hundredths of a second (pillow truncates milliseconds to them)
    durations = [10 * round(100 / fps)] * (len(images) - 1) + [round(1000 * GIF_HOLD_S)]
    images[0].save(out, save_all=True, append_images=images[1:], duration=durations,
                   loop=0, optimize=False, disposal=1, transparency=_CLEAR)


# --------------------------------------------------------------------------- entry points


def plot_runs(runs: list[PlotRun], out: Path, *, panels: Sequence[str] = PANELS,
              field: bool = False, at: float | None = None, stride: int = 1) -> Path:
    """Write the figure of `runs` to `out`; the suffix picks the kind.

    .png / .svg / .pdf: :func:`path_figure` (one run, or an overlay of several);
    .gif: :func:`animate_runs` with frame `stride` (`panels`, `field`, `at` do not apply).
    Returns `out`.
    """
    out = Path(out)
    suffix = out.suffix.lower()
    if suffix in ANIMATION_SUFFIXES:
        if field or at is not None:
            raise PlotError("--field / --at apply to still images (.png, .svg, .pdf), not to .gif")
        if tuple(panels) != PANELS:
            raise PlotError("--panels applies to still images (.png, .svg, .pdf), not to .gif")
        return animate_runs(runs, out, stride=stride)
    if stride != 1:
        raise PlotError("--stride applies to animations (.gif), not to still images")
    if suffix not in STILL_SUFFIXES:
        known = ", ".join(STILL_SUFFIXES + ANIMATION_SUFFIXES)
        raise PlotError(f"cannot tell the figure kind from {out.name!r}: use one of {known}")
    return _save(path_figure(runs, panels=panels, field=field, at=at), out)


def safe_stem(name: str) -> str:
    """A file-name-safe version of a scenario name (the rule of the CLI's log names)."""
    return file_stem(name)


def plot_compare_dir(runs_by_scenario: Mapping[str, Sequence[PlotRun]], out_dir: Path,
                     *, panels: Sequence[str] = PANELS) -> list[Path]:
    """One overlay figure per scenario: ``out_dir/<scenario>.png``. Returns the paths."""
    out_dir = Path(out_dir)
    written = []
    for name, runs in runs_by_scenario.items():
        if runs:
            written.append(plot_runs(list(runs), out_dir / f"{safe_stem(name)}.png",
                                     panels=panels))
    return written


# --------------------------------------------------------------------------- fuzzy surfaces

_PI_TICKS = (np.array([-1, -0.5, 0, 0.5, 1]) * math.pi, ["−π", "−π/2", "0", "π/2", "π"])
_SYMBOLS = {"d": "d [m]", "theta": "θ [rad]", "dv": "ΔV", "eta": "η", "k_v_rep": "K'_v"}


def _sym(name: str) -> str:
    return _SYMBOLS.get(name, name)


def fuzzy_surface_figure(controllers: Mapping[str, Controller] | None = None,
                         n: int = 61) -> Figure:
    """Fig 3 of the paper: each controller's output over its two inputs (3D surface), and
    below, the membership functions of every input and output variable."""
    _require_mpl()
    from .fuzzy import CONTROLLER_KEYS, paper_controllers

    ctls = dict(controllers) if controllers is not None else paper_controllers()
    keys = [k for k in CONTROLLER_KEYS if k in ctls] + [k for k in ctls
                                                         if k not in CONTROLLER_KEYS]
    fig = _new_figure(12.0, 4.6 + 2.0 * len(keys))
    gs = fig.add_gridspec(1 + len(keys), 3 * len(keys),
                          height_ratios=[4.6] + [2.0] * len(keys))
    for col, key in enumerate(keys):
        ctl = ctls[key]
        spec = ctl.to_dict()
        (v1, v2), vo = spec["inputs"], spec["output"]
        a = np.linspace(*v1["universe"], n)
        b = np.linspace(*v2["universe"], n)
        A, B = np.meshgrid(a, b, indexing="ij")
        Z = np.asarray(ctl.evaluate(A, B))
        ax = fig.add_subplot(gs[0, 3 * col:3 * col + 3], projection="3d")
        ax.plot_surface(A, B, Z, cmap="viridis", rstride=1, cstride=1, lw=0.1,
                        edgecolor="#00000022", antialiased=True)
        ax.set_xlabel(_sym(v1["name"]), fontsize=8)
        ax.set_ylabel(_sym(v2["name"]), fontsize=8)
        ax.set_zlabel(_sym(vo["name"]), fontsize=8)
        if v2.get("period"):
            ax.set_yticks(*_PI_TICKS)
        ax.set_zlim(*vo["universe"])
        ax.tick_params(labelsize=6.5)
        ax.view_init(elev=28, azim=-130)
        ax.set_title(f"controller {col + 1}: ({_sym(v1['name'])}, {_sym(v2['name'])}) → "
                     f"{_sym(vo['name'])}", fontsize=9)

        for i, (var, kind) in enumerate(((v1, 0), (v2, 1), (vo, None))):
            mx = fig.add_subplot(gs[1 + col, i * len(keys):(i + 1) * len(keys)])
            x = np.linspace(*var["universe"], 400)
            mu = ctl.membership(kind, x) if kind is not None else ctl.output_membership(x)
            for s, setspec in enumerate(var["sets"]):
                line = mx.plot(x, mu[:, s], lw=1.3)[0]
                peak = int(np.argmax(mu[:, s]))
                # sets peaking at a universe end get their name aligned inwards, not clipped
                ha = "left" if peak == 0 else "right" if peak == len(x) - 1 else "center"
                mx.annotate(setspec["name"], (x[peak], mu[peak, s]), xytext=(0, 2),
                            textcoords="offset points", ha=ha, va="bottom",
                            fontsize=6.5, color=line.get_color())
            mx.set_ylim(0, 1.18)
            mx.set_xlim(*var["universe"])
            if var.get("period"):
                mx.set_xticks(*_PI_TICKS)
            mx.set_xlabel(_sym(var["name"]), fontsize=8)
            mx.set_yticks([0, 0.5, 1])
            mx.tick_params(labelsize=7)
            mx.grid(True, lw=0.4, alpha=0.4)
            role = "output" if kind is None else f"input {kind + 1}"
            mx.set_title(f"controller {col + 1}, {role}: {_sym(var['name'])}", fontsize=8,
                         loc="left")
            if i == 0:
                mx.set_ylabel("membership μ", fontsize=8)
    return fig


def plot_fuzzy_surfaces(out: Path, controllers: Mapping[str, Controller] | None = None) -> Path:
    """Write :func:`fuzzy_surface_figure` to `out` (.png, .svg or .pdf). Returns `out`."""
    out = Path(out)
    if out.suffix.lower() not in STILL_SUFFIXES:
        raise PlotError(f"cannot write a surface figure as {out.name!r}: use one of "
                        f"{', '.join(STILL_SUFFIXES)}")
    return _save(fuzzy_surface_figure(controllers), out, dpi=SURFACE_DPI)
