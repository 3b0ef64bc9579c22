"""docs/interval.md: "every operation is computed in the current rounding mode and widened by one
ulp each way ... the exact result is always inside, in any rounding mode", and the midpoint-radius
kernels' default and AVX2 clones agree.

The FPU mode is set through libm's fesetround only around the call into the compiled core; the
oracles (Fraction, mpmath) and numpy run in round-to-nearest.
"""

import contextlib
import ctypes
import ctypes.util
from fractions import Fraction
from itertools import combinations
from pathlib import Path

import mpmath
import numpy as np
import pytest

import cdprkit
from cdprkit import Workspace
from cdprkit._core import _testing
from cdprkit.fk import interval_model

GEOMETRIES = Path(__file__).resolve().parent.parent / "geometries"
_LIBM = ctypes.CDLL(ctypes.util.find_library("m"))
# <fenv.h> values on x86-64 and aarch64 glibc differ; read them from the FPU instead of hard-coding.
MODES = {"nearest": 0x000, "downward": 0x400, "upward": 0x800, "toward_zero": 0xC00}
if _LIBM.fesetround(MODES["upward"]) != 0 or _LIBM.fegetround() != MODES["upward"]:  # not x86 values
    MODES = {"nearest": 0x0, "upward": 0x400000, "downward": 0x800000, "toward_zero": 0xC00000}
_LIBM.fesetround(MODES["nearest"])
DIRECTED = ["downward", "upward", "toward_zero"]
INF = float("inf")


@contextlib.contextmanager
def rounding(mode):
    before = _LIBM.fegetround()
    assert _LIBM.fesetround(MODES[mode]) == 0 and _LIBM.fegetround() == MODES[mode]
    try:
        yield
    finally:
        _LIBM.fesetround(before)


def op(name, a, b, mode):
    with rounding(mode):
        return _testing.interval_op(name, a, b)


def random_intervals(rng, n, exponent=30):
    """(n, 2) intervals over many magnitudes, with points, zeros and subnormal endpoints mixed in."""
    raw = rng.standard_normal((n, 2)) * 10.0 ** rng.uniform(-exponent, exponent, (n, 2))
    raw[::17, 1] = raw[::17, 0]              # points
    raw[::23, 0] = 0.0                       # a zero endpoint
    raw[5::29] = rng.standard_normal((len(raw[5::29]), 2)) * 1e-310  # subnormal
    return np.sort(raw, axis=1)


def exact_points(interval, t):
    lo, hi = Fraction(interval[0]), Fraction(interval[1])
    return [lo, hi, lo + Fraction(t) * (hi - lo)]


def encloses(result, x) -> bool:
    lo, hi = result
    return lo <= hi and (lo == -INF or Fraction(lo) <= x) and (hi == INF or x <= Fraction(hi))


def is_empty(result) -> bool:
    return not result[0] <= result[1]


N = 600


@pytest.mark.parametrize("mode", list(MODES))
def test_outward_steps_one_double_each_way_like_nextafter_in_each_rounding_mode(mode):
    """next_up / next_down (bit arithmetic, branch-free) agree with nextafter everywhere, whatever
    the FPU's rounding mode: signed zeros, subnormals, the largest doubles, infinities and NaN."""
    tiny, big, normal = np.nextafter(0.0, 1.0), np.finfo(float).max, np.finfo(float).tiny
    special = np.array([0.0, -0.0, tiny, -tiny, 2 * tiny, -2 * tiny, normal, -normal, 1.0, -1.0, big, -big,
                        INF, -INF, np.nan])
    values = np.concatenate([special, np.random.default_rng(3).normal(0, 1, 500) * 10.0 ** np.arange(-250, 250)])
    r = op("outward", np.stack([values, values], axis=1), np.zeros((len(values), 2)), mode)
    with np.errstate(over="ignore"):  # the largest doubles step to infinity
        np.testing.assert_array_equal(r[:, 1], np.nextafter(values, INF))
        np.testing.assert_array_equal(r[:, 0], np.nextafter(values, -INF))
    # Zero results keep nextafter's signs: next_up(-tiny) is -0, next_down(tiny) is +0.
    assert np.signbit(r[3, 1]) and not np.signbit(r[2, 0])




@pytest.mark.parametrize("mode", DIRECTED + ["nearest"])
def test_every_scalar_operation_encloses_the_exact_result_in_each_rounding_mode(mode):
    """add, sub, mul, div, scale, neg, sqr, sqrt, sqr_backward, intersect, hull against Fraction;
    sqrt, sin and cos against mpmath at 200 bits."""
    rng = np.random.default_rng({"nearest": 0, "downward": 1, "upward": 2, "toward_zero": 3}[mode])
    a, b = random_intervals(rng, N), random_intervals(rng, N)
    t = rng.uniform(size=(N, 2))
    results = {name: op(name, a, b, mode) for name in ("add", "sub", "mul", "div", "scale", "neg", "sqr", "intersect", "hull")}
    for i in range(N):
        xs, ys = exact_points(a[i], t[i, 0]), exact_points(b[i], t[i, 1])
        s = Fraction(b[i, 0])
        for x in xs:
            assert encloses(results["neg"][i], -x)
            assert encloses(results["sqr"][i], x * x) and results["sqr"][i][0] >= 0
            assert encloses(results["scale"][i], s * x)
            assert encloses(results["hull"][i], x)
            for y in ys:
                assert encloses(results["add"][i], x + y), (mode, a[i], b[i])
                assert encloses(results["sub"][i], x - y), (mode, a[i], b[i])
                assert encloses(results["mul"][i], x * y), (mode, a[i], b[i])
                if not b[i, 0] <= 0.0 <= b[i, 1]:
                    assert encloses(results["div"][i], x / y), (mode, a[i], b[i])
                else:
                    assert tuple(results["div"][i]) == (-INF, INF)
                if x == y:
                    assert encloses(results["intersect"][i], x)
    # sqrt of the non-negative part, and the backward square: both square-root branches are kept
    c = np.abs(a)
    c.sort(axis=1)
    roots = op("sqrt", c, c, mode)
    z = np.stack([np.zeros(N), np.abs(b[:, 1]) + 1.0], axis=1)
    back = op("sqr_backward", a, z, mode)
    mpmath.mp.prec = 200
    for i in range(N):
        for x in exact_points(c[i], t[i, 0]):
            lo, hi = roots[i]
            assert 0.0 <= lo <= hi and Fraction(lo) ** 2 <= x <= Fraction(hi) ** 2
            assert mpmath.mpf(lo) <= mpmath.sqrt(mpmath.mpf(x.numerator) / x.denominator) <= mpmath.mpf(hi)
        for x in exact_points(a[i], t[i, 1]):
            if x * x <= Fraction(z[i, 1]):
                assert encloses(back[i], x)
    # sin and cos (libm within an ulp; widened by two)
    angles = np.sort(rng.uniform(-20, 20, (N, 2)), axis=1)
    angles[::3, 1] = angles[::3, 0] + rng.uniform(0, 1e-6, len(angles[::3]))
    for name, fn in (("sin", mpmath.sin), ("cos", mpmath.cos)):
        values = op(name, angles, angles, mode)
        for i in range(N):
            for x in exact_points(angles[i], t[i, 0]):
                v = fn(mpmath.mpf(x.numerator) / x.denominator)
                assert mpmath.mpf(values[i, 0]) <= v <= mpmath.mpf(values[i, 1]), (mode, name, angles[i])


@pytest.mark.parametrize("mode", DIRECTED)
def test_directed_modes_give_other_roundings_but_stay_within_two_ulps(mode):
    """The mode reaches the compiled core (results differ from round-to-nearest), and the result
    is still tight: each bound within two ulps of the exact one."""
    rng = np.random.default_rng(7)
    x = rng.uniform(-10, 10, (2000, 1)).repeat(2, axis=1)
    y = rng.uniform(-10, 10, (2000, 1)).repeat(2, axis=1)
    for name, f in (("add", lambda p, q: p + q), ("mul", lambda p, q: p * q), ("div", lambda p, q: p / q)):
        near, directed = op(name, x, y, "nearest"), op(name, x, y, mode)
        assert np.any(near != directed), f"{name}: the rounding mode did not reach the core"
        for i in range(0, 2000, 7):
            exact = f(Fraction(x[i, 0]), Fraction(y[i, 0]))
            lo, hi = directed[i]
            assert Fraction(lo) <= exact <= Fraction(hi)
            assert Fraction(np.nextafter(np.nextafter(lo, INF), INF)) >= exact
            assert Fraction(np.nextafter(np.nextafter(hi, -INF), -INF)) <= exact


def local_cases():
    """IPAnema 3: 8 poses with local regions (±2 cm, ±1°), and the same lengths with cable 1
    one centimetre too long (no pose fits)."""
    geometry = cdprkit.Geometry.from_yaml(GEOMETRIES / "ipanema3.yaml")
    positions, angles = cdprkit.sample_poses(geometry.workspace, 8, seed=12)
    rotations = cdprkit.rotation_xyz(angles)
    lengths = geometry.inverse_kinematics(positions, rotations)
    boxes = np.stack([
        cdprkit.search_box(geometry, Workspace(p - 0.02, p + 0.02, a - np.radians(1), a + np.radians(1)))
        for p, a in zip(positions, angles)
    ])
    bad = lengths.copy()
    bad[:, 1] += 0.01
    return geometry, positions, rotations, lengths, bad, boxes


@pytest.fixture(scope="module")
def cases_in_nearest():
    geometry, positions, rotations, lengths, bad, boxes = local_cases()
    good = cdprkit.solve_batch(geometry, lengths, region=boxes)
    none = cdprkit.solve_batch(geometry, bad, region=boxes)
    return good, none


@pytest.mark.parametrize("mode", DIRECTED)
def test_local_solves_and_none_cases_agree_in_every_rounding_mode(mode, cases_in_nearest):
    geometry, positions, rotations, lengths, bad, boxes = local_cases()
    reference, _ = interval_model(geometry)
    with rounding(mode):  # one thread: the mode is the calling thread's
        good = cdprkit.solve_batch(geometry, lengths, region=boxes, threads=1)
        none = cdprkit.solve_batch(geometry, bad, region=boxes, threads=1)
    near_good, near_none = cases_in_nearest
    differs = False
    for result, near, p, R in zip(good, near_good, positions, rotations):
        assert result.status == near.status == "unique", result.reason
        box = result.solutions[0].box
        points = cdprkit.pose_to_points(reference, p, R).ravel()
        assert np.all((box[:, 0] <= points) & (points <= box[:, 1]))
        position_box = result.solutions[0].position_box
        assert np.all((position_box[:, 0] <= p) & (p <= position_box[:, 1]))
        differs |= not np.array_equal(box, near.solutions[0].box)
    for result, near in zip(none, near_none):
        assert result.status == near.status == "none", result.reason
    assert differs, "no enclosure changed with the rounding mode: the mode did not reach the solver"


# ---- default and AVX2 clones of the midpoint-radius kernels -------------------------------------

def _has_avx2():
    try:
        _testing.midrad_times_vector(np.zeros((1, 1, 2)), np.zeros((1, 2)), kernel="avx2")
        return True
    except ValueError:
        return False


needs_avx2 = pytest.mark.skipif(not _has_avx2(), reason="no AVX2 kernel on this machine")


def solver_shaped_inputs(rng, exponent=300):
    """Interval Jacobians of IPAnema 3 over boxes around poses (the products' real inputs), and
    random ones with tiny, huge, subnormal and zero entries."""
    geometry = cdprkit.Geometry.from_yaml(GEOMETRIES / "ipanema3.yaml")
    reference, model = interval_model(geometry)
    positions, angles = cdprkit.sample_poses(geometry.workspace, 10, seed=3)
    out = []
    for p, a in zip(positions, angles):
        points = cdprkit.pose_to_points(reference, p, cdprkit.rotation_xyz(a)).ravel()
        J = _testing.jacobian(model, np.stack([points - 1e-3, points + 2e-3], axis=1))  # (M, n, 2)
        Jm = J.mean(axis=2)
        Y = np.linalg.pinv(Jm)  # (n, M): the preconditioner kind of point matrix
        out.append((Y, J))
    for k in (1, 3, 14, 64):
        Y = rng.standard_normal((7, k)) * 10.0 ** rng.integers(-exponent, exponent, (7, k))
        Y[:, ::5] = 0.0
        m = rng.standard_normal((k, 9)) * 10.0 ** rng.integers(-exponent - 10, exponent, (k, 9))
        r = np.abs(rng.standard_normal((k, 9))) * 10.0 ** rng.integers(-320, 0, (k, 9)) * np.abs(m)
        out.append((Y, np.stack([m - r, m + r], axis=2)))
    return out


@needs_avx2
def test_default_and_avx2_clones_agree_bit_for_bit():
    rng = np.random.default_rng(11)
    for Y, M in solver_shaped_inputs(rng):
        results = [_testing.midrad_product(Y, M, kernel=k) for k in ("default", "avx2", "auto")]
        np.testing.assert_array_equal(results[0], results[1])
        np.testing.assert_array_equal(results[0], results[2])
        v = M[:, 0, :]
        A = np.stack([Y, Y], axis=2) if Y.shape[1] == len(v) else None
        if A is not None:
            vectors = [_testing.midrad_times_vector(A, v, kernel=k) for k in ("default", "avx2", "auto")]
            np.testing.assert_array_equal(vectors[0], vectors[1])
            np.testing.assert_array_equal(vectors[0], vectors[2])


@needs_avx2
@pytest.mark.parametrize("kernel", ["default", "avx2"])
@pytest.mark.parametrize("mode", ["nearest", "upward", "toward_zero"])
def test_each_clone_encloses_the_exact_product(kernel, mode):
    """Each clone on its own, against exact rationals, in round-to-nearest and directed modes."""
    rng = np.random.default_rng(5)
    for Y, M in solver_shaped_inputs(rng)[:4] + solver_shaped_inputs(rng, exponent=150)[-4:]:
        with rounding(mode):
            out = _testing.midrad_product(Y, M, kernel=kernel)
        n, k = Y.shape
        p = M.shape[1]
        finite = np.isfinite(out).all(axis=2)
        assert finite.mean() > 0.5  # overflowing products are "no enclosure" (non-finite), not wrong ones
        for i in range(0, n, 2):
            for j in range(0, p, 3):
                if not finite[i, j]:
                    continue
                for pick in (0, 1):  # the all-lower and the all-upper matrix of the interval
                    exact = sum(Fraction(Y[i, l]) * Fraction(M[l, j, pick]) for l in range(k))
                    assert Fraction(out[i, j, 0]) <= exact <= Fraction(out[i, j, 1]), (kernel, mode, i, j)


KRAWCZYK_TOL = 1e-9  # the targets: each length within +- this (metres)


def exact_equation(geometry, reference, e, x):
    """g_e at the rational point x (3f Fractions), in exact arithmetic (the model's equations: the
    cable's platform point sum_k C_ek P_k minus its anchor, squared; or a pair's squared distance)."""
    m = geometry.num_cables
    if e < m:
        c, a = reference.conversion[e], geometry.anchors[e]
        return sum((sum(Fraction(float(c[k])) * x[3 * k + d] for k in range(reference.count)) - Fraction(float(a[d]))) ** 2
                   for d in range(3))
    p, q = list(combinations(range(reference.count), 2))[e - m]
    return sum((x[3 * p + d] - x[3 * q + d]) ** 2 for d in range(3))


@pytest.mark.parametrize("mode", DIRECTED + ["nearest"])
@pytest.mark.parametrize("name", ["ipanema3", "cogiro", "segesta", "ipanema1"])
def test_krawczyk_image_holds_the_newton_map_of_every_point(name, mode):
    """K(X) = xt - Y (g(xt) - T) + (I - Y J(X)) (X - xt) contains x - Y (g_rows(x) - t) for every x in
    X and t in T (g(x) - g(xt) = S (x - xt) with a slope matrix S whose rows are Jacobian rows at
    points of X): checked in exact rational arithmetic at corners and inside points of boxes of
    1e-6 to 3e-2 m, with the centre xt at the middle, elsewhere inside, and outside the box, the
    core running in each rounding mode (its bounds of |I - Y J(xt)| and of the curvature terms)."""
    geometry = cdprkit.Geometry.from_yaml(GEOMETRIES / f"{name}.yaml")
    reference, model = interval_model(geometry)
    m, n = geometry.num_cables, model.num_unknowns
    rng = np.random.default_rng(21)
    closest = 0.0  # the largest |value - mid K| / rad K seen: the bound is not loose everywhere
    positions, angles = cdprkit.sample_poses(geometry.workspace, 3, seed=5)
    for position, angle in zip(positions, angles):
        rotation = cdprkit.rotation_xyz(angle)
        lengths = geometry.inverse_kinematics(position, rotation)
        points = cdprkit.pose_to_points(reference, position, rotation).ravel()
        pair_t = [exact_equation(geometry, reference, e, [Fraction(float(v)) for v in reference.points.ravel()])
                  for e in range(m, model.num_equations)]
        for size in (1e-6, 1e-3, 3e-2):
            half = size * rng.uniform(0.3, 1.0, size=n)
            box = np.stack([points - half, points + half], axis=1)
            for where in ("middle", "inside", "outside"):
                centre = {"middle": points, "inside": points + rng.uniform(-0.8, 0.8, n) * half,
                          "outside": points + 1.5 * half * rng.choice([-1.0, 1.0], n)}[where]
                with rounding(mode):
                    K, _, rows, Y = _testing.krawczyk(model, lengths, KRAWCZYK_TOL, box, centre)
                Y = [[Fraction(v) for v in Y[i * n:(i + 1) * n]] for i in range(n)]
                for sample in range(6):
                    if sample < 3:  # corners, where the quadratic terms are largest
                        x = np.where(rng.random(n) < 0.5, box[:, 0], box[:, 1])
                    else:
                        x = rng.uniform(box[:, 0], box[:, 1])
                    xf = [Fraction(float(v)) for v in x]
                    residual = []
                    for r in rows:  # t anywhere in T: a cable's length within +- TOL, or a pair's distance
                        t = (Fraction(float(lengths[r])) + Fraction(KRAWCZYK_TOL) * int(rng.integers(-1, 2))) ** 2 if r < m else pair_t[r - m]
                        residual.append(exact_equation(geometry, reference, r, xf) - t)
                    for i in range(n):
                        value = xf[i] - sum(Y[i][j] * residual[j] for j in range(n))
                        lo, hi = Fraction(float(K[i, 0])), Fraction(float(K[i, 1]))
                        assert lo <= value <= hi, (size, where, i)
                        closest = max(closest, float(abs(value - (lo + hi) / 2) / ((hi - lo) / 2)))
    assert closest > 0.5, closest
