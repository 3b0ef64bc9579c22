"""A lean MCAP writer (https://mcap.dev/spec) that takes messages in batches.

`mcap.writer.Writer.add_message` costs ~5 us a message (a dataclass, statistics and a chunk
builder per message); `cdprkit solve` writes three or four messages per sample at >= 20k
samples/s, so that alone would eat the budget. This writer builds the message record headers of
a whole batch with one numpy structured array, joins headers and payloads into the chunk with
one `bytes.join`, and keeps the message index as arrays. It writes what mcap's own writer
writes (readers see no difference):

  magic, Header, Schema and Channel records (in the data section, before any chunk, so a
  truncated file still names its channels), Chunk records (zstd, lz4 or none; CRC of the
  uncompressed records) each followed by one MessageIndex per channel, DataEnd; then the
  summary: Schemas, Channels, Statistics, ChunkIndexes, SummaryOffsets; Footer (summary CRC),
  magic.

Sequence numbers are 0 and publish time equals log time, as cdprkit has always written them.
Chunks close once their uncompressed records pass `chunk_size` (1 MiB, as mcap's default); a
batch is split across chunks, so one big batch never makes one big chunk.
"""

from __future__ import annotations

import struct
import zlib
from typing import BinaryIO, Sequence

import numpy as np

from .mcap_spec import (
    COMPRESSIONS, MAGIC, MESSAGE_FIELDS_SIZE, MESSAGE_HEAD, MESSAGE_HEAD_SIZE, OP_CHANNEL, OP_CHUNK, OP_CHUNK_INDEX,
    OP_DATA_END, OP_FOOTER, OP_HEADER, OP_MESSAGE, OP_MESSAGE_INDEX, OP_SCHEMA, OP_STATISTICS, OP_SUMMARY_OFFSET,
)  # fmt: skip

_INDEX_ENTRY = np.dtype([("log_time", "<u8"), ("offset", "<u8")])


def _string(text: str) -> bytes:
    data = text.encode()
    return struct.pack("<I", len(data)) + data


def _record(opcode: int, body: bytes) -> bytes:
    return struct.pack("<BQ", opcode, len(body)) + body


class McapWriter:
    """Write an MCAP file to `file` (a binary stream positioned at its start).

    >>> w = McapWriter(f, profile="ros2", library="cdprkit/1.0")
    >>> channel = w.add_channel("/tf", "cdr", w.add_schema("tf2_msgs/msg/TFMessage", "ros2msg", msgdef))
    >>> w.add_messages(channels, log_times, payloads)           # messages in file order
    >>> w.finish()                                              # summary and footer; f stays open
    """

    def __init__(self, file: BinaryIO, profile: str = "", library: str = "", chunk_size: int = 1 << 20,
                 compression: str = "zstd"):  # fmt: skip
        if compression not in COMPRESSIONS:
            raise ValueError(f"unsupported compression {compression!r}; choose one of {COMPRESSIONS}")
        self._file = file
        self._offset = 0  # bytes written so far: record offsets without tell()
        self.chunk_size = chunk_size
        self.compression = compression
        if compression == "zstd":
            import zstandard

            # Level 1, not mcap's 3: on cdprkit's chunks (repetitive records) it is 1.5-2.5x faster
            # and compresses no worse (measured: 2.51 vs 2.53 MB for 20k ros2 samples). A 256 KiB
            # window instead of level 1's 512 KiB: ~17 % faster on foxglove chunks, the same size.
            params = zstandard.ZstdCompressionParameters.from_level(1, window_log=18)
            self._compress = zstandard.ZstdCompressor(compression_params=params).compress
        elif compression == "lz4":
            import lz4.frame

            self._compress = lz4.frame.compress
        else:
            self._compress = None
        self._schemas: list[bytes] = []  # records, repeated in the summary
        self._channels: list[bytes] = []
        self._chunk_indexes: list[bytes] = []
        self._counts: dict[int, int] = {}  # channel id -> messages
        self.message_count = 0
        self._start_time: int | None = None
        self._end_time = 0
        self._new_chunk()
        self._write(MAGIC + _record(OP_HEADER, _string(profile) + _string(library)))

    # --- registration ----------------------------------------------------------------------------
    def add_schema(self, name: str, encoding: str, data: bytes) -> int:
        schema_id = len(self._schemas) + 1
        record = _record(OP_SCHEMA, struct.pack("<H", schema_id) + _string(name) + _string(encoding)
                         + struct.pack("<I", len(data)) + bytes(data))  # fmt: skip
        self._schemas.append(record)
        self._write(record)
        return schema_id

    def add_channel(self, topic: str, message_encoding: str, schema_id: int, metadata: dict[str, str] | None = None) -> int:
        channel_id = len(self._channels) + 1
        entries = b"".join(_string(k) + _string(v) for k, v in (metadata or {}).items())
        record = _record(OP_CHANNEL, struct.pack("<HH", channel_id, schema_id) + _string(topic) + _string(message_encoding)
                         + struct.pack("<I", len(entries)) + entries)  # fmt: skip
        self._channels.append(record)
        self._write(record)
        return channel_id

    # --- messages --------------------------------------------------------------------------------
    def add_messages(self, channels, log_times, payloads: Sequence[bytes]) -> None:
        """Messages in file order: channels (K,) ids, log_times (K,) ns, payloads K bytes objects."""
        k = len(payloads)
        if k == 0:
            return
        channels = np.broadcast_to(np.asarray(channels, dtype=np.uint16), (k,))
        log_times = np.asarray(log_times, dtype=np.int64)
        if log_times.shape != (k,):
            raise ValueError(f"{k} payloads but log_times of shape {log_times.shape}")
        if np.any(log_times < 0):
            raise ValueError("log times must be >= 0 (nanoseconds)")
        sizes = np.fromiter(map(len, payloads), dtype=np.int64, count=k)
        heads = np.empty(k, dtype=MESSAGE_HEAD)
        heads["op"] = OP_MESSAGE
        heads["length"] = sizes + MESSAGE_FIELDS_SIZE
        heads["channel"] = channels
        heads["sequence"] = 0
        heads["log_time"] = heads["publish_time"] = log_times
        ends = np.cumsum(sizes + MESSAGE_HEAD_SIZE)  # record ends, relative to the batch start
        head_bytes = heads.view(np.dtype((np.void, MESSAGE_HEAD_SIZE))).tolist()  # one bytes each, in C
        first = 0
        while first < k:
            # Take messages until the chunk passes chunk_size (the message that crosses it included).
            before = int(ends[first - 1]) if first else 0
            room = self.chunk_size - self._size + before
            last = min(int(np.searchsorted(ends, room, side="right")) + 1, k)  # one past the segment
            parts = [None] * (2 * (last - first))
            parts[0::2] = head_bytes[first:last]
            parts[1::2] = payloads[first:last]
            self._parts += parts
            starts = ends[first:last] - (sizes[first:last] + MESSAGE_HEAD_SIZE) - before + self._size
            self._batches.append((channels[first:last], log_times[first:last], starts))
            self._size += int(ends[last - 1]) - before
            if self._size > self.chunk_size:
                self._finish_chunk()
            first = last
        ids, counts = np.unique(channels, return_counts=True)
        for i, c in zip(ids.tolist(), counts.tolist()):
            self._counts[i] = self._counts.get(i, 0) + c
        self.message_count += k
        lo, hi = int(log_times.min()), int(log_times.max())
        if self._start_time is None or lo < self._start_time:
            self._start_time = lo
        self._end_time = max(self._end_time, hi)

    @property
    def channel_counts(self) -> dict[int, int]:
        """Messages written so far per channel id."""
        return dict(self._counts)

    @property
    def time_range(self) -> tuple[int, int]:
        """(first, last) log time written so far, ns; (0, 0) before any message."""
        return (self._start_time or 0, self._end_time)

    # --- chunks ----------------------------------------------------------------------------------
    def _new_chunk(self) -> None:
        self._parts: list[bytes] = []
        self._size = 0  # uncompressed bytes of the chunk's records
        self._batches: list[tuple[np.ndarray, np.ndarray, np.ndarray]] = []

    def _finish_chunk(self) -> None:
        if not self._parts:
            return
        records = b"".join(self._parts)
        channels, times, offsets = (np.concatenate(column) for column in zip(*self._batches))  # in file order
        data = self._compress(records) if self._compress is not None else records
        start, end = int(times.min()), int(times.max())
        body = (struct.pack("<QQQI", start, end, len(records), zlib.crc32(records)) + _string(self.compression)
                + struct.pack("<Q", len(data)))  # fmt: skip
        chunk_offset = self._offset
        self._write(struct.pack("<BQ", OP_CHUNK, len(body) + len(data)) + body)
        self._write(data)
        chunk_length = self._offset - chunk_offset
        index_start = self._offset
        index_offsets = []
        for channel in np.unique(channels).tolist():
            mine = channels == channel
            entries = np.empty(int(mine.sum()), dtype=_INDEX_ENTRY)
            entries["log_time"], entries["offset"] = times[mine], offsets[mine]
            index_offsets.append(struct.pack("<HQ", channel, self._offset))
            raw = entries.tobytes()
            self._write(_record(OP_MESSAGE_INDEX, struct.pack("<HI", channel, len(raw)) + raw))
        offsets_map = b"".join(index_offsets)
        self._chunk_indexes.append(_record(
            OP_CHUNK_INDEX,
            struct.pack("<QQQQI", start, end, chunk_offset, chunk_length, len(offsets_map)) + offsets_map
            + struct.pack("<Q", self._offset - index_start) + _string(self.compression)
            + struct.pack("<QQ", len(data), len(records)),
        ))  # fmt: skip
        self._new_chunk()

    # --- the end ---------------------------------------------------------------------------------
    def finish(self) -> None:
        """Close the last chunk, write the summary and the footer. The stream is not closed."""
        self._finish_chunk()
        self._write(_record(OP_DATA_END, struct.pack("<I", 0)))  # 0: no data section CRC
        summary_start = self._offset
        groups = []  # (opcode, records)
        counts = b"".join(struct.pack("<HQ", c, n) for c, n in sorted(self._counts.items()))
        statistics = _record(OP_STATISTICS, struct.pack(
            "<QHIIIIQQI", self.message_count, len(self._schemas), len(self._channels), 0, 0, len(self._chunk_indexes),
            self._start_time or 0, self._end_time, len(counts)) + counts)  # fmt: skip
        for opcode, records in ((OP_SCHEMA, self._schemas), (OP_CHANNEL, self._channels),
                                (OP_STATISTICS, [statistics]), (OP_CHUNK_INDEX, self._chunk_indexes)):  # fmt: skip
            if records:
                groups.append((opcode, b"".join(records)))
        summary = bytearray()
        offsets = bytearray()
        for opcode, data in groups:
            offsets += _record(OP_SUMMARY_OFFSET, struct.pack("<BQQ", opcode, summary_start + len(summary), len(data)))
            summary += data
        summary_offset_start = summary_start + len(summary)
        summary += offsets
        footer_head = struct.pack("<BQQQ", OP_FOOTER, 20, summary_start, summary_offset_start)
        crc = zlib.crc32(footer_head, zlib.crc32(summary))
        self._write(bytes(summary) + footer_head + struct.pack("<I", crc) + MAGIC)

    def _write(self, data: bytes) -> None:
        self._file.write(data)
        self._offset += len(data)
