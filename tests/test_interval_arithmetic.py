"""Interval arithmetic of the compiled core: every enclosure must contain the exact real result.

Exact values come from Python's Fraction (exact rational arithmetic on the doubles) for + - * / and
squares, from exact squaring for sqrt, and from mpmath at 200 bits for sin and cos.
"""

from fractions import Fraction
import math

import mpmath
import numpy as np
import pytest
from hypothesis import given, settings, strategies as st

from cdprkit._core import _testing

INF = math.inf
mpmath.mp.prec = 200


def op(name, a, b=(0.0, 0.0)):
    res = _testing.interval_op(name, np.array([a], dtype=float), np.array([b], dtype=float))
    return float(res[0, 0]), float(res[0, 1])


def encloses(result, exact) -> bool:
    lo, hi = result
    if not lo <= hi:
        return False
    return (lo == -INF or Fraction(lo) <= exact) and (hi == INF or exact <= Fraction(hi))


# Doubles over the whole exponent range, subnormals included (no NaN / infinity as bounds).
doubles = st.floats(allow_nan=False, allow_infinity=False, width=64)
moderate = st.floats(min_value=-1e150, max_value=1e150, allow_nan=False, allow_infinity=False)


@st.composite
def interval_and_point(draw, values=doubles):
    a, b = sorted([draw(values), draw(values)])
    t = draw(st.sampled_from(["lo", "hi", "inside"]))
    if t == "lo":
        x = Fraction(a)
    elif t == "hi":
        x = Fraction(b)
    else:
        w = Fraction(draw(st.integers(0, 2**20)), 2**20)
        x = Fraction(a) + w * (Fraction(b) - Fraction(a))
    return (a, b), x


EXAMPLES = settings(max_examples=1500, deadline=None)


@EXAMPLES
@given(interval_and_point(), interval_and_point())
def test_add_sub_enclose_exact(ax, by):
    (a, x), (b, y) = ax, by
    assert encloses(op("add", a, b), x + y)
    assert encloses(op("sub", a, b), x - y)


@EXAMPLES
@given(interval_and_point(moderate), interval_and_point(moderate))
def test_mul_encloses_exact(ax, by):
    (a, x), (b, y) = ax, by
    assert encloses(op("mul", a, b), x * y)


@EXAMPLES
@given(interval_and_point(doubles), interval_and_point(doubles))
def test_mul_full_range_including_overflow_and_underflow(ax, by):
    (a, x), (b, y) = ax, by
    assert encloses(op("mul", a, b), x * y)


@EXAMPLES
@given(interval_and_point(moderate), interval_and_point(moderate))
def test_div_encloses_exact(ax, by):
    (a, x), (b, y) = ax, by
    result = op("div", a, b)
    if b[0] <= 0.0 <= b[1]:
        assert result == (-INF, INF)  # divisor may be zero: the whole line (sound)
    else:
        assert encloses(result, x / y)


@EXAMPLES
@given(interval_and_point(), st.floats(allow_nan=False, allow_infinity=False))
def test_scale_encloses_exact(ax, s):
    a, x = ax
    assert encloses(op("scale", a, (s, s)), Fraction(s) * x)


@EXAMPLES
@given(interval_and_point(moderate))
def test_sqr_encloses_exact_and_is_nonnegative(ax):
    a, x = ax
    result = op("sqr", a)
    assert result[0] >= 0.0
    assert encloses(result, x * x)


@EXAMPLES
@given(interval_and_point(st.floats(min_value=0.0, allow_nan=False, allow_infinity=False)))
def test_sqrt_encloses_exact(ax):
    a, x = ax
    lo, hi = op("sqrt", a)
    assert 0.0 <= lo <= hi
    # sqrt(x) in [lo, hi]  <=>  lo^2 <= x <= hi^2 (exactly, in rationals)
    assert Fraction(lo) ** 2 <= x <= Fraction(hi) ** 2
    r = mpmath.sqrt(mpmath.mpf(x.numerator) / x.denominator)
    assert mpmath.mpf(lo) <= r <= mpmath.mpf(hi)


@EXAMPLES
@given(interval_and_point(st.floats(min_value=-20.0, max_value=20.0)))
def test_sin_cos_enclose_mpmath(ax):
    (a, b), x = ax
    xs = mpmath.mpf(x.numerator) / x.denominator
    for name, fn in (("sin", mpmath.sin), ("cos", mpmath.cos)):
        lo, hi = op(name, (a, b))
        v = fn(xs)
        assert mpmath.mpf(lo) <= v <= mpmath.mpf(hi), (name, a, b, float(xs))


@EXAMPLES
@given(interval_and_point(st.floats(min_value=-8.0, max_value=8.0)))
def test_sin_cos_contain_interior_extrema(ax):
    """The range over the whole interval, not just at sampled points: check every extremum inside."""
    (a, b), _ = ax
    for name, fn, phases in (("sin", mpmath.sin, (1, 3)), ("cos", mpmath.cos, (0, 2))):
        lo, hi = op(name, (a, b))
        k0, k1 = math.floor(a / (math.pi / 2)) - 1, math.ceil(b / (math.pi / 2)) + 1
        for k in range(k0, k1 + 1):
            t = k * mpmath.pi / 2
            if mpmath.mpf(a) <= t <= mpmath.mpf(b):
                v = fn(t)
                assert mpmath.mpf(lo) - mpmath.mpf(1e-300) <= v <= mpmath.mpf(hi) + mpmath.mpf(1e-300), (name, a, b, k)


@EXAMPLES
@given(interval_and_point(moderate), st.floats(min_value=0.0, max_value=1e100))
def test_sqr_backward_keeps_every_compatible_point(ax, z_hi):
    (a, x) = ax
    z = (0.0, z_hi)
    lo, hi = op("sqr_backward", a, z)
    if x * x <= Fraction(z_hi):
        assert encloses((lo, hi), x)  # x is compatible with x^2 in z: it must stay


def tight(result, exact_lo, exact_hi) -> bool:
    """Each bound at most two ulps outside the exact range (an enclosure that is too wide, e.g. the
    whole line, passes `encloses` but fails here)."""
    lo, hi = result
    return (Fraction(np.nextafter(np.nextafter(lo, INF), INF)) >= exact_lo
            and Fraction(np.nextafter(np.nextafter(hi, -INF), -INF)) <= exact_hi)


def test_bulk_random_enclosures():
    """Many random cases at once (vectorised): endpoints and interior points enclosed exactly, and
    every bound within two ulps of the exact range (computed from the endpoints in Fraction)."""
    rng = np.random.default_rng(20240607)
    n = 4000
    scale = 10.0 ** rng.uniform(-30, 30, size=(n, 4))
    raw = rng.standard_normal((n, 4)) * scale
    a = np.sort(raw[:, :2], axis=1)
    b = np.sort(raw[:, 2:], axis=1)
    results = {name: _testing.interval_op(name, a, b) for name in ("add", "sub", "mul", "div")}
    t = rng.uniform(size=(n, 2))
    divided = 0
    for i in range(n):
        ends_a, ends_b = [Fraction(v) for v in a[i]], [Fraction(v) for v in b[i]]
        for ta, tb in ((0.0, 0.0), (1.0, 1.0), (t[i, 0], t[i, 1]), (0.0, 1.0)):
            x = ends_a[0] + Fraction(ta) * (ends_a[1] - ends_a[0])
            y = ends_b[0] + Fraction(tb) * (ends_b[1] - ends_b[0])
            assert encloses(results["add"][i], x + y)
            assert encloses(results["sub"][i], x - y)
            assert encloses(results["mul"][i], x * y)
            if y != 0 and not (b[i, 0] <= 0 <= b[i, 1]):
                assert encloses(results["div"][i], x / y)
        products = [p * q for p in ends_a for q in ends_b]
        assert tight(results["add"][i], ends_a[0] + ends_b[0], ends_a[1] + ends_b[1])
        assert tight(results["sub"][i], ends_a[0] - ends_b[1], ends_a[1] - ends_b[0])
        if all(abs(p) < Fraction(1e300) for p in products) and all(p == 0 or abs(p) > Fraction(1e-290) for p in products):
            assert tight(results["mul"][i], min(products), max(products))
        if not (b[i, 0] <= 0 <= b[i, 1]):
            quotients = [p / q for p in ends_a for q in ends_b]
            if all(Fraction(1e-290) < abs(q) < Fraction(1e300) for q in quotients):
                assert tight(results["div"][i], min(quotients), max(quotients))
                divided += 1
    assert divided > n // 4  # the divisor excluded zero often enough for the division checks to matter


def test_rounding_is_outward_but_tight():
    """Point operations give at most one ulp on each side of the rounded result."""
    rng = np.random.default_rng(5)
    x = rng.uniform(-10, 10, size=1000)
    y = rng.uniform(-10, 10, size=1000)
    pts = lambda v: np.stack([v, v], axis=1)  # noqa: E731
    for name, f in (("add", np.add), ("sub", np.subtract), ("mul", np.multiply), ("div", np.divide)):
        r = _testing.interval_op(name, pts(x), pts(y))
        near = f(x, y)
        np.testing.assert_array_equal(r[:, 0], np.nextafter(near, -np.inf))
        np.testing.assert_array_equal(r[:, 1], np.nextafter(near, np.inf))
    # exact zero factors stay exact
    r = _testing.interval_op("mul", np.array([[0.0, 0.0]]), np.array([[-3.0, 7.0]]))
    assert tuple(r[0]) == (0.0, 0.0)


def test_special_values():
    empty = (INF, -INF)
    assert op("add", empty, (1.0, 2.0))[0] > op("add", empty, (1.0, 2.0))[1]  # empty stays empty
    assert op("mul", (0.0, 0.0), (-INF, INF)) == (0.0, 0.0)
    assert op("div", (1.0, 2.0), (-1.0, 1.0)) == (-INF, INF)
    lo, hi = op("sqrt", (-4.0, -1.0))
    assert lo > hi  # empty: no real square root
    assert op("sqrt", (-4.0, 4.0))[0] == 0.0
    lo, hi = op("intersect", (0.0, 1.0), (2.0, 3.0))
    assert lo > hi
    assert op("hull", (0.0, 1.0), (2.0, 3.0)) == (0.0, 3.0)
    # overflow goes to infinity on the outside, never to a finite wrong bound
    lo, hi = op("mul", (1e200, 1e200), (1e200, 1e200))
    assert hi == INF and lo == np.finfo(float).max
    # the smallest subnormal neighbours of zero
    lo, hi = op("add", (0.0, 0.0), (5e-324, 5e-324))
    assert lo == 0.0 and hi == 1e-323
    with pytest.raises(ValueError):
        op("frobnicate", (0.0, 1.0))


def test_trig_extrema_and_clamping():
    assert op("cos", (-0.1, 0.1))[1] == 1.0
    assert op("sin", (1.5, 1.7))[1] == 1.0
    assert op("cos", (3.0, 3.3))[0] == -1.0
    lo, hi = op("sin", (0.1, 0.2))
    assert math.sin(0.1) - 1e-15 < lo < math.sin(0.1) and math.sin(0.2) < hi < math.sin(0.2) + 1e-15
    assert op("cos", (0.0, 100.0)) == (-1.0, 1.0)
