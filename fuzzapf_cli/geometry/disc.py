"""Discs: the paper's obstacles (and the goal tolerance the engine checks the same way)."""

from __future__ import annotations

from collections.abc import Sequence
from typing import Any

import numpy as np
from numpy.typing import ArrayLike

from ..fields import TINY
from .base import FloatArray, Shape, _inflate, register_shape


@register_shape("disc")
class Disc(Shape):
    """Discs of radius r around the reference point: ρ = |X − p| − r − r_robot,
    ∂ρ/∂X = (X − p)/|X − p| (the zero vector at the centre)."""

    __slots__ = ("radius",)
    broadcasts = True

    def __init__(self, radius: ArrayLike) -> None:
        self.radius = np.asarray(radius, dtype=np.float64)

    def clearance(self, rel: FloatArray, inflate: ArrayLike = 0.0
                  ) -> tuple[FloatArray, FloatArray]:
        dist = np.hypot(rel[..., 0], rel[..., 1])
        return dist - self.radius - _inflate(inflate), dist

    def gradient(self, rel: FloatArray, partial: FloatArray) -> FloatArray:
        # rel is exactly 0 wherever the distance is, so the tiny floor gives the zero vector
        return rel / np.maximum(partial, TINY)[..., None]

    def swept_gap(self, rel: FloatArray, disp: FloatArray, inflate: ArrayLike = 0.0,
                  ends: tuple[FloatArray, FloatArray] | None = None
                  ) -> tuple[FloatArray, FloatArray]:
        """Closest approach of rel + s·disp, s in [0, 1], to the centre (closed form, so
        `ends` are not needed)."""
        dd = disp[..., 0] * disp[..., 0] + disp[..., 1] * disp[..., 1]
        ad = rel[..., 0] * disp[..., 0] + rel[..., 1] * disp[..., 1]
        frac = np.clip(-ad / np.maximum(dd, 1e-300), 0.0, 1.0)
        gap = np.hypot(rel[..., 0] + frac * disp[..., 0], rel[..., 1] + frac * disp[..., 1])
        return gap - self.radius - _inflate(inflate), frac

    def first_contact(self, rel: FloatArray, disp: FloatArray, inflate: ArrayLike = 0.0
                      ) -> FloatArray:
        """The smaller root of |d|²s² + 2(a·d)s + |a|² − R² = 0 in [0, 1], R = r + r_robot;
        0 where already touching."""
        reach = self.radius + _inflate(inflate)
        dd = disp[..., 0] * disp[..., 0] + disp[..., 1] * disp[..., 1]
        ad = rel[..., 0] * disp[..., 0] + rel[..., 1] * disp[..., 1]
        c = rel[..., 0] * rel[..., 0] + rel[..., 1] * rel[..., 1] - reach * reach
        root = np.sqrt(np.maximum(ad * ad - dd * c, 0.0))
        s = np.clip((-ad - root) / np.maximum(dd, 1e-300), 0.0, 1.0)
        return np.where((c <= 0.0) | (dd == 0.0), 0.0, s)

    def reach(self) -> FloatArray:
        return self.radius

    def take(self, index: ArrayLike) -> Disc:
        return Disc(self.radius[..., index])

    def scaled(self, factor: FloatArray) -> Disc:
        return Disc(self.radius * np.asarray(factor, dtype=np.float64)[:, None])

    def take_episodes(self, keep: ArrayLike) -> Disc:
        return Disc(self.radius[keep])

    @classmethod
    def stack_episodes(cls, shapes: Sequence[Shape]) -> Disc:
        return Disc(np.stack([s.radius for s in shapes]))  # type: ignore[attr-defined]

    @classmethod
    def stack(cls, shapes: Sequence[Shape]) -> Disc:
        # along the obstacle (last) axis: radii may carry leading episode dimensions
        return Disc(np.concatenate([np.atleast_1d(s.radius)  # type: ignore[attr-defined]
                                    for s in shapes], axis=-1).astype(np.float64))

    def describe(self, i: int = 0) -> str:
        return f"disc r {float(np.ravel(self.radius)[i]):g}"

    def scene_primitives(self, i, at, influence, body_rgba, influence_rgba):  # type: ignore[no-untyped-def]
        r = float(self.radius[..., i]) if self.radius.ndim else float(self.radius)

        def cylinder(diameter: float, height: float, rgba: Sequence[float]) -> dict[str, Any]:
            return {"pose": {"position": {"x": at["x"], "y": at["y"], "z": height / 2},
                             "orientation": {"x": 0.0, "y": 0.0, "z": 0.0, "w": 1.0}},
                    "size": {"x": diameter, "y": diameter, "z": height},
                    "bottom_scale": 1.0, "top_scale": 1.0,
                    "color": dict(zip("rgba", rgba, strict=True))}

        # ρ0 is measured from the surface, hence radius + influence
        return {"cylinders": [cylinder(2 * (r + influence), 0.02, influence_rgba),
                              cylinder(2 * r, r, body_rgba)]}

    def draw(self, ax, i, centre, influence, colour, *, alpha=1.0, zorder=2.0):  # type: ignore[no-untyped-def]
        from matplotlib.colors import to_rgba
        from matplotlib.patches import Circle

        r = float(self.radius[..., i]) if self.radius.ndim else float(self.radius)
        out = [
            # one patch for the translucent body and its solid rim (a GIF moves two, not three)
            Circle(centre, r, facecolor=to_rgba(colour, 0.3 * alpha),
                   edgecolor=to_rgba(colour, alpha), lw=1.2, zorder=zorder),
            # ρ0 is measured from the obstacle's surface, hence radius + influence
            Circle(centre, r + influence, facecolor="none", edgecolor=colour,
                   alpha=0.8 * alpha, lw=0.9, ls=(0, (4, 3)), zorder=zorder),
        ]
        for patch in out:
            ax.add_patch(patch)
        return out
