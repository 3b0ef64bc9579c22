"""cdprkit's own MCAP writer and the batch write path, checked with the `mcap` library's readers.

`check_mcap` reads a file the ways other tools do (seeking reader through the summary, the
non-seeking stream reader) and checks the summary against the data itself: statistics, chunk
indexes (offsets, lengths, CRCs), message indexes (every entry points at its message), summary
offsets and the footer's CRC. `write_samples` is then checked in chunks against one call, and
its messages decoded by independent readers.
"""

import io
import json
import math
import struct
import zlib
from collections import Counter

import numpy as np
import pytest
from mcap.reader import NonSeekingReader, make_reader
from mcap.records import Chunk, Footer, MessageIndex, SummaryOffset
from mcap.stream_reader import StreamReader
from mcap.writer import Writer
from mcap_ros2.decoder import DecoderFactory

from cdprkit.io import PoseLogWriter
from cdprkit.io.cdr import PoseStampedEncoder, TFMessageEncoder
from cdprkit.io import schemas
from cdprkit.io.jsontext import float_texts, int_texts
from cdprkit.io.mcap_writer import McapWriter
from cdprkit.model.rotations import quaternion_from_rotation, rotation_xyz


def _decompress(compression, data, size):
    if compression == "zstd":
        import zstandard

        return zstandard.ZstdDecompressor().decompress(data, max_output_size=size)
    if compression == "lz4":
        import lz4.frame

        return lz4.frame.decompress(data)
    return data


def check_mcap(data: bytes):
    """Validate an MCAP file's structure with mcap's readers; returns its messages in file order
    as (topic, log_time, publish_time, data)."""
    reader = make_reader(io.BytesIO(data))
    summary = reader.get_summary()
    seeking = [(c.topic, m.log_time, m.publish_time, m.data) for _, c, m in reader.iter_messages(log_time_order=False)]
    stream = [(c.topic, m.log_time, m.publish_time, m.data)
              for _, c, m in NonSeekingReader(io.BytesIO(data), validate_crcs=True).iter_messages(log_time_order=False)]  # fmt: skip
    assert seeking == stream
    by_time = [m[1] for m in make_reader(io.BytesIO(data)).iter_messages(log_time_order=True)]
    assert len(by_time) == len(seeking)
    topic_of = {c.id: c.topic for c in summary.channels.values()}

    # Statistics: counts and times are those of the messages.
    stats = summary.statistics
    ids = {t: i for i, t in topic_of.items()}
    assert stats.message_count == len(seeking)
    assert stats.channel_message_counts == dict(Counter(ids[m[0]] for m in seeking))
    assert stats.channel_count == len(summary.channels) and stats.schema_count == len(summary.schemas)
    assert stats.chunk_count == len(summary.chunk_indexes)
    if seeking:
        assert (stats.message_start_time, stats.message_end_time) == (min(m[1] for m in seeking), max(m[1] for m in seeking))

    # Chunk indexes point at chunks; message indexes at every message of their chunk.
    indexed = []
    for index in summary.chunk_indexes:
        record = data[index.chunk_start_offset : index.chunk_start_offset + index.chunk_length]
        opcode, length = struct.unpack_from("<BQ", record)
        assert opcode == 0x06 and length + 9 == index.chunk_length
        chunk = next(StreamReader(io.BytesIO(record), skip_magic=True, emit_chunks=True).records)
        assert isinstance(chunk, Chunk) and chunk.compression == index.compression
        assert len(chunk.data) == index.compressed_size and chunk.uncompressed_size == index.uncompressed_size
        records = _decompress(chunk.compression, chunk.data, chunk.uncompressed_size)
        assert len(records) == chunk.uncompressed_size and zlib.crc32(records) == chunk.uncompressed_crc
        assert (index.message_start_time, index.message_end_time) == (chunk.message_start_time, chunk.message_end_time)
        messages_in_chunk = {}
        position = 0
        while position < len(records):
            opcode, length = struct.unpack_from("<BQ", records, position)
            if opcode == 0x05:
                channel, _seq, log_time = struct.unpack_from("<HIQ", records, position + 9)
                messages_in_chunk[position] = (channel, log_time)
                assert index.message_start_time <= log_time <= index.message_end_time
            position += 9 + length
        assert position == len(records)
        start = min(index.message_index_offsets.values())
        assert start == index.chunk_start_offset + index.chunk_length
        pointed = {}
        for channel, offset in index.message_index_offsets.items():
            message_index = next(StreamReader(io.BytesIO(data[offset:]), skip_magic=True).records)
            assert isinstance(message_index, MessageIndex) and message_index.channel_id == channel
            for log_time, at in message_index.records:
                assert messages_in_chunk[at] == (channel, log_time)
                pointed[at] = channel
        assert sorted(pointed) == sorted(messages_in_chunk)  # every message indexed, once
        end = max(index.message_index_offsets.values())
        last_length = struct.unpack_from("<Q", data, end + 1)[0] + 9
        assert end + last_length - start == index.message_index_length
        indexed += [topic_of[pointed[at]] for at in sorted(pointed)]
    assert indexed == [m[0] for m in seeking]

    # Summary offsets, footer and its CRC.
    records = list(StreamReader(io.BytesIO(data), emit_chunks=True).records)
    footer = records[-1]
    assert isinstance(footer, Footer) and data.endswith(b"\x89MCAP0\r\n")
    footer_at = len(data) - 8 - 29
    assert zlib.crc32(data[footer.summary_start : footer_at + 9 + 16]) == footer.summary_crc
    offsets = [r for r in records if isinstance(r, SummaryOffset)]
    assert {o.group_opcode for o in offsets} >= {0x03, 0x04, 0x0B} | ({0x08} if summary.chunk_indexes else set())
    for o in offsets:
        assert o.group_length == 0 or data[o.group_start] == o.group_opcode  # mcap's writer lists empty groups too
        assert footer.summary_start <= o.group_start <= o.group_start + o.group_length <= footer.summary_offset_start
    return seeking


@pytest.mark.parametrize("compression", ["zstd", "lz4", ""])
def test_batches_split_into_chunks_and_read_back_with_the_mcap_library(compression):
    out = io.BytesIO()
    w = McapWriter(out, profile="ros2", library="test", chunk_size=4000, compression=compression)
    schema = w.add_schema("s", "jsonschema", b"{}")
    a, b = w.add_channel("/a", "json", schema), w.add_channel("/b", "json", schema, {"k": "v"})
    w.add_messages([a, b], [5, 3], [b'{"first":1}', b'{"early":1}'])  # out of log-time order: indexed by time
    payloads = [json.dumps({"i": i, "pad": "x" * (i % 50)}).encode() for i in range(700)]
    channels = np.where(np.arange(700) % 3 == 0, a, b)
    w.add_messages(channels, 10 + np.arange(700), payloads)
    w.add_messages(b, [10**6], [b'{"last":1}'])
    w.add_messages([], [], [])
    w.finish()
    data = out.getvalue()
    messages = check_mcap(data)
    expected = [("/a", 5, b'{"first":1}'), ("/b", 3, b'{"early":1}')]
    expected += [("/a" if c == a else "/b", 10 + i, p) for i, (c, p) in enumerate(zip(channels, payloads))]
    expected.append(("/b", 10**6, b'{"last":1}'))
    assert [(t, lt, d) for t, lt, _pt, d in messages] == expected
    assert all(lt == pt for _t, lt, pt, _d in messages)
    with io.BytesIO(data) as f:
        reader = make_reader(f)
        assert reader.get_header().profile == "ros2" and reader.get_header().library == "test"
        summary = reader.get_summary()
    assert summary.channels[b].metadata == {"k": "v"}
    assert len(summary.chunk_indexes) > 5  # the batch was split: no chunk much over chunk_size
    assert all(i.uncompressed_size <= 4000 + 31 + 60 for i in summary.chunk_indexes)


def test_a_file_without_messages_still_lists_its_channels():
    out = io.BytesIO()
    w = McapWriter(out)
    w.add_channel("/a", "json", w.add_schema("s", "jsonschema", b"{}"))
    w.finish()
    assert check_mcap(out.getvalue()) == []
    with io.BytesIO(out.getvalue()) as f:
        assert [c.topic for c in make_reader(f).get_summary().channels.values()] == ["/a"]


def test_bad_batches_are_refused():
    w = McapWriter(io.BytesIO())
    with pytest.raises(ValueError, match="log_times of shape"):
        w.add_messages([1, 1], [1], [b"a", b"b"])
    with pytest.raises(ValueError, match=">= 0"):
        w.add_messages([1], [-1], [b"a"])
    with pytest.raises(ValueError, match="unsupported compression"):
        McapWriter(io.BytesIO(), compression="gzip")


# --- the pieces of write_samples ------------------------------------------------------------------

def test_float_texts_are_json_numbers_that_read_back_exactly():
    rng = np.random.default_rng(3)
    bits = rng.integers(0, 2**63, 20_000, dtype=np.int64).view(np.float64)
    values = np.concatenate([bits, rng.uniform(-1, 1, 1000) * 10.0 ** rng.integers(-12, 20, 1000),
                             [0.0, -0.0, 1e-5, 1e16, 5e-324, np.nan, np.inf, -np.inf]])  # fmt: skip
    texts = float_texts(values)
    back = json.loads(b"[" + b",".join(texts) + b"]")
    finite = np.isfinite(values)
    assert np.array_equal(np.array(back, dtype=float)[finite], values[finite])  # shortest round-trip digits
    assert all(back[i] is None for i in np.flatnonzero(~finite))  # JSON has no NaN: null
    grid = values[:21_000].reshape(-1, 7)[:, ::2]  # a strided view: read in C order
    assert float_texts(grid) == [texts[i] for i in np.arange(21_000).reshape(-1, 7)[:, ::2].ravel()]
    assert float_texts(values[:0]) == [] and float_texts([7.5]) == [b"7.5"]
    assert int_texts(np.array([[0, -3], [2**40, 7]])) == [b"0", b"-3", b"1099511627776", b"7"]


def test_batch_cdr_encoding_is_the_per_message_encoding():
    rng = np.random.default_rng(5)
    n = 50
    secs, nanosecs = rng.integers(-(2**31), 2**31, n), rng.integers(0, 2**32, n)
    values = rng.standard_normal((n, 7))
    for encoder in (PoseStampedEncoder(""), PoseStampedEncoder("world"), TFMessageEncoder("odom_1", "p")):
        expected = [encoder.encode(int(s), int(ns), *v) for s, ns, v in zip(secs, nanosecs, values.tolist())]
        assert encoder.encode_many(secs, nanosecs, values) == expected
        assert encoder.encode_many(secs[:0], nanosecs[:0], values[:0]) == []
        with pytest.raises(ValueError, match="out of range"):
            encoder.encode_many([2**31], [0], values[:1])  # numpy would wrap it silently


# --- write_samples -------------------------------------------------------------------------------

def sample_chunk(n, seed, geometry):
    """Arrays for n samples: some without a pose, FkStatus columns with NaN and defaults."""
    rng = np.random.default_rng(seed)
    log_times = 1_000_000 + np.arange(n) * 1000
    stamps = np.stack([np.full(n, 7), np.arange(n) * 1000], axis=1)
    rotations = rotation_xyz(rng.uniform(-0.5, 0.5, (n, 3)))
    positions = rng.uniform(-1, 1, (n, 3))
    no_pose = rng.random(n) < 0.2
    positions[no_pose] = np.nan
    quaternions = quaternion_from_rotation(rotations)
    invalid = no_pose & (rng.random(n) < 0.5)
    residual = rng.uniform(0, 1e-6, n)
    residual[rng.random(n) < 0.2] = np.nan
    status = {
        "status": np.where(invalid, "invalid_input", np.where(no_pose, "none", "unique")).astype(object),
        "message": np.where(invalid, "missing cable(s) cable_3 \u00e9 \"quoted\"", "").astype(object),
        "method": "certified",
        "boxes": np.where(invalid, -1, rng.integers(1, 9, n)),
        "solve_time_us": np.where(invalid, np.nan, rng.uniform(1, 500, n)),
        "max_cable_residual": residual,
        "position_min": positions - 1e-3,
        "position_max": positions + 2e-3,
        "cable_residuals": rng.uniform(0, 1e-6, (n, geometry.num_cables)),
        "certified": ~no_pose,
        "has_pose": ~no_pose,
        "worst_cable": np.where(no_pose, "", geometry.cable_names[0]).astype(object),
    }
    return log_times, stamps, positions, quaternions, rotations, status


@pytest.mark.parametrize("format", ["ros2", "foxglove"])
def test_write_samples_in_chunks_writes_what_one_call_writes(tmp_path, ipanema3, format):
    n, chunk = 260, 100
    log_times, stamps, positions, quaternions, rotations, status = sample_chunk(n, 6, ipanema3)
    batch, whole = tmp_path / "batch.mcap", tmp_path / "whole.mcap"
    with PoseLogWriter(batch, ipanema3, format=format) as out:
        for a in range(0, n, chunk):
            b = a + chunk
            out.write_samples(log_times[a:b], stamps[a:b], positions[a:b], quaternions[a:b], rotations[a:b],
                              {key: v if isinstance(v, str) else v[a:b] for key, v in status.items()})  # fmt: skip
        out.write_samples(log_times[:0], stamps[:0], positions[:0], quaternions[:0], rotations[:0], {})
    assert out.poses == int(np.isfinite(positions[:, 0]).sum()) and out.statuses == n
    with PoseLogWriter(whole, ipanema3, format=format) as out:
        out.write_samples(log_times, stamps, positions, quaternions, rotations, status)
    got, want = check_mcap(batch.read_bytes()), check_mcap(whole.read_bytes())
    assert len(got) == len(want) == n + (2 if format == "ros2" else 3) * out.poses
    assert got == want
    # The same messages written by mcap's own writer read back the same, summary included.
    reference = io.BytesIO()
    with open(batch, "rb") as f:
        summary = make_reader(f).get_summary()
    writer = Writer(reference)
    writer.start(profile="ros2" if format == "ros2" else "", library="mcap")
    ids = {}
    for channel in summary.channels.values():
        schema = summary.schemas[channel.schema_id]
        ids[channel.topic] = writer.register_channel(channel.topic, channel.message_encoding,
                                                     writer.register_schema(schema.name, schema.encoding, schema.data))  # fmt: skip
    for topic, log_time, publish_time, data in want:
        writer.add_message(ids[topic], log_time, data, publish_time)
    writer.finish()
    assert check_mcap(reference.getvalue()) == got
    reference_summary = make_reader(io.BytesIO(reference.getvalue())).get_summary()
    for key in ("message_count", "channel_message_counts", "message_start_time", "message_end_time", "channel_count"):
        assert getattr(reference_summary.statistics, key) == getattr(summary.statistics, key)
    # and what they hold, decoded independently
    topics = Counter(m[0] for m in got)
    assert topics["/cdpr/fk_status"] == n and topics["/cdpr/platform_pose"] == out.poses == topics["/tf"]
    factory = DecoderFactory()
    with open(batch, "rb") as f:
        reader = make_reader(f)
        decoded = [(c.topic, json.loads(m.data) if format == "foxglove" else factory.decoder_for("cdr", s)(m.data))
                   for s, c, m in reader.iter_messages(log_time_order=False)]  # fmt: skip
    statuses = [v for t, v in decoded if t == "/cdpr/fk_status"]
    field = (lambda v, k: v[k]) if format == "foxglove" else getattr
    for i, v in enumerate(statuses):
        for name, kind in schemas.FK_STATUS_FIELDS:
            expected = status.get(name, schemas.FK_STATUS_DEFAULTS[kind])
            expected = expected if isinstance(expected, str) or np.ndim(expected) == 0 else expected[i]
            value = field(v, name)
            if kind.startswith("f8"):
                value = np.array(value, dtype=float)  # JSON null: NaN
                np.testing.assert_array_equal(value, np.broadcast_to(np.asarray(expected, dtype=float), value.shape))
            else:
                assert value == expected, (i, name)
    poses = [v for t, v in decoded if t == "/cdpr/platform_pose"]
    rows = np.flatnonzero(np.isfinite(positions[:, 0]))
    for msg, i in zip(poses, rows):
        if format == "ros2":
            p, q = msg.pose.position, msg.pose.orientation
            assert [p.x, p.y, p.z, q.x, q.y, q.z, q.w] == [*positions[i], *quaternions[i]]
            assert (msg.header.stamp.sec, msg.header.stamp.nanosec) == tuple(stamps[i])
        else:
            p, q = msg["pose"]["position"], msg["pose"]["orientation"]
            assert [p["x"], p["y"], p["z"], q["x"], q["y"], q["z"], q["w"]] == [*positions[i], *quaternions[i]]


def test_write_samples_refuses_unknown_status_fields(tmp_path, ipanema3):
    log_times, stamps, positions, quaternions, rotations, _ = sample_chunk(5, 7, ipanema3)
    with PoseLogWriter(tmp_path / "a.mcap", ipanema3) as out:
        with pytest.raises(ValueError, match="unknown FkStatus field.*statis"):
            out.write_samples(log_times, stamps, positions, quaternions, rotations, {"statis": ["x"] * 5})


def test_write_samples_derives_what_it_is_not_given_and_refuses_bad_poses(tmp_path, ipanema3):
    log_times, stamps, positions, quaternions, rotations, _ = sample_chunk(20, 7, ipanema3)
    a, b = tmp_path / "a.mcap", tmp_path / "b.mcap"
    with PoseLogWriter(a, ipanema3, format="foxglove") as out:
        out.write_samples(log_times, stamps, positions, quaternions=quaternions)  # rotations from them
        with pytest.raises(ValueError, match="quaternions or rotations"):
            out.write_samples(log_times, stamps, positions)
        bad = quaternions.copy()
        bad[np.flatnonzero(np.isfinite(positions[:, 0]))[3]] = np.nan
        with pytest.raises(ValueError, match="not finite"):
            out.write_samples(log_times, stamps, positions, bad, rotations)
        with pytest.raises(ValueError, match="stamp out of range"):
            out.write_samples(log_times, stamps + 2**32, positions, quaternions, rotations)
    with PoseLogWriter(b, ipanema3, format="foxglove") as out:
        out.write_samples(log_times, stamps, positions, rotations=rotations)  # quaternions from them
    assert out.statuses == 0
    scenes = [[json.loads(m[3]) for m in check_mcap(p.read_bytes()) if m[0] == "/cdpr/scene"] for p in (a, b)]
    assert len(scenes[0]) == len(scenes[1]) == out.poses > 0
    for x, y in zip(*scenes):
        points = [np.array([[p["x"], p["y"], p["z"]] for p in s["entities"][0]["lines"][0]["points"]]) for s in (x, y)]
        np.testing.assert_allclose(points[0], points[1], atol=1e-12)
