"""GIF animations of runs, encoded with pillow on a fixed palette."""

from __future__ import annotations

import math
from collections.abc import Callable, Sequence
from pathlib import Path
from typing import TYPE_CHECKING, Any

import numpy as np
from numpy.typing import NDArray

if TYPE_CHECKING:  # matplotlib is optional: only the type checker imports it up front
    from matplotlib.figure import Figure
    from matplotlib.transforms import Affine2D


from ..engine import Run
from ..io_safety import atomic_path
from .canvas import new_figure, require_mpl
from .declutter import place_legends, planned_legend
from .layout import (
    body_reach,
    check_same_world,
    extent,
    is_moving,
    longest_run,
    obstacle_colours_for,
    run_colours,
    run_label,
)
from .runs import run_name
from .style import (
    COLLISION_COLOUR,
    FORCE_SERIES,
    GIF_DPI,
    GIF_FPS,
    GIF_HOLD_S,
    GOAL_COLOUR,
    OBSTACLE_GREY,
    OBSTACLE_PALETTE,
    PlotDependencyError,
    PlotError,
)


def animate_runs(runs: Sequence[Run], out: Path, *, stride: int = 1,
                 fps: int = GIF_FPS, progress: Callable[[int, int], None] | None = None,
                 blit: bool = True, dpi: int | None = None) -> Path:
    """A GIF of the run(s): robot(s) with trail, obstacles with influence, goal, forces.

    `blit=False` redraws the whole figure for every frame (the reference that
    benchmarks/gif_bench.py measures the blitted frames against: same pixels, ~4× slower).

    Every `stride`-th record row becomes a frame (plus the last row). Force arrows: for one
    run F_att, ΣF_rep and F_total, scaled so the largest of the three at that instant is a
    fixed length (magnitudes span decades); for several runs each run's F_total.
    """
    require_mpl()
    try:
        import PIL  # noqa: F401
    except ImportError as exc:
        raise PlotDependencyError("GIF output needs pillow: pip install 'fuzzapf[plot]'") \
            from exc
    from matplotlib.patches import Circle
    from matplotlib.transforms import Affine2D

    if stride < 1:
        raise PlotError(f"--stride must be >= 1, got {stride}")
    if not runs:
        raise PlotError("nothing to plot: no runs given")
    check_same_world(runs)
    longest = longest_run(runs)
    scn, rec = longest.scenario, longest.record
    colours = run_colours(runs)
    single = len(runs) == 1
    x0, x1, y0, y1 = extent(runs)
    aspect = (y1 - y0) / (x1 - x0)
    width = 6.0
    fig = new_figure(width, float(np.clip(width * aspect, 3.5, 8.5)) + 0.5)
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

    # every body is drawn by its shape (geometry `Shape.draw`) where it starts; a moving one
    # is translated each frame by where its reference point has gone since
    movers: list[tuple[int, Affine2D, list[Any]]] = []
    # a marker too on bodies that are small at full-path scale (a true-size disc can be a
    # pixel wide); not on large ones (a room's walls) nor on a backdrop (a map)
    small = 0.02 * max(x1 - x0, y1 - y0)
    dotted: list[int] = []
    obstacle_colours = obstacle_colours_for(runs)
    for j, ob in enumerate(scn.obstacles):
        c = obstacle_colours[j]
        shape = ob.shape()
        artists = shape.draw(ax, 0, rec.obstacles[0, j], ob.influence, c, zorder=2)
        if shape.backdrop:
            continue
        if body_reach(ob) < small:
            dotted.append(j)
        if is_moving(rec.obstacles[:, j]):
            ax.plot(*rec.obstacles[:, j].T, color=c, lw=0.6, alpha=0.35, zorder=1)
            shift = Affine2D()  # one per body, updated in place each frame
            for a in artists:
                a.set_transform(shift + ax.transData)
            movers.append((j, shift, list(artists)))
    obs_dots = ax.scatter(rec.obstacles[0, dotted, 0], rec.obstacles[0, dotted, 1], s=18,
                          zorder=4, c=[obstacle_colours[j] for j in dotted])
    if is_moving(rec.goal):
        ax.plot(*rec.goal.T, color=GOAL_COLOUR, lw=0.7, ls=(0, (1, 2)), alpha=0.6)
    (goal,) = ax.plot([], [], "^", ms=9, color=GOAL_COLOUR, zorder=6)
    (start,) = ax.plot(*runs[0].record.robot[0], "s", ms=7, mfc="white", mec="black",
                       zorder=5)

    robots = []
    for run, c in zip(runs, colours, strict=True):
        (trail,) = ax.plot([], [], color=c, lw=1.4, zorder=4)
        (dot,) = ax.plot([], [], "s", ms=6, color=c, mec="black", mew=0.6, zorder=7)
        body = Circle((0, 0), run.scenario.robot.radius, fc=c, alpha=0.35, zorder=6)
        ax.add_patch(body)
        robots.append((run, trail, dot, body))
    # a planner without recorded forces (one that commands a velocity): its command only
    from ..log import recorded_planner  # (mcap: imported only where a figure is drawn)

    forced = [recorded_planner(run).records_forces() for run in runs]

    arrow_cols = (["#1a9850", "#d73027", "#222222"] if single else list(colours))
    quiver = ax.quiver(np.zeros(len(arrow_cols)), np.zeros(len(arrow_cols)),
                       np.zeros(len(arrow_cols)), np.zeros(len(arrow_cols)),
                       color=arrow_cols, angles="xy", scale_units="xy", scale=1,
                       width=0.006, zorder=8)
    from matplotlib.lines import Line2D

    handles = [Line2D([], [], color=c, lw=1.8, label=run_label(r, False))
               for r, c in zip(runs, colours, strict=True)]
    if single:
        handles += [Line2D([], [], color=col, lw=2, label=f"{lab} (arrow)")
                    for (_, lab, _, _), col in zip(FORCE_SERIES, arrow_cols, strict=True)]
    # the legend where the whole paths (what the trails become) and the bodies are not;
    # below the axes when every corner has some
    planned_legend(ax, ("upper left", "upper right", "lower left"),  # lower right: t =
                   outside={"loc": "upper center", "bbox_to_anchor": (0.5, 0.0), "ncol": 2,
                            "borderaxespad": 30 / 6.5},
                   handles=handles, fontsize=6.5, framealpha=0.85)
    stamp = ax.text(0.98, 0.02, "", transform=ax.transAxes, ha="right", va="bottom",
                    fontsize=8, family="monospace",  # readable over a map's walls too
                    bbox={"fc": "white", "ec": "none", "alpha": 0.8, "pad": 1})
    ax.set_title(f"{run_name(longest)} — {' vs '.join(dict.fromkeys(r.planner for r in runs))}",
                 fontsize=9)

    for run, trail, _, _ in robots:
        trail.set_data(run.record.robot[:, 0], run.record.robot[:, 1])
    fig.draw_without_rendering()
    place_legends(fig)
    for _, trail, _, _ in robots:
        trail.set_data([], [])

    n = len(rec)
    frames = list(range(0, n, stride))
    if frames[-1] != n - 1:
        frames.append(n - 1)

    def update(i: int) -> list[Any]:
        for j, shift, _ in movers:
            dx, dy = rec.obstacles[i, j] - rec.obstacles[0, j]
            shift.clear().translate(dx, dy)
        obs_dots.set_offsets(rec.obstacles[i, dotted].reshape(-1, 2))
        goal.set_data([rec.goal[i, 0]], [rec.goal[i, 1]])
        offsets, vecs = [], []
        for (run, trail, dot, body), has_forces in zip(robots, forced, strict=True):
            r = run.record
            ii = min(i, len(r) - 1)  # a run that ended earlier stays where it stopped
            trail.set_data(r.robot[: ii + 1, 0], r.robot[: ii + 1, 1])
            dot.set_data([r.robot[ii, 0]], [r.robot[ii, 1]])
            body.set_center(r.robot[ii])
            if not single:
                fs = [r.f_total[ii]]
            elif not has_forces:
                fs = [np.zeros(2), np.zeros(2), r.f_total[ii]]
            else:
                fs = [r.f_att[ii], r.f_rep[ii].sum(axis=0) if r.f_rep.shape[1] else
                      np.zeros(2), r.f_total[ii]]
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

    moving: list[Any] = [a for _, _, artists in movers for a in artists]
    moving += [obs_dots, goal, quiver, stamp, start]  # start: static, but above the trails
    moving += [a for _, trail, dot, body in robots for a in (trail, dot, body)]
    _write_gif(fig, update, frames, out, fps, colours, progress, moving if blit else (),
               dpi or GIF_DPI)
    return out


_WHITE, _CLEAR = 0, 255  # palette slots: background, and "unchanged since last frame"


def _gif_palette(colours: Sequence[str]) -> Any:
    """A "P" image holding every colour the animation draws, with tints toward white.

    Built from the colours in use rather than fitted to one frame: a fitted palette drops
    small elements (an arrow, a marker) and repaints them in a neighbour's colour.
    """
    from matplotlib.colors import to_rgb
    from PIL import Image

    base = {*colours, *OBSTACLE_PALETTE, COLLISION_COLOUR,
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
               colours: Sequence[str], progress: Callable[[int, int], None] | None = None,
               moving: Sequence[Any] = (), dpi: int = GIF_DPI) -> None:
    """Render frames with Agg and write them with pillow, all in one shared palette.

    Rather than matplotlib's PillowWriter: the layout is computed once (not per frame), and
    one palette (no dithering) keeps unchanged pixels identical between frames, and those
    are written as transparent over the kept previous frame, which LZW packs into almost
    nothing (fig6 at stride 1: ~1 MB instead of ~3 MB).
    """
    from PIL import Image

    fig.set_dpi(dpi)
    canvas = fig.canvas
    # Blitting: everything that does not move (axes, ticks, grid, legend, title, tracks) is
    # drawn once into a background; each frame restores it and draws only the `moving`
    # artists, in z order. Redrawing the whole figure cost ~90 % of the time in text and
    # tick layout (benchmarks/gif_bench.py measures the ratio).
    for a in moving:
        a.set_animated(True)
    canvas.draw()
    fig.set_layout_engine("none")  # freeze the constrained layout of that first draw
    background = canvas.copy_from_bbox(fig.bbox)
    order = sorted(moving, key=lambda a: a.get_zorder())

    def grab() -> Image.Image:
        if moving:
            canvas.restore_region(background)
            for a in order:
                fig.draw_artist(a)
        else:
            canvas.draw()
        return Image.fromarray(np.asarray(canvas.buffer_rgba())[..., :3])

    palette = _gif_palette(colours)
    pal_data = palette.getpalette()
    images = []
    prev: NDArray[np.uint8] | None = None
    for k, i in enumerate(frames):
        if progress is not None:
            progress(k, len(frames))
        update(i)
        idx = np.asarray(grab().quantize(palette=palette, dither=Image.Dither.NONE))
        idx = np.where(idx == _CLEAR, _WHITE, idx).astype(np.uint8)  # _CLEAR is reserved
        shown = idx if prev is None else np.where(idx == prev, _CLEAR, idx).astype(np.uint8)
        prev = idx
        img = Image.fromarray(shown, mode="P")
        img.putpalette(pal_data)
        images.append(img)
    # the last frame stays up a while before the loop restarts
    # GIF delays are whole hundredths of a second (pillow truncates milliseconds to them)
    durations = [10 * round(100 / fps)] * (len(images) - 1) + [round(1000 * GIF_HOLD_S)]
    with atomic_path(out) as tmp:  # a full disk or an interrupt keeps the previous GIF
        images[0].save(tmp, format="GIF", save_all=True, append_images=images[1:],
                       duration=durations, loop=0, optimize=False, disposal=1,
                       transparency=_CLEAR)
