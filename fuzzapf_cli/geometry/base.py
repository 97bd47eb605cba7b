"""The shape interface: distance ρ, its gradient ∂ρ/∂X, swept contact, presentation.

A `Shape` describes the bodies of k obstacles of one kind (its parameters are arrays over the
obstacles, optionally with leading episode dimensions). Every method takes the robot's
position relative to each obstacle's reference point, `rel = X − p` (..., k, 2), so a shape
moves by translating its reference point (the obstacle's `position`), and the robot's own
radius `inflate` (a scalar or (...,)):

* `distance(rel, inflate)` → ρ (..., k), the surface-to-surface distance between the robot
  disc and the body (≤ 0 on contact), and ∂ρ/∂X (..., k, 2), its gradient: the unit normal
  from the nearest body point toward the robot (eqs 2, 4–7; the zero vector where undefined);
* `swept_gap(rel, disp, inflate, ends=None)` → the smallest ρ while `rel` moves to
  `rel + disp` in a straight line (both bodies move uniformly within a step), and when
  (fraction of the step); `ends`, when the caller has them, are ρ at both ends (what
  `clearance` gives there), which a shape may use instead of computing them again; a
  `rel` repeated over samples by `np.broadcast_to` (DWA's) is computed once by the shapes
  that take one broadcasting against `disp` (`Shape.broadcasts`);
* `first_contact(rel, disp, inflate)` → the first fraction of the step at which ρ = 0;
* `reach()` → (k,) the distance from the reference point to the farthest body point (plot
  extents, zoom boxes); `bounds(i)` obstacle i's box around it (where a figure names it);
* `scene_primitives(i, ...)` / `draw(ax, i, ...)`: obstacle i as Foxglove primitives (the log)
  and as matplotlib artists (the plot and the GIF; matplotlib is imported only when
  drawing). `draw` returns the artists it added: the GIF moves a moving body by
  translating them, so every shape moves the same way; `backdrop` marks a body that is the
  world itself (a map): drawn once under everything, not named, not fitting the view.

Shapes register by their scenario key (`@register_shape("disc")`); `stack` combines the
per-obstacle shapes of a scenario into the arrays the engine uses. Adding a shape: a file in
this package with a registered subclass, the scenario schema's spelling, and its drawing.
"""

from __future__ import annotations

from collections.abc import Sequence
from typing import Any, ClassVar

import numpy as np
from numpy.typing import ArrayLike, NDArray

from ..registry import Registry

FloatArray = NDArray[np.float64]


def _inflate(inflate: ArrayLike) -> FloatArray | float:
    """A per-robot radius broadcast against (..., k)."""
    if isinstance(inflate, (int, float)):
        return float(inflate)
    return np.asarray(inflate, dtype=np.float64)[..., None]


def _collapse(x: FloatArray) -> FloatArray:
    """x (..., 2) with each broadcast leading axis (stride 0, length > 1) cut to length 1
    (a view): what a caller's `np.broadcast_to` repeated is computed once, and broadcast
    back by the arithmetic with the other operands."""
    if 0 not in x.strides[:-1]:
        return x
    return x[tuple(slice(0, 1) if st == 0 and n > 1 else slice(None)
                   for st, n in zip(x.strides[:-1], x.shape[:-1], strict=True))]


class Shape:
    """The bodies of k obstacles of one kind; subclasses define the geometry."""

    kind: ClassVar[str] = ""
    #: the world itself (a map): figures draw it once under everything, do not label it,
    #: and fit their view to the paths, not to it
    backdrop: ClassVar[bool] = False
    #: ρ changes by at most this times |Δrel| (the distance to a set: 1; `min_swept_gap`)
    lipschitz: ClassVar[float] = 1.0
    #: `swept_gap` and `first_contact` take a `rel` that only broadcasts against `disp` (a
    #: start shared by many samples, computed once); else they get it written out
    broadcasts: ClassVar[bool] = False

    def clearance(self, rel: FloatArray, inflate: ArrayLike = 0.0) -> tuple[FloatArray, Any]:
        """ρ (..., k) and whatever `gradient` needs to finish the job (shape-specific), so
        a caller that finds every obstacle out of reach pays for ρ alone."""
        raise NotImplementedError

    def gradient(self, rel: FloatArray, partial: Any) -> FloatArray:
        """∂ρ/∂X (..., k, 2) from `clearance`'s second result."""
        raise NotImplementedError

    def distance(self, rel: FloatArray, inflate: ArrayLike = 0.0
                 ) -> tuple[FloatArray, FloatArray]:
        """ρ (..., k) and ∂ρ/∂X (..., k, 2)."""
        rho, partial = self.clearance(rel, inflate)
        return rho, self.gradient(rel, partial)

    def bearing(self, rel: FloatArray) -> FloatArray:
        """The vector (..., k, 2) from the robot to the point of each body the fuzzy input θ
        is measured to: the reference point (a disc's centre) unless a shape says else."""
        return -rel

    def vertices(self, i: int) -> FloatArray | None:
        """Obstacle i's outline (n, 2) around its reference point, for planners that need
        polygons (ORCA's static obstacles); None for bodies without one (discs)."""
        return None

    def swept_gap(self, rel: FloatArray, disp: FloatArray, inflate: ArrayLike = 0.0,
                  ends: tuple[FloatArray, FloatArray] | None = None
                  ) -> tuple[FloatArray, FloatArray]:
        raise NotImplementedError

    def first_contact(self, rel: FloatArray, disp: FloatArray, inflate: ArrayLike = 0.0
                      ) -> FloatArray:
        raise NotImplementedError

    def reach(self) -> FloatArray:
        raise NotImplementedError

    def bounds(self, i: int) -> FloatArray:
        """Obstacle i's body as a box around its reference point, (x0, y0, x1, y1) (where
        figures write its name): ±reach unless a shape knows better."""
        reach = self.reach()
        r = float(np.ravel(reach)[i]) if np.ndim(reach) else float(reach)
        return np.array([-r, -r, r, r])

    def take(self, index: ArrayLike) -> Shape:
        """The shapes of the obstacles at `index` (last axis)."""
        raise NotImplementedError

    def scaled(self, factor: FloatArray) -> Shape:
        """Every length times `factor` (E,), which becomes the leading episode dimension
        (unit conversion: scenario units to force-law units)."""
        raise NotImplementedError

    def take_episodes(self, keep: ArrayLike) -> Shape:
        """The episodes `keep` selects along the leading dimension."""
        raise NotImplementedError

    @classmethod
    def stack_episodes(cls, shapes: Sequence[Shape]) -> Shape:
        """One shape per episode (each over the same k obstacles) as a leading dimension."""
        raise NotImplementedError

    def __len__(self) -> int:
        return int(np.shape(self.reach())[-1]) if np.ndim(self.reach()) else 1

    @classmethod
    def stack(cls, shapes: Sequence[Shape]) -> Shape:
        """One shape of this kind for all `shapes` (each of this kind), along the last axis."""
        raise NotImplementedError

    # -- presentation: in words (report), Foxglove primitives (log), matplotlib (plot)

    def describe(self, i: int = 0) -> str:
        """Obstacle i's body in a few words, for the report's obstacle table."""
        return self.kind

    def scene_primitives(self, i: int, at: dict[str, Any], influence: float,
                         body_rgba: Sequence[float], influence_rgba: Sequence[float]
                         ) -> dict[str, list[dict[str, Any]]]:
        """Obstacle i with its reference point at `at` ({"x", "y"}: numbers, or the log's
        template holes for a moving body) as Foxglove SceneEntity primitive lists
        ({"cylinders": [...], ...}): the body and its translucent influence region."""
        raise NotImplementedError

    def draw(self, ax: Any, i: int, centre: Sequence[float], influence: float, colour: str,
             *, alpha: float = 1.0, zorder: float = 2.0) -> list[Any]:
        """Draw obstacle i's body and influence boundary on matplotlib axes `ax` with its
        reference point at `centre`; return the artists added (all in data coordinates,
        so translating them moves the body)."""
        raise NotImplementedError


#: scenario key -> Shape subclass; `@register_shape("kind")` sets `cls.kind`
SHAPES: Registry[type[Shape]] = Registry("shape", attr="kind")
register_shape = SHAPES.register


class Mixed(Shape):
    """Obstacles of several kinds: each group computes its own, results land at its indices."""

    def __init__(self, groups: Sequence[tuple[Shape, NDArray[np.intp]]], k: int) -> None:
        self.groups = list(groups)
        self.k = k
        self.lipschitz = max(shape.lipschitz for shape, _ in self.groups)  # type: ignore[misc]

    def clearance(self, rel, inflate=0.0):  # type: ignore[no-untyped-def]
        rho, partials = np.empty(rel.shape[:-1]), []
        for shape, idx in self.groups:
            rho[..., idx], part = shape.clearance(rel[..., idx, :], inflate)
            partials.append(part)
        return rho, partials

    def gradient(self, rel, partial):  # type: ignore[no-untyped-def]
        n_hat = np.empty(rel.shape)
        for (shape, idx), part in zip(self.groups, partial, strict=True):
            n_hat[..., idx, :] = shape.gradient(rel[..., idx, :], part)
        return n_hat

    def bearing(self, rel: FloatArray) -> FloatArray:
        out = np.empty(rel.shape)
        for shape, idx in self.groups:
            out[..., idx, :] = shape.bearing(rel[..., idx, :])
        return out

    def vertices(self, i: int) -> FloatArray | None:
        shape, j = self._locate(i)
        return shape.vertices(j)

    def bounds(self, i: int) -> FloatArray:
        shape, j = self._locate(i)
        return shape.bounds(j)

    def swept_gap(self, rel, disp, inflate=0.0, ends=None):  # type: ignore[no-untyped-def]
        out = np.broadcast_shapes(rel.shape, disp.shape)[:-1]
        out_gap, out_frac = np.empty(out), np.empty(out)
        one = _collapse(rel)  # a start broadcast over samples: computed once where it can be
        for shape, idx in self.groups:
            # the ends only when the caller gave them
            mine = {} if ends is None else {"ends": (ends[0][..., idx], ends[1][..., idx])}
            start = (one if shape.broadcasts else rel)[..., idx, :]
            gap, frac = shape.swept_gap(start, disp[..., idx, :], inflate, **mine)
            out_gap[..., idx], out_frac[..., idx] = gap, frac
        return out_gap, out_frac

    def first_contact(self, rel, disp, inflate=0.0):  # type: ignore[no-untyped-def]
        out = np.empty(np.broadcast_shapes(rel.shape, disp.shape)[:-1])
        one = _collapse(rel)
        for shape, idx in self.groups:
            start = (one if shape.broadcasts else rel)[..., idx, :]
            out[..., idx] = shape.first_contact(start, disp[..., idx, :], inflate)
        return out

    def reach(self) -> FloatArray:
        parts = [(np.asarray(shape.reach()), idx) for shape, idx in self.groups]
        lead = np.broadcast_shapes(*(r.shape[:-1] for r, _ in parts if r.ndim))
        out = np.empty((*lead, self.k))
        for r, idx in parts:
            out[..., idx] = r
        return out

    def scaled(self, factor: FloatArray) -> Mixed:
        return Mixed([(shape.scaled(factor), idx) for shape, idx in self.groups], self.k)

    def take_episodes(self, keep: ArrayLike) -> Mixed:
        return Mixed([(shape.take_episodes(keep), idx) for shape, idx in self.groups], self.k)

    @classmethod
    def stack_episodes(cls, shapes: Sequence[Shape]) -> Mixed:
        first = shapes[0]
        assert isinstance(first, Mixed)
        groups = [(type(g).stack_episodes([s.groups[n][0] for s in shapes]),  # type: ignore[attr-defined]
                   idx) for n, (g, idx) in enumerate(first.groups)]
        return Mixed(groups, first.k)

    def _locate(self, i: int) -> tuple[Shape, int]:
        for shape, idx in self.groups:
            hit = np.flatnonzero(idx == i)
            if hit.size:
                return shape, int(hit[0])
        raise IndexError(i)

    def take(self, index: ArrayLike) -> Shape:
        """The obstacles at `index` (last axis, in its order), each group taking its own
        along its own obstacle axis, so parameters with leading episode dimensions stay
        aligned; one kind left: that kind's shape itself."""
        index = np.asarray(index)
        index = np.flatnonzero(index) if index.dtype == bool else np.atleast_1d(index)
        group_of, local = np.empty(self.k, dtype=np.intp), np.empty(self.k, dtype=np.intp)
        for g, (_, idx) in enumerate(self.groups):
            group_of[idx], local[idx] = g, np.arange(len(idx))
        picked = []
        for g, (shape, _) in enumerate(self.groups):
            mine = np.flatnonzero(group_of[index] == g)
            if mine.size:
                picked.append((shape.take(local[index[mine]]), mine))
        if len(picked) == 1:
            return picked[0][0]
        if not picked:
            from .disc import Disc  # none of the obstacles

            return Disc(np.zeros(0))
        return Mixed(picked, len(index))

    def scene_primitives(self, i, at, influence, body_rgba, influence_rgba):  # type: ignore[no-untyped-def]
        shape, j = self._locate(i)
        return shape.scene_primitives(j, at, influence, body_rgba, influence_rgba)

    def draw(self, ax, i, centre, influence, colour, *, alpha=1.0, zorder=2.0):  # type: ignore[no-untyped-def]
        shape, j = self._locate(i)
        return shape.draw(ax, j, centre, influence, colour, alpha=alpha, zorder=zorder)


def min_swept_gap(shape: Shape, rel: FloatArray, disp: FloatArray, inflate: ArrayLike,
                  rho_start: FloatArray, rho_end: FloatArray, below: float) -> float:
    """min(below, the smallest `shape.swept_gap` over steps (N, k)), computing the swept
    gap only on the steps that can reach below `below`: along a step of length L, ρ ≥
    (ρ_start + ρ_end − λL)/2 (λ = `Shape.lipschitz`), so a step whose bound clears `below`
    by more than rounding cannot change the result. The same number as the full minimum
    (for shapes whose swept gap of a step does not depend on the other steps)."""
    length = np.hypot(disp[..., 0], disp[..., 1])
    bound = 0.5 * (rho_start + rho_end - shape.lipschitz * length)
    margin = 1e-9 * (1.0 + float(np.abs(rel).max(initial=0.0)) + abs(below))
    rows = (bound <= below + margin).any(axis=-1)
    if not rows.any():
        return below
    gap, _ = shape.swept_gap(rel[rows], disp[rows], inflate, (rho_start[rows], rho_end[rows]))
    return min(below, float(gap.min()))


def stack(shapes: Sequence[Shape]) -> Shape:
    """The shapes of a scenario's obstacles as one `Shape` over k obstacles: the kind's own
    arrays when all are of one kind (the fast path), else a `Mixed` of one group per kind."""
    if not shapes:
        from .disc import Disc  # no obstacles: an empty set of discs

        return Disc(np.zeros(0))
    kinds = {type(s) for s in shapes}
    if len(kinds) == 1:
        return type(shapes[0]).stack(shapes)
    groups = []
    for kind in sorted(kinds, key=lambda c: c.kind):
        idx = np.array([i for i, s in enumerate(shapes) if type(s) is kind], dtype=np.intp)
        groups.append((kind.stack([shapes[i] for i in idx]), idx))
    return Mixed(groups, len(shapes))


def stack_episodes(shapes: Sequence[Shape]) -> Shape:
    """Per-episode shapes (same kinds at the same obstacle indices) along a leading episode
    dimension."""
    kinds = {type(s) for s in shapes}
    if len(kinds) != 1:
        raise ValueError("episodes advanced together need the same shape kinds")
    return type(shapes[0]).stack_episodes(shapes)

