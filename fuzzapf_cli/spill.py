"""Per-step values of a long run kept on disk, not in memory, and reduced exactly.

A streamed run (`engine.simulate(..., sink=)`) holds only a chunk of steps in memory. What
must see every step at the end — the median |F_total| behind the log's arrow scale, the
report's sparkline buckets — reads the values back from a `Column`: float64 values
appended to an anonymous temporary file (`O_TMPFILE` where the OS has it, else unlinked at
once), so nothing is ever left on disk, not even after a kill. Short runs never touch the
disk: a column stays in memory up to `SPILL_AT` values.

`median_above` gives exactly what np.median gives on the whole array in memory (tests
compare bit for bit), so a streamed run's log equals an in-memory run's.
"""

from __future__ import annotations

import os
import tempfile
from pathlib import Path
from typing import IO

import numpy as np
from numpy.typing import NDArray

FloatArray = NDArray[np.float64]

SPILL_AT = 1 << 16  # values a column keeps in memory before it moves to disk
READ = 1 << 16  # values read back at a time


def anonymous_file(folder: str | Path | None = None) -> IO[bytes]:
    """A read-write temporary file with no name (in `folder`, default the system's
    temporary folder): it disappears when closed or when the process dies."""
    return tempfile.TemporaryFile(dir=None if folder is None else os.fspath(folder))


class Column:
    """float64 values appended in order, read back by index range."""

    def __init__(self, folder: str | Path | None = None) -> None:
        self._folder = folder
        self._mem: list[FloatArray] = []
        self._file: IO[bytes] | None = None
        self.n = 0
        self.spill_at: int | None = SPILL_AT  # None: never to disk

    def __len__(self) -> int:
        return self.n

    def add(self, values: FloatArray) -> None:
        """Append `values` (kept as they are while in memory: do not change them after)."""
        a = np.ascontiguousarray(values, dtype=np.float64).ravel()
        self.n += a.size
        if self._file is None:
            self._mem.append(a)
            if self.spill_at is not None and self.n > self.spill_at:
                self._file = anonymous_file(self._folder)
                for part in self._mem:
                    self._file.write(part.tobytes())
                self._mem = []
        else:
            self._file.write(a.tobytes())

    def read(self, lo: int, hi: int) -> FloatArray:
        """Values lo..hi-1 (a new array)."""
        lo, hi = max(0, lo), min(hi, self.n)
        if hi <= lo:
            return np.empty(0)
        if self._file is None:
            return self.whole()[lo:hi].copy()
        self._file.flush()
        self._file.seek(8 * lo)
        out = np.frombuffer(self._file.read(8 * (hi - lo)), dtype=np.float64).copy()
        self._file.seek(0, os.SEEK_END)
        return out

    def whole(self) -> FloatArray:
        """All values, for a column still in memory (one array)."""
        if self._file is not None:
            raise ValueError("the column is on disk; read it by ranges")
        if len(self._mem) != 1:
            self._mem = [np.concatenate(self._mem) if self._mem else np.empty(0)]
        return self._mem[0]

    @property
    def in_memory(self) -> bool:
        return self._file is None

    def __getitem__(self, key: slice) -> FloatArray:
        lo, hi, _ = key.indices(self.n)
        return self.read(lo, hi)

    def close(self) -> None:
        if self._file is not None:
            self._file.close()
            self._file = None
        self._mem = []
        self.n = 0


def kth_smallest(col: Column, k: int, keep: float = 0.0) -> float:
    """The k-th smallest (0-based) of the values of `col` above `keep` (all of them
    non-negative, finite), exact, reading the column a few times instead of holding it:
    a radix selection on the float64 bit patterns (ordered like the numbers for values
    >= 0), 16 bits a pass, until the candidates fit in memory."""
    prefix, shift = 0, 64
    while True:
        cand_bits = 0
        shift -= 16
        counts = np.zeros(1 << 16, dtype=np.int64)
        cand: list[FloatArray] = []
        for start in range(0, col.n, READ):
            part = col.read(start, start + READ)
            part = part[part > keep]
            bits = part.view(np.uint64)
            if shift + 16 < 64:
                mine = (bits >> np.uint64(shift + 16)) == np.uint64(prefix)
                part, bits = part[mine], bits[mine]
            counts += np.bincount(((bits >> np.uint64(shift)) & np.uint64(0xFFFF)).astype(
                np.int64), minlength=1 << 16)
            cand_bits += part.size
            if cand_bits <= READ:
                cand.append(part)
        if cand_bits <= READ:  # everything in the range fits: finish in memory
            values = np.concatenate(cand) if cand else np.empty(0)
            return float(np.partition(values, k)[k])
        csum = np.cumsum(counts)
        bucket = int(np.searchsorted(csum, k, side="right"))
        k -= int(csum[bucket - 1]) if bucket else 0
        prefix = (prefix << 16) | bucket
        if shift == 0:  # all 64 bits fixed: every remaining candidate is this number
            return float(np.array([prefix], dtype=np.uint64).view(np.float64)[0])


def median_above(col: Column, keep: float = 0.0) -> float | None:
    """np.median of the values of `col` above `keep`, exact; None when there are none."""
    if col.in_memory:
        a = col.whole()
        a = a[a > keep]
        return float(np.median(a)) if a.size else None
    n = 0
    for start in range(0, col.n, READ):
        n += int((col.read(start, start + READ) > keep).sum())
    if not n:
        return None
    hi = kth_smallest(col, n // 2, keep)
    if n % 2:
        return hi
    lo = kth_smallest(col, n // 2 - 1, keep)
    return float(np.mean(np.array([lo, hi])))  # np.median's mean of the two middle ones
