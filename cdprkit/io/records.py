"""A lean, salvaging MCAP record reader: streams records, and says exactly where a file breaks.

mcap's own readers either need the summary section (missing in a truncated file) or stop at the
first bad byte without telling the caller which messages were complete. This reader walks the
data section record by record with bounded memory (one chunk at a time), decompresses a
truncated final chunk as far as its bytes go, and reports the break as a `Break` (byte offset,
record kind, reason) after the last complete record.
"""

from __future__ import annotations

import io
import os
import struct
import zlib
from dataclasses import dataclass
from typing import Iterator, NamedTuple

import numpy as np
from mcap.data_stream import ReadDataStream
from mcap.records import Channel, Schema

from .mcap_writer import MESSAGE_HEAD, MESSAGE_HEAD_SIZE

MAGIC = b"\x89MCAP0\r\n"
OP_HEADER, OP_FOOTER, OP_SCHEMA, OP_CHANNEL, OP_MESSAGE, OP_CHUNK, OP_DATA_END = 0x01, 0x02, 0x03, 0x04, 0x05, 0x06, 0x0F
OPCODE_NAMES = {
    0x01: "Header", 0x02: "Footer", 0x03: "Schema", 0x04: "Channel", 0x05: "Message", 0x06: "Chunk",
    0x07: "MessageIndex", 0x08: "ChunkIndex", 0x09: "Attachment", 0x0A: "AttachmentIndex", 0x0B: "Statistics",
    0x0C: "Metadata", 0x0D: "MetadataIndex", 0x0E: "SummaryOffset", 0x0F: "DataEnd",
}  # fmt: skip
_RECORD_HEAD = struct.Struct("<BQ")
_MESSAGE_HEAD = struct.Struct("<HIQQ")  # channel_id, sequence, log_time, publish_time
_CHUNK_HEAD = struct.Struct("<QQQI")  # message start/end time, uncompressed size, uncompressed crc


@dataclass(frozen=True)
class Break:
    """Where and why a file stopped being readable."""

    offset: int  # byte offset of the record that could not be read
    record: str  # its kind ("Chunk", "Message", ...)
    reason: str

    def describe(self) -> str:
        return f"at byte {self.offset} ({self.record} record): {self.reason}"


class RawMessage(NamedTuple):  # a NamedTuple: ~4x cheaper to make than a frozen dataclass
    channel_id: int
    log_time: int
    publish_time: int
    data: bytes


class MessageRun:
    """Consecutive Message records (from one chunk, or one top-level record), as arrays: message
    i has channel `channels[i]`, log time `log_times[i]` and its data at
    `buffer[starts[i] : starts[i] + sizes[i]]`. Lets readers decode many messages at once."""

    __slots__ = ("buffer", "channels", "log_times", "publish_times", "starts", "sizes")

    def __init__(self, buffer: bytes, records: list[int]):
        """records: the offsets of the Message records in `buffer` (each at least 31 bytes)."""
        self.buffer = buffer
        at = np.array(records, dtype=np.int64)
        # All record heads with one gather: opcode, length, channel, sequence, log and publish time.
        heads = np.frombuffer(buffer, dtype=np.uint8)[at[:, None] + np.arange(MESSAGE_HEAD_SIZE)].view(MESSAGE_HEAD)[:, 0]
        self.channels = heads["channel"]
        self.log_times = heads["log_time"]
        self.publish_times = heads["publish_time"]
        self.starts = at + MESSAGE_HEAD_SIZE
        self.sizes = heads["length"].astype(np.int64) - 22

    def __len__(self) -> int:
        return len(self.starts)

    def message(self, i: int) -> RawMessage:
        start = int(self.starts[i])
        data = self.buffer[start : start + int(self.sizes[i])]
        return RawMessage(int(self.channels[i]), int(self.log_times[i]), int(self.publish_times[i]), data)


def _decompress(compression: str, data: bytes, size: int, complete: bool) -> bytes:
    """Chunk records; for a truncated chunk (complete=False) as much as the bytes hold."""
    if compression == "":
        return data
    if compression == "zstd":
        import zstandard

        if complete:
            return zstandard.ZstdDecompressor().decompress(data, max_output_size=size)
        return zstandard.ZstdDecompressor().decompressobj().decompress(data)
    if compression == "lz4":
        import lz4.frame

        if complete:
            return lz4.frame.decompress(data)
        decompressor = lz4.frame.LZ4FrameDecompressor()
        return decompressor.decompress(data)
    raise ValueError(f"unsupported chunk compression {compression!r}")


class RecordReader:
    """Iterate Schema, Channel and RawMessage records of an MCAP file, in file order.

    After iteration, `broken` is None for a complete file, else a `Break`; `footer_seen` says the
    file ended properly. Records inside chunks are yielded as they are parsed. With `runs=True`,
    messages come as `MessageRun`s instead: each run of consecutive Message records of a chunk
    as one object (a top-level Message as a run of one), still in file order with the Schema
    and Channel records between them.
    """

    def __init__(self, path, validate_crcs: bool = True, runs: bool = False):
        self.path = os.fspath(path)
        self.validate_crcs = validate_crcs
        self.runs = runs
        self.broken: Break | None = None
        self.footer_seen = False

    def __iter__(self) -> Iterator[object]:
        with open(self.path, "rb") as f:
            size = os.fstat(f.fileno()).st_size
            if f.read(8) != MAGIC:
                self.broken = Break(0, "magic", "not an MCAP file (bad magic bytes)")
                return
            offset = 8
            while True:
                head = f.read(9)
                if len(head) == 0:
                    self.broken = Break(offset, "end", "the file ends without a footer (truncated?)")
                    return
                if len(head) < 9:
                    self.broken = Break(offset, "record header", f"truncated: {len(head)} of 9 header bytes")
                    return
                opcode, length = _RECORD_HEAD.unpack(head)
                kind = OPCODE_NAMES.get(opcode, f"unknown opcode 0x{opcode:02x}")
                if length > size - offset - 9:
                    body = f.read(min(length, size - offset - 9))
                    reason = f"truncated: {len(body)} of {length} bytes present"
                    if opcode == OP_CHUNK:  # salvage the complete records at the start of the chunk
                        salvaged = yield from self._chunk(body, complete=False)
                        reason += f" ({salvaged} messages recovered from it)"
                    elif opcode not in OPCODE_NAMES:
                        reason = f"corrupt record header: length {length} exceeds the file size {size}"
                    self.broken = Break(offset, kind, reason)
                    return
                body = f.read(length)
                try:
                    if opcode == OP_CHUNK:
                        yield from self._chunk(body, complete=True)
                    elif opcode in (OP_SCHEMA, OP_CHANNEL, OP_MESSAGE):
                        record = _parse(opcode, body)
                        if self.runs and opcode == OP_MESSAGE:
                            record = MessageRun(head + body, [0])
                        yield record
                    elif opcode == OP_FOOTER:
                        self.footer_seen = True
                        if f.read(8) != MAGIC:
                            self.broken = Break(offset + 9 + length, "magic", "missing or bad magic after the footer")
                        return
                except _Corrupt as exc:
                    self.broken = Break(offset, kind, str(exc))
                    return
                offset += 9 + length

    def _chunk(self, body: bytes, complete: bool):
        """Yield the records of one chunk; returns how many messages it held."""
        try:
            _start, _end, uncompressed_size, crc = _CHUNK_HEAD.unpack_from(body, 0)
            (n,) = struct.unpack_from("<I", body, 28)
            compression = body[32 : 32 + n].decode()
            (records_length,) = struct.unpack_from("<Q", body, 32 + n)
            data = body[40 + n : 40 + n + records_length]
        except (struct.error, UnicodeDecodeError):
            if complete:
                raise _Corrupt("corrupt chunk header") from None
            return 0
        complete = complete and len(data) == records_length
        try:
            records = _decompress(compression, data, uncompressed_size, complete)
        except Exception as exc:  # zstd/lz4 raise their own error types
            if complete:
                raise _Corrupt(f"cannot decompress chunk ({compression}): {exc}") from None
            return 0
        if complete and self.validate_crcs and crc != 0 and zlib.crc32(records) != crc:
            raise _Corrupt("chunk fails its CRC check (corrupt bytes)")
        if self.runs:
            return (yield from self._chunk_runs(records, complete))
        count = 0
        view = memoryview(records)
        position, end = 0, len(records)
        while position + 9 <= end:
            opcode, length = _RECORD_HEAD.unpack_from(view, position)
            if position + 9 + length > end:
                break
            if opcode in (OP_SCHEMA, OP_CHANNEL, OP_MESSAGE):
                try:
                    record = _parse(opcode, bytes(view[position + 9 : position + 9 + length]))
                except _Corrupt:
                    if complete:
                        raise
                    break
                count += isinstance(record, RawMessage)
                yield record
            position += 9 + length
        if complete and position != end:
            raise _Corrupt("chunk records overrun the chunk (corrupt bytes)")
        return count

    def _chunk_runs(self, records: bytes, complete: bool):
        """`_chunk` for runs=True: the same walk and the same stops, messages gathered into runs."""
        count = 0
        heads: list[int] = []  # offsets of the current run's records; yielded before anything else (or any error)
        position, end = 0, len(records)
        unpack_record = _RECORD_HEAD.unpack_from
        error = None
        while position + 9 <= end:  # the walk: only offsets here, MessageRun decodes the heads at once
            opcode, length = unpack_record(records, position)
            if position + 9 + length > end:
                break
            if opcode == OP_MESSAGE:
                if length < 22:
                    error = _Corrupt(f"corrupt Message record: {length} bytes, less than its 22-byte head")
                    break
                heads.append(position)
            elif opcode in (OP_SCHEMA, OP_CHANNEL):
                try:
                    record = _parse(opcode, records[position + 9 : position + 9 + length])
                except _Corrupt as exc:
                    error = exc
                    break
                if heads:
                    count += len(heads)
                    yield MessageRun(records, heads)
                    heads = []
                yield record
            position += 9 + length
        if heads:
            count += len(heads)
            yield MessageRun(records, heads)
        if complete:
            if error is not None:
                raise error
            if position != end:
                raise _Corrupt("chunk records overrun the chunk (corrupt bytes)")
        return count


class _Corrupt(Exception):
    pass


def _parse(opcode: int, body: bytes):
    try:
        if opcode == OP_MESSAGE:
            channel_id, _sequence, log_time, publish_time = _MESSAGE_HEAD.unpack_from(body, 0)
            return RawMessage(channel_id, log_time, publish_time, body[22:])
        stream = ReadDataStream(io.BytesIO(body))
        return Schema.read(stream) if opcode == OP_SCHEMA else Channel.read(stream)
    except Exception as exc:
        raise _Corrupt(f"corrupt {OPCODE_NAMES[opcode]} record: {exc}") from None
