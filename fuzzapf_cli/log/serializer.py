"""JSON messages from templates: serialised once with holes, filled per step.

JSON numbers are written as `float.__repr__` writes them (the shortest text that
round-trips); keys are sorted.
"""

from __future__ import annotations

import functools
import json
import re
from collections.abc import Sequence
from typing import Any, ClassVar

import numpy as np
import orjson
import yaml


def dumps(obj: Any) -> str:
    return json.dumps(obj, sort_keys=True, separators=(",", ":"), allow_nan=False)


def yaml_text(data: Any) -> str:
    """JSON-like `data` (dicts, lists, str, int, float, bool, None) as block-style YAML,
    exactly what `yaml.dump(data, Dumper=CSafeDumper, sort_keys=False, allow_unicode=True,
    width=100)` writes, in a quarter less time: PyYAML's representer and resolver are
    Python; `_Dumper` builds the nodes directly and remembers how each scalar resolves."""
    return yaml.dump(data, Dumper=_dumper(), sort_keys=False, allow_unicode=True, width=100)


@functools.cache
def _dumper() -> type:
    from yaml.nodes import MappingNode, ScalarNode, SequenceNode

    # libyaml's emitter when present: the pure-Python one costs as much as the messages.
    base = getattr(yaml, "CSafeDumper", yaml.SafeDumper)
    tag = "tag:yaml.org,2002:"

    class _Dumper(base):  # type: ignore[valid-type, misc]
        resolved: ClassVar[dict[tuple[str, Any], str]] = {}

        def represent_data(self, data: Any) -> Any:
            kind = type(data)
            if kind is str:
                return ScalarNode(tag + "str", data)
            if kind is dict:  # SafeRepresenter's nodes, without its alias bookkeeping:
                rep = self.represent_data  # model_dump output shares no containers
                return MappingNode(tag + "map", [(rep(k), rep(v)) for k, v in data.items()],
                                   flow_style=self.default_flow_style)
            if kind is list:
                rep = self.represent_data
                return SequenceNode(tag + "seq", [rep(v) for v in data],
                                    flow_style=self.default_flow_style)
            if kind is float:
                return self.represent_float(data)
            if kind is bool:
                return ScalarNode(tag + "bool", "true" if data else "false")
            if kind is int:
                return ScalarNode(tag + "int", str(data))
            if data is None:
                return ScalarNode(tag + "null", "null")
            return super().represent_data(data)

        def resolve(self, kind: Any, value: Any, implicit: Any) -> str:
            if kind is not ScalarNode:
                return super().resolve(kind, value, implicit)
            key = (value, tuple(implicit))
            found = self.resolved.get(key)
            if found is None:
                if len(self.resolved) > 4096:  # bounded: scenarios are small, sweeps many
                    self.resolved.clear()
                found = self.resolved[key] = super().resolve(kind, value, implicit)
            return found

    return _Dumper


def decor(values: np.ndarray) -> np.ndarray:
    """Round scene-only geometry (arrow lengths, quaternions): shorter, faster text."""
    return np.round(values, 6)


_HOLE = re.compile(r'"\\u0000(\d+)\\u0000"')


Key = tuple[int, tuple[int, ...], tuple[int, ...]]

# orjson (Ryu) finds the same shortest digits as `float.__repr__`, twenty times faster; only
# its notation of small numbers differs (checked over random bits in tests/test_log.py):
# from 1e-9 to 1e-5 its exponent has one digit (`1.5e-7`, repr `1.5e-07`), from 1e-5 to 1e-4
# it writes a decimal (`0.000015`, repr `1.5e-05`). Elsewhere the texts are the same.
_PADDED, _DECIMAL, _EXPONENT = 1e-9, 1e-5, 1e-4
_OPT = orjson.OPT_SERIALIZE_NUMPY
# `,D` -> `,D.`: the point after the first digit of `0.0000DDD` once `0.0000` is cut
_POINT = [(b",%s%d" % (sign, d), b",%s%d." % (sign, d)) for sign in (b"", b"-")
          for d in range(1, 10)]


def float_texts(values: np.ndarray) -> list[bytes]:
    """The JSON text of every float in `values`, exactly `float.__repr__`'s (the shortest
    text that round-trips, what json.dumps writes), as bytes.

    orjson's texts, with those of the numbers from 1e-9 to 1e-4 rewritten in repr's notation
    by a few text replacements over all of them at once (no float is converted twice)."""
    flat = np.ascontiguousarray(values, dtype=np.float64).ravel()
    if not flat.size:
        return []
    texts = orjson.dumps(flat, option=_OPT)[1:-1].split(b",")
    mag = np.abs(flat)
    small = mag < _EXPONENT
    if not small.any():
        return texts
    padded = np.flatnonzero(small & (mag >= _PADDED) & (mag < _DECIMAL))
    if padded.size:  # d.ddde-7 -> d.ddde-07
        fixed = orjson.dumps(flat[padded], option=_OPT)[1:-1].replace(b"e-", b"e-0")
        for j, text in zip(padded.tolist(), fixed.split(b","), strict=True):
            texts[j] = text
    decimal = np.flatnonzero(small & (mag >= _DECIMAL))
    if decimal.size:  # 0.0000ddd -> d.dde-05, 0.0000d -> de-05
        cut = b"," + orjson.dumps(flat[decimal], option=_OPT)[1:-1].replace(b"0.0000", b"")
        for digit, pointed in _POINT:
            cut = cut.replace(digit, pointed)
        fixed = (cut[1:] + b",").replace(b",", b"e-05,").replace(b".e", b"e")[:-1]
        for j, text in zip(decimal.tolist(), fixed.split(b","), strict=True):
            texts[j] = text
    return texts


class Numbers:
    """Text of the logged float columns for the current block of steps.

    Float → text is the costliest part of writing. The same column feeds several messages
    (the robot position is in /scene four times, in /tf, /robot/pose and /state), so columns
    are keyed by the memory they view and registered once; `block` then converts all of them
    in one call. Working in blocks of BLOCK steps keeps memory flat however long the run.
    """

    def __init__(self) -> None:
        self._columns: dict[Key, np.ndarray] = {}
        self._text: dict[Key, list[bytes]] = {}

    def add(self, column: np.ndarray) -> Key:
        """Register a float column (one value per step); its key for `text`."""
        # Templates hold their columns for the whole write, so addresses are not reused.
        key = (column.__array_interface__["data"][0], column.strides, column.shape)
        self._columns.setdefault(key, column)
        return key

    def block(self, lo: int, hi: int) -> None:
        """Convert rows lo:hi of every registered column.

        A column constant over the block (a static obstacle, a fixed gain) is converted once;
        columns equal bit for bit (the same numbers in two arrays) share their texts."""
        rows = hi - lo
        if not self._columns or rows <= 0:
            self._text = {key: [] for key in self._columns}
            return
        cols = np.stack([c[lo:hi] for c in self._columns.values()])
        bits = cols.view(np.int64)  # bits, not values: -0.0 and 0.0 have different texts
        constant = (bits == bits[:, :1]).all(axis=1)
        # per column: its row in `picked` (the distinct varying columns) or -1 - its constant's
        source: list[int] = []
        seen: dict[bytes, int] = {}
        picked: list[int] = []
        n_const = 0
        for j, const in enumerate(constant.tolist()):
            if const:
                source.append(-1 - n_const)
                n_const += 1
                continue
            s = seen.setdefault(bits[j].tobytes(), len(picked))
            if s == len(picked):
                picked.append(j)
            source.append(s)
        texts = float_texts(cols[picked])
        singles = float_texts(cols[constant, 0])
        self._text = {key: texts[s * rows:(s + 1) * rows] if s >= 0 else [singles[-1 - s]] * rows
                      for key, s in zip(self._columns, source, strict=True)}

    def text(self, key: Key) -> list[bytes]:
        return self._text[key]


class Template:
    """A JSON message serialised once (sorted keys) with holes, filled per step.

    Holes 0 and 1 are the timestamp's sec and nsec; `hole(column)` adds a float hole fed from
    `column[i]` at step i. Only the changing numbers are produced per step; a message is
    joined from pre-cut constant pieces of UTF-8 (docs/model.md, "Cost of a log").
    """

    TIME: ClassVar[dict[str, str]] = {"sec": "\x000\x00", "nsec": "\x001\x00"}
    RAW = "\x002\x00"  # in a template without columns: a JSON fragment given to fill()

    def __init__(self, numbers: Numbers) -> None:
        self._numbers = numbers
        self._columns: list[Key] = []
        self._consts: list[bytes] = []
        self._order: list[int] = []

    def hole(self, column: np.ndarray) -> str:
        self._columns.append(self._numbers.add(np.asarray(column, dtype=np.float64)))
        return f"\x00{len(self._columns) + 1}\x00"

    def vec3(self, x: np.ndarray, y: np.ndarray, z: float = 0.0) -> dict[str, Any]:
        return {"x": self.hole(x), "y": self.hole(y), "z": z}

    def compile(self, obj: Any) -> Template:
        pieces = _HOLE.split(dumps(obj))  # const, hole, const, ..., const
        self._consts = [p.encode() for p in pieces[0::2]]
        self._order = [int(k) for k in pieces[1::2]]
        return self

    def fill(self, *parts: bytes) -> bytes:
        """The message with holes 0, 1, ... replaced by `parts` (JSON texts)."""
        out = [b""] * (2 * len(self._order) + 1)
        out[0::2] = self._consts
        out[1::2] = [parts[k] for k in self._order]
        return b"".join(out)

    def render(self, sec: Sequence[bytes], nsec: Sequence[bytes],
               raw: Sequence[bytes] | None = None) -> list[bytes]:
        """The messages of the current block's steps (sec/nsec: that block's times;
        raw: the RAW fragment of each, in a template without columns)."""
        numbers = self._numbers
        sources: list[Sequence[bytes] | None] = [sec, nsec, *([None] * len(self._columns))]
        if raw is not None:
            sources[2:] = [raw]
        slots = []
        for k in self._order:
            if sources[k] is None:
                sources[k] = numbers.text(self._columns[k - 2])
            slots.append(sources[k])
        if not slots:
            return [self._consts[0]] * len(sec)
        out = [b""] * (2 * len(slots) + 1)
        out[0::2] = self._consts
        join = b"".join
        texts = []
        for row in zip(*slots, strict=True):
            out[1::2] = row
            texts.append(join(out))
        return texts
