"""Cable lengths from MCAP logs: ROS 2 (CDR) `sensor_msgs/msg/JointState` or JSON equivalents.

`read_cable_lengths(path, geometry, topic=None)` yields one `Sample` per message, streaming (one
chunk in memory at a time). Log-wide problems raise `LogError` before the first sample: no
supported channel, several without `topic`, or cable names on the first message that do not match
the geometry's. Per-sample problems (NaN, negative, a cable missing from one message, an
undecodable message) come back in `Sample.problem` and reading goes on. A damaged file (corrupt
bytes, a truncated end) or a missing split of a rosbag2 folder loses only what is damaged: every
readable message is yielded, then `LogError` lists each damaged byte range and how many samples
were read and lost.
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

from mcap.reader import SeekingReader
from mcap.records import Channel, Schema
from mcap_ros2.decoder import DecoderFactory

from ..errors import LogError
from ..model.geometry import Geometry
from .bag import is_bag, read_metadata
from .cdr import JointStateDecoder
from .mcap_spec import MAGIC
from .records import Damage, MessageRun, RawMessage, RecordReader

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


class _FileIndex(NamedTuple):
    """What the summary section of one MCAP file says, or what a scan of its data section found."""

    channels: list[ChannelInfo]
    counts: dict[int, int] | None  # channel id -> messages (None without a summary)
    chunk_offsets: tuple[int, ...]
    damage: tuple[Damage, ...]  # a scan's damage (empty with a summary)


def _index(path: str) -> _FileIndex:
    """Channels from the summary section, or from scanning the data section without one."""
    try:
        with open(path, "rb") as f:
            summary = SeekingReader(f).get_summary()
    except Exception:  # any damage there: scan the data section
        summary = None
    if summary is not None and summary.channels:
        channels = []
        for channel in summary.channels.values():
            schema = summary.schemas.get(channel.schema_id)
            channels.append(ChannelInfo(channel.id, channel.topic, channel.message_encoding, schema.name if schema else "",
                                        schema.encoding if schema else ""))  # fmt: skip
        counts = dict(summary.statistics.channel_message_counts) if summary.statistics else None
        offsets = tuple(c.chunk_start_offset for c in summary.chunk_indexes)
        return _FileIndex(channels, counts, offsets, ())
    schemas: dict[int, Schema] = {}
    found: dict[int, ChannelInfo] = {}
    reader = RecordReader(path, validate_crcs=False)
    for record in reader:
        if isinstance(record, Schema):
            schemas[record.id] = record
        elif isinstance(record, Channel) and record.id not in found:
            schema = schemas.get(record.schema_id)
            found[record.id] = ChannelInfo(record.id, record.topic, record.message_encoding, getattr(schema, "name", ""),
                                           getattr(schema, "encoding", ""))  # fmt: skip
    return _FileIndex(list(found.values()), None, (), tuple(reader.damage))


class FileDamage(NamedTuple):
    """Damage in one file of a log: `damage` lists the skipped byte ranges (empty for a missing or
    unreadable file, which `reason` describes); `lost`: the samples of the chosen topic lost
    there, None where the file does not say."""

    path: str
    damage: tuple[Damage, ...]
    lost: int | None
    reason: str = ""

    def describe(self) -> str:
        parts = [self.reason] if self.reason else []
        parts += [d.describe() for d in self.damage]
        lost = "" if self.lost is None else f" ({self.lost} samples lost)"
        return f"{self.path}: " + "; ".join(parts) + lost


class CableLengthLog:
    """An opened log: the chosen channel is known (and checked) before iteration starts.

    `path`: one MCAP file, or a rosbag2 folder (metadata.yaml and the MCAP files it lists, read in
    order as one log). `topic`, `kind` ('ros2' or 'json'), `message_count` (from the summaries or
    metadata.yaml, None when unknown, e.g. a truncated file) and, during and after iteration,
    `messages_read` and `damage` (a `FileDamage` per damaged or missing file). Iteration yields
    every readable sample, then raises LogError listing the damage, if any.
    """

    def __init__(self, path, geometry: Geometry, topic: str | None = None):
        self.path = os.fspath(path)
        self.geometry = geometry
        self.bag = read_metadata(self.path) if is_bag(self.path) else None
        files = self.bag.files if self.bag else (self.path,)
        if self.bag is None and not os.path.isfile(self.path):
            raise LogError(f"{self.path}: no such file")
        self._indexes: dict[str, _FileIndex] = {}
        self._problems: dict[str, str] = {}  # file -> why it cannot be read at all
        for file in files:
            problem = _unreadable(file)
            if problem:
                self._problems[file] = problem
            else:
                self._indexes[file] = _index(file)
        if not self._indexes:
            raise LogError("; ".join(f"{f}: {p}" for f, p in self._problems.items()))
        self.files = files
        first = next(iter(self._indexes))
        self._scan_damage = self._indexes[first].damage
        chosen, self.kind = self._select(self._indexes[first].channels, topic, first)
        self.channels = chosen
        self.topic = chosen[0].topic
        self.has_summary = all(i.counts is not None for i in self._indexes.values()) and not self._problems
        self.message_count = self._count()
        self.messages_read = 0
        self.damage: list[FileDamage] = []

    def _count(self) -> int | None:
        if self.bag is not None and self.topic in self.bag.counts:
            return self.bag.counts[self.topic]
        if not self.has_summary:
            return None
        return sum(self._file_count(file) or 0 for file in self.files)

    def _file_count(self, file: str) -> int | None:
        index = self._indexes[file]
        if index.counts is None:
            return None
        return sum(index.counts.get(c.id, 0) for c in self._matching(index.channels))

    def _matching(self, channels: list[ChannelInfo]) -> list[ChannelInfo]:
        return [c for c in channels if c.topic == self.topic and channel_kind(c, explicit=True) == self.kind]

    def _select(self, channels: list[ChannelInfo], topic: str | None, path: str) -> tuple[list[ChannelInfo], str]:
        listing = "\n".join(f"  {c.describe()}" for c in sorted(channels, key=lambda c: c.topic)) or "  (none)"
        for damage in self._scan_damage[:1]:
            listing += f"\n(the file has no summary and breaks at {damage.describe()})"
        if topic is not None:
            chosen = [c for c in channels if c.topic == topic]
            if not chosen:
                raise LogError(f"{path}: no channel on topic {topic!r}; channels in the log:\n{listing}")
            kinds = {channel_kind(c, explicit=True) for c in chosen}
            if None in kinds or len(kinds) != 1:
                raise LogError(
                    f"{path}: topic {topic!r} is not a supported joint-state channel "
                    f"({', '.join(c.describe() for c in chosen)}); cdprkit reads sensor_msgs/msg/JointState "
                    f"in CDR (ROS 2) or JSON"
                )
            return chosen, kinds.pop()
        supported = [c for c in channels if channel_kind(c)]
        topics = sorted({c.topic for c in supported})
        if not topics:
            raise LogError(f"{path}: no sensor_msgs/msg/JointState channel (CDR or JSON); channels in the log:\n{listing}")
        if len(topics) > 1:
            raise LogError(
                f"{path}: several joint-state channels, choose one with --topic:\n"
                + "\n".join(f"  {c.describe()}" for c in sorted(supported, key=lambda c: c.topic))
            )
        chosen = [c for c in supported if c.topic == topics[0]]
        return chosen, channel_kind(chosen[0])

    # --- iteration ---------------------------------------------------------------------------
    def __iter__(self) -> Iterator[Sample]:
        samples = _Samples(self)
        self.messages_read = 0
        self.damage = []
        for file in self.files:
            if file in self._problems:
                self.damage.append(FileDamage(file, (), None, self._problems[file]))
                continue
            before = self.messages_read
            index = self._indexes[file]
            mine = self._matching(index.channels)
            if not mine:
                self.damage.append(FileDamage(file, (), None, f"no channel {self.topic} ({self.kind}) in this file"))
                continue
            yield from samples.file(file, mine, index.chunk_offsets)
            reader = samples.reader
            if reader.damage:
                count = self._file_count(file)
                ids = {c.id for c in mine}
                if count is not None:
                    lost = count - (self.messages_read - before)
                elif all(d.counted or d.end == d.start for d in reader.damage):
                    lost = sum(n for d in reader.damage for c, n in d.lost.items() if c in ids)
                else:
                    lost = None
                self.damage.append(FileDamage(file, tuple(reader.damage), lost))
        if self.damage:
            listing = "\n  ".join(d.describe() for d in self.damage)
            known = [d.lost for d in self.damage if d.lost is not None]
            lost = f", {sum(known)} lost" if len(known) == len(self.damage) else ""
            raise LogError(
                f"{self.path}: damaged:\n  {listing}\n{self.messages_read} messages on {self.topic} were read{lost}"
            )

    @property
    def damaged(self) -> bool:
        return bool(self.damage)


def _unreadable(file: str) -> str:
    """Why `file` cannot be opened as an MCAP file ('' when it can)."""
    if not os.path.exists(file):
        return "missing"
    if not os.path.isfile(file):
        return "not a file"
    try:
        with open(file, "rb") as f:
            if f.read(8) != MAGIC:
                return "not an MCAP file (bad magic bytes)"
    except OSError as exc:
        return f"cannot be read: {exc.strerror}"
    return ""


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

    def __init__(self, log: CableLengthLog):
        self.log = log
        self.names = log.geometry.cable_names
        self.m = len(self.names)
        self.index_of = {n: i for i, n in enumerate(self.names)}
        self.cache: dict[tuple, tuple] = {}  # message names -> (gather indices, problem)
        self.first = True  # the first decodable message of the log (not of each file) decides the names
        self.reader: RecordReader | None = None

    def file(self, path: str, channels: list[ChannelInfo], chunk_offsets) -> Iterator[Sample]:
        """The samples of one MCAP file of the log, from its `channels` (ids are per file)."""
        ids = {c.id for c in channels}
        id_array = np.array(sorted(ids), dtype=np.uint16)
        self.decode = _Ros2Decoder() if self.log.kind == "ros2" else _JsonDecoder()
        schemas: dict[int, Schema] = {}
        self.reader = RecordReader(path, chunk_offsets=chunk_offsets)
        for record in self.reader:
            if type(record) is MessageRun:
                index = np.flatnonzero(np.isin(record.channels, id_array))
                if len(index):
                    yield from self.run(record, index)
            elif isinstance(record, Schema):
                schemas[record.id] = record
            elif isinstance(record, Channel) and record.id in ids:
                self.decode.prepare(record, schemas.get(record.schema_id))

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
        self._factory = DecoderFactory()  # mcap-ros2-support's public decoder, compiled once per schema
        self._by_channel: dict[int, object] = {}
        self._fast: dict[int, JointStateDecoder] = {}

    def prepare(self, channel, schema) -> None:
        if schema is None:
            raise LogError(f"channel {channel.topic!r} has no schema record before its messages")
        if channel.id in self._by_channel:
            return
        self._by_channel[channel.id] = self._factory.decoder_for(channel.message_encoding, schema)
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
