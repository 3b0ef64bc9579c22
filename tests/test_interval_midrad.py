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


# ---- one-row forms: the Krawczyk test's Jacobian and the existence check's values ---------------

def exact_sum_of_squares_range(box):
    lo = hi = Fraction(0)
    for a, b in box:
        a, b = Fraction(a), Fraction(b)
        lo += 0 if a <= 0 <= b else min(a * a, b * b)
        hi += max(a * a, b * b)
    return lo, hi


@pytest.mark.parametrize("mode", MODES)
@EXAMPLES
@given(data=st.data(), k=st.integers(1, 5))
def test_affine_scale_and_sum_of_squares_enclose_the_exact_range(mode, data, k):
    c = np.array([data.draw(magnitudes) for _ in range(k)], dtype=float)
    x = np.array([data.draw(interval()) for _ in range(k)], dtype=float).reshape(k, 2)
    offset = data.draw(magnitudes)
    with rounding(mode):
        affine = _testing.midrad_form("affine", c, x, offset)
        scaled = _testing.midrad_form("scale", c[:1], x[:1], offset)
        squares = _testing.midrad_form("sum_squares", c, x, 0.0)
    terms = [exact_product_range((c[j], c[j]), x[j]) for j in range(k)]
    assert encloses(affine, Fraction(offset) + sum(t[0] for t in terms), Fraction(offset) + sum(t[1] for t in terms))
    assert encloses(scaled, *exact_product_range((offset, offset), x[0]))
    if np.all(np.abs(x) < 1e150):  # squares of three stay finite
        assert encloses(squares, *exact_sum_of_squares_range(x))


def test_the_krawczyk_jacobian_and_values_enclose_the_interval_ones_closely():
    """equation_gradient_midrad / equation_value_midrad against the interval-arithmetic
    equation_gradient / equation_value on IPAnema 3 boxes around poses: each Jacobian entry contains
    the exact gradient at the box's corners and random points (Fraction), and is at most 1e-13 times
    its magnitude wider than the interval one (the same range; the a priori rounding bound is a few
    ulps wider at a point). The values (used at points only: the existence check) contain the exact
    value at the point and are at most 1e-13 times their magnitude wider there."""
    from pathlib import Path

    import cdprkit
    from cdprkit.fk import interval_model

    geometry = cdprkit.Geometry.from_yaml(Path(__file__).resolve().parent.parent / "geometries" / "ipanema3.yaml")
    reference, model = interval_model(geometry)
    C, anchors = reference.conversion, geometry.anchors
    m, f = C.shape
    pairs = [(p, q) for p in range(f) for q in range(p + 1, f)]
    positions, angles = cdprkit.sample_poses(geometry.workspace, 6, seed=5)
    rng = np.random.default_rng(2)

    def exact_gradient(x):  # (M, 3f) Fractions at a point of doubles
        X = [[Fraction(float(v)) for v in x[3 * k:3 * k + 3]] for k in range(f)]
        rows = []
        for i in range(m):
            u = [sum(Fraction(float(C[i, k])) * X[k][d] for k in range(f)) - Fraction(float(anchors[i, d])) for d in range(3)]
            rows.append([2 * Fraction(float(C[i, k])) * u[d] for k in range(f) for d in range(3)])
        for p, q in pairs:
            row = [Fraction(0)] * (3 * f)
            for d in range(3):
                row[3 * p + d] = 2 * (X[p][d] - X[q][d])
                row[3 * q + d] = -2 * (X[p][d] - X[q][d])
            rows.append(row)
        return rows

    for p, a, half in zip(positions, angles, (0.0, 1e-9, 1e-6, 1e-3, 0.1, 0.3)):
        points = cdprkit.pose_to_points(reference, p, cdprkit.rotation_xyz(a)).ravel()
        box = np.stack([points - half, points + 2 * half], axis=1)
        J, J_interval = _testing.jacobian_midrad(model, box), _testing.jacobian(model, box)
        g, g_interval = _testing.equations_midrad(model, box), _testing.equations(model, box)
        width, width_interval = J[..., 1] - J[..., 0], J_interval[..., 1] - J_interval[..., 0]
        assert np.all(width <= width_interval * (1 + 1e-12) + 1e-13 * np.maximum(1.0, np.abs(J_interval).max(axis=-1)))
        if half == 0.0:
            excess = (g[:, 1] - g[:, 0]) - (g_interval[:, 1] - g_interval[:, 0])
            assert np.all(excess <= 1e-13 * np.maximum(1.0, np.abs(g_interval).max(axis=-1)))
            for e, row in enumerate(exact_gradient(points)):
                value = sum(v * v for v in row) / 8 if e >= m else None  # pairs: the row is (2u, -2u)
                if value is not None:
                    assert Fraction(float(g[e, 0])) <= value <= Fraction(float(g[e, 1])), e
            for i in range(m):  # cables: |u|^2 from the exact offset
                X = [Fraction(float(v)) for v in points]
                u = [sum(Fraction(float(C[i, k])) * X[3 * k + d] for k in range(f)) - Fraction(float(anchors[i, d]))
                     for d in range(3)]
                assert Fraction(float(g[i, 0])) <= sum(v * v for v in u) <= Fraction(float(g[i, 1])), i
        corners = [box[:, 0], box[:, 1]] + [box[:, 0] + rng.uniform(0, 1, len(box)) * (box[:, 1] - box[:, 0]) for _ in range(3)]
        for x in corners:
            x = np.clip(x, box[:, 0], box[:, 1])
            for e, row in enumerate(exact_gradient(x)):
                for j, v in enumerate(row):
                    assert Fraction(float(J[e, j, 0])) <= v <= Fraction(float(J[e, j, 1])), (half, e, j)


# ---- balls (midrad::Ball): the scalar of the enclose path's pose equations ------------------------

@pytest.mark.parametrize("mode", MODES)
@EXAMPLES
@given(a=interval(), b=interval())
def test_ball_operations_enclose_the_exact_range(mode, a, b):
    """Sum, difference, product and square of the balls around two intervals hold the exact range
    of the operation over the intervals themselves (the ball around an interval holds it), in
    every rounding mode."""
    if max(abs(a[0]), abs(a[1]), abs(b[0]), abs(b[1])) > 1e150:
        return  # keep the products finite
    x, y = np.array([a], dtype=float), np.array([b], dtype=float)
    with rounding(mode):
        out = {op: _testing.interval_op(op, x, y)[0] for op in ("ball_add", "ball_sub", "ball_mul", "ball_sqr")}
    fa, fb = [Fraction(v) for v in a], [Fraction(v) for v in b]
    assert encloses(out["ball_add"], fa[0] + fb[0], fa[1] + fb[1])
    assert encloses(out["ball_sub"], fa[0] - fb[1], fa[1] - fb[0])
    assert encloses(out["ball_mul"], *exact_product_range(a, b))
    assert encloses(out["ball_sqr"], *exact_sum_of_squares_range([a]))


def test_balls_are_as_tight_as_intervals_on_narrow_operands():
    """Over narrow operands away from zero a ball product is the interval product to second order."""
    mid = np.array([[1.3, 1.3 + 1e-6], [-0.7, -0.7 + 2e-6], [2.5e-3, 2.5e-3 + 1e-9]])
    other = np.array([[0.9, 0.9 + 3e-6], [1.1, 1.1 + 1e-6], [-4.0, -4.0 + 1e-6]])
    for op, ball in (("mul", "ball_mul"), ("add", "ball_add"), ("sub", "ball_sub")):
        plain, balls = _testing.interval_op(op, mid, other), _testing.interval_op(ball, mid, other)
        width_plain, width_ball = plain[:, 1] - plain[:, 0], balls[:, 1] - balls[:, 0]
        assert np.all(width_ball >= width_plain * (1 - 1e-9)) and np.all(width_ball <= width_plain * (1 + 1e-5) + 1e-15)
