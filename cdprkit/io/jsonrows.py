"""JSON objects from columns, byte for byte what `json.dumps(row, separators=(",", ":"))` gives.

`json.dumps` of one small status dict costs ~4.4 us; `cdprkit solve` writes one per sample. Here
each column is rendered once for all rows (numbers by `float_texts`; strings escaped once per
distinct value), and each row is one `str.join` of its pieces.

`float_texts` writes a whole array of floats at once, byte for byte what `repr` (and so
`json.dumps`) writes: Python's `repr` costs ~0.5 us a 17-digit number, and the foxglove output
has ~34 numbers a sample. orjson (Ryu: the same shortest round-trip digits as `repr`, at ~0.05 us)
writes them where its notation is also `repr`'s, 1e-4 <= |x| < 1e16; `repr` writes the others.

A column is a sequence of N values, or a numpy array. Values: str, int, float, bool, None
(written `null`), or anything `json.dumps` takes. NaN and infinities are written `null`, as
`PoseLogWriter.write_status` does. A key is left out of a row where its column is masked
(a `numpy.ma.MaskedArray`): that is how a row says "no such field" rather than "null".
"""

from __future__ import annotations

import json
import math
import re
from itertools import repeat
from json.encoder import encode_basestring_ascii as _quote  # json.dumps' own (C) string escaping

import numpy as np

try:
    import orjson
except ImportError:  # optional: without it, float_texts uses repr for every number (slower, same bytes)
    orjson = None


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

    def table(self, n: int) -> np.ndarray:
        """An (n, 2 * count + 1) object array for `join`: the constant pieces (bytes) in the even
        columns; the caller puts slot j's texts (bytes) in column 2 * j + 1."""
        if not hasattr(self, "_bytes"):
            self._bytes = np.array([p.encode() for p in self.pieces], dtype=object)
        table = np.empty((n, 2 * self.count + 1), dtype=object)
        table[:, 0::2] = self._bytes
        return table

    @staticmethod
    def join(table: np.ndarray) -> list[bytes]:
        """One message per row of a filled `table`: the same bytes as `fill` of that row's slots."""
        return list(map(b"".join, table.tolist()))


def _repr_or_null(v: float) -> str:
    return float.__repr__(v) if math.isfinite(v) else "null"


_SHORT_EXPONENT = re.compile(rb"e-(\d)(?!\d)")
_EXPONENT_SIGN = re.compile(rb"e(?=\d)")


def _float_json(a: np.ndarray) -> bytes:
    """The numbers of a float64 array (C order, at least one) as JSON, comma-separated, no brackets."""
    return orjson.dumps(a, option=orjson.OPT_SERIALIZE_NUMPY)[1:-1]  # NaN and infinities: null


def float_texts(values, as_str: bool = False) -> list:
    """The JSON text of each number of `values` (flattened, float64), as bytes (str with as_str):
    byte for byte `float.__repr__`, and `null` for NaN and infinities."""
    a = np.ascontiguousarray(values, dtype=np.float64).ravel()
    if not _FAST:
        texts = list(map(_repr_or_null, a.tolist()))
        return texts if as_str else [t.encode() for t in texts]
    if not len(a):
        return []
    text = _float_json(a)
    texts = text.decode().split(",") if as_str else text.split(b",")
    mag = np.abs(a)
    # Where repr writes an exponent: orjson writes the same digits with an unsigned or one-digit
    # exponent ("1e16", "2.5e-7": repr "1e+16", "2.5e-07"), mended here; from 1e-5 to 1e-4 it
    # writes no exponent at all ("0.00003"), so repr writes those.
    other = np.flatnonzero(((mag < 1e-4) & (a != 0) | (mag >= 1e16)) & (mag != np.inf))
    if len(other):
        fixed = _EXPONENT_SIGN.sub(rb"e+", _SHORT_EXPONENT.sub(rb"e-0\1", _float_json(a[other])))
        fixed = fixed.decode().split(",") if as_str else fixed.split(b",")
        for j in np.flatnonzero((mag[other] >= 1e-5) & (mag[other] < 1e-4)).tolist():
            text = float.__repr__(float(a[other[j]]))
            fixed[j] = text if as_str else text.encode()
        for i, t in zip(other.tolist(), fixed):
            texts[i] = t
    return texts


def int_texts(values) -> list[bytes]:
    """The decimal text of each integer of `values` (flattened), as bytes."""
    return " ".join(map(str, np.asarray(values).ravel().tolist())).encode().split()


def _check_fast() -> bool:
    """orjson's float notation, checked against repr once: a version that wrote numbers
    differently would silently change the output, so it is used only if it agrees."""
    if orjson is None:
        return False
    probe = np.array([0.1, 1 / 3, -2.5, 1e-4, 1.0000000000000002e-4, 9.999999999999999e-5, 1e15 + 0.5,
                      9999999999999998.0, 1e16, 123456.789, 0.0, -0.0, 5e-324, 2.0**-20, 1.7976931348623157e308,
                      float("nan"), float("inf"), 10.853432056850464, 7.332e-09, 2.5e-7, -3e-5, 1.5e300, 1e-100])  # fmt: skip
    try:
        return float_texts(probe) == [_repr_or_null(v).encode() for v in probe.tolist()]
    except Exception:
        return False


_FAST = True  # for the check itself
_FAST = _check_fast()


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
            return list(map(prefix.__add__, float_texts(values, as_str=True)))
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
