"""Obstacle shapes behind one interface (`base.Shape`), one file per kind.

`disc` (the paper's obstacles), `polygon` (segments, polylines, polygons, rectangles) and
`grid` (occupancy-grid maps). Importing the package registers every shape kind in `SHAPES`.
"""

from __future__ import annotations

from .base import (
           SHAPES,
           FloatArray,
           Mixed,
           Shape,
           min_swept_gap,
           register_shape,
           stack,
           stack_episodes,
)
from .disc import Disc
from .grid import Grid
from .polygon import Polygon

__all__ = ["SHAPES", "Disc", "FloatArray", "Grid", "Mixed", "Polygon", "Shape",
           "min_swept_gap", "register_shape", "stack", "stack_episodes"]
