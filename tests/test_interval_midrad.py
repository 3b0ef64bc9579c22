"""The midpoint-radius products behind the Krawczyk operator (interval.hpp, namespace midrad).

They are computed in round-to-nearest with a priori error bounds instead of interval operations,
so they get the same treatment as the scalar operations: each enclosure must contain the exact
range, computed with Python's Fraction on the doubles. Magnitudes cover tiny, huge, subnormal
and exact-zero entries and point intervals (the sparse Jacobian's zeros).
"""

import contextlib
import ctypes
import ctypes.util
import platform
from fractions import Fraction

import numpy as np
import pytest
from hypothesis import given, settings, strategies as st

from cdprkit._core import _testing

EXAMPLES = settings(max_examples=200, deadline=None)

# The bounds must hold in every IEEE rounding mode: another library in the process may leave the
# FPU rounding upwards (importing codac does). x86-64 glibc values of FE_TONEAREST, FE_DOWNWARD,
# FE_UPWARD and FE_TOWARDZERO.
MODES = {"nearest": 0x000, "downward": 0x400, "upward": 0x800, "towards zero": 0xC00}
_LIBM = ctypes.CDLL(ctypes.util.find_library("m")) if platform.machine() == "x86_64" else None


@contextlib.contextmanager
def rounding(mode: str):
    if _LIBM is None:
        pytest.skip("rounding-mode switching is only wired up for x86-64")
    before = _LIBM.fegetround()
    _LIBM.fesetround(MODES[mode])
    try:
        yield
    finally:
        _LIBM.fesetround(before)


# Finite doubles from 1e-300 to 1e150 in magnitude, with zeros and subnormals; products of three
# stay finite.
magnitudes = st.one_of(
    st.just(0.0),
    st.floats(min_value=-1e100, max_value=1e100, allow_nan=False, allow_infinity=False),
    st.floats(min_value=-1e-300, max_value=1e-300, allow_nan=False, allow_infinity=False),
    st.floats(min_value=-10.0, max_value=10.0, allow_nan=False, allow_infinity=False),
)


@st.composite
def interval(draw):
    a, b = draw(magnitudes), draw(magnitudes)
    if draw(st.booleans()):  # point intervals are common (exact zeros of the Jacobian)
        b = a
    return sorted([a, b])


@st.composite
def shapes(draw):
    return draw(st.integers(1, 5)), draw(st.integers(1, 13)), draw(st.integers(1, 4))


def exact_product_range(a, b):
    """Exact range of x * y over x in a, y in b (intervals as [lo, hi] of floats)."""
    ends = [Fraction(x) * Fraction(y) for x in a for y in b]
    return min(ends), max(ends)


def encloses(result, lo, hi) -> bool:
    return result[0] <= result[1] and Fraction(float(result[0])) <= lo and hi <= Fraction(float(result[1]))


@pytest.mark.parametrize("mode", MODES)
@EXAMPLES
@given(data=st.data(), shape=shapes())
def test_point_times_interval_matrix_encloses_the_exact_range(mode, data, shape):
    n, k, p = shape
    Y = np.array([[data.draw(magnitudes) for _ in range(k)] for _ in range(n)], dtype=float).reshape(n, k)
    M = np.array([[data.draw(interval()) for _ in range(p)] for _ in range(k)], dtype=float).reshape(k, p, 2)
    with rounding(mode):
        out = _testing.midrad_product(Y, M)
    for i in range(n):
        for l in range(p):
            # A point row times an interval column: the range is the sum of the term ranges.
            terms = [exact_product_range((Y[i, j], Y[i, j]), M[j, l]) for j in range(k)]
            assert encloses(out[i, l], sum(t[0] for t in terms), sum(t[1] for t in terms)), (i, l)


@pytest.mark.parametrize("mode", MODES)
@EXAMPLES
@given(data=st.data(), shape=shapes())
def test_interval_matrix_times_interval_vector_encloses_the_exact_range(mode, data, shape):
    n, k, _ = shape
    A = np.array([[data.draw(interval()) for _ in range(k)] for _ in range(n)], dtype=float).reshape(n, k, 2)
    v = np.array([data.draw(interval()) for _ in range(k)], dtype=float).reshape(k, 2)
    with rounding(mode):
        out = _testing.midrad_times_vector(A, v)
    for i in range(n):
        terms = [exact_product_range(A[i, j], v[j]) for j in range(k)]
        assert encloses(out[i], sum(t[0] for t in terms), sum(t[1] for t in terms)), i


def test_products_are_tight_for_ordinary_values():
    """Not only sound but useful: for O(1) data the radius is the true spread plus ~1e-15."""
    rng = np.random.default_rng(0)
    Y = rng.uniform(-1, 1, (12, 12))
    mid = rng.uniform(-1, 1, (12, 12))
    rad = 1e-6 * rng.uniform(0, 1, (12, 12))
    out = _testing.midrad_product(Y, np.stack([mid - rad, mid + rad], axis=-1))
    true_rad = np.abs(Y) @ rad
    got_rad = 0.5 * (out[..., 1] - out[..., 0])
    assert np.all(got_rad >= true_rad * (1 - 1e-12))
    assert np.all(got_rad <= true_rad + 1e-13)
    assert np.allclose(0.5 * (out[..., 1] + out[..., 0]), Y @ mid, atol=1e-14)


def test_an_exact_zero_matrix_gives_an_exact_zero_product():
    """Point zeros have radius 0: no subnormal radius creeps in (it slowed every product down)."""
    out = _testing.midrad_product(np.ones((3, 3)), np.zeros((3, 3, 2)))
    assert np.all(np.abs(out) <= 1e-300)
