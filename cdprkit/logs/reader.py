"""Cable lengths from MCAP logs: ROS 2 (CDR) `sensor_msgs/msg/JointState` or JSON equivalents.

`read_cable_lengths(path, geometry, topic=None)` yields one `Sample` per message, streaming (one
chunk in memory at a time). Log-wide problems raise `LogError` before the first sample: no
supported channel, several without `topic`, or cable names on the first message that do not match
the geometry's. Per-sample problems (NaN, negative, a cable missing from one message, an
undecodable message) come back in `Sample.problem` and reading goes on. A truncated or corrupt
file yields every complete message, then raises `LogError` saying where it broke and how many
messages were read.
"""

from __future__ import annotations

import json
import math
import os
from typing import Iterator, NamedTuple

import numpy as np

from ..errors import LogError
from ..geometry import Geometry
from .cdr import JointStateDecoder
from .records import Break, RawMessage, RecordReader

ROS2_JOINT_STATE_NAMES = {"sensor_msgs/msg/JointState", "sensor_msgs/JointState"}


class Sample(NamedTuple):
    """One message's cable lengths, in the geometry's cable order (metres, float64).

    `lengths` holds NaN where a cable is missing; `problem` is None when every length is usable.
    """

    log_time: int  # ns, the MCAP record's log time
    stamp: tuple[int, int]  # header.stamp (sec, nanosec)
    lengths: np.ndarray
    problem: str | None


class ChannelInfo(NamedTuple):
    id: int
    topic: str
    message_encoding: str
    schema_name: str
    schema_encoding: str

    def describe(self) -> str:
        schema = self.schema_name or "no schema"
        return f"{self.topic} ({schema}, {self.message_encoding or 'no'} encoding)"


def channel_kind(channel: ChannelInfo, explicit: bool = False) -> str | None:
    """'ros2' or 'json' when the channel carries joint states cdprkit reads, else None.

    JSON channels qualify when their schema is named ...JointState; a schema-less JSON channel
    qualifies only when picked explicitly with `topic`.
    """
    if channel.message_encoding == "cdr" and channel.schema_encoding == "ros2msg":
        return "ros2" if channel.schema_name in ROS2_JOINT_STATE_NAMES else None
    if channel.message_encoding == "json":
        last = channel.schema_name.replace(".", "/").rsplit("/", 1)[-1]
        if last == "JointState" or (explicit and not channel.schema_name):
            return "json"
    return None


def _channels_from_summary(path: str) -> tuple[list[ChannelInfo], dict[int, int]] | None:
    """Channels and per-channel message counts from the summary section, or None without one."""
    from mcap.reader import SeekingReader

    try:
        with open(path, "rb") as f:
            summary = SeekingReader(f).get_summary()
    except Exception:  # any damage: fall back to scanning the data section
        return None
    if summary is None or not summary.channels:
        return None
    channels = []
    for channel in summary.channels.values():
        schema = summary.schemas.get(channel.schema_id)
        channels.append(
            ChannelInfo(channel.id, channel.topic, channel.message_encoding, schema.name if schema else "", schema.encoding if schema else "")
        )
    counts = dict(summary.statistics.channel_message_counts) if summary.statistics else {}
    return channels, counts


def _channels_from_scan(path: str) -> tuple[list[ChannelInfo], Break | None]:
    schemas: dict[int, object] = {}
    channels: dict[int, ChannelInfo] = {}
    from mcap.records import Channel, Schema

    reader = RecordReader(path, validate_crcs=False)
    for record in reader:
        if isinstance(record, Schema):
            schemas[record.id] = record
        elif isinstance(record, Channel) and record.id not in channels:
            schema = schemas.get(record.schema_id)
            channels[record.id] = ChannelInfo(
                record.id, record.topic, record.message_encoding, getattr(schema, "name", ""), getattr(schema, "encoding", "")
            )
    return list(channels.values()), reader.broken


class CableLengthLog:
    """An opened log: the chosen channel is known (and checked) before iteration starts.

    `topic`, `kind` ('ros2' or 'json'), `message_count` (from the summary, None when the file has
    none, e.g. truncated) and, during and after iteration, `messages_read`.
    """

    def __init__(self, path, geometry: Geometry, topic: str | None = None):
        self.path = os.fspath(path)
        self.geometry = geometry
        if not os.path.isfile(self.path):
            raise LogError(f"{self.path}: no such file")
        with open(self.path, "rb") as f:
            if f.read(8) != b"\x89MCAP0\r\n":
                raise LogError(f"{self.path}: not an MCAP file (bad magic bytes)")
        found = _channels_from_summary(self.path)
        self._scan_break: Break | None = None
        if found is None:
            (channels, self._scan_break), counts, self.has_summary = _channels_from_scan(self.path), {}, False
        else:
            (channels, counts), self.has_summary = found, True
        self.channels, self.kind = self._select(channels, topic)
        self.topic = self.channels[0].topic
        ids = {c.id for c in self.channels}
        self.message_count = sum(counts.get(i, 0) for i in ids) if counts else None
        self.messages_read = 0
        self.broken: Break | None = None

    def _select(self, channels: list[ChannelInfo], topic: str | None) -> tuple[list[ChannelInfo], str]:
        listing = "\n".join(f"  {c.describe()}" for c in sorted(channels, key=lambda c: c.topic)) or "  (none)"
        if self._scan_break is not None:
            listing += f"\n(the file has no summary and breaks {self._scan_break.describe()})"
        if topic is not None:
            chosen = [c for c in channels if c.topic == topic]
            if not chosen:
                raise LogError(f"{self.path}: no channel on topic {topic!r}; channels in the log:\n{listing}")
            kinds = {channel_kind(c, explicit=True) for c in chosen}
            if None in kinds or len(kinds) != 1:
                raise LogError(
                    f"{self.path}: topic {topic!r} is not a supported joint-state channel "
                    f"({', '.join(c.describe() for c in chosen)}); cdprkit reads sensor_msgs/msg/JointState "
                    f"in CDR (ROS 2) or JSON"
                )
            return chosen, kinds.pop()
        supported = [c for c in channels if channel_kind(c)]
        topics = sorted({c.topic for c in supported})
        if not topics:
            raise LogError(
                f"{self.path}: no sensor_msgs/msg/JointState channel (CDR or JSON); channels in the log:\n{listing}"
            )
        if len(topics) > 1:
            raise LogError(
                f"{self.path}: several joint-state channels, choose one with --topic:\n"
                + "\n".join(f"  {c.describe()}" for c in sorted(supported, key=lambda c: c.topic))
            )
        chosen = [c for c in supported if c.topic == topics[0]]
        return chosen, channel_kind(chosen[0])

    # --- iteration ---------------------------------------------------------------------------
    def __iter__(self) -> Iterator[Sample]:
        from mcap.records import Channel, Schema

        ids = {c.id for c in self.channels}
        decode = self._decoder()
        names = self.geometry.cable_names
        m = len(names)
        index_of = {n: i for i, n in enumerate(names)}
        cache: dict[tuple, tuple] = {}  # message names -> (gather indices, problem)
        first = True
        schemas: dict[int, Schema] = {}
        reader = RecordReader(self.path)
        self.messages_read = 0
        for record in reader:
            if type(record) is not RawMessage:
                if isinstance(record, Schema):
                    schemas[record.id] = record
                elif isinstance(record, Channel) and record.id in ids:
                    decode.prepare(record, schemas.get(record.schema_id))
                continue
            if record.channel_id not in ids:
                continue
            self.messages_read += 1
            try:
                stamp, msg_names, position = decode(record)
            except Exception as exc:
                yield Sample(record.log_time, (0, 0), np.full(m, np.nan), f"cannot decode message: {exc}")
                continue
            key = tuple(msg_names)
            entry = cache.get(key)
            if entry is None:
                entry = cache[key] = _match(key, names, index_of)
                if first and entry[1] is not None:
                    raise LogError(
                        f"{self.path}: the cable names on {self.topic} do not match geometry "
                        f"{self.geometry.name!r}: {entry[1]} (geometry cables: {', '.join(names)})"
                    )
            first = False
            gather, problem = entry
            if len(position) != len(key):
                yield Sample(record.log_time, stamp, np.full(m, np.nan), f"{len(position)} positions for {len(key)} names")
                continue
            values = np.asarray(position, dtype=np.float64)
            lengths = values[gather] if gather is not None else _partial(values, key, index_of, m)
            if problem is None:
                problem = _value_problem(lengths, names)
            yield Sample(record.log_time, stamp, lengths, problem)
        self.broken = reader.broken
        if reader.broken is not None:
            raise LogError(
                f"{self.path}: the file breaks {reader.broken.describe()}; "
                f"{self.messages_read} messages on {self.topic} were read before it"
            )

    def _decoder(self) -> "_Decoder":
        return _Ros2Decoder() if self.kind == "ros2" else _JsonDecoder()


def read_cable_lengths(path, geometry: Geometry, topic: str | None = None) -> Iterator[Sample]:
    """Stream the samples of a log (see the module docstring); a generator."""
    yield from CableLengthLog(path, geometry, topic)


# --- helpers ---------------------------------------------------------------------------------

def _match(key: tuple, names: tuple[str, ...], index_of: dict[str, int]):
    """(indices gathering the geometry's order from the message's, problem or None)."""
    position = {}
    duplicates = []
    for i, n in enumerate(key):
        if n in position:
            duplicates.append(n)
        position.setdefault(n, i)
    missing = [n for n in names if n not in position]
    unknown = [n for n in key if n not in index_of]
    parts = []
    if missing:
        parts.append(f"missing cable(s) {', '.join(missing)}")
    if unknown:
        parts.append(f"unknown name(s) {', '.join(unknown)}")
    if duplicates:
        parts.append(f"duplicate name(s) {', '.join(duplicates)}")
    gather = None if missing else np.array([position[n] for n in names], dtype=np.intp)
    return gather, ("; ".join(parts) or None)


def _partial(values: np.ndarray, key: tuple, index_of: dict[str, int], m: int) -> np.ndarray:
    lengths = np.full(m, np.nan)
    for value, n in zip(values, key):
        i = index_of.get(n)
        if i is not None:
            lengths[i] = value
    return lengths


def _value_problem(lengths: np.ndarray, names: tuple[str, ...]) -> str | None:
    if np.all(lengths >= 0):  # False for NaN too
        return None
    bad = []
    for n, v in zip(names, lengths.tolist()):
        if not math.isfinite(v):
            bad.append(f"{n} = {v}")
        elif v < 0:
            bad.append(f"{n} = {v:g} < 0")
    if not bad:  # finite and >= 0 after all (cannot happen), keep going
        return None
    return "invalid cable length(s): " + ", ".join(bad)


class _Decoder:
    def prepare(self, channel, schema) -> None:
        pass


class _Ros2Decoder(_Decoder):
    """CDR JointState: a fast fixed-layout decoder, with mcap-ros2-support's general decoder
    (compiled once per schema) for anything the fast one declines."""

    def __init__(self):
        self._by_channel: dict[int, object] = {}
        self._fast: dict[int, JointStateDecoder] = {}

    def prepare(self, channel, schema) -> None:
        from mcap_ros2._dynamic import generate_dynamic

        if schema is None:
            raise LogError(f"channel {channel.topic!r} has no schema record before its messages")
        if channel.id in self._by_channel:
            return
        types = generate_dynamic(schema.name, schema.data.decode())
        self._by_channel[channel.id] = types[schema.name]
        self._fast[channel.id] = JointStateDecoder()

    def __call__(self, record: RawMessage):
        try:
            sec, nanosec, names, position = self._fast[record.channel_id].decode(record.data)
            return (sec, nanosec), names, position
        except ValueError:
            pass
        msg = self._by_channel[record.channel_id](record.data)
        stamp = msg.header.stamp
        return (stamp.sec, stamp.nanosec), msg.name, msg.position


class _JsonDecoder(_Decoder):
    def __call__(self, record: RawMessage):
        msg = json.loads(record.data)
        stamp = msg.get("header", {}).get("stamp", {})
        nanosec = stamp.get("nanosec", stamp.get("nsec", 0))
        names, position = msg["name"], msg["position"]
        if not isinstance(names, list) or not isinstance(position, list):
            raise ValueError("'name' and 'position' must be lists")
        position = [math.nan if v is None else v for v in position]
        return (int(stamp.get("sec", 0)), int(nanosec)), names, position
