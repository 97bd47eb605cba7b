"""The results table: one row per episode × grid point × planner, as CSV or Parquet.

Rows are plain dicts. While a sweep runs, each finished batch is written atomically to its own
part file beside the output (`OUT.parts/`, JSON lines: exact floats, nulls kept); the output
file itself is rewritten atomically from all rows now and then and at the end, after which the
parts are removed. `--resume` reads the output and any parts left by a killed run.
"""

from __future__ import annotations

import contextlib
import csv
import math
import os
import re
from collections.abc import Iterable
from pathlib import Path
from typing import Any

import orjson

from ..io_safety import OutputError, write_atomic

#: the fixed columns, in order; drawn and grid values follow
COLUMNS = ("episode", "grid", "planner", "outcome", "steps", "sim_time", "path_length",
           "min_clearance", "collisions", "oscillations", "time_to_goal", "wall_s", "reason",
           "redraws", "sweep_id")
INT_COLUMNS = {"episode", "grid", "steps", "collisions", "oscillations", "redraws",
               "obstacles.count"}
STR_COLUMNS = {"planner", "outcome", "reason", "sweep_id", "kind", "obstacles"}
FORMATS = {".csv": "csv", ".parquet": "parquet", ".pq": "parquet"}


class TableError(ValueError):
    """A results file that cannot be read or written (a user error: exit 2)."""


def key(row: dict[str, Any]) -> tuple[int, int, str]:
    return int(row["episode"]), int(row["grid"]), str(row["planner"])


def file_format(path: Path) -> str:
    fmt = FORMATS.get(path.suffix.lower())
    if fmt is None:
        raise TableError(f"{path}: results go to a .csv or .parquet file, not {path.suffix!r}")
    return fmt


def columns_of(rows: Iterable[dict[str, Any]]) -> list[str]:
    seen: dict[str, None] = dict.fromkeys(COLUMNS)
    for r in rows:
        seen.update(dict.fromkeys(r))
    return list(seen)


def sort_rows(rows: Iterable[dict[str, Any]], planners: list[str]) -> list[dict[str, Any]]:
    order = {p: i for i, p in enumerate(planners)}
    return sorted(rows, key=lambda r: (r["episode"], r["grid"],
                                       order.get(r["planner"], len(order)), r["planner"]))


def _require_pyarrow() -> Any:
    try:
        import pyarrow as pa
        import pyarrow.parquet
    except ImportError:
        raise TableError("Parquet needs pyarrow: pip install 'fuzzapf[parquet]' (or write "
                         "the results to a .csv file)") from None
    return pa


_SPECIAL = re.compile(r'[,"\r\n]')


def _csv_cell(value: Any) -> str:
    """A cell as the `csv` module's default dialect writes it (minimal quoting, quotes
    doubled), ~3x faster on the long `obstacles` texts, which it scans a character at a time:
    the sweep's parent writes the whole table at the end, while no worker runs. A float as
    its repr (reads back as the same float); None as an empty cell."""
    if value is None:
        return ""
    if isinstance(value, float):
        return repr(value)
    text = value if isinstance(value, str) else str(value)
    if _SPECIAL.search(text) is None:
        return text
    return '"' + text.replace('"', '""') + '"'


def write_table(path: Path, rows: list[dict[str, Any]]) -> None:
    """Write all rows to `path` (CSV or Parquet by suffix), atomically."""
    cols = columns_of(rows)
    if file_format(path) == "csv":
        lines = [",".join(map(_csv_cell, cols))]
        lines += [",".join([_csv_cell(v) for v in map(r.get, cols)]) for r in rows]
        lines.append("")
        write_atomic(path, "\n".join(lines).encode("utf-8"))
        return
    pa = _require_pyarrow()
    arrays = {}
    for c in cols:
        values = [r.get(c) for r in rows]
        kind = (pa.int64() if is_int_column(c) else pa.string() if c in STR_COLUMNS
                or any(isinstance(v, str) for v in values) else pa.float64())
        arrays[c] = pa.array(values, type=kind)
    sink = pa.BufferOutputStream()
    pa.parquet.write_table(pa.table(arrays), sink)
    write_atomic(path, sink.getvalue().to_pybytes())


def is_int_column(column: str) -> bool:
    return column in INT_COLUMNS or column.startswith("redraws.")


def _cell(column: str, text: str) -> Any:
    if text == "":
        return None
    if column in STR_COLUMNS:
        return text
    if is_int_column(column):
        return int(text)
    try:
        return float(text)
    except ValueError:
        return text


def read_table(path: Path) -> list[dict[str, Any]]:
    """All rows of a results file (CSV or Parquet)."""
    fmt = file_format(path)
    try:
        if fmt == "csv":
            with path.open(encoding="utf-8", newline="") as f:
                rows = [{c: _cell(c, v) for c, v in r.items()} for r in csv.DictReader(f)]
        else:
            pa = _require_pyarrow()
            rows = pa.parquet.read_table(path).to_pylist()
    except TableError:
        raise
    except FileNotFoundError:
        raise TableError(f"{path}: no such file") from None
    except (OSError, ValueError, UnicodeDecodeError) as exc:
        raise TableError(f"{path}: not a readable results file ({exc})") from None
    missing = [c for c in ("episode", "grid", "planner", "outcome") if rows and c not in rows[0]]
    if missing:
        raise TableError(f"{path}: not a sweep results file (no column {missing[0]!r})")
    for r in rows:
        for c, v in r.items():
            if isinstance(v, float) and math.isnan(v):
                r[c] = None
    return rows


def json_lines(rows: list[dict[str, Any]]) -> bytes:
    """One JSON object per row and line, floats in their shortest exact digits. orjson,
    ~4x faster than `json` in the sweep's parent (it writes every batch); it would write a
    NaN or an infinity as null, so those are refused, as `json.dumps(allow_nan=False)` did."""
    for r in rows:
        for v in r.values():
            if isinstance(v, float) and not math.isfinite(v):
                raise ValueError(f"row {key(r)}: {v} is not a JSON number")
    return b"".join([orjson.dumps(r, default=_float, option=orjson.OPT_APPEND_NEWLINE)
                     for r in rows])


def _float(value: Any) -> float:
    # what `json` accepts and orjson does not: float subclasses (numpy's float64)
    if isinstance(value, float):
        return float(value)
    raise TypeError(f"{type(value).__name__} is not a JSON number")


class Parts:
    """Each finished batch as its own atomically written JSON-lines file in OUT.parts/."""

    def __init__(self, out: Path) -> None:
        self.dir = out.with_name(out.name + ".parts")
        self._n = 0

    def ready(self) -> None:
        """Make the folder (before any batch runs: an unwritable one is a user error, not a
        batch's lost work)."""
        try:
            self.dir.mkdir(parents=True, exist_ok=True)
        except OSError as exc:
            raise OutputError(self.dir, exc.strerror or type(exc).__name__) from None

    def write(self, rows: list[dict[str, Any]]) -> None:
        if not rows:
            return
        self.ready()
        first = rows[0]
        self._n += 1
        name = f"e{first['episode']}-g{first['grid']}-{first['planner']}-{os.getpid()}-{self._n}"
        write_atomic(self.dir / f"{name}.jsonl", json_lines(rows))

    def read(self) -> list[dict[str, Any]]:
        rows: list[dict[str, Any]] = []
        if self.dir.is_dir():
            for p in sorted(self.dir.glob("*.jsonl")):
                rows += [orjson.loads(line) for line in p.read_bytes().splitlines() if line]
        return rows

    def clear(self) -> None:
        if self.dir.is_dir():
            for p in self.dir.glob("*.jsonl"):
                p.unlink()
            with contextlib.suppress(OSError):
                self.dir.rmdir()
