"""Choices shared by the figures: colours and labels of runs and obstacles, extents,
zoom regions, free corners, time indices.
"""

from __future__ import annotations

import difflib
import math
from collections.abc import Sequence
from typing import TYPE_CHECKING, Any

import numpy as np
from numpy.typing import NDArray

from ..scenario import Scenario

if TYPE_CHECKING:  # matplotlib is optional: only the type checker imports it up front
    from matplotlib.axes import Axes


from ..engine import Run
from .runs import run_name
from .style import (
    MAX_OBSTACLE_LINES,
    OBSTACLE_GREY,
    OBSTACLE_PALETTE,
    OBSTACLE_STYLES,
    PANELS,
    RUN_PALETTE,
    WIDE_RANGE,
    FloatArray,
    PlotError,
    planner_colour,
)


def body_reach(ob: Any) -> float:
    """How far obstacle `ob`'s body extends from its reference point (scenario units), as
    its shape says; 0 for a backdrop (a map: views follow the paths, the map is drawn
    under them)."""
    shape = ob.shape()
    return 0.0 if shape.backdrop else float(np.max(shape.reach()))


def is_backdrop(ob: Any) -> bool:
    """True for a body that is the world itself (geometry `Shape.backdrop`: a map)."""
    return bool(ob.shape().backdrop)


def check_panels(panels: Sequence[str]) -> tuple[str, ...]:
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


def check_same_world(runs: Sequence[Run]) -> None:
    # An overlay draws the first run's obstacles and goal: with another world underneath,
    # the other paths would be shown among obstacles they never saw.
    first = _world_key(runs[0].scenario)
    for run in runs[1:]:
        if _world_key(run.scenario) != first:
            where = f" ({run.source.path})" if run.source else ""
            raise PlotError(
                f"cannot overlay {run_name(run)}{where} on {run_name(runs[0])}: their start, "
                "goal or "
                "obstacles differ; plot them separately")


def run_colours(runs: Sequence[Run]) -> list[str]:
    planners = [r.planner for r in runs]
    own = [planner_colour(p) for p in planners]
    if len(set(own)) == len(own) and None not in own:
        return own  # type: ignore[return-value]
    return [RUN_PALETTE[i % len(RUN_PALETTE)] for i in range(len(runs))]


def run_label(run: Run, with_scenario: bool) -> str:
    m = run.metrics
    outcome = m.outcome
    t = m.time_to_goal if outcome == "reached" else m.sim_time
    when = f" in {float(t):g} s" if outcome == "reached" and t is not None else (
        f" at {float(t):g} s" if t is not None else "")
    extra = f", path {float(m.path_length):.1f} units"
    head = f"{run_name(run)} · " if with_scenario else ""
    return f"{head}{run.planner}: {outcome}{when}{extra}"


def obstacle_name(scn: Scenario, j: int) -> str:
    ob = scn.obstacles[j]
    return ob.name or f"obstacle {j}"


def longest_run(runs: Sequence[Run]) -> Run:
    return max(runs, key=lambda r: len(r.record))


def is_moving(track: FloatArray) -> bool:
    """True if a (N, 2) track moves more than a hair."""
    return bool(len(track) > 1 and np.ptp(track, axis=0).max() > 1e-9)


def nice_step(span: float, target: int = 5) -> float:
    """A 1-2-5 step that cuts `span` into about `target` intervals."""
    if span <= 0:
        return 1.0
    raw = span / target
    mag = 10 ** math.floor(math.log10(raw))
    for f in (1, 2, 5, 10):
        if raw <= f * mag:
            return f * mag
    return 10 * mag


def marker_indices(t: FloatArray, step: float) -> NDArray[np.intp]:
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


def extent(runs: Sequence[Run], frozen: int | None = None, pad: float = 0.06) -> Box:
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
            if is_backdrop(ob):
                continue
            pts.append(rec.obstacles[rows, j])
            reach.append(body_reach(ob) + ob.influence)
    return _padded(_bbox(pts, reach), pad)


def zoom_region(runs: Sequence[Run], view: Box, max_share: float = 0.3) -> Box | None:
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
                if near[:, j].any() and not is_backdrop(ob):
                    pts.append(rec.obstacles[near[:, j], j])
                    reach.append(body_reach(ob))
    if not pts:
        return None
    zoom = _padded(_bbox(pts, reach), 0.12, min_ratio=0.6)
    span = max(zoom[1] - zoom[0], zoom[3] - zoom[2])
    view_span = max(view[1] - view[0], view[3] - view[2])
    return zoom if span < max_share * view_span else None


def static(run: Run) -> bool:
    rec = run.record
    return not any(is_moving(rec.obstacles[:, j]) for j in range(rec.obstacles.shape[1]))


def zoom_frozen(run: Run, i: int, view: Box, max_share: float = 0.3) -> Box | None:
    """For a field over moving obstacles: the robot at row i and the obstacles near it then."""
    rec, scn = run.record, run.scenario
    pts, reach = [rec.robot[i : i + 1]], [scn.robot.radius]
    for j, ob in enumerate(scn.obstacles):
        if rec.clearance[i, j] < 2 * ob.influence and not is_backdrop(ob):
            pts.append(rec.obstacles[i : i + 1, j])
            reach.append(body_reach(ob) + ob.influence)
    if len(pts) == 1:
        return None
    zoom = _padded(_bbox(pts, reach), 0.12, min_ratio=0.6)
    span = max(zoom[1] - zoom[0], zoom[3] - zoom[2])
    return zoom if span < max_share * max(view[1] - view[0], view[3] - view[2]) else None


CORNERS = {  # legend loc -> (x0, y0) of a 0.45 × 0.45 box in axes fraction
    "upper left": (0.0, 0.55), "upper right": (0.55, 0.55),
    "lower left": (0.0, 0.0), "lower right": (0.55, 0.0),
}


def corners_by_emptiness(runs: Sequence[Run], view: Box,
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
            if is_backdrop(ob):
                continue
            pieces.append((rec.obstacles[:, j], 0.2))
            pieces.append((rec.obstacles[0, j] + (body_reach(ob) + ob.influence) * ring, 1.0))
    if avoid is not None:  # the zoomed box must stay visible next to its inset
        ax0, ax1, ay0, ay1 = avoid
        gx, gy = np.meshgrid(np.linspace(ax0, ax1, 12), np.linspace(ay0, ay1, 12))
        pieces.append((np.stack([gx.ravel(), gy.ravel()], axis=1), 4.0))
    scores = {}
    for loc, (cx, cy) in CORNERS.items():
        total = 0.0
        for p, weight in pieces:
            u = (p[:, 0] - x0) / (x1 - x0)
            v = (p[:, 1] - y0) / (y1 - y0)
            inside = (u >= cx) & (u <= cx + 0.45) & (v >= cy) & (v <= cy + 0.45)
            total += weight * inside.mean() if len(p) else 0.0  # long runs weigh as 1
        scores[loc] = total
    order = sorted(scores, key=lambda k: (scores[k], list(CORNERS).index(k)))
    return [(k, scores[k]) for k in order]


def time_index(run: Run, at: float | None) -> int:
    if at is None:
        return 0
    t = run.record.t
    if at < 0 or at > t[-1] + 1e-9:
        raise PlotError(f"--at {at:g} s is outside the run of {run_name(run)} · {run.planner} "
                        f"(0 to {t[-1]:g} s)")
    return int(np.abs(t - at).argmin())


def log_if_wide(ax: Axes, values: FloatArray) -> bool:
    v = values[np.isfinite(values) & (values > 0)]
    if v.size and v.max() / v.min() > WIDE_RANGE:
        ax.set_yscale("log")
        return True
    return False


def obstacle_colours_for(runs: Sequence[Run]) -> list[str]:
    """One colour per obstacle: for one run, distinct colours for the obstacles that get
    their own panel lines (`shown_obstacles`) and grey for the rest, so a colour names one
    obstacle; for several runs all grey (the runs own the colours)."""
    k = len(runs[0].scenario.obstacles)
    out = [OBSTACLE_GREY] * k
    if len(runs) == 1:
        for n, j in enumerate(shown_obstacles(runs)[0]):
            out[j] = OBSTACLE_PALETTE[n % len(OBSTACLE_PALETTE)]
    return out


def shown_obstacles(runs: Sequence[Run]) -> tuple[list[int], int]:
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
