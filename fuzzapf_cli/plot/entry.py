"""Entry points: write the figure a file suffix asks for; one overlay per scenario."""

from __future__ import annotations

from collections.abc import Callable, Mapping, Sequence
from pathlib import Path

from ..engine import Run
from ..scenario import file_stem
from .canvas import save
from .gif import animate_runs
from .path import path_figure
from .style import ANIMATION_SUFFIXES, PANELS, STILL_SUFFIXES, PlotError


def plot_runs(runs: list[Run], out: Path, *, panels: Sequence[str] = PANELS,
              field: bool = False, at: float | None = None, stride: int = 1,
              progress: Callable[[int, int], None] | None = None,
              dpi: int | None = None) -> Path:
    """Write the figure of `runs` to `out`; the suffix picks the kind.

    .png / .svg / .pdf: :func:`path_figure` (one run, or an overlay of several);
    .gif: :func:`animate_runs` with frame `stride` (`panels`, `field`, `at` do not apply),
    calling `progress(frame, frames)` before each frame. `dpi`: pixels per inch (default:
    style.DPI for figures, style.GIF_DPI for animations). Returns `out`.
    """
    out = Path(out)
    suffix = out.suffix.lower()
    if suffix in ANIMATION_SUFFIXES:
        if field or at is not None:
            raise PlotError("--field / --at apply to still images (.png, .svg, .pdf), not to .gif")
        if tuple(panels) != PANELS:
            raise PlotError("--panels applies to still images (.png, .svg, .pdf), not to .gif")
        return animate_runs(runs, out, stride=stride, progress=progress, dpi=dpi)
    if stride != 1:
        raise PlotError("--stride applies to animations (.gif), not to still images")
    if suffix not in STILL_SUFFIXES:
        known = ", ".join(STILL_SUFFIXES + ANIMATION_SUFFIXES)
        raise PlotError(f"cannot tell the figure kind from {out.name!r}: use one of {known}")
    fig = path_figure(runs, panels=panels, field=field, at=at)
    return save(fig, out) if dpi is None else save(fig, out, dpi)


def plot_compare_dir(runs_by_scenario: Mapping[str, Sequence[Run]], out_dir: Path,
                     *, panels: Sequence[str] = PANELS) -> list[Path]:
    """One overlay figure per scenario: ``out_dir/<scenario>.png``. Returns the paths."""
    out_dir = Path(out_dir)
    written = []
    for name, runs in runs_by_scenario.items():
        if runs:
            written.append(plot_runs(list(runs), out_dir / f"{file_stem(name)}.png",
                                     panels=panels))
    return written
