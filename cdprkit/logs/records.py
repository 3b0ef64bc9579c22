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
from typing import Iterator

from mcap.data_stream import ReadDataStream
from mcap.records import Channel, Schema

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


@dataclass(frozen=True)
class RawMessage:
    channel_id: int
    log_time: int
    publish_time: int
    data: bytes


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
    file ended properly. Records inside chunks are yielded as they are parsed.
    """

    def __init__(self, path, validate_crcs: bool = True):
        self.path = os.fspath(path)
        self.validate_crcs = validate_crcs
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
                        yield _parse(opcode, body)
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
