"""JSON objects from columns, byte for byte what `json.dumps(row, separators=(",", ":"))` gives.

`json.dumps` of one small status dict costs ~4.4 us; `cdprkit solve` writes one per sample. Here
each column is rendered once for all rows (numbers by `repr` over `tolist()`, as json does;
strings escaped once per distinct value), and each row is one `str.join` of its pieces.

A column is a sequence of N values, or a numpy array. Values: str, int, float, bool, None
(written `null`), or anything `json.dumps` takes. NaN and infinities are written `null`, as
`PoseLogWriter.write_status` does. A key is left out of a row where its column is masked
(a `numpy.ma.MaskedArray`): that is how a row says "no such field" rather than "null".
"""

from __future__ import annotations

import json
import math
from json.encoder import encode_basestring_ascii as _quote  # json.dumps' own (C) string escaping

import numpy as np


SLOT = "\x00"  # never in json.dumps output (it escapes control characters), so safe as a marker


class Slots:
    """A JSON text with `SLOT` markers where per-message values go, filled by one `str.join`.

    For big templates (a SceneUpdate is ~4.5 kB) this is ~2.5x faster than `%` formatting,
    which scans the whole template every time."""

    def __init__(self, text: str):
        self.pieces = text.split(SLOT)
        self.count = len(self.pieces) - 1
        self._slots: list = [None] * (2 * self.count + 1)
        self._slots[0::2] = self.pieces

    def fill(self, values) -> bytes:
        """The message with `values` (count texts, in order) in the slots, as UTF-8 bytes."""
        slots = self._slots
        slots[1::2] = values
        return "".join(slots).encode()


def json_rows(columns: dict, n: int, lead: list[str] | None = None) -> list[str]:
    """N JSON objects (text) with the keys of `columns` in order; masked entries leave the key out.

    `lead`, when given, is N pieces rendered by the caller that open every row, each
    `'"key":value'` (e.g. a nested stamp object): they come first, before the columns.
    """
    pieces = [] if lead is None else [lead]
    for key, values in columns.items():
        pieces.append(_column(key, values, n))
    if not pieces:
        return ["{}"] * n
    rows = list(map("".join, zip(*pieces))) if len(pieces) > 1 else list(pieces[0])
    if lead is not None:
        return ["{" + r + "}" for r in rows]
    return ["{" + r[1:] + "}" for r in rows]  # every column piece starts with ","


def _column(key: str, values, n: int) -> list[str]:
    """',"key":value' for each row, '' where masked."""
    mask = None
    if isinstance(values, np.ma.MaskedArray):
        mask = np.ma.getmaskarray(values)
        values = values.data
    if isinstance(values, np.ndarray):
        if values.shape != (n,):
            raise ValueError(f"column {key!r} has shape {values.shape}, expected ({n},)")
        texts = _array_texts(values)
    else:
        if len(values) != n:
            raise ValueError(f"column {key!r} has {len(values)} values, expected {n}")
        texts = _values_texts(values)
    prefix = "," + _quote(key) + ":"
    pieces = [prefix + t for t in texts]
    if mask is not None:
        for i in np.flatnonzero(mask).tolist():
            pieces[i] = ""
    return pieces


def _array_texts(values: np.ndarray) -> list[str]:
    kind = values.dtype.kind
    if kind == "b":
        return ["true" if v else "false" for v in values.tolist()]
    if kind in "iu":
        return list(map(str, values.tolist()))
    if kind == "f":
        texts = list(map(float.__repr__, values.astype(np.float64, copy=False).tolist()))
        for i in np.flatnonzero(~np.isfinite(values)).tolist():
            texts[i] = "null"
        return texts
    return _values_texts(values.tolist())  # strings, objects


def _values_texts(values) -> list[str]:
    cache: dict = {}  # str -> its JSON (a column holds few distinct strings)
    out = []
    append = out.append
    for v in values:
        t = type(v)
        if t is str:
            text = cache.get(v)
            if text is None:
                text = cache[v] = _quote(v)
            append(text)
        elif t is float:
            append(float.__repr__(v) if math.isfinite(v) else "null")
        elif t is int:
            append(int.__repr__(v))
        else:
            append(_other(v))
    return out


def _other(v) -> str:
    if v is None:
        return "null"
    if isinstance(v, (bool, np.bool_)):
        return "true" if v else "false"
    if isinstance(v, np.integer):
        return str(int(v))
    if isinstance(v, (float, np.floating)):
        v = float(v)
        return float.__repr__(v) if math.isfinite(v) else "null"
    if isinstance(v, str):
        return _quote(v)
    return json.dumps(json_safe(v), separators=(",", ":"), allow_nan=False)


def json_safe(value):
    """NaN and infinities (nested in dicts and lists too) become None: JSON has no such numbers."""
    if isinstance(value, float):
        return value if math.isfinite(value) else None
    if isinstance(value, dict):
        return {k: json_safe(v) for k, v in value.items()}
    if isinstance(value, (list, tuple)):
        return [json_safe(v) for v in value]
    return value
