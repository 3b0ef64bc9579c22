"""Round-to-nearest around Python's float texts.

CPython parses and prints floats (`float("0.3")`, `repr`, `json`, YAML) with code that assumes
the FPU rounds to nearest. Some libraries switch the whole process to another mode (importing
codac sets upward rounding), and then "0.3" parses one ulp high, a bundle's checksums of its
numbers no longer match, and a robot file reads as a slightly different robot. The interval
solver itself is sound in any mode (docs/interval.md); only text <-> float needs this.
"""

from __future__ import annotations

import contextlib
import ctypes
import ctypes.util
import functools

_NEAREST = 0  # FE_TONEAREST on every glibc and macOS target (x86-64, aarch64, ppc64, riscv)


def _libm():
    try:
        lib = ctypes.CDLL(ctypes.util.find_library("m") or "libm.so.6")
        lib.fegetround.restype = ctypes.c_int
        lib.fesetround.argtypes = [ctypes.c_int]
        return lib
    except (OSError, AttributeError):  # no C99 fenv (an unusual platform): nothing to guard
        return None


_LIBM = _libm()


@contextlib.contextmanager
def nearest_rounding():
    """Round to nearest inside the block, then the caller's mode again."""
    mode = _LIBM.fegetround() if _LIBM is not None else _NEAREST
    if mode == _NEAREST:
        yield
        return
    _LIBM.fesetround(_NEAREST)
    try:
        yield
    finally:
        _LIBM.fesetround(mode)


def round_to_nearest(function):
    """Decorator: `function` runs under `nearest_rounding()`."""

    @functools.wraps(function)
    def wrapper(*args, **kwargs):
        with nearest_rounding():
            return function(*args, **kwargs)

    return wrapper
