"""The Foxglove scene of a run (robot, goal, obstacles, force arrows) as message templates."""

from __future__ import annotations

from typing import Any

import numpy as np

from ..engine import Run
from .serializer import Numbers, Template, decor
from .topics import (
    FRAME,
)

# Colours (r, g, b, a) of the scene.
ROBOT_RGBA = (0.20, 0.55, 1.00, 1.0)
GOAL_RGBA = (0.15, 0.85, 0.35, 0.6)
OBSTACLE_RGBA = (0.90, 0.25, 0.20, 1.0)
INFLUENCE_RGBA = (0.90, 0.25, 0.20, 0.15)  # translucent: overlapping discs stay readable
LABEL_RGBA = (1.0, 1.0, 1.0, 0.9)
F_ATT_RGBA = (0.15, 0.85, 0.35, 1.0)
F_REP_RGBA = (1.00, 0.45, 0.10, 1.0)
F_TOTAL_RGBA = (0.30, 0.75, 1.00, 1.0)


def _rgba(c: tuple[float, float, float, float]) -> dict[str, float]:
    return {"r": c[0], "g": c[1], "b": c[2], "a": c[3]}


def yaw_quat(tpl: Template, qz: np.ndarray, qw: np.ndarray) -> dict[str, Any]:
    return {"x": 0.0, "y": 0.0, "z": tpl.hole(qz), "w": tpl.hole(qw)}


_IDENTITY = {"x": 0.0, "y": 0.0, "z": 0.0, "w": 1.0}


def quat_of(vx: np.ndarray, vy: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
    """Quaternion (z, w) of a rotation about +z by the direction of (vx, vy); 0 for zero."""
    half = 0.5 * np.arctan2(vy, vx)
    return decor(np.sin(half)), decor(np.cos(half))


def _entity(eid: str, **prims: Any) -> dict[str, Any]:
    """A foxglove.SceneEntity in the world frame; the schema requires every field."""
    ent: dict[str, Any] = {
        "timestamp": Template.TIME, "frame_id": FRAME, "id": eid,
        "lifetime": {"sec": 0, "nsec": 0}, "frame_locked": False, "metadata": [],
        "arrows": [], "cubes": [], "spheres": [], "cylinders": [], "lines": [],
        "triangles": [], "texts": [], "models": [],
    }
    ent.update(prims)
    return ent


def _disc(tpl: Template, x: np.ndarray, y: np.ndarray, diameter: float, height: float,
          rgba: tuple[float, float, float, float], z: float = 0.0) -> dict[str, Any]:
    """A flat cylinder standing on the z = `z` plane (a body or a region in 2-D)."""
    return {
        "pose": {"position": tpl.vec3(x, y, z + height / 2), "orientation": _IDENTITY},
        "size": {"x": diameter, "y": diameter, "z": height},
        "bottom_scale": 1.0, "top_scale": 1.0, "color": _rgba(rgba),
    }


def _label(tpl: Template, x: np.ndarray, y: np.ndarray, text: str) -> dict[str, Any]:
    text = text.replace("\x00", "")  # NUL marks the templates' holes
    return {
        "pose": {"position": tpl.vec3(x, y, 1.0), "orientation": _IDENTITY},
        "billboard": True, "font_size": 14.0, "scale_invariant": True,
        "color": _rgba(LABEL_RGBA), "text": text,
    }


def force_arrow_scale(run: Run) -> tuple[float, float]:
    """(scale, max_len): arrow length = min(|F| · scale, max_len), in scenario units.

    Forces have no length, so one scale per run maps the median |F_total| to four robot radii;
    arrows of repulsion spikes are clipped at three times that (their size is in /forces).
    """
    mag = np.hypot(run.record.f_total[:, 0], run.record.f_total[:, 1])
    mag = mag[mag > 0.0]
    return arrow_scale(run.scenario.robot.radius, float(np.median(mag)) if mag.size else None)


def arrow_scale(robot_radius: float, median_force: float | None) -> tuple[float, float]:
    """`force_arrow_scale` from the median of the run's nonzero |F_total| (None: none)."""
    ref_len = 4.0 * robot_radius
    scale = ref_len / median_force if median_force is not None else 0.0
    return scale, 3.0 * ref_len


def scene_template(run: Run, numbers: Numbers, arrow_scale: float, arrow_max: float
                    ) -> Template:
    scn, rec = run.scenario, run.record
    tpl = Template(numbers)
    rr = scn.robot.radius
    entities = [
        _entity("robot", cylinders=[_disc(tpl, rec.robot[:, 0], rec.robot[:, 1], 2 * rr, rr,
                                          ROBOT_RGBA)]),
        _entity("goal",
                cylinders=[_disc(tpl, rec.goal[:, 0], rec.goal[:, 1], 2 * scn.goal.tolerance,
                                 0.05, GOAL_RGBA)],
                texts=[_label(tpl, rec.goal[:, 0], rec.goal[:, 1], "goal")]),
    ]
    for j, ob in enumerate(scn.obstacles):
        if ob.kind == "map":
            continue  # published once: /map (map_message), /map/influence (map_influence)
        ox, oy = rec.obstacles[:, j, 0], rec.obstacles[:, j, 1]
        name = ob.name or f"obstacles[{j}]"
        meta = [{"key": "name", "value": name.replace("\x00", "")},
                {"key": "kind", "value": ob.kind}] if ob.kind != "disc" else [
                {"key": "name", "value": name.replace("\x00", "")},
                {"key": "radius", "value": repr(ob.radius)}]
        meta.append({"key": "influence", "value": repr(ob.influence)})
        at = {"x": tpl.hole(ox), "y": tpl.hole(oy)}
        prims = ob.shape().scene_primitives(0, at, ob.influence, OBSTACLE_RGBA, INFLUENCE_RGBA)
        entities.append(_entity(f"obstacle/{j}", metadata=meta,
                                texts=[_label(tpl, ox, oy, name)], **prims))
    # Arrows start at the robot centre, above its body so they stay visible from the top.
    arrows = []
    shown = [(rec.f_total, F_TOTAL_RGBA)]
    if rec.f_att is not None and rec.f_rep is not None:
        rep_sum = rec.f_rep.sum(axis=1) if rec.f_rep.shape[1] else np.zeros_like(rec.f_att)
        shown = [(rec.f_att, F_ATT_RGBA), (rep_sum, F_REP_RGBA), *shown]
    for f, rgba in shown:
        length = np.minimum(np.hypot(f[:, 0], f[:, 1]) * arrow_scale, arrow_max)
        head = np.minimum(0.4 * length, 0.1 * arrow_max)
        qz, qw = quat_of(f[:, 0], f[:, 1])
        arrows.append({
            "pose": {"position": tpl.vec3(rec.robot[:, 0], rec.robot[:, 1], 1.1 * rr),
                     "orientation": yaw_quat(tpl, qz, qw)},
            "shaft_length": tpl.hole(decor(length - head)), "shaft_diameter": 0.3 * rr,
            "head_length": tpl.hole(decor(head)), "head_diameter": 0.7 * rr, "color": _rgba(rgba),
        })
    what = ("F_att (green), sum of F_rep (orange), F_total (blue)" if len(shown) == 3 else
            "the commanded velocity (blue)")
    entities.append(_entity(
        "forces", arrows=arrows,
        metadata=[{"key": "arrows", "value": what},
                  {"key": "length", "value": f"min(|F| * {arrow_scale!r}, {arrow_max!r}) units"}],
    ))
    return tpl.compile({"deletions": [], "entities": entities})


#: colours of a map's cells in the /map Grid: occupied, unknown, free (RGBA bytes)
MAP_RGBA = {100: (60, 60, 60, 255), -1: (200, 200, 200, 120), 0: (255, 255, 255, 0)}


def map_message(run: Run) -> dict[str, Any] | None:
    """The scenario's occupancy-grid map as one foxglove.Grid (RGBA cells, so the 3D panel
    shows walls dark and unknown space light), or None without a map."""
    import base64

    for ob in run.scenario.obstacles:
        if ob.kind != "map":
            continue
        grid = ob.shape()
        cells = grid.cells
        rgba = np.zeros((*cells.shape, 4), dtype=np.uint8)
        rgba[...] = MAP_RGBA[0]
        rgba[cells < 0] = MAP_RGBA[-1]
        rgba[cells == 100] = MAP_RGBA[100]
        x0, y0 = grid.cells_origin()
        half = 0.5 * grid.yaw
        return {
            "timestamp": {"sec": 0, "nsec": 0}, "frame_id": FRAME,
            "pose": {"position": {"x": float(x0), "y": float(y0), "z": -0.01},
                     "orientation": {"x": 0.0, "y": 0.0, "z": float(np.sin(half)),
                                     "w": float(np.cos(half))}},
            "column_count": int(cells.shape[1]),
            "cell_size": {"x": float(grid.resolution), "y": float(grid.resolution)},
            "row_stride": int(cells.shape[1]) * 4, "cell_stride": 4,
            "fields": [{"name": c, "offset": k, "type": 1}
                       for k, c in enumerate(("red", "green", "blue", "alpha"))],
            "data": base64.b64encode(rgba.tobytes()).decode(),
        }
    return None


def map_influence(run: Run) -> dict[str, Any] | None:
    """The boundary of the map's influence region (ρ = ρ0, `Grid.influence_outline`) as one
    foxglove.SceneUpdate with a LINE_LIST, published once (the per-step /scene carries each
    disc's and polygon's own; a map's outline has hundreds of pieces), or None without a
    map. Coloured as the polygons' influence lines."""
    for ob in run.scenario.obstacles:
        if ob.kind != "map":
            continue
        seg = ob.shape().influence_outline(ob.influence).reshape(-1, 2)
        rgba = (*INFLUENCE_RGBA[:3], max(INFLUENCE_RGBA[3], 0.5))
        line = {"type": 2, "pose": {"position": {"x": 0.0, "y": 0.0, "z": 0.0},
                                    "orientation": _IDENTITY},
                "thickness": 0.03, "scale_invariant": False,
                "points": [{"x": float(x), "y": float(y), "z": 0.01} for x, y in seg],
                "color": _rgba(rgba), "colors": [], "indices": []}
        ent = _entity("map/influence", lines=[line], metadata=[
            {"key": "influence", "value": repr(ob.influence)}])
        ent["timestamp"] = {"sec": 0, "nsec": 0}
        return {"deletions": [], "entities": [ent]}
    return None
