"""Fast CDR (little-endian, XCDR1 as ROS 2 uses) encoders for the few fixed-layout messages cdprkit writes.

mcap-ros2-support's dynamic encoder handles any msgdef but costs ~20 us a message; these
precompiled `struct` layouts cost ~1 us, which matters at 20k samples/s with three messages each.
Tests check every encoder against mcap-ros2-support's decoder (`tests/test_logs_io.py`).
Alignment is relative to the byte after the 4-byte encapsulation header; float64 aligns to 8.
"""

from __future__ import annotations

import struct

import numpy as np

ENCAPSULATION = b"\x00\x01\x00\x00"  # CDR_LE


def _pad(position: int, alignment: int) -> int:
    return (-position) % alignment


def _string_field(text: str) -> tuple[bytes, int]:
    data = text.encode() + b"\x00"
    return struct.pack("<I", len(data)) + data, len(data) + 4


class _StampedPoseLayout:
    """Batch encoding for a fixed layout whose only variable fields are the stamp (int32 sec and
    uint32 nanosec at `stamp_offset`) and 7 float64 at the end (x, y, z, qx, qy, qz, qw).

    `encode_many` fills a numpy structured array laid over copies of one encoded message, so
    its bytes are those of `encode` by construction (and tested to be)."""

    _struct: struct.Struct
    _stamp_offset: int

    def encode_many(self, secs, nanosecs, values) -> list[bytes]:
        """N messages: secs (N,), nanosecs (N,), values (N, 7)."""
        size = self._struct.size
        if not hasattr(self, "_dtype"):
            self._template = self.encode(0, 0, *([0.0] * 7))
            self._dtype = np.dtype({"names": ["sec", "nanosec", "values"], "formats": ["<i4", "<u4", ("<f8", 7)],
                                    "offsets": [self._stamp_offset, self._stamp_offset + 4, size - 56], "itemsize": size})  # fmt: skip
        values = np.asarray(values, dtype=np.float64)
        n = len(values)
        secs, nanosecs = np.asarray(secs), np.asarray(nanosecs)
        if values.shape != (n, 7) or secs.shape != (n,) or nanosecs.shape != (n,):
            raise ValueError("encode_many takes secs (N,), nanosecs (N,) and values (N, 7)")
        if n and not (secs.min() >= -(2**31) and secs.max() < 2**31 and nanosecs.min() >= 0 and nanosecs.max() < 2**32):
            raise ValueError("stamp out of range: sec must fit int32, nanosec uint32")  # numpy would wrap silently
        rows = np.frombuffer(bytearray(self._template * n), dtype=self._dtype)
        rows["sec"], rows["nanosec"], rows["values"] = secs, nanosecs, values
        blob = rows.tobytes()
        return [blob[i : i + size] for i in range(0, n * size, size)]


class PoseStampedEncoder(_StampedPoseLayout):
    """geometry_msgs/msg/PoseStamped with a fixed frame_id: encode(sec, nanosec, x, y, z, qx, qy, qz, qw)."""

    _stamp_offset = 4

    def __init__(self, frame_id: str):
        frame, size = _string_field(frame_id)
        position = 8 + size
        self._struct = struct.Struct(f"<4siI{size}s{_pad(position, 8)}x7d")
        self._frame = frame

    def encode(self, sec: int, nanosec: int, x, y, z, qx, qy, qz, qw) -> bytes:
        return self._struct.pack(ENCAPSULATION, sec, nanosec, self._frame, x, y, z, qx, qy, qz, qw)


class TFMessageEncoder(_StampedPoseLayout):
    """tf2_msgs/msg/TFMessage holding one transform parent -> child."""

    _stamp_offset = 8  # after the sequence length

    def __init__(self, parent: str, child: str):
        parent_field, parent_size = _string_field(parent)
        child_field, child_size = _string_field(child)
        position = 4 + 8 + parent_size
        pad1 = _pad(position, 4)
        position += pad1 + child_size
        pad2 = _pad(position, 8)
        self._struct = struct.Struct(f"<4sIiI{parent_size}s{pad1}x{child_size}s{pad2}x7d")
        self._parent, self._child = parent_field, child_field

    def encode(self, sec: int, nanosec: int, x, y, z, qx, qy, qz, qw) -> bytes:
        return self._struct.pack(ENCAPSULATION, 1, sec, nanosec, self._parent, self._child, x, y, z, qx, qy, qz, qw)


class JointStateEncoder:
    """sensor_msgs/msg/JointState with fixed names, empty frame_id, velocity and effort."""

    def __init__(self, names, frame_id: str = ""):
        frame, frame_size = _string_field(frame_id)
        body = bytearray()
        position = 8 + frame_size  # after stamp and frame_id
        body += frame
        pad = _pad(position, 4)
        body += b"\x00" * pad
        position += pad
        body += struct.pack("<I", len(names))
        position += 4
        for name in names:
            pad = _pad(position, 4)
            field, size = _string_field(name)
            body += b"\x00" * pad + field
            position += pad + size
        pad = _pad(position, 4)
        body += b"\x00" * pad + struct.pack("<I", len(names))
        position += pad + 4
        pad = _pad(position, 8)
        body += b"\x00" * pad
        position += pad + 8 * len(names)
        self._n = len(names)
        self._prefix = bytes(body)
        # velocity and effort: empty sequences (uint32 0, aligned to 4; already aligned after float64s).
        self._suffix = struct.pack("<II", 0, 0)
        self._struct = struct.Struct(f"<4siI{len(self._prefix)}s{self._n}d8s")

    def encode(self, sec: int, nanosec: int, positions) -> bytes:
        return self._struct.pack(ENCAPSULATION, sec, nanosec, self._prefix, *positions, self._suffix)


class JointStateDecoder:
    """Decode header.stamp, name and position of a little-endian CDR sensor_msgs/msg/JointState.

    Consecutive messages of a log nearly always share frame_id and names; their bytes are kept
    and compared, so a repeat costs one slice comparison and one `unpack_from`. Raises ValueError
    on anything it does not understand (big-endian, short buffer); callers then fall back to
    mcap-ros2-support's general decoder.
    """

    def __init__(self):
        self._prefix = b""  # bytes 12.. up to the first float64 of `position`
        self._names: list[str] = []
        self._positions = struct.Struct("<0d")
        self._offset = 0

    def decode(self, data: bytes) -> tuple[int, int, list[str], tuple[float, ...]]:
        if data[:2] != b"\x00\x01":
            raise ValueError("not little-endian CDR")
        sec, nanosec = struct.unpack_from("<iI", data, 4)
        end = 12 + len(self._prefix)
        if self._prefix and data[12:end] == self._prefix:
            return sec, nanosec, self._names, self._positions.unpack_from(data, end)
        return (sec, nanosec, *self._parse(data))

    def _parse(self, data: bytes):
        try:
            position = 12  # absolute offset; CDR alignment is relative to offset 4
            (size,) = struct.unpack_from("<I", data, position)
            position += 4 + size  # frame_id
            position += (-(position - 4)) % 4
            (count,) = struct.unpack_from("<I", data, position)
            position += 4
            names = []
            for _ in range(count):
                position += (-(position - 4)) % 4
                (size,) = struct.unpack_from("<I", data, position)
                if position + 4 + size > len(data):
                    raise ValueError("name runs past the end of the message")
                raw = data[position + 4 : position + 4 + size]
                names.append(raw[:-1].decode() if raw.endswith(b"\x00") else raw.decode())
                position += 4 + size
            position += (-(position - 4)) % 4
            (n,) = struct.unpack_from("<I", data, position)
            position += 4
            if n:
                position += (-(position - 4)) % 8
            positions = struct.Struct(f"<{n}d")
            values = positions.unpack_from(data, position)
        except struct.error as exc:
            raise ValueError(f"truncated JointState: {exc}") from None
        self._prefix, self._names, self._positions = bytes(data[12:position]), names, positions
        return names, values


class FkStatusEncoder:
    """cdprkit_msgs/msg/FkStatus (schemas.FK_STATUS_FIELDS) for a fixed frame_id and cable count.

    The numbers, flags and per-cable residuals sit at fixed offsets (a numpy structured array over
    copies of one encoded head, filled column by column for a whole batch); the strings come last
    and are encoded once per distinct (status, worst_cable, method, start, message) tuple."""

    def __init__(self, fields, frame_id: str, num_cables: int):
        frame, size = _string_field(frame_id)
        names, formats, offsets = ["sec", "nanosec"], ["<i4", "<u4"], [4, 8]
        position = 12 + size  # absolute offsets; CDR aligns relative to byte 4
        width = {"f8": 8, "f8[3]": 8, "f8[]": 8, "i4": 4, "bool": 1}
        self._strings = []
        for name, kind in fields:
            if kind == "str":
                self._strings.append(name)
                continue
            if kind == "f8[]":  # a sequence: uint32 count, then the values
                position += (-(position - 4)) % 4
                names.append(name + "__count"), formats.append("<u4"), offsets.append(position)
                position += 4
            position += (-(position - 4)) % width[kind]
            shape = {"f8[3]": (3,), "f8[]": (num_cables,)}.get(kind)
            fmt = {"i4": "<i4", "bool": "u1"}.get(kind, "<f8")
            names.append(name), formats.append((fmt, shape) if shape else fmt), offsets.append(position)
            position += width[kind] * (shape[0] if shape else 1)
        self.size = position
        self._dtype = np.dtype({"names": names, "formats": formats, "offsets": offsets, "itemsize": position})
        head = bytearray(position)
        head[:4], head[12 : 12 + size] = ENCAPSULATION, frame
        self._head = bytes(head)
        self._num_cables = num_cables
        self._tails: dict[tuple, bytes] = {}

    def encode_many(self, secs, nanosecs, columns: dict) -> list[bytes]:
        """N messages; columns: every field of `fields` as an array of N (rows for f8[3] and f8[])."""
        n = len(secs)
        rows = np.frombuffer(bytearray(self._head * n), dtype=self._dtype)
        rows["sec"], rows["nanosec"] = secs, nanosecs
        for name in self._dtype.names[2:]:
            if name.endswith("__count"):
                rows[name] = self._num_cables
            else:
                rows[name] = columns[name]
        blob = rows.tobytes()
        size = self.size
        keys = zip(*(columns[name] for name in self._strings))
        tails = list(map(self._tail, keys))
        return [blob[i * size : (i + 1) * size] + tail for i, tail in enumerate(tails)]

    def _tail(self, key: tuple) -> bytes:
        tail = self._tails.get(key)
        if tail is None:
            out, position = bytearray(), self.size
            for text in key:
                pad = (-(position - 4)) % 4
                field, length = _string_field(text)
                out += b"\x00" * pad + field
                position += pad + length
            if len(self._tails) > 4096:  # messages may quote values: keep the cache bounded
                self._tails.clear()
            tail = self._tails[key] = bytes(out)
        return tail
