"""cdprkit's own MCAP writer, checked with the `mcap` library's readers.

`check_mcap` reads a file the ways other tools do (seeking reader through the summary, the
non-seeking stream reader) and checks the summary against the data itself: statistics, chunk
indexes (offsets, lengths, CRCs), message indexes (every entry points at its message), summary
offsets and the footer's CRC.
"""

import io
import json
import struct
import zlib
from collections import Counter

import numpy as np
import pytest
from mcap.reader import NonSeekingReader, make_reader
from mcap.records import Chunk, Footer, MessageIndex, SummaryOffset
from mcap.stream_reader import StreamReader

from cdprkit.logs.mcap_writer import McapWriter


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
        assert data[o.group_start] == o.group_opcode
        assert footer.summary_start <= o.group_start < o.group_start + o.group_length <= footer.summary_offset_start
    return seeking


@pytest.mark.parametrize("compression", ["zstd", "lz4", ""])
def test_batches_split_into_chunks_and_read_back_with_the_mcap_library(compression):
    out = io.BytesIO()
    w = McapWriter(out, profile="ros2", library="test", chunk_size=4000, compression=compression)
    schema = w.add_schema("s", "jsonschema", b"{}")
    a, b = w.add_channel("/a", "json", schema), w.add_channel("/b", "json", schema, {"k": "v"})
    w.add_message(a, 5, b'{"first":1}')
    w.add_message(b, 3, b'{"early":1}')  # out of log-time order within a chunk: indexed by its time
    payloads = [json.dumps({"i": i, "pad": "x" * (i % 50)}).encode() for i in range(700)]
    channels = np.where(np.arange(700) % 3 == 0, a, b)
    w.add_messages(channels, 10 + np.arange(700), payloads)
    w.add_message(b, 10**6, b'{"last":1}')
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
