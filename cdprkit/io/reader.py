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

try:
    import orjson
except ImportError:  # optional: json alone reads the same, slower
    orjson = None

from ..errors import LogError
from ..model.geometry import Geometry
from .cdr import JointStateDecoder
from .records import Break, MessageRun, RawMessage, RecordReader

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
        id_array = np.array(sorted(ids), dtype=np.uint16)
        decode = self._decoder()
        samples = _Samples(self, decode)
        schemas: dict[int, Schema] = {}
        reader = RecordReader(self.path, runs=True)
        self.messages_read = 0
        for record in reader:
            if type(record) is MessageRun:
                index = np.flatnonzero(np.isin(record.channels, id_array))
                if len(index):
                    yield from samples.run(record, index)
            elif isinstance(record, Schema):
                schemas[record.id] = record
            elif isinstance(record, Channel) and record.id in ids:
                decode.prepare(record, schemas.get(record.schema_id))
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
        parts.append(f"unknown name(s) {', '.join(map(str, unknown))}")  # a JSON name may be a number
    if duplicates:
        parts.append(f"duplicate name(s) {', '.join(map(str, duplicates))}")
    gather = None if missing else np.array([position[n] for n in names], dtype=np.intp)
    return gather, ("; ".join(parts) or None)


def _partial(values: np.ndarray, key: tuple, index_of: dict[str, int], m: int) -> np.ndarray:
    lengths = np.full(m, np.nan)
    for value, n in zip(values, key):
        i = index_of.get(n)
        if i is not None:
            lengths[i] = value
    return lengths


def _usable(lengths: np.ndarray) -> np.ndarray:
    """Per row (or for one vector): every length finite and >= 0 (NaN compares False)."""
    return np.all((lengths >= 0) & (lengths < np.inf), axis=-1)


def _value_problem(lengths: np.ndarray, names: tuple[str, ...]) -> str | None:
    if _usable(lengths):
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


class _Samples:
    """Messages of the chosen channel -> `Sample`s, for `CableLengthLog.__iter__`.

    `one` handles any message (the per-message path, and the reference). `run` handles a run of
    messages at once where it can: after the first decodable message (which decides the names
    for the whole log), the decoder's `decode_run` picks the messages of the run it can take
    together (ROS 2: the layout of the last message decoded, i.e. the same names and frame_id,
    gathered with numpy; JSON: the run's first names, parsed one by one as `one` does), their
    name matching and value checks are done once for all, and the rest go through `one`, which
    reports what is wrong with them. Samples come out in file order either way.
    """

    MIN_RUN = 8  # fewer messages: numpy's per-call overhead costs more than it saves

    def __init__(self, log: CableLengthLog, decode: "_Decoder"):
        self.log, self.decode = log, decode
        self.names = log.geometry.cable_names
        self.m = len(self.names)
        self.index_of = {n: i for i, n in enumerate(self.names)}
        self.cache: dict[tuple, tuple] = {}  # message names -> (gather indices, problem)
        self.first = True

    def entry(self, key: tuple):
        entry = self.cache.get(key)
        if entry is None:
            entry = self.cache[key] = _match(key, self.names, self.index_of)
            if self.first and entry[1] is not None:
                log = self.log
                raise LogError(
                    f"{log.path}: the cable names on {log.topic} do not match geometry "
                    f"{log.geometry.name!r}: {entry[1]} (geometry cables: {', '.join(self.names)})"
                )
        self.first = False
        return entry

    def one(self, record: RawMessage) -> Sample:
        self.log.messages_read += 1
        m = self.m
        try:
            stamp, msg_names, position = self.decode(record)
        except Exception as exc:
            return Sample(record.log_time, (0, 0), np.full(m, np.nan), f"cannot decode message: {exc}")
        key = tuple(msg_names)
        gather, problem = self.entry(key)
        if len(position) != len(key):
            return Sample(record.log_time, stamp, np.full(m, np.nan), f"{len(position)} positions for {len(key)} names")
        values = np.asarray(position, dtype=np.float64)
        lengths = values[gather] if gather is not None else _partial(values, key, self.index_of, m)
        if problem is None:
            problem = _value_problem(lengths, self.names)
        return Sample(record.log_time, stamp, lengths, problem)

    def run(self, run: MessageRun, index: np.ndarray) -> Iterator[Sample]:
        i = 0
        while self.first and i < len(index):  # the names are not settled yet
            yield self.one(run.message(index[i]))
            i += 1
        index = index[i:]
        batch = self.decode.decode_run(run, index) if len(index) >= self.MIN_RUN else None
        if batch is None:
            for j in index.tolist():
                yield self.one(run.message(j))
            return
        ok, stamps, positions, names = batch  # positions: rows of the `ok` messages only
        key = tuple(names)
        gather, problem = self.entry(key)
        if gather is not None:
            lengths = positions if np.array_equal(gather, np.arange(len(key))) else positions[:, gather]
        else:
            lengths = np.array([_partial(row, key, self.index_of, self.m) for row in positions]).reshape(-1, self.m)
        problems = [problem] * len(lengths)
        if problem is None:
            for r in np.flatnonzero(~_usable(lengths)).tolist():
                problems[r] = _value_problem(lengths[r], self.names)
        log_times = run.log_times[index].tolist()
        k = 0  # next row of the batch
        log = self.log
        if ok.all():  # the common case, without the per-message branch and indexing
            for sample in map(Sample, log_times, stamps, lengths, problems):
                log.messages_read += 1
                yield sample
            return
        for j, good in enumerate(ok.tolist()):
            if good:
                log.messages_read += 1
                yield Sample(log_times[j], stamps[k], lengths[k], problems[k])
                k += 1
            else:
                yield self.one(run.message(index[j]))


class _Decoder:
    def prepare(self, channel, schema) -> None:
        pass

    def decode_run(self, run: MessageRun, index: np.ndarray):
        """(ok mask, stamps of the ok messages, their positions (K, n), their names), or None."""
        return None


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

    def decode_run(self, run: MessageRun, index: np.ndarray):
        """The messages `index` of `run` that have the layout the channel's fast decoder saw last,
        decoded at once: their bytes up to the end of `position` are gathered into one (K, W)
        array, the layout is checked by comparing bytes, stamps and positions are views of it."""
        channels = run.channels[index]
        fast = self._fast.get(int(channels[0]))
        if fast is None or not fast._prefix or np.any(channels != channels[0]):
            return None
        prefix = np.frombuffer(fast._prefix, dtype=np.uint8)
        p, n = len(prefix), len(fast._names)
        if fast._positions.size != 8 * n:  # as many positions as names, else the slow path says so
            return None
        width = 12 + p + 8 * n  # encapsulation, stamp, prefix, position
        starts, sizes = run.starts[index], run.sizes[index]
        ok = sizes >= width
        buffer = np.frombuffer(run.buffer, dtype=np.uint8)
        steps = np.diff(starts)
        if ok.all() and len(steps) and np.all(steps == steps[0]):
            # evenly spaced (the same records repeating): a strided view, no copy
            rows = np.lib.stride_tricks.as_strided(buffer[starts[0] :], shape=(len(starts), width), strides=(int(steps[0]), 1),
                                                   writeable=False)  # fmt: skip
        else:
            rows = buffer[starts[ok][:, None] + np.arange(width)]
        same = (rows[:, 0] == 0) & (rows[:, 1] == 1) & np.all(rows[:, 12 : 12 + p] == prefix, axis=1)
        ok[ok] = same  # little-endian CDR with the same frame_id and names
        rows = rows[same]
        secs = rows[:, 4:8].copy().view("<i4")[:, 0].tolist()
        nanosecs = rows[:, 8:12].copy().view("<u4")[:, 0].tolist()
        positions = rows[:, 12 + p :].copy().view("<f8")
        return ok, list(zip(secs, nanosecs)), positions, fast._names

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
    def decode_run(self, run: MessageRun, index: np.ndarray):
        """Each message parsed as `__call__` does; those with the first one's names and as many
        positions as names are then converted to one array (the others take the slow path,
        which says what is wrong with them)."""
        buffer, fields = run.buffer, self._fields
        datas = [buffer[start : start + size] for start, size in zip(run.starts[index].tolist(), run.sizes[index].tolist())]
        ok = np.zeros(len(index), dtype=bool)
        stamps, positions, names = [], [], None
        for j, msg in enumerate(map(_loads_or_none, datas)):
            try:
                stamp, msg_names, position = fields(msg, datas[j], False)
            except Exception:
                continue
            if names is None:
                names = msg_names
            if msg_names != names or len(position) != len(names):
                continue
            ok[j] = True
            stamps.append(stamp)
            positions.append(position)
        if names is None or not all(type(n) is str for n in names):  # the names checked once, for all
            return None
        try:  # None (JSON null) becomes NaN here, as in _parse
            values = np.array(positions, dtype=np.float64).reshape(len(positions), len(names))
        except (TypeError, ValueError):  # a non-number somewhere: message by message
            return None
        return ok, stamps, values, names

    def __call__(self, record: RawMessage):
        return self._parse(record.data)

    @classmethod
    def _parse(cls, data: bytes):
        stamp, names, position = cls._fields(_loads(data), data)
        return stamp, names, [math.nan if v is None else v for v in position]

    @staticmethod
    def _fields(msg, data: bytes, check_names: bool = True):
        """(stamp, names, position) of a parsed message (position may hold None); check_names=False
        leaves checking that the names are strings to the caller."""
        stamp = msg.get("header", {}).get("stamp", {})
        sec, nanosec = stamp.get("sec", 0), stamp.get("nanosec", stamp.get("nsec", 0))
        names, position = msg["name"], msg["position"]
        if not isinstance(names, list) or not isinstance(position, list):
            raise ValueError("'name' and 'position' must be lists")
        if type(sec) is not int or type(nanosec) is not int or (check_names and not all(type(n) is str for n in names)):
            # orjson reads integers past 64 bits as floats, json as ints: let json say what these are
            msg = json.loads(data)
            stamp = msg.get("header", {}).get("stamp", {})
            sec, nanosec = stamp.get("sec", 0), stamp.get("nanosec", stamp.get("nsec", 0))
            names = msg["name"]
        return (int(sec), int(nanosec)), names, position


def _loads(data: bytes):
    """`json.loads(data)`: through orjson (~3x faster, the same values, floats included), and
    json itself wherever orjson refuses (NaN, 1e400, other encodings, ...) and for its errors."""
    if orjson is not None:
        try:
            return orjson.loads(data)
        except Exception:
            pass
    return json.loads(data)


def _loads_or_none(data: bytes):
    try:
        return _loads(data)
    except Exception:
        return None
