"""Reading a fuzzapf MCAP log back: its summary, or the engine's Run (its Record exactly)."""

from __future__ import annotations

import json
import os
import struct
from collections.abc import Iterator
from contextlib import contextmanager
from dataclasses import dataclass, field, fields
from pathlib import Path
from typing import TYPE_CHECKING, Any

import numpy as np
import zstandard
from mcap.exceptions import McapError
from mcap.reader import make_reader

from ..engine import CHANNEL_FIELDS, Metrics, Record, Run
from ..scenario import Scenario, parse_scenario
from .maps import PREFIX as MAPS_PREFIX
from .maps import with_logged_maps
from .topics import (
    FIELD_TOPICS,
    FLAT_TOPICS,
    FORMAT,
    MCAP_MAGIC,
    PLANNER_TOPIC,
    Kind,
    LogError,
)

if TYPE_CHECKING:
    from ..planners import Planner


@dataclass(frozen=True, eq=False)
class LogSource:
    """The log a run was read from (`Run.source` of `read_log`'s run): the file and what the
    log holds besides the record and the metrics."""

    path: Path
    scenario_name: str  # as the log's metadata names it (no parsing needed)
    scenario_yaml: str  # the resolved scenario as logged, every default filled in
    metadata: dict[str, dict[str, str]]  # metadata record name -> its key/value pairs
    topics: dict[str, dict[str, Any]]  # topic -> {"message_count", "schema"}
    tool_version: str = ""
    # Record fields the log lacks: NaN arrays of their shape, or None where Record allows it
    missing_fields: tuple[str, ...] = field(default=())
    # the map files the log carries (attachment name -> bytes; `log.maps`)
    maps: dict[str, bytes] = field(default_factory=dict)

    def scenario(self) -> Scenario:
        """The run's scenario, parsed back from the logged YAML (its maps from the log's
        copies, `log.maps`); a ScenarioError located in `PATH:scenario.yaml`."""
        return parse_scenario(with_logged_maps(self.scenario_yaml, self.maps),
                              f"{self.path}:scenario.yaml")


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


def _library(reader: Any) -> str:
    """The MCAP header's writer name ("" when absent or unreadable)."""
    try:
        return str(reader.get_header().library or "")
    except _CORRUPT:
        return ""


def not_ours(library: str, topics: dict[str, dict[str, Any]]) -> str:
    """What `inspect` and `plot` both say about a valid MCAP file another tool wrote."""
    listed = "; ".join(f"{t} ({v.get('schema') or 'no schema'}, "
                       f"{v.get('message_count', v.get('messages', 0))} messages)"
                       for t, v in sorted(topics.items())) or "none"
    by = f", written by {library!r}" if library else ""
    return (f"an MCAP file, but not a fuzzapf log (no 'fuzzapf' metadata record{by}); "
            f"its topics: {listed}")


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
        library = _library(reader)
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
    topics = _topics(summary)
    return {
        "path": str(p),
        "fuzzapf_log": bool(ours),
        "library": library,
        "note": None if ours else not_ours(library, topics),
        "scenario": ours.get("scenario"),
        "planner": ours.get("planner"),
        "outcome": (metrics or {}).get("outcome", ours.get("outcome")),
        "metrics": metrics,
        "topics": {t: {"messages": v["message_count"], "schema": v["schema"]}
                   for t, v in topics.items()},
        "tool_version": ours.get("tool_version"),
        # Log times are the simulation clock, so these are seconds of simulated time.
        "start_time": stats.message_start_time / 1e9 if stats else None,
        "end_time": stats.message_end_time / 1e9 if stats else None,
    }


def _shape(kind: Kind, n: int, k: int) -> tuple[int, ...]:
    """The array shape of a field of this kind: (N,), (N, 2), (N, k, 2) or (N, k)."""
    return {"scalar": (n,), "vec": (n, 2), "vecs": (n, k, 2), "list": (n, k)}[kind]


def _rebuild(kind: Kind, values: list[Any], n: int, k: int) -> np.ndarray:
    if kind == "scalar":
        return np.array(values, dtype=np.float64).reshape(n)
    if kind == "vec":
        return np.array([(v["x"], v["y"]) for v in values], dtype=np.float64).reshape(n, 2)
    if kind == "vecs":
        return np.array([[(e["x"], e["y"]) for e in v] for v in values],
                        dtype=np.float64).reshape(n, k, 2)
    return np.array(values, dtype=np.float64).reshape(n, k)


def recorded_planner(run: Run) -> type[Planner]:
    """The planner class whose declarations the plot and the report follow for `run`: its
    registered class (`planners.declared`); for a log of a planner not registered here (a
    plugin not installed) a stand-in declaring what the log recorded: the channels the
    writer's planner declared (`planner_declares`) that the record holds, or, in a log
    without them, the channel fields and own channels the record holds — so recorded forces
    still get the forces panel and the |F_total| trace, not the commanded-speed fallback."""
    from ..planners import Channel, Planner, declared

    cls = declared(run.planner)
    source, rec = run.source, run.record
    if cls is not Planner or not isinstance(source, LogSource) or rec is None:
        return cls
    ours = source.metadata.get("fuzzapf", {})
    try:
        said = json.loads(ours.get("planner_declares") or "{}")
        channels = [Channel(**c) for c in said.get("channels", [])]
    except (ValueError, TypeError, AttributeError):
        said, channels = {}, []
    if not channels:  # an older log: what its arrays are (the channel fields: as APF's)
        from ..planners.apf import APF_CHANNELS

        channels = [c for c in APF_CHANNELS if c.name in CHANNEL_FIELDS]
        try:
            own = [tuple(c) for c in json.loads(ours.get("planner_channels") or "[]")]
        except (ValueError, TypeError):
            own = []
        channels += [Channel(name, "step" if kind in ("scalar", "vec") else "obstacle",
                             vector=kind in ("vec", "vecs"))
                     for name, _, _, kind in own]
    held = tuple(c for c in channels if _holds(rec, c.name))
    colour = said.get("colour") if isinstance(said.get("colour"), str) else None
    return type(f"Logged[{run.planner}]", (Planner,),
                {"name": run.planner, "channels": held, "colour": colour})


def _holds(rec: Record, name: str) -> bool:
    a = rec.channel(name)
    return a is not None and bool(np.isfinite(a).any() or not a.size)


def read_log(path: str | Path) -> Run:
    """Load a fuzzapf log back as the engine's `Run`: the per-step arrays the engine
    produced (fields the log lacks in their own shape), the metrics, the planner's name and
    the log as its `source` (the scenario is parsed from it on first use)."""
    p = _check_file(path)
    with _opened(p) as (reader, summary, meta):
        ours = meta.get("fuzzapf")
        if ours is None:
            raise LogError(f"{p}: {not_ours(_library(reader), _topics(summary))}")
        fmt = ours.get("format", "")
        if fmt != FORMAT:
            raise LogError(f"{p}: its 'fuzzapf' metadata record says format {fmt!r}, not "
                           f"{FORMAT!r}: written by another tool or by an incompatible version")
        attached = {a.name: a.data for a in reader.iter_attachments()}
        extra = [tuple(c) for c in json.loads(ours.get("planner_channels", "[]"))]
        absent = set(filter(None, ours.get("absent_fields", "").split(",")))
        flat = (*FLAT_TOPICS, PLANNER_TOPIC) if extra else FLAT_TOPICS
        msgs: dict[str, list[tuple[int, bytes]]] = {t: [] for t in (*flat, "/summary")}
        for _, ch, msg in reader.iter_messages(topics=list(msgs)):
            msgs[ch.topic].append((msg.sequence, msg.data))
        n = int(ours["steps"]) + 1
        k = int(ours["obstacles"])
        decoded: dict[str, list[dict[str, Any]]] = {}
        for topic in flat:
            rows = sorted(msgs[topic])
            if [s for s, _ in rows] != list(range(n)):
                raise LogError(f"{p}: {topic} has {len(rows)} messages for {n} steps; the log "
                               "is incomplete")
            decoded[topic] = [json.loads(d) for _, d in rows]
        if not msgs["/summary"]:
            raise LogError(f"{p}: no /summary message")
        result = json.loads(msgs["/summary"][-1][1])
        arrays: dict[str, np.ndarray | None] = {}
        missing = []
        # None where the record allows it; an APF field a log of that planner lacks (an older
        # version) is NaN, since only `absent_fields` says a planner has none
        optional = {f.name for f in fields(Record) if f.default is None} - set(CHANNEL_FIELDS)
        for name in Record.FIELDS:
            if name in absent:  # the planner has no such field (None in its Record)
                arrays[name] = None
                continue
            topic, key, kind = FIELD_TOPICS[name]
            if key not in decoded[topic][0] and name in Record.PER_RUN:
                arrays[name] = None  # this run has none (a point robot's heading)
                continue
            if key not in decoded[topic][0]:
                # a field this log does not hold (written before it existed, or a planner
                # without potentials): None where the record allows it, else NaN of the
                # field's own shape, so every consumer sees the arrays the engine makes
                missing.append(name)
                arrays[name] = None if name in optional else np.full(_shape(kind, n, k),
                                                                     np.nan)
                continue
            arrays[name] = _rebuild(kind, [m[key] for m in decoded[topic]], n, k)
        channels = {name: _rebuild(kind, [m[key] for m in decoded[topic]], n, k)
                    for name, topic, key, kind in extra}
        yaml_bytes = attached.get("scenario.yaml")
        text = yaml_bytes.decode() if yaml_bytes is not None else meta.get(
            "scenario", {}).get("yaml", "")
        topics = _topics(summary)
    try:
        metrics = Metrics.from_dict(result["metrics"])
    except (KeyError, TypeError, AttributeError) as exc:
        raise LogError(f"{p}: its /summary metrics are incomplete ({exc})") from None
    source = LogSource(
        path=p,
        scenario_name=ours.get("scenario", ""),
        scenario_yaml=text,
        metadata=meta,
        topics=topics,
        tool_version=ours.get("tool_version", ""),
        missing_fields=tuple(missing),
        maps={k: v for k, v in attached.items() if k.startswith(MAPS_PREFIX)},
    )
    # the scenario is parsed when first asked for (Run.scenario), so `diff` reads a log
    # whose scenario no longer validates
    record = Record(**arrays, channels=channels)
    return Run(None, ours.get("planner", ""), record, metrics, source)  # type: ignore[arg-type]
