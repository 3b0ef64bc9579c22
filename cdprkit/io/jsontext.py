"""JSON message texts from templates, for the foxglove output (one per sample, at >= 20k samples/s).

`json.dumps` of one small dict costs ~4 us and Python's float `repr` ~0.5 us a number; a foxglove
sample has ~60 numbers. So a message type is a `Slots` template whose constant parts are written
once, and the numbers of a whole batch are written by one `orjson.dumps` of an array
(`float_texts`: shortest round-trip digits; NaN and infinities become `null`).
"""

from __future__ import annotations

import numpy as np
import orjson

SLOT = "\x00"  # never in JSON text (control characters are escaped), so safe as a marker


class Slots:
    """A JSON text with `SLOT` markers where per-message texts go.

    `table(n)` is an (n, 2 * count + 1) object array with the constant pieces (bytes) in the even
    columns; the caller puts slot j's texts (bytes) in column 2 * j + 1, and `join` makes one
    message per row. For a big template (a SceneUpdate is ~5 kB) this is ~2.5x faster than `%`
    formatting, which scans the whole template every time."""

    def __init__(self, text: str):
        pieces = text.split(SLOT)
        self.count = len(pieces) - 1
        self._bytes = np.array([p.encode() for p in pieces], dtype=object)

    def table(self, n: int) -> np.ndarray:
        table = np.empty((n, 2 * self.count + 1), dtype=object)
        table[:, 0::2] = self._bytes
        return table

    @staticmethod
    def join(table: np.ndarray) -> list[bytes]:
        return list(map(b"".join, table.tolist()))


def float_texts(values) -> list[bytes]:
    """The JSON text of each number of `values` (flattened, float64); `null` for NaN and infinities."""
    a = np.ascontiguousarray(values, dtype=np.float64).ravel()
    if not len(a):
        return []
    return orjson.dumps(a, option=orjson.OPT_SERIALIZE_NUMPY)[1:-1].split(b",")


def int_texts(values) -> list[bytes]:
    """The decimal text of each integer of `values` (flattened)."""
    return " ".join(map(str, np.asarray(values).ravel().tolist())).encode().split()


def string_texts(values) -> list[bytes]:
    """Each string of `values` as a JSON string; a column holds few distinct values, each quoted once."""
    table = {v: orjson.dumps(v) for v in set(values)}
    return list(map(table.__getitem__, values))


def bool_texts(values) -> list[bytes]:
    return np.where(np.asarray(values, dtype=bool), b"true", b"false").tolist()
