"""MCAP constants (https://mcap.dev/spec), the one definition for cdprkit's reader and writer."""

from __future__ import annotations

import struct

import numpy as np

MAGIC = b"\x89MCAP0\r\n"
OP_HEADER, OP_FOOTER, OP_SCHEMA, OP_CHANNEL, OP_MESSAGE, OP_CHUNK = 0x01, 0x02, 0x03, 0x04, 0x05, 0x06
OP_MESSAGE_INDEX, OP_CHUNK_INDEX, OP_STATISTICS, OP_SUMMARY_OFFSET, OP_DATA_END = 0x07, 0x08, 0x0B, 0x0E, 0x0F
OPCODE_NAMES = {
    0x01: "Header", 0x02: "Footer", 0x03: "Schema", 0x04: "Channel", 0x05: "Message", 0x06: "Chunk",
    0x07: "MessageIndex", 0x08: "ChunkIndex", 0x09: "Attachment", 0x0A: "AttachmentIndex", 0x0B: "Statistics",
    0x0C: "Metadata", 0x0D: "MetadataIndex", 0x0E: "SummaryOffset", 0x0F: "DataEnd",
}  # fmt: skip
COMPRESSIONS = ("zstd", "lz4", "")

RECORD_HEAD = struct.Struct("<BQ")  # opcode, record length
CHUNK_HEAD = struct.Struct("<QQQI")  # message start/end time, uncompressed size, uncompressed crc
# A Message record up to its data: opcode, record length, channel id, sequence, log and publish time.
MESSAGE_HEAD = np.dtype([("op", "u1"), ("length", "<u8"), ("channel", "<u2"), ("sequence", "<u4"),
                         ("log_time", "<u8"), ("publish_time", "<u8")])  # fmt: skip
MESSAGE_HEAD_SIZE = MESSAGE_HEAD.itemsize  # 31, packed (numpy adds no padding without align=True)
MESSAGE_FIELDS_SIZE = 22  # channel, sequence, log and publish time: the Message record before its data
