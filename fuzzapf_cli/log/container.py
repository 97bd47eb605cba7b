"""The MCAP container of every log: the mcap library's writer, with a bulk message path.

The library's `Writer.add_message` costs 5–15 µs per message in Python (a record object,
five `struct.pack` calls and two seeks per message, a bounds check per message), more than
everything else the log writer does. `LogWriter.add_messages` appends a block of messages to
the current chunk in a few calls: one `struct.pack` per message header, one write per chunk,
the chunk's message index kept as the library keeps it. Chunks are cut, compressed, indexed
and summarised by the library itself (`Writer._Writer__finalize_chunk`, `Writer.finish`), so
the file is byte for byte the one `add_message` for each message would write (a test holds
the two paths to the same bytes across chunk boundaries).

The bulk path reaches into the library's private state (its chunk builder and statistics).
A library version without them (`_BULK` false, found on the first block written) falls back
to `add_message` per message: slower, the same bytes.
"""

from __future__ import annotations

import itertools
import struct
from bisect import bisect_right
from collections import Counter
from collections.abc import Sequence
from typing import Any

from mcap.data_stream import RecordBuilder
from mcap.opcode import Opcode
from mcap.records import MessageIndex
from mcap.writer import CompressionType, IndexType, Writer

# opcode, record length, channel id, sequence, log time, publish time: a Message record's
# header (the MCAP specification's field order), 31 bytes before its data
_HEAD = struct.Struct("<BQHIQQ")
_FIXED = _HEAD.size - 9  # the record length counts the fields after opcode and length


class _Index(MessageIndex):
    """A chunk's message index, written with one `struct.pack` (the library's `write`
    packs each of its 2 numbers per message separately)."""

    def write(self, stream: RecordBuilder) -> None:
        records = self.records
        stream.start_record(Opcode.MESSAGE_INDEX)
        stream.write2(self.channel_id)
        stream.write4(len(records) * 16)
        stream.write(struct.pack(f"<{2 * len(records)}Q",
                                 *itertools.chain.from_iterable(records)))
        stream.finish_record()


class LogWriter(Writer):
    """`mcap.writer.Writer` plus `add_messages`, a bulk `add_message`."""

    def add_messages(self, channels: Sequence[int], times: Sequence[int],
                     datas: Sequence[bytes], sequences: Sequence[int]) -> None:
        """Messages i = 0, 1, ... on channel `channels[i]` at log time and publish time
        `times[i]`, in this order: the same bytes as `add_message(channels[i], times[i],
        datas[i], times[i], sequences[i])` for each."""
        n = len(datas)
        builder = getattr(self, "_Writer__chunk_builder", None)
        if builder is None or not n or not _bulk_state(self, builder):
            for c, t, d, s in zip(channels, times, datas, sequences, strict=True):
                self.add_message(c, t, d, t, s)
            return
        if not len(channels) == len(times) == len(sequences) == n:
            raise ValueError("add_messages: channels, times, datas and sequences differ "
                             "in length")
        stats = self._Writer__statistics  # type: ignore[attr-defined]
        first, last = min(times), max(times)
        stats.message_start_time = (first if stats.message_count == 0
                                    else min(first, stats.message_start_time))
        stats.message_end_time = max(last, stats.message_end_time)
        counts = stats.channel_message_counts
        for c, k in Counter(channels).items():
            counts[c] += k
        stats.message_count += n

        pack = _HEAD.pack
        op = Opcode.MESSAGE
        heads = [pack(op, _FIXED + len(d), c, s, t, t)
                 for c, s, t, d in zip(channels, sequences, times, datas, strict=True)]
        sizes = [len(h) + len(d) for h, d in zip(heads, datas, strict=True)]
        ends = list(itertools.accumulate(sizes))  # bytes of messages 0..i
        limit = self._Writer__chunk_size  # type: ignore[attr-defined]
        indices = builder.message_indices
        i = 0
        while i < n:
            pos = builder.count
            done = ends[i - 1] if i else 0
            # the library closes the chunk after the first message that takes it past limit
            j = min(n, bisect_right(ends, limit - pos + done, lo=i) + 1)
            builder.record_writer.write(b"".join(itertools.chain.from_iterable(
                zip(heads[i:j], datas[i:j], strict=True))))
            shift = pos - done
            for c, t, end, size in zip(channels[i:j], times[i:j], ends[i:j], sizes[i:j],
                                       strict=True):
                index = indices.get(c)
                if index is None:
                    index = indices[c] = _Index(channel_id=c, records=[])
                index.records.append((t, shift + end - size))
            part = times[i:j]
            lo, hi = min(part), max(part)
            builder.message_start_time = (lo if builder.num_messages == 0
                                          else min(lo, builder.message_start_time))
            builder.message_end_time = max(hi, builder.message_end_time)
            builder.num_messages += j - i
            if builder.count > limit:
                self._Writer__finalize_chunk()  # type: ignore[attr-defined]
            i = j


#: whether this mcap version keeps the private state `add_messages` fills: None until the
#: first block of messages is written (checked then, once, on that writer: not at import,
#: which `fuzzapf --help` and every command that writes no log pay for)
_BULK: bool | None = None


def _bulk_state(w: Writer, builder: Any) -> bool:
    global _BULK
    if _BULK is None:
        _BULK = (hasattr(w, "_Writer__statistics") and hasattr(w, "_Writer__chunk_size")
                 and hasattr(w, "_Writer__finalize_chunk")
                 and all(hasattr(builder, a) for a in ("record_writer", "message_indices",
                                                       "num_messages", "message_start_time",
                                                       "message_end_time", "count")))
    return _BULK


def new_writer(out: Any) -> LogWriter:
    """The mcap writer of every log: zstd chunks of the library's default size, all indexes."""
    return LogWriter(out, compression=CompressionType.ZSTD, index_types=IndexType.ALL)
