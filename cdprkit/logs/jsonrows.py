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
from itertools import repeat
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
    pieces = [_column(key, values, n) for key, values in columns.items()]
    if lead is not None:
        return list(map("".join, zip(repeat("{", n), lead, *pieces, repeat("}", n))))
    if not pieces:
        return ["{}"] * n
    return ["{" + "".join(r)[1:] + "}" for r in zip(*pieces)]  # every column piece starts with ","


def _column(key: str, values, n: int) -> list[str]:
    """',"key":value' for each row, '' where masked."""
    mask = None
    if isinstance(values, np.ma.MaskedArray):
        mask = np.ma.getmaskarray(values)
        values = values.data
    if isinstance(values, np.ndarray):
        if values.shape != (n,):
            raise ValueError(f"column {key!r} has shape {values.shape}, expected ({n},)")
    elif len(values) != n:
        raise ValueError(f"column {key!r} has {len(values)} values, expected {n}")
    pieces = _texts("," + _quote(key) + ":", values)
    if mask is not None:
        for i in np.flatnonzero(mask).tolist():
            pieces[i] = ""
    return pieces


def _texts(prefix: str, values) -> list[str]:
    """prefix + the JSON of each value. The common cases (a numeric array, a column of strings)
    go through C-level map() calls; anything else value by value."""
    if isinstance(values, np.ndarray):
        kind = values.dtype.kind
        if kind == "f":
            texts = list(map(prefix.__add__, map(float.__repr__, values.astype(np.float64, copy=False).tolist())))
            for i in np.flatnonzero(~np.isfinite(values)).tolist():
                texts[i] = prefix + "null"
            return texts
        if kind in "iu":
            return list(map(prefix.__add__, map(str, values.tolist())))
        if kind == "b":
            return [prefix + ("true" if v else "false") for v in values.tolist()]
        values = values.tolist()  # strings, objects
    elif not isinstance(values, list):
        values = list(values)
    if set(map(type, values)) == {str}:  # a column holds few distinct strings: escape each once
        table = {v: prefix + _quote(v) for v in set(values)}
        return list(map(table.__getitem__, values))
    out = []
    for v in values:
        t = type(v)
        if t is str:
            out.append(prefix + _quote(v))
        elif t is float:
            out.append(prefix + (float.__repr__(v) if math.isfinite(v) else "null"))
        elif t is int:
            out.append(prefix + int.__repr__(v))
        else:
            out.append(prefix + _other(v))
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
