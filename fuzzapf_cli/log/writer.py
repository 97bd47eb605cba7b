"""Writing a `Run` as an MCAP log, atomically."""

from __future__ import annotations

import io
import itertools
import json
import warnings
from collections.abc import Iterable, Iterator
from dataclasses import replace
from pathlib import Path
from typing import IO, Any

import numpy as np

from .. import __version__
from ..engine import Record, Run
from ..io_safety import OutputError, atomic_output
from .container import LogWriter, new_writer
from .maps import map_attachments
from .scene import (
    arrow_scale,
    force_arrow_scale,
    map_influence,
    map_message,
    quat_of,
    scene_template,
    yaw_quat,
)
from .serializer import Numbers, Template, dumps, yaml_text
from .topics import (
    BLOCK,
    CHANNELS,
    FIELD_TOPICS,
    FLAT_TOPICS,
    FORMAT,
    FRAME,
    LIBRARY,
    MAP_CHANNEL,
    PLANNER_TOPIC,
    ROBOT_FRAME,
    Kind,
    path_steps,
    schema_record,
)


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
        if name not in arrays:
            continue  # an optional field this run does not have (u_att, u_rep)
        topic, key, kind = FIELD_TOPICS[name]
        cols[topic].append((key, kind, arrays[name]))
    # Derived, for plotting only: the time on every flat topic, ΣF_rep and |F_total|.
    total_norm = np.hypot(rec.f_total[:, 0], rec.f_total[:, 1])
    cols["/forces"] += [("t", "scalar", rec.t), ("total_norm", "scalar", total_norm)]
    if rec.f_rep is not None:
        rep_sum = rec.f_rep.sum(axis=1) if rec.f_rep.shape[1] else np.zeros((len(rec), 2))
        cols["/forces"].append(("rep_sum", "vec", rep_sum))
    cols["/fuzzy"].append(("t", "scalar", rec.t))
    return cols


def planner_columns(run: Run, record: Record | None = None
                    ) -> list[tuple[str, str, str, Kind]]:
    """(channel name, topic, JSON key, kind) of the run's planner channels that are not
    Record fields (`Record.channels`), as the planner declares them; all on /planner.
    `record`: the run's record or a chunk of it (default: `run.record`)."""
    from ..planners import declared

    rec = run.record if record is None else record
    own = {c.name: c for c in declared(run.planner).channels}
    out = []
    for name in rec.channels:
        c = own.get(name)
        if c is None:  # not declared by a registered planner: read it from its shape
            a = rec.channels[name]
            kind: Kind = ("scalar" if a.ndim == 1 else "vecs" if a.ndim == 3 else "list")
            out.append((name, PLANNER_TOPIC, name, kind))
            continue
        kind = ("vecs" if c.vector else "list") if c.per == "obstacle" else (
            "vec" if c.vector else "scalar")
        out.append((name, PLANNER_TOPIC, c.json_key, kind))
    return out


def declaration(planner: str) -> str:
    """The JSON of what the planner class of `planner` declares for the plot and the report
    (`planners.declared`): its colour and its channels (`log.recorded_planner` reads it)."""
    from dataclasses import asdict

    from ..planners import declared

    cls = declared(planner)
    return json.dumps({"colour": cls.colour, "channels": [asdict(c) for c in cls.channels]},
                      sort_keys=True)


def _flat_template(columns: list[tuple[str, Kind, np.ndarray]], numbers: Numbers
                   ) -> Template:
    tpl = Template(numbers)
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


def _check_finite(run: Run, rec: Record) -> None:
    """JSON has no NaN/inf: name the field and step instead of failing inside json."""
    for name, a in rec.arrays().items():
        bad = ~np.isfinite(a)
        if bad.any():
            i = int(np.argwhere(bad)[0][0])
            raise ValueError(
                f"cannot log {run.scenario.name}/{run.planner}: Record.{name} is not finite at "
                f"step {i} (t = {rec.t[i]!r}); the engine should stop before that"
            )


def scenario_yaml(run: Run) -> str:
    """The resolved scenario (defaults filled in) as YAML; `parse_scenario` reads it back."""
    return yaml_text(run.scenario.model_dump(mode="json"))


def _write(run: Run, out: Any, chunks: Iterable[Record], n: int,
           arrows: tuple[float, float]) -> None:
    """The log of `run`, whose record comes as `chunks` (consecutive, n rows in all; the
    whole record in one piece, or a streamed run's chunks read back), `arrows` its force
    arrow scale (`force_arrow_scale`). The bytes do not depend on how the record is cut."""
    scn = run.scenario
    name = scn.name or "unnamed"
    metrics = run.metrics.to_dict()
    arrow_scale, arrow_max = arrows
    steps, stride = path_steps(n)
    text = scenario_yaml(run)
    summary = {"scenario": name, "planner": run.planner, "tool_version": __version__,
               "metrics": metrics}
    try:
        summary_data = dumps(summary).encode()
    except ValueError as exc:  # before writing anything: NaN/inf in a metric
        raise ValueError(f"cannot log {name}/{run.planner}: metrics are not finite: "
                         f"{metrics}") from exc
    chunks = iter(chunks)
    first = next(chunks)
    extra = planner_columns(run, first)
    topics = [t for t in CHANNELS if t != PLANNER_TOPIC or extra]
    writer = new_writer(out)
    writer.start(profile="", library=LIBRARY)
    schema_ids = {
        topic: writer.register_schema(name=CHANNELS[topic][0], encoding="jsonschema",
                                      data=schema_record(topic))
        for topic in topics
    }
    chan = {topic: writer.register_channel(topic=topic, message_encoding="json",
                                           schema_id=schema_ids[topic])
            for topic in topics}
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
        # Record fields this planner does not have (None), and its own channels
        "absent_fields": ",".join(f for f in Record.FIELDS if getattr(first, f) is None),
        "planner_channels": json.dumps([list(c) for c in extra]),
        # what the planner declares (its channels' labels, panels, traces; its colour), so a
        # reader without the planner installed still shows the log as its planner would
        "planner_declares": declaration(run.planner),
    })
    writer.add_metadata("scenario", {"name": name, "yaml": text})
    writer.add_attachment(create_time=0, log_time=0, name="scenario.yaml",
                          media_type="application/yaml", data=text.encode())
    for att_name, data in map_attachments(scn):  # a moved log still finds its maps
        writer.add_attachment(create_time=0, log_time=0, name=att_name,
                              media_type="application/octet-stream", data=data)
    # the map and the boundary of its influence, once, before the first step (latched);
    # the influence is a SceneUpdate, whose schema /scene registered already
    for topic, msg in (("/map", map_message(run)), ("/map/influence", map_influence(run))):
        if msg is None:
            continue
        gname, _ = MAP_CHANNEL[topic]
        sid = next((schema_ids[t] for t in schema_ids if CHANNELS[t][0] == gname), None)
        if sid is None:
            sid = writer.register_schema(name=gname, encoding="jsonschema",
                                         data=schema_record(topic))
        mid = writer.register_channel(topic=topic, message_encoding="json", schema_id=sid)
        writer.add_message(mid, 0, dumps(msg).encode(), 0, 0)
    is_path = set(steps)
    trail: list[bytes] = []  # pose texts of the steps i % stride == 0 so far
    t, offset = 0, 0
    for rec in itertools.chain([first], chunks):
        t = _write_chunk(writer, chan, replace(run, record=rec), offset, extra, arrows,
                         is_path, stride, trail)
        offset += len(rec)
    if offset != n:
        raise ValueError(f"the record has {offset} rows, the log was started for {n}")
    add = writer.add_message
    add(chan["/summary"], t, summary_data, t, n - 1)
    writer.finish()


def _write_chunk(writer: LogWriter, chan: dict[str, int], part: Run, first: int,
                 extra: list[tuple[str, str, str, Kind]], arrows: tuple[float, float],
                 is_path: set[int], stride: int, trail: list[bytes]) -> int:
    """The messages of steps first.. of the record, one chunk of it (`part.record`); the
    log time of its last step."""
    rec = part.record
    assert rec is not None
    ns = np.rint(rec.t * 1e9).astype(np.int64)
    log_times = ns.tolist()
    sec = [str(v).encode() for v in (ns // 1_000_000_000).tolist()]
    nsec = [str(v).encode() for v in (ns % 1_000_000_000).tolist()]
    # /tf, /robot/pose and the path share the pose numbers; the path reuses pose texts.
    numbers = Numbers()
    # the pose's yaw: the robot's heading where its kinematic model has one (diff_drive),
    # else the direction it moves in (the point robot has no heading of its own)
    yaw = ((rec.robot_vel[:, 0], rec.robot_vel[:, 1]) if rec.heading is None
           else (np.cos(rec.heading), np.sin(rec.heading)))
    qz, qw = quat_of(*yaw)
    pose_tpl = Template(numbers)
    pose_tpl.compile({"position": pose_tpl.vec3(rec.robot[:, 0], rec.robot[:, 1]),
                      "orientation": yaw_quat(pose_tpl, qz, qw)})
    in_frame = Template(numbers).compile(
        {"frame_id": FRAME, "pose": Template.RAW, "timestamp": Template.TIME})
    tf_tpl = Template(numbers)
    tf_tpl.compile({
        "timestamp": Template.TIME, "parent_frame_id": FRAME, "child_frame_id": ROBOT_FRAME,
        "translation": tf_tpl.vec3(rec.robot[:, 0], rec.robot[:, 1]),
        "rotation": yaw_quat(tf_tpl, qz, qw),
    })
    path_tpl = Template(numbers).compile(
        {"frame_id": FRAME, "poses": [Template.RAW], "timestamp": Template.TIME})
    scene_tpl = scene_template(part, numbers, *arrows)
    columns = _flat_columns(rec)
    if extra:
        columns[PLANNER_TOPIC] = [("t", "scalar", rec.t), *(
            (key, kind, rec.channels[name]) for name, _, key, kind in extra)]
    flat = [_flat_template(cols, numbers) for cols in columns.values()]
    # Per step, in a fixed order: /tf, /robot/pose, /scene, /state, /forces, /fuzzy,
    # (/planner), and /robot/path on its decimated steps.
    order = [chan[topic] for topic in ("/tf", "/robot/pose", "/scene", *columns)]
    with_path = [*order, chan["/robot/path"]]
    k = len(order)
    n = len(rec)
    for lo in range(0, n, BLOCK):
        hi = min(n, lo + BLOCK)
        numbers.block(lo, hi)
        b_sec, b_nsec = sec[lo:hi], nsec[lo:hi]
        poses = pose_tpl.render(b_sec, b_nsec)
        texts = [tf_tpl.render(b_sec, b_nsec), in_frame.render(b_sec, b_nsec, poses),
                 scene_tpl.render(b_sec, b_nsec), *(t.render(b_sec, b_nsec) for t in flat)]
        channels: list[int] = []
        times: list[int] = []
        datas: list[bytes] = []
        seqs: list[int] = []
        for j, row in enumerate(zip(*texts, strict=True), lo):
            t = log_times[j]
            i = first + j
            datas += row
            if i in is_path:
                pose = poses[j - lo]
                datas.append(path_tpl.fill(b_sec[j - lo], b_nsec[j - lo],
                                           b",".join([*trail, pose])))
                channels += with_path
                m = k + 1
            else:
                channels += order
                m = k
            times += [t] * m
            seqs += [i] * m
            if i % stride == 0:
                trail.append(poses[j - lo])
        writer.add_messages(channels, times, datas, seqs)
    return log_times[-1]


def write_log(run: Run, path: str | Path, *, durable: bool = False) -> Path:
    """Write `run` as an MCAP log at `path` atomically; return the path.

    Through `io_safety.atomic_output`: the log goes to a temporary file next to the target
    and is renamed over it only when complete, so a failed or interrupted run never leaves a
    half-written log (and keeps an older log at `path` intact). Parent folders are created.
    `durable=True` also fsyncs before the rename, so even a power cut cannot lose the new
    log; it is off by default because it costs as much as a fifth of the writing. A file
    that cannot be written raises `OutputError` naming it.
    """
    target = Path(path)
    if run.record is None:
        raise ValueError("this run was streamed (simulate(..., sink=)) and has no record: "
                         "write its log with the LogSink it was streamed to")
    _check_finite(run, run.record)
    with atomic_output(target, durable=durable) as out:
        _write(run, out, [run.record], len(run.record), force_arrow_scale(run))
    return target


write_run = write_log  # the earlier name, kept for existing callers


class LogSink:
    """The log of a streamed run, without its record in memory:

        sink = LogSink("runs/long.mcap")
        run = simulate(scn, sink=sink)   # record chunks go to a spool as they come
        sink.write(run)                  # the log, atomically, at runs/long.mcap

    The chunks wait in an anonymous temporary file beside the log (no name: nothing is
    left behind, whatever happens), zstd-compressed (a few to a hundred bytes a step at 10
    obstacles instead of 1.1 kB), because the log's header needs what only the end of the
    run knows (outcome, steps, the arrow scale). `write(run, other_path)` writes the log
    elsewhere: the partial run of an interrupt (`exc.partial_run`, `simulate`) is written
    like a whole one. A file that cannot be written raises `OutputError` naming the log.
    """

    def __init__(self, path: str | Path | None = None, *,
                 folder: str | Path | None = None) -> None:
        self.path = None if path is None else Path(path)
        # the spool's folder: `folder`, else the log's (same disk as the log)
        self.folder = Path(folder) if folder is not None else (
            None if self.path is None else self.path.parent)
        self.n = 0  # rows spooled
        self._file: IO[bytes] | None = None
        self._names: list[str] | None = None
        # (offset, size) of each chunk's arrays and of its |F_total|, its rows
        self._chunks: list[tuple[int, int, int, int, int]] = []
        self._end = 0  # the end of the last complete chunk in the spool

    def __call__(self, chunk: Record) -> None:
        import zstandard

        from ..spill import anonymous_file

        if self._names is None:
            self._names = [*chunk.arrays(), *(f"channels.{c}" for c in chunk.channels)]
        arrays = _frame([_field(chunk, name) for name in self._names])
        mag = _frame([np.hypot(chunk.f_total[:, 0], chunk.f_total[:, 1])])
        z = zstandard.ZstdCompressor(level=1)
        arrays, mag = z.compress(arrays), z.compress(mag)
        try:
            if self._file is None:
                if self.folder is not None:
                    self.folder.mkdir(parents=True, exist_ok=True)
                self._file = anonymous_file(self.folder)
            f = self._file
            f.seek(self._end)  # over a chunk an interrupt cut short
            f.write(arrays)
            f.write(mag)
        except OSError as exc:
            raise OutputError(self.path or self.folder or "the log's spool",
                              exc.strerror or str(exc)) from None
        at = self._end
        self._chunks.append((at, len(arrays), at + len(arrays), len(mag), len(chunk)))
        self._end = at + len(arrays) + len(mag)  # complete: count it
        self.n += len(chunk)

    def _read(self, at: int, size: int) -> list[np.ndarray]:
        import zstandard

        assert self._file is not None
        self._file.seek(at)
        data = zstandard.ZstdDecompressor().decompress(self._file.read(size))
        return _unframe(data)

    def chunks(self) -> Iterator[Record]:
        """The spooled record chunks, in order."""
        assert self._names is not None
        for at, size, _, _, _ in self._chunks:
            arrays = dict(zip(self._names, self._read(at, size), strict=True))
            yield Record(**{k: v for k, v in arrays.items() if "." not in k},
                         channels={k.split(".", 1)[1]: v for k, v in arrays.items()
                                   if "." in k})

    def arrow_scale(self, run: Run) -> tuple[float, float]:
        """`force_arrow_scale` of the spooled record (the median |F_total|, exact)."""
        from ..spill import Column, median_above

        col = Column(self.folder)
        try:
            for _, _, at, size, _ in self._chunks:
                col.add(self._read(at, size)[0])
            return arrow_scale(run.scenario.robot.radius, median_above(col))
        finally:
            col.close()

    def write(self, run: Run, path: str | Path | None = None, *, durable: bool = False
              ) -> Path:
        """Write the log of `run` (the run this sink was streamed, or its partial run) at
        `path` (default: the sink's path) atomically; return the path."""
        target = self.path if path is None else Path(path)
        if target is None:
            raise ValueError("LogSink.write: no path (give one here or to LogSink)")
        if not self.n:
            raise ValueError("nothing was streamed to this sink")
        if run.metrics.steps != self.n - 1:
            raise ValueError(f"the run has {run.metrics.steps + 1} steps, the sink "
                             f"{self.n}: not the run streamed to it")
        try:
            arrows = self.arrow_scale(run)
        except OSError as exc:
            raise OutputError(target, exc.strerror or str(exc)) from None
        with atomic_output(target, durable=durable) as out:
            _write(run, out, self.chunks(), self.n, arrows)
        return target

    def close(self) -> None:
        """Drop the spool (also when the sink is garbage-collected)."""
        if self._file is not None:
            self._file.close()
            self._file = None


def _frame(arrays: list[np.ndarray]) -> bytes:
    """float64 arrays as one byte string (.npy records back to back)."""
    from numpy.lib.format import write_array

    buf = io.BytesIO()
    for a in arrays:
        write_array(buf, np.ascontiguousarray(a, dtype=np.float64), allow_pickle=False)
    return buf.getvalue()


def _unframe(data: bytes) -> list[np.ndarray]:
    from numpy.lib.format import read_array

    buf, out = io.BytesIO(data), []
    while buf.tell() < len(data):
        out.append(read_array(buf, allow_pickle=False))
    return out


def _field(rec: Record, name: str) -> np.ndarray:
    if name.startswith("channels."):
        return rec.channels[name.split(".", 1)[1]]
    return getattr(rec, name)
