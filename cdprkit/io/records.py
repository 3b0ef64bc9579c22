"""A lean, salvaging MCAP record reader: streams records, skips damaged ones, says where.

mcap's own readers either need the summary section (missing in a truncated file) or stop at the
first bad byte without telling the caller which messages were complete. This reader walks the
data section record by record with bounded memory (one chunk at a time). A record that fails its
CRC or cannot be parsed is skipped by its length; a record whose header itself is corrupt is
skipped by resynchronising at the next chunk (the summary's chunk index where it is readable,
else a search for the next well-formed chunk record). A truncated final chunk is decompressed as
far as its bytes go. Every skipped byte range is a `Damage`, with the messages it held per
channel where the MessageIndex records after a chunk say so.
"""

from __future__ import annotations

import io
import os
import struct
import zlib
from dataclasses import dataclass, field
from typing import Iterator, NamedTuple

import lz4.frame
import numpy as np
import zstandard
from mcap.data_stream import ReadDataStream
from mcap.records import Channel, Schema

from .mcap_spec import (
    CHUNK_HEAD, COMPRESSIONS, MAGIC, MESSAGE_FIELDS_SIZE, MESSAGE_HEAD, MESSAGE_HEAD_SIZE, OP_CHANNEL, OP_CHUNK,
    OP_FOOTER, OP_MESSAGE, OP_MESSAGE_INDEX, OP_SCHEMA, OPCODE_NAMES, RECORD_HEAD,
)  # fmt: skip

_MESSAGE_INDEX_HEAD = struct.Struct("<HI")  # channel id, entries length (16 bytes an entry)
_RESYNC_WINDOW = 1 << 20


@dataclass
class Damage:
    """Bytes [start, end) of a file that could not be read, and why.

    `lost`: messages per channel id the skipped bytes held, where the file says (the MessageIndex
    records after a chunk); empty when unknown (a truncated file, a corrupt record header)."""

    start: int
    end: int
    record: str  # the kind of record there ("Chunk", "Message", ...)
    reason: str
    lost: dict[int, int] = field(default_factory=dict)
    counted: bool = False  # `lost` comes from the file's message index

    def describe(self) -> str:
        span = f"bytes {self.start}-{self.end}" if self.end > self.start else f"byte {self.start}"
        return f"{span} ({self.record} record): {self.reason}"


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
        self.sizes = heads["length"].astype(np.int64) - MESSAGE_FIELDS_SIZE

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
        if complete:
            return zstandard.ZstdDecompressor().decompress(data, max_output_size=size)
        return zstandard.ZstdDecompressor().decompressobj().decompress(data)
    if compression == "lz4":
        if complete:
            return lz4.frame.decompress(data)
        return lz4.frame.LZ4FrameDecompressor().decompress(data)
    raise _Corrupt(f"unsupported chunk compression {compression!r}")


class _Corrupt(Exception):
    pass


class RecordReader:
    """Iterate Schema, Channel and MessageRun records of an MCAP file, in file order.

    Each run of consecutive Message records of a chunk comes as one `MessageRun` (a top-level
    Message as a run of one), with the Schema and Channel records between them. After iteration,
    `damage` lists what was skipped (empty for an intact file) and `footer_seen` says the file
    ended properly. `chunk_offsets`: where chunks start (from the summary), to resume after a
    corrupt record header.
    """

    def __init__(self, path, validate_crcs: bool = True, chunk_offsets=()):
        self.path = os.fspath(path)
        self.validate_crcs = validate_crcs
        self.chunk_offsets = sorted(chunk_offsets)
        self.damage: list[Damage] = []
        self.footer_seen = False

    def __iter__(self) -> Iterator[object]:
        with open(self.path, "rb") as f:
            size = os.fstat(f.fileno()).st_size
            if f.read(8) != MAGIC:
                self.damage.append(Damage(0, size, "magic", "not an MCAP file (bad magic bytes)"))
                return
            offset = 8
            counting = None  # the Damage of a skipped chunk, whose MessageIndex records follow it
            while offset < size:
                f.seek(offset)
                head = f.read(9)
                if len(head) < 9:
                    self.damage.append(Damage(offset, size, "record header", f"truncated: {len(head)} of 9 header bytes"))
                    return
                opcode, length = RECORD_HEAD.unpack(head)
                kind = OPCODE_NAMES.get(opcode, f"unknown opcode 0x{opcode:02x}")
                if opcode not in OPCODE_NAMES and opcode < 0x80 or length > size - offset - 9 and opcode != OP_CHUNK:
                    # A corrupt record header (0x80 and up are user records, skipped by length).
                    resume = self._resync(f, offset + 1, size)
                    what = "corrupt record header" if length <= size - offset - 9 or opcode not in OPCODE_NAMES else (
                        f"corrupt record header: length {length} exceeds the file size {size}")  # fmt: skip
                    self.damage.append(Damage(offset, resume, kind, what + self._resumed(resume, size)))
                    offset, counting = resume, None
                    continue
                if length > size - offset - 9:
                    resume = self._resync(f, offset + 1, size)
                    if resume < size:  # a chunk follows: this length is corrupt, not cut short
                        reason = f"corrupt record header: length {length} exceeds the file size {size}"
                        self.damage.append(Damage(offset, resume, kind, reason + self._resumed(resume, size)))
                        offset, counting = resume, None
                        continue
                    # a chunk cut short (the recorder stopped): salvage its complete records
                    f.seek(offset + 9)
                    body = f.read(size - offset - 9)
                    salvaged = 0
                    try:
                        salvaged = yield from self._chunk(body, complete=False)
                    except _Corrupt:
                        pass
                    reason = f"truncated: {len(body)} of {length} bytes present ({salvaged} messages recovered from it)"
                    self.damage.append(Damage(offset, size, kind, reason))
                    return
                body = f.read(length)
                end = offset + 9 + length
                try:
                    if opcode == OP_CHUNK:
                        yield from self._chunk(body, complete=True)
                    elif opcode in (OP_SCHEMA, OP_CHANNEL):
                        yield _parse(opcode, body)
                    elif opcode == OP_MESSAGE:
                        if length < MESSAGE_FIELDS_SIZE:
                            raise _Corrupt(f"corrupt Message record: {length} bytes, less than its 22-byte head")
                        yield MessageRun(head + body, [0])
                    elif opcode == OP_MESSAGE_INDEX and counting is not None:
                        channel, entries = _MESSAGE_INDEX_HEAD.unpack_from(body, 0)
                        counting.lost[channel] = counting.lost.get(channel, 0) + entries // 16
                        counting.counted = True
                    elif opcode == OP_FOOTER:
                        self.footer_seen = True
                        if f.read(8) != MAGIC:
                            self.damage.append(Damage(end, size, "magic", "missing or bad magic after the footer"))
                        return
                except (_Corrupt, struct.error) as exc:
                    self.damage.append(Damage(offset, end, kind, str(exc)))
                    counting = self.damage[-1] if opcode == OP_CHUNK else None
                    offset = end
                    continue
                if opcode != OP_MESSAGE_INDEX:
                    counting = None
                offset = end
            self.damage.append(Damage(size, size, "end", "the file ends without a footer (truncated?)"))

    @staticmethod
    def _resumed(resume: int, size: int) -> str:
        return f"; resumed at byte {resume}" if resume < size else "; nothing readable after it"

    def _resync(self, f, start: int, size: int) -> int:
        """The offset of the first well-formed Chunk record at or after `start` (`size` if none)."""
        for offset in self.chunk_offsets:  # the summary's chunk index: exact
            if offset >= start and self._chunk_at(f, offset, size):
                return offset
        position = start
        while position < size:  # no index: search for a chunk record whose header adds up
            f.seek(position)
            window = f.read(_RESYNC_WINDOW)
            at = window.find(b"\x06")
            while at != -1:
                if self._chunk_at(f, position + at, size):
                    return position + at
                at = window.find(b"\x06", at + 1)
            position += max(len(window) - 64, 1)  # overlap: a header may straddle windows
        return size

    @staticmethod
    def _chunk_at(f, offset: int, size: int) -> bool:
        f.seek(offset)
        head = f.read(9 + 32 + 8)
        if len(head) < 9 + 32 or head[0] != OP_CHUNK:
            return False
        (length,) = struct.unpack_from("<Q", head, 1)
        (n,) = struct.unpack_from("<I", head, 9 + 28)
        if length > size - offset - 9 or n > 4:
            return False
        f.seek(offset + 9 + 32)
        rest = f.read(n + 8)
        if len(rest) < n + 8 or rest[:n].decode(errors="replace") not in COMPRESSIONS:
            return False
        (records_length,) = struct.unpack_from("<Q", rest, n)
        return length == 40 + n + records_length

    def _chunk(self, body: bytes, complete: bool):
        """Yield the records of one chunk; returns how many messages it held. Raises _Corrupt
        (before yielding anything, for a complete chunk) when the chunk cannot be trusted."""
        try:
            _start, _end, uncompressed_size, crc = CHUNK_HEAD.unpack_from(body, 0)
            (n,) = struct.unpack_from("<I", body, 28)
            compression = body[32 : 32 + n].decode()
            (records_length,) = struct.unpack_from("<Q", body, 32 + n)
            data = body[40 + n : 40 + n + records_length]
        except (struct.error, UnicodeDecodeError):
            raise _Corrupt("corrupt chunk header") from None
        complete = complete and len(data) == records_length
        try:
            records = _decompress(compression, data, uncompressed_size, complete)
        except _Corrupt:
            raise
        except Exception as exc:  # zstd/lz4 raise their own error types
            raise _Corrupt(f"cannot decompress chunk ({compression}): {exc}") from None
        if complete and self.validate_crcs and crc != 0 and zlib.crc32(records) != crc:
            raise _Corrupt("chunk fails its CRC check (corrupt bytes)")
        parsed = _walk(records, complete)
        count = 0
        for record in parsed:
            if type(record) is MessageRun:
                count += len(record)
            yield record
        return count


def _walk(records: bytes, complete: bool) -> list:
    """A chunk's records: Schema and Channel records, and runs of Message records (only their
    offsets are noted here; MessageRun decodes the heads at once). A complete chunk must parse
    to its end (else _Corrupt, nothing returned); a truncated one gives what it holds."""
    out: list = []
    heads: list[int] = []  # offsets of the current run's records
    position, end = 0, len(records)
    unpack_record = RECORD_HEAD.unpack_from
    while position + 9 <= end:
        opcode, length = unpack_record(records, position)
        if position + 9 + length > end:
            break
        if opcode == OP_MESSAGE:
            if length < MESSAGE_FIELDS_SIZE:
                if complete:
                    raise _Corrupt(f"corrupt Message record: {length} bytes, less than its 22-byte head")
                break
            heads.append(position)
        elif opcode in (OP_SCHEMA, OP_CHANNEL):
            try:
                record = _parse(opcode, records[position + 9 : position + 9 + length])
            except _Corrupt:
                if complete:
                    raise
                break
            if heads:
                out.append(MessageRun(records, heads))
                heads = []
            out.append(record)
        position += 9 + length
    if complete and position != end:
        raise _Corrupt("chunk records overrun the chunk (corrupt bytes)")
    if heads:
        out.append(MessageRun(records, heads))
    return out


def _parse(opcode: int, body: bytes):
    try:
        stream = ReadDataStream(io.BytesIO(body))
        return Schema.read(stream) if opcode == OP_SCHEMA else Channel.read(stream)
    except Exception as exc:
        raise _Corrupt(f"corrupt {OPCODE_NAMES[opcode]} record: {exc}") from None
