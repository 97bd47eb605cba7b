"""A two-input, one-output controller tabulated once on a grid and read by bilinear
interpolation: the approximation behind ``planner.fuzzy.evaluation: table``.

Not exact: the error is measured, not derived (the output has kinks where the min/max of the
rules switch, so it falls only like the grid spacing), and documented in docs/model.md
("Lookup tables"); :func:`table_error` measures it for any controller. Inputs are clipped or
wrapped exactly as the controller does, so the table covers every input. Elementwise over
points, hence batch-invariant like the controller.
"""

from __future__ import annotations

import numpy as np
from numpy.typing import ArrayLike, NDArray

from .controller import Controller

FloatArray = NDArray[np.float64]


class TableController:
    """`ctl` sampled at `size` = (n1, n2) nodes over its two inputs' ranges (a periodic
    input over one period), evaluated by bilinear interpolation between them."""

    __slots__ = ("_inv", "_lo", "_mf", "_n2", "_top", "_values", "controller", "size")

    def __init__(self, ctl: Controller, size: tuple[int, int]) -> None:
        spec = ctl.spec
        if len(spec.inputs) != 2 or len(spec.outputs) != 1:
            raise ValueError("a lookup table needs two inputs and one output")
        n1, n2 = (int(n) for n in size)
        if min(n1, n2) < 2:
            raise ValueError(f"a table needs at least 2 nodes per input, got {size}")
        nodes = []
        for var, n in zip(spec.inputs, (n1, n2), strict=True):
            lo = float(var.universe[0])
            hi = lo + var.period if var.period is not None else float(var.universe[1])
            nodes.append(np.linspace(lo, hi, n))
        self.controller, self.size = ctl, (n1, n2)
        self._mf = ctl._mf
        self._lo = (float(nodes[0][0]), float(nodes[1][0]))
        self._inv = ((n1 - 1) / (nodes[0][-1] - nodes[0][0]),
                     (n2 - 1) / (nodes[1][-1] - nodes[1][0]))
        self._top = (n1 - 2, n2 - 2)
        self._n2 = n2
        grid = np.meshgrid(*nodes, indexing="ij")
        self._values = np.ascontiguousarray(ctl.evaluate(*grid), dtype=np.float64).ravel()
        self._values.setflags(write=False)

    def evaluate(self, x1: ArrayLike, x2: ArrayLike, *, compiled: bool = False,
                 ) -> FloatArray | np.float64:
        """The table's values at (x1, x2); `compiled` (`Controller.evaluate`'s) changes
        nothing here."""
        a = np.asarray(x1, dtype=np.float64)
        b = np.asarray(x2, dtype=np.float64)
        if a.shape != b.shape:
            a, b = np.broadcast_arrays(a, b)
        shape = a.shape
        out = self._flat(a.ravel(), b.ravel())
        return out.reshape(shape) if shape else out[0]

    def _flat(self, x1: FloatArray, x2: FloatArray) -> FloatArray:
        cells, fracs = [], []
        for k, x in enumerate((x1, x2)):
            u = (self._mf[k].prepared(x) - self._lo[k]) * self._inv[k]
            # fmax/fmin drop NaN: a NaN input reads cell 0, and its NaN fraction gives NaN
            i = np.fmin(np.fmax(u, 0.0), self._top[k]).astype(np.intp)
            cells.append(i)
            fracs.append(u - i)
        at = cells[0] * self._n2 + cells[1]
        v, n2 = self._values, self._n2
        v00, v01, v10, v11 = v[at], v[at + 1], v[at + n2], v[at + n2 + 1]
        fu, fv = fracs
        lo = v00 + (v01 - v00) * fv
        hi = v10 + (v11 - v10) * fv
        return lo + (hi - lo) * fu


def table_error(table: TableController, points: int = 200_000, seed: int = 0) -> float:
    """Largest |table − controller| over `points` random inputs in the table's ranges plus
    the centres of every cell (where bilinear interpolation is furthest from the nodes)."""
    rng = np.random.default_rng(seed)
    spans = []
    for k, n in enumerate(table.size):
        lo, inv = table._lo[k], table._inv[k]
        spans.append((lo, lo + (n - 1) / inv, n))
    xs = [rng.uniform(lo, hi, points) for lo, hi, _ in spans]
    mids = np.meshgrid(*[np.linspace(lo, hi, n)[:-1] + (hi - lo) / (n - 1) / 2
                         for lo, hi, n in spans], indexing="ij")
    x1 = np.concatenate([xs[0], mids[0].ravel()])
    x2 = np.concatenate([xs[1], mids[1].ravel()])
    return float(np.abs(table.evaluate(x1, x2) - table.controller.evaluate(x1, x2)).max())
