"""MCAP run logs: write a `Run` so Foxglove shows it without any setup, read it back.

Layout (all channels: message encoding `json`, schema encoding `jsonschema`; the README
section "Run logs (MCAP) and Foxglove" shows how to open it in Foxglove):

| topic         | schema                   | when                                         |
|---------------|--------------------------|----------------------------------------------|
| `/scene`      | foxglove.SceneUpdate     | every step: robot, goal, obstacles (body and |
|               |                          | translucent influence disc), force arrows    |
| `/tf`         | foxglove.FrameTransform  | every step: `world` → `robot` (heading)      |
| `/robot/pose` | foxglove.PoseInFrame     | every step                                   |
| `/robot/path` | foxglove.PosesInFrame    | decimated: about 50 messages and the last    |
| `/state`      | fuzzapf.State            | every step: t, positions, velocities, ...    |
| `/forces`     | fuzzapf.Forces           | every step: att, rep[], rep_sum, total       |
| `/fuzzy`      | fuzzapf.Fuzzy            | every step: eta[], k_v_rep[], d[], theta[],  |
|               |                          | dv[]                                         |
| `/summary`    | fuzzapf.Summary          | once, at the last step: the metrics          |

plus a metadata record `fuzzapf` (scenario, planner, tool version, outcome, layout
parameters), a metadata record `scenario` and an attachment `scenario.yaml` holding the
resolved scenario (every default filled in) as YAML.

Every Record field lives in exactly one flat topic (`FIELD_TOPICS`), so `read_log` can rebuild
the engine's arrays exactly: JSON numbers are written with `float.__repr__`, which round-trips.
Bytes are deterministic: times come from the simulation clock (t = 0 at the start), the
header's library string is ours, JSON keys are sorted, nothing reads the wall clock.
"""

from __future__ import annotations

import json
import math
import os
import re
import struct
import warnings
from collections.abc import Iterator, Sequence
from contextlib import contextmanager
from dataclasses import dataclass, field
from functools import cache
from importlib import resources
from pathlib import Path
from typing import Any, ClassVar, Literal

import numpy as np
import yaml
import zstandard
from mcap.exceptions import McapError
from mcap.reader import make_reader
from mcap.writer import CompressionType, IndexType, Writer

from . import __version__
from .engine import Record, Run
from .scenario import Scenario, parse_scenario

FORMAT = "fuzzapf-log/1"  # bump when the layout changes incompatibly
LIBRARY = f"fuzzapf {__version__}"  # the mcap default would embed mcap's own version
FRAME = "world"  # fixed frame of every scene entity and pose
ROBOT_FRAME = "robot"  # child frame published on /tf, for the 3D panel's follow mode
MCAP_MAGIC = b"\x89MCAP0\r\n"

PATH_MESSAGES = 50  # aim for about this many /robot/path messages per run
PATH_MIN_EVERY = 10  # ... but never more often than every 10th step
PATH_MAX_POSES = 500  # the trail in one path message keeps at most this many poses
BLOCK = 1024  # steps converted to text at a time (bounds memory on long runs)

Kind = Literal["scalar", "vec", "vecs", "list"]  # (N,), (N, 2), (N, k, 2), (N, k)

# Record field -> (topic, JSON key, kind). Every field of Record.FIELDS must be here, and the
# schema file of its topic (schemas/fuzzapf/*.json) must list the key; tests check both.
FIELD_TOPICS: dict[str, tuple[str, str, Kind]] = {
    "t": ("/state", "t", "scalar"),
    "robot": ("/state", "robot", "vec"),
    "robot_vel": ("/state", "robot_vel", "vec"),
    "goal": ("/state", "goal", "vec"),
    "goal_vel": ("/state", "goal_vel", "vec"),
    "obstacles": ("/state", "obstacles", "vecs"),
    "obstacle_vel": ("/state", "obstacle_vel", "vecs"),
    "clearance": ("/state", "clearance", "list"),
    "f_att": ("/forces", "att", "vec"),
    "f_rep": ("/forces", "rep", "vecs"),
    "f_total": ("/forces", "total", "vec"),
    "eta": ("/fuzzy", "eta", "list"),
    "k_v_rep": ("/fuzzy", "k_v_rep", "list"),
    "d": ("/fuzzy", "d", "list"),
    "theta": ("/fuzzy", "theta", "list"),
    "dv": ("/fuzzy", "dv", "list"),
}
FLAT_TOPICS = ("/state", "/forces", "/fuzzy")

# topic -> (schema name, schema file under schemas/), in channel registration order.
CHANNELS: dict[str, tuple[str, str]] = {
    "/scene": ("foxglove.SceneUpdate", "foxglove/SceneUpdate.json"),
    "/tf": ("foxglove.FrameTransform", "foxglove/FrameTransform.json"),
    "/robot/pose": ("foxglove.PoseInFrame", "foxglove/PoseInFrame.json"),
    "/robot/path": ("foxglove.PosesInFrame", "foxglove/PosesInFrame.json"),
    "/state": ("fuzzapf.State", "fuzzapf/State.json"),
    "/forces": ("fuzzapf.Forces", "fuzzapf/Forces.json"),
    "/fuzzy": ("fuzzapf.Fuzzy", "fuzzapf/Fuzzy.json"),
    "/summary": ("fuzzapf.Summary", "fuzzapf/Summary.json"),
}

# Colours (r, g, b, a) of the scene.
ROBOT_RGBA = (0.20, 0.55, 1.00, 1.0)
GOAL_RGBA = (0.15, 0.85, 0.35, 0.6)
OBSTACLE_RGBA = (0.90, 0.25, 0.20, 1.0)
INFLUENCE_RGBA = (0.90, 0.25, 0.20, 0.15)  # translucent: overlapping discs stay readable
LABEL_RGBA = (1.0, 1.0, 1.0, 0.9)
F_ATT_RGBA = (0.15, 0.85, 0.35, 1.0)
F_REP_RGBA = (1.00, 0.45, 0.10, 1.0)
F_TOTAL_RGBA = (0.30, 0.75, 1.00, 1.0)


class LogError(ValueError):
    """A log that cannot be read: missing, not MCAP, truncated, corrupt, or not ours."""


# --------------------------------------------------------------------------- JSON helpers


def _dumps(obj: Any) -> str:
    return json.dumps(obj, sort_keys=True, separators=(",", ":"), allow_nan=False)


def _reprs(values: np.ndarray) -> list[str]:
    """Shortest round-tripping text of every float (exactly what json.dumps writes)."""
    flat = values.ravel()
    if flat.size and flat.min() == flat.max():
        sign = np.signbit(flat)  # 0.0 == -0.0, but their texts differ
        if sign.all() or not sign.any():
            # Constant columns (fixed gains, constant velocities) are common: convert once.
            return [repr(float(flat[0]))] * flat.size
    return list(map(float.__repr__, flat.tolist()))


def _decor(values: np.ndarray) -> np.ndarray:
    """Round scene-only geometry (arrow lengths, quaternions): shorter, faster text."""
    return np.round(values, 6)


_HOLE = re.compile(r'"\\u0000(\d+)\\u0000"')


class _Numbers:
    """Text of the logged float columns for the current block of steps, each converted once.

    The same column feeds several messages (the robot position is in /scene four times, in
    /tf, /robot/pose and /state), and float → text is the costliest part of writing, so
    columns are keyed by the memory they view and converted on first use. Working in blocks
    of BLOCK steps keeps memory flat however long the run.
    """

    def __init__(self) -> None:
        self._text: dict[tuple[int, tuple[int, ...], tuple[int, ...]], list[str]] = {}
        self.lo, self.hi = 0, 0

    def block(self, lo: int, hi: int) -> None:
        self._text.clear()
        self.lo, self.hi = lo, hi

    def text(self, col: np.ndarray) -> list[str]:
        # Templates hold their columns for the whole write, so addresses are not reused.
        key = (col.__array_interface__["data"][0], col.strides, col.shape)
        found = self._text.get(key)
        if found is None:
            found = self._text[key] = _reprs(col[self.lo:self.hi])
        return found


class _Template:
    """A JSON message serialised once (sorted keys) with holes, filled per step.

    Holes 0 and 1 are the timestamp's sec and nsec; `hole(column)` adds a float hole fed from
    `column[i]` at step i. Only the changing numbers are produced per step, and the text is
    joined from pre-cut constant pieces (ten times faster than str.format): that is what
    keeps logging cheap next to the simulation (benchmarks/log_bench.py).
    """

    TIME: ClassVar[dict[str, str]] = {"sec": "\x000\x00", "nsec": "\x001\x00"}
    RAW = "\x002\x00"  # in a template without columns: a JSON fragment given to fill()

    def __init__(self, numbers: _Numbers) -> None:
        self._numbers = numbers
        self._columns: list[np.ndarray] = []
        self._consts: list[str] = []
        self._order: list[int] = []

    def hole(self, column: np.ndarray) -> str:
        self._columns.append(np.asarray(column, dtype=np.float64))
        return f"\x00{len(self._columns) + 1}\x00"

    def vec3(self, x: np.ndarray, y: np.ndarray, z: float = 0.0) -> dict[str, Any]:
        return {"x": self.hole(x), "y": self.hole(y), "z": z}

    def compile(self, obj: Any) -> _Template:
        pieces = _HOLE.split(_dumps(obj))  # const, hole, const, ..., const
        self._consts = pieces[0::2]
        self._order = [int(k) for k in pieces[1::2]]
        return self

    def fill(self, *parts: str) -> str:
        """The message text with holes 0, 1, ... replaced by `parts` (JSON texts)."""
        out = [""] * (2 * len(self._order) + 1)
        out[0::2] = self._consts
        out[1::2] = [parts[k] for k in self._order]
        return "".join(out)

    def render(self, sec: Sequence[str], nsec: Sequence[str]) -> list[str]:
        """The message texts of the current block's steps (sec/nsec: that block's times)."""
        numbers = self._numbers
        sources: list[Sequence[str] | None] = [sec, nsec, *([None] * len(self._columns))]
        slots = []
        for k in self._order:
            if sources[k] is None:
                sources[k] = numbers.text(self._columns[k - 2])
            slots.append(sources[k])
        if not slots:
            return [self._consts[0]] * len(sec)
        out = [""] * (2 * len(slots) + 1)
        out[0::2] = self._consts
        join = "".join
        texts = []
        for row in zip(*slots, strict=True):
            out[1::2] = row
            texts.append(join(out))
        return texts


def _rgba(c: tuple[float, float, float, float]) -> dict[str, float]:
    return {"r": c[0], "g": c[1], "b": c[2], "a": c[3]}


def _yaw_quat(tpl: _Template, qz: np.ndarray, qw: np.ndarray) -> dict[str, Any]:
    return {"x": 0.0, "y": 0.0, "z": tpl.hole(qz), "w": tpl.hole(qw)}


_IDENTITY = {"x": 0.0, "y": 0.0, "z": 0.0, "w": 1.0}


def _quat_of(vx: np.ndarray, vy: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
    """Quaternion (z, w) of a rotation about +z by the direction of (vx, vy); 0 for zero."""
    half = 0.5 * np.arctan2(vy, vx)
    return _decor(np.sin(half)), _decor(np.cos(half))


# --------------------------------------------------------------------------- schemas


@cache
def schema_bytes(topic: str) -> bytes:
    """The jsonschema file shipped for `topic`, read from the package (never fetched)."""
    _, rel = CHANNELS[topic]
    return resources.files("fuzzapf_cli").joinpath("schemas", *rel.split("/")).read_bytes()


@cache
def _schema_record(topic: str) -> bytes:
    """The schema as registered: the same JSON without indentation (each log stores it
    twice, in the data and in the summary; SceneUpdate's text alone is 50 kB indented)."""
    return json.dumps(json.loads(schema_bytes(topic)), separators=(",", ":"),
                      ensure_ascii=False).encode()


# --------------------------------------------------------------------------- writing


def _entity(eid: str, **prims: Any) -> dict[str, Any]:
    """A foxglove.SceneEntity in the world frame; the schema requires every field."""
    ent: dict[str, Any] = {
        "timestamp": _Template.TIME, "frame_id": FRAME, "id": eid,
        "lifetime": {"sec": 0, "nsec": 0}, "frame_locked": False, "metadata": [],
        "arrows": [], "cubes": [], "spheres": [], "cylinders": [], "lines": [],
        "triangles": [], "texts": [], "models": [],
    }
    ent.update(prims)
    return ent


def _disc(tpl: _Template, x: np.ndarray, y: np.ndarray, diameter: float, height: float,
          rgba: tuple[float, float, float, float], z: float = 0.0) -> dict[str, Any]:
    """A flat cylinder standing on the z = `z` plane (a body or a region in 2-D)."""
    return {
        "pose": {"position": tpl.vec3(x, y, z + height / 2), "orientation": _IDENTITY},
        "size": {"x": diameter, "y": diameter, "z": height},
        "bottom_scale": 1.0, "top_scale": 1.0, "color": _rgba(rgba),
    }


def _label(tpl: _Template, x: np.ndarray, y: np.ndarray, text: str) -> dict[str, Any]:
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
    ref_len = 4.0 * run.scenario.robot.radius
    mag = np.hypot(run.record.f_total[:, 0], run.record.f_total[:, 1])
    mag = mag[mag > 0.0]
    scale = ref_len / float(np.median(mag)) if mag.size else 0.0
    return scale, 3.0 * ref_len


def _scene_template(run: Run, numbers: _Numbers, arrow_scale: float, arrow_max: float
                    ) -> _Template:
    scn, rec = run.scenario, run.record
    tpl = _Template(numbers)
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
        ox, oy = rec.obstacles[:, j, 0], rec.obstacles[:, j, 1]
        name = ob.name or f"obstacles[{j}]"
        entities.append(_entity(
            f"obstacle/{j}",
            metadata=[{"key": "name", "value": name.replace("\x00", "")},
                      {"key": "radius", "value": repr(ob.radius)},
                      {"key": "influence", "value": repr(ob.influence)}],
            cylinders=[
                _disc(tpl, ox, oy, 2 * (ob.radius + ob.influence), 0.02, INFLUENCE_RGBA),
                _disc(tpl, ox, oy, 2 * ob.radius, ob.radius, OBSTACLE_RGBA),
            ],
            texts=[_label(tpl, ox, oy, name)],
        ))
    # Arrows start at the robot centre, above its body so they stay visible from the top.
    arrows = []
    rep_sum = rec.f_rep.sum(axis=1) if rec.f_rep.shape[1] else np.zeros_like(rec.f_att)
    for f, rgba in ((rec.f_att, F_ATT_RGBA), (rep_sum, F_REP_RGBA), (rec.f_total, F_TOTAL_RGBA)):
        length = np.minimum(np.hypot(f[:, 0], f[:, 1]) * arrow_scale, arrow_max)
        head = np.minimum(0.4 * length, 0.1 * arrow_max)
        qz, qw = _quat_of(f[:, 0], f[:, 1])
        arrows.append({
            "pose": {"position": tpl.vec3(rec.robot[:, 0], rec.robot[:, 1], 1.1 * rr),
                     "orientation": _yaw_quat(tpl, qz, qw)},
            "shaft_length": tpl.hole(_decor(length - head)), "shaft_diameter": 0.3 * rr,
            "head_length": tpl.hole(_decor(head)), "head_diameter": 0.7 * rr, "color": _rgba(rgba),
        })
    entities.append(_entity(
        "forces", arrows=arrows,
        metadata=[{"key": "arrows", "value": "F_att (green), sum of F_rep (orange), "
                                             "F_total (blue)"},
                  {"key": "length", "value": f"min(|F| * {arrow_scale!r}, {arrow_max!r}) units"}],
    ))
    return tpl.compile({"deletions": [], "entities": entities})


def _flat_columns(rec: Record) -> dict[str, list[tuple[str, Kind, np.ndarray]]]:
    """The flat topics' (key, kind, array) lists, from FIELD_TOPICS plus derived keys."""
    cols: dict[str, list[tuple[str, Kind, np.ndarray]]] = {t: [] for t in FLAT_TOPICS}
    arrays = rec.arrays()
    for name in Record.FIELDS:
        if name not in FIELD_TOPICS:
            # Not silently: the round-trip test fails until the field gets a topic.
            warnings.warn(f"Record field {name!r} has no log topic (log.FIELD_TOPICS); "
                          "it is not logged", stacklevel=3)
            continue
        topic, key, kind = FIELD_TOPICS[name]
        cols[topic].append((key, kind, arrays[name]))
    # Derived, for plotting only: the time on every flat topic and ΣF_rep.
    k = rec.f_rep.shape[1]
    rep_sum = rec.f_rep.sum(axis=1) if k else np.zeros_like(rec.f_att)
    cols["/forces"] += [("t", "scalar", rec.t), ("rep_sum", "vec", rep_sum)]
    cols["/fuzzy"].append(("t", "scalar", rec.t))
    return cols


def _flat_template(columns: list[tuple[str, Kind, np.ndarray]], numbers: _Numbers
                   ) -> _Template:
    tpl = _Template(numbers)
    obj: dict[str, Any] = {}
    for key, kind, a in columns:
        if kind == "scalar":
            obj[key] = tpl.hole(a)
        elif kind == "vec":
            obj[key] = {"x": tpl.hole(a[:, 0]), "y": tpl.hole(a[:, 1])}
        elif kind == "vecs":
            obj[key] = [{"x": tpl.hole(a[:, j, 0]), "y": tpl.hole(a[:, j, 1])}
                        for j in range(a.shape[1])]
        else:
            obj[key] = [tpl.hole(a[:, j]) for j in range(a.shape[1])]
    return tpl.compile(obj)


def path_steps(n: int) -> tuple[list[int], int]:
    """(steps that get a /robot/path message, stride of the trail's poses) for n rows."""
    every = max(PATH_MIN_EVERY, math.ceil(n / PATH_MESSAGES))
    stride = max(1, math.ceil(n / PATH_MAX_POSES))
    steps = list(range(0, n, every))
    if steps[-1] != n - 1:
        steps.append(n - 1)
    return steps, stride


def _check_finite(run: Run) -> None:
    """JSON has no NaN/inf: name the field and step instead of failing inside json."""
    for name, a in run.record.arrays().items():
        bad = ~np.isfinite(a)
        if bad.any():
            i = int(np.argwhere(bad)[0][0])
            raise ValueError(
                f"cannot log {run.scenario.name}/{run.planner}: Record.{name} is not finite at "
                f"step {i} (t = {run.record.t[i]!r}); the engine should stop before that"
            )


def scenario_yaml(run: Run) -> str:
    """The resolved scenario (defaults filled in) as YAML; `parse_scenario` reads it back."""
    data = run.scenario.model_dump(mode="json")
    # libyaml's emitter when present: the pure-Python one costs as much as the messages.
    dumper = getattr(yaml, "CSafeDumper", yaml.SafeDumper)
    return yaml.dump(data, Dumper=dumper, sort_keys=False, allow_unicode=True, width=100)


def _write(run: Run, out: Any) -> None:
    rec, scn = run.record, run.scenario
    n = len(rec)
    name = scn.name or "unnamed"
    metrics = run.metrics.to_dict()
    ns = np.rint(rec.t * 1e9).astype(np.int64)
    log_times = ns.tolist()
    sec = list(map(str, (ns // 1_000_000_000).tolist()))
    nsec = list(map(str, (ns % 1_000_000_000).tolist()))
    arrow_scale, arrow_max = force_arrow_scale(run)
    steps, stride = path_steps(n)
    text = scenario_yaml(run)
    summary = {"scenario": name, "planner": run.planner, "tool_version": __version__,
               "metrics": metrics}
    try:
        summary_data = _dumps(summary).encode()
    except ValueError as exc:  # before writing anything: NaN/inf in a metric
        raise ValueError(f"cannot log {name}/{run.planner}: metrics are not finite: "
                         f"{metrics}") from exc

    writer = Writer(out, compression=CompressionType.ZSTD, index_types=IndexType.ALL)
    writer.start(profile="", library=LIBRARY)
    schema_ids = {
        topic: writer.register_schema(name=sname, encoding="jsonschema",
                                      data=_schema_record(topic))
        for topic, (sname, _) in CHANNELS.items()
    }
    chan = {topic: writer.register_channel(topic=topic, message_encoding="json",
                                           schema_id=schema_ids[topic])
            for topic in CHANNELS}
    writer.add_metadata("fuzzapf", {
        "format": FORMAT,
        "tool_version": __version__,
        "scenario": name,
        "planner": run.planner,
        "outcome": str(metrics["outcome"]),
        "steps": str(n - 1),
        "dt": repr(scn.sim.dt),
        "obstacles": str(len(scn.obstacles)),
        "meters_per_unit": repr(scn.units.meters_per_unit),
        "frame_id": FRAME,
        "force_arrow_scale": repr(arrow_scale),
        "force_arrow_max": repr(arrow_max),
        "path_every": str(steps[1] - steps[0] if len(steps) > 1 else 1),
        "path_stride": str(stride),
    })
    writer.add_metadata("scenario", {"name": name, "yaml": text})
    writer.add_attachment(create_time=0, log_time=0, name="scenario.yaml",
                          media_type="application/yaml", data=text.encode())

    # /tf, /robot/pose and the path share the pose numbers; the path reuses pose texts.
    numbers = _Numbers()
    qz, qw = _quat_of(rec.robot_vel[:, 0], rec.robot_vel[:, 1])
    pose_tpl = _Template(numbers)
    pose_tpl.compile({"position": pose_tpl.vec3(rec.robot[:, 0], rec.robot[:, 1]),
                      "orientation": _yaw_quat(pose_tpl, qz, qw)})
    in_frame = _Template(numbers).compile(
        {"frame_id": FRAME, "pose": _Template.RAW, "timestamp": _Template.TIME})
    tf_tpl = _Template(numbers)
    tf_tpl.compile({
        "timestamp": _Template.TIME, "parent_frame_id": FRAME, "child_frame_id": ROBOT_FRAME,
        "translation": tf_tpl.vec3(rec.robot[:, 0], rec.robot[:, 1]),
        "rotation": _yaw_quat(tf_tpl, qz, qw),
    })
    path_tpl = _Template(numbers).compile(
        {"frame_id": FRAME, "poses": [_Template.RAW], "timestamp": _Template.TIME})
    templates = [(chan["/tf"], tf_tpl),
                 (chan["/scene"], _scene_template(run, numbers, arrow_scale, arrow_max))]
    templates += [(chan[topic], _flat_template(cols, numbers))
                  for topic, cols in _flat_columns(rec).items()]
    pose_chan, path_chan = chan["/robot/pose"], chan["/robot/path"]
    is_path = set(steps)
    trail: list[str] = []  # pose texts of the steps i % stride == 0 so far
    add = writer.add_message
    for lo in range(0, n, BLOCK):
        hi = min(n, lo + BLOCK)
        numbers.block(lo, hi)
        b_sec, b_nsec = sec[lo:hi], nsec[lo:hi]
        poses = pose_tpl.render(b_sec, b_nsec)
        texts = [(cid, tpl.render(b_sec, b_nsec)) for cid, tpl in templates]
        # Per step, in a fixed order: /tf, /robot/pose, /scene, /state, /forces, /fuzzy,
        # and /robot/path on its decimated steps.
        for b in range(hi - lo):
            i, t = lo + b, log_times[lo + b]
            s, ns, pose = b_sec[b], b_nsec[b], poses[b]
            add(channel_id=texts[0][0], log_time=t, data=texts[0][1][b].encode(),
                publish_time=t, sequence=i)
            add(channel_id=pose_chan, log_time=t, data=in_frame.fill(s, ns, pose).encode(),
                publish_time=t, sequence=i)
            for cid, msgs in texts[1:]:
                add(channel_id=cid, log_time=t, data=msgs[b].encode(), publish_time=t,
                    sequence=i)
            if i in is_path:
                add(channel_id=path_chan, log_time=t, publish_time=t, sequence=i,
                    data=path_tpl.fill(s, ns, ",".join([*trail, pose])).encode())
            if i % stride == 0:
                trail.append(pose)
    t = log_times[-1]
    add(channel_id=chan["/summary"], log_time=t, data=summary_data, publish_time=t,
        sequence=n - 1)
    writer.finish()


def write_run(run: Run, path: str | Path, *, durable: bool = False) -> Path:
    """Write `run` as an MCAP log at `path` atomically; return the path.

    The log goes to a temporary file next to the target and is renamed over it only when
    complete, so a failed or interrupted run never leaves a half-written log (and keeps an
    older log at `path` intact). Parent folders are created. `durable=True` also fsyncs
    before the rename, so even a power cut cannot lose the new log; it is off by default
    because it costs as much as a fifth of the writing.
    """
    target = Path(path)
    _check_finite(run)
    target.parent.mkdir(parents=True, exist_ok=True)
    tmp, fd = _temp_file(target)
    try:
        with os.fdopen(fd, "wb") as out:
            _write(run, out)
            if durable:
                out.flush()
                os.fsync(out.fileno())  # the rename must not reach the disk before the data
        os.replace(tmp, target)
    except BaseException:
        tmp.unlink(missing_ok=True)
        raise
    return target


def _temp_file(target: Path) -> tuple[Path, int]:
    """A new hidden temp file beside `target` (same filesystem, so the rename is atomic)."""
    flags = os.O_WRONLY | os.O_CREAT | os.O_EXCL | getattr(os, "O_BINARY", 0)
    for n in range(1000):
        p = target.with_name(f".{target.name}.{os.getpid()}.{n}.tmp")
        try:
            # O_EXCL: never share another writer's temp file; 0o666 lets the umask decide.
            return p, os.open(p, flags, 0o666)
        except FileExistsError:
            continue
    raise FileExistsError(f"{target}: too many stale temporary files next to it")


# --------------------------------------------------------------------------- reading


@dataclass
class LoggedRun:
    """A log read back: run identity, metrics and the engine's Record."""

    path: Path
    scenario_name: str
    planner: str
    metadata: dict[str, dict[str, str]]  # metadata record name -> its key/value pairs
    metrics: dict[str, Any]
    scenario_yaml: str
    record: Record
    topics: dict[str, dict[str, Any]]  # topic -> {"message_count", "schema"}
    tool_version: str = ""
    missing_fields: tuple[str, ...] = field(default=())  # Record fields the log lacks (NaN)

    def scenario(self) -> Scenario:
        """The run's scenario, parsed back from the logged YAML."""
        return parse_scenario(self.scenario_yaml, f"{self.path}:scenario.yaml")


# Errors a damaged file can raise anywhere inside the mcap reader or the JSON decoding.
_CORRUPT = (McapError, struct.error, EOFError, ValueError, KeyError, IndexError, TypeError,
            AttributeError, zstandard.ZstdError)


def _check_file(path: str | Path) -> Path:
    p = Path(path)
    if not p.exists():
        raise LogError(f"{p}: no such file")
    if p.is_dir():
        raise LogError(f"{p}: is a directory, not an MCAP log")
    try:
        with p.open("rb") as f:
            head = f.read(len(MCAP_MAGIC))
            size = f.seek(0, os.SEEK_END)
            f.seek(max(0, size - len(MCAP_MAGIC)))
            tail = f.read()
    except OSError as exc:
        raise LogError(f"{p}: cannot read: {exc.strerror or exc}") from None
    if head != MCAP_MAGIC:
        raise LogError(f"{p}: not an MCAP file (it does not start with the MCAP magic bytes)")
    if size < 2 * len(MCAP_MAGIC) or tail != MCAP_MAGIC:
        raise LogError(f"{p}: truncated MCAP file ({size} bytes, no footer at the end: the "
                       "writer was interrupted or the file was cut)")
    return p


def _corrupt(p: Path, exc: BaseException) -> LogError:
    return LogError(f"{p}: corrupt MCAP file ({type(exc).__name__}: {exc})")


def _topics(summary: Any) -> dict[str, dict[str, Any]]:
    counts = summary.statistics.channel_message_counts if summary.statistics else {}
    out: dict[str, dict[str, Any]] = {}
    for cid, ch in sorted(summary.channels.items()):
        schema = summary.schemas.get(ch.schema_id)
        out[ch.topic] = {"message_count": int(counts.get(cid, 0)),
                         "schema": schema.name if schema else ""}
    return out


@contextmanager
def _opened(p: Path) -> Iterator[tuple[Any, Any, dict[str, dict[str, str]]]]:
    """(reader, summary, metadata) of an MCAP file; anything that goes wrong reading it, in
    here or in the caller's block, becomes a LogError naming the file."""
    try:
        with p.open("rb") as f:
            reader = make_reader(f, validate_crcs=True)
            summary = reader.get_summary()
            if summary is None:
                raise LogError(f"{p}: MCAP file without a summary section (no index)")
            yield reader, summary, {m.name: dict(m.metadata) for m in reader.iter_metadata()}
    except LogError:
        raise
    except _CORRUPT as exc:
        raise _corrupt(p, exc) from None


_TEXT_METRICS = ("outcome", "reason")


def summarize_log(path: str | Path) -> dict[str, Any]:
    """What `fuzzapf inspect` prints; reads only the summary section and /summary.

    Works on any finished MCAP file (scenario/planner/metrics are None when it is not a
    fuzzapf log); raises LogError for a missing, non-MCAP, truncated or corrupt file.
    """
    p = _check_file(path)
    with _opened(p) as (reader, summary, meta):
        result: dict[str, Any] | None = None
        ours = meta.get("fuzzapf", {})
        # only our own /summary is read: another tool's may be anything (binary, other JSON)
        if ours and any(ch.topic == "/summary" for ch in summary.channels.values()):
            for _, _, msg in reader.iter_messages(topics=["/summary"]):
                try:
                    result = json.loads(msg.data)
                except ValueError as exc:
                    raise LogError(f"{p}: its /summary message is not JSON ({exc})") from None
    metrics = result.get("metrics") if isinstance(result, dict) else None
    if isinstance(metrics, dict):  # keep what the report can show: texts and numbers
        metrics = {k: v for k, v in metrics.items()
                   if (isinstance(v, str) if k in _TEXT_METRICS else v is None
                       or (isinstance(v, int | float) and not isinstance(v, bool)))}
    else:
        metrics = None
    stats = summary.statistics
    return {
        "path": str(p),
        "scenario": ours.get("scenario"),
        "planner": ours.get("planner"),
        "outcome": (metrics or {}).get("outcome", ours.get("outcome")),
        "metrics": metrics,
        "topics": {t: {"messages": v["message_count"], "schema": v["schema"]}
                   for t, v in _topics(summary).items()},
        "tool_version": ours.get("tool_version"),
        # Log times are the simulation clock, so these are seconds of simulated time.
        "start_time": stats.message_start_time / 1e9 if stats else None,
        "end_time": stats.message_end_time / 1e9 if stats else None,
    }


def _rebuild(kind: Kind, values: list[Any], n: int, k: int) -> np.ndarray:
    if kind == "scalar":
        return np.array(values, dtype=np.float64).reshape(n)
    if kind == "vec":
        return np.array([(v["x"], v["y"]) for v in values], dtype=np.float64).reshape(n, 2)
    if kind == "vecs":
        return np.array([[(e["x"], e["y"]) for e in v] for v in values],
                        dtype=np.float64).reshape(n, k, 2)
    return np.array(values, dtype=np.float64).reshape(n, k)


def read_log(path: str | Path) -> LoggedRun:
    """Load a fuzzapf log back into the per-step arrays the engine produced."""
    p = _check_file(path)
    with _opened(p) as (reader, summary, meta):
        ours = meta.get("fuzzapf")
        if ours is None:
            raise LogError(f"{p}: an MCAP file, but not a fuzzapf log (no 'fuzzapf' "
                           "metadata record)")
        fmt = ours.get("format", "")
        if fmt != FORMAT:
            raise LogError(f"{p}: its 'fuzzapf' metadata record says format {fmt!r}, not "
                           f"{FORMAT!r}: written by another tool or by an incompatible version")
        attached = {a.name: a.data for a in reader.iter_attachments()}
        msgs: dict[str, list[tuple[int, bytes]]] = {t: [] for t in (*FLAT_TOPICS,
                                                                    "/summary")}
        for _, ch, msg in reader.iter_messages(topics=list(msgs)):
            msgs[ch.topic].append((msg.sequence, msg.data))
        n = int(ours["steps"]) + 1
        k = int(ours["obstacles"])
        decoded: dict[str, list[dict[str, Any]]] = {}
        for topic in FLAT_TOPICS:
            rows = sorted(msgs[topic])
            if [s for s, _ in rows] != list(range(n)):
                raise LogError(f"{p}: {topic} has {len(rows)} messages for {n} steps; the log "
                               "is incomplete")
            decoded[topic] = [json.loads(d) for _, d in rows]
        if not msgs["/summary"]:
            raise LogError(f"{p}: no /summary message")
        result = json.loads(msgs["/summary"][-1][1])
        arrays: dict[str, np.ndarray] = {}
        missing = []
        for name in Record.FIELDS:
            if name not in FIELD_TOPICS or FIELD_TOPICS[name][1] not in decoded[
                    FIELD_TOPICS[name][0]][0]:
                missing.append(name)  # a field added after this log was written
                arrays[name] = np.full(n, np.nan)
                continue
            topic, key, kind = FIELD_TOPICS[name]
            arrays[name] = _rebuild(kind, [m[key] for m in decoded[topic]], n, k)
        yaml_bytes = attached.get("scenario.yaml")
        text = yaml_bytes.decode() if yaml_bytes is not None else meta.get(
            "scenario", {}).get("yaml", "")
    return LoggedRun(
        path=p,
        scenario_name=ours.get("scenario", ""),
        planner=ours.get("planner", ""),
        metadata=meta,
        metrics=result.get("metrics", {}),
        scenario_yaml=text,
        record=Record(**arrays),
        topics=_topics(summary),
        tool_version=ours.get("tool_version", ""),
        missing_fields=tuple(missing),
    )
