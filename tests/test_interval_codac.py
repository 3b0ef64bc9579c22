"""Cross-check with an independent interval library, codac (v2, PyPI).

For `unique` results codac re-proves existence and uniqueness by itself: it evaluates the
Krawczyk operator of the square subsystem over our uniqueness domain with its own interval
arithmetic and automatic differentiation, and checks the other equations and the handedness on
its own enclosure. For `none` results codac's forward-backward contractor (CtcInverse) on all
equations, iterated with bisection, must empty the search box.
"""

import ctypes
import ctypes.util
from pathlib import Path

import numpy as np
import pytest

import cdprkit
from cdprkit import Workspace
from cdprkit.fk import interval_model
from cdprkit.fk.interval import solver_params

_LIBM = ctypes.CDLL(ctypes.util.find_library("m"))
_BEFORE = _LIBM.fegetround()
codac = pytest.importorskip("codac")
from codac import AnalyticFunction, CtcInverse, Interval, IntervalMatrix, IntervalVector, Matrix, Vector, VectorVar, sqr  # noqa: E402

# Importing codac switches the whole process's FPU to rounding upwards (its interval library
# relies on that). Give it that mode during its tests only, and round to nearest everywhere else,
# so that numpy in the other test modules computes what it computes without codac.
_CODAC_MODE = _LIBM.fegetround()
_LIBM.fesetround(_BEFORE)


@pytest.fixture(autouse=True)
def codac_rounding():
    _LIBM.fesetround(_CODAC_MODE)
    try:
        yield
    finally:
        _LIBM.fesetround(_BEFORE)

GEOMETRIES = Path(__file__).resolve().parent.parent / "geometries"


def expressions(geometry, reference, x):
    C, A, f = reference.conversion, geometry.anchors, reference.count
    exprs = []
    for i in range(geometry.num_cables):
        terms = []
        for d in range(3):
            u = -float(A[i, d])
            for k in range(f):
                if C[i, k] != 0.0:
                    u = u + float(C[i, k]) * x[3 * k + d]
            terms.append(sqr(u))
        exprs.append(terms[0] + terms[1] + terms[2])
    for p, q in reference.pairs:
        exprs.append(sqr(x[3 * p] - x[3 * q]) + sqr(x[3 * p + 1] - x[3 * q + 1]) + sqr(x[3 * p + 2] - x[3 * q + 2]))
    return exprs


class System:
    """The equations as codac scalar functions (codac's vec() takes at most 10 components)."""

    def __init__(self, geometry, reference):
        self.n = 3 * reference.count
        x = VectorVar(self.n)
        self.functions = [AnalyticFunction([x], e) for e in expressions(geometry, reference, x)]

    def eval(self, X, rows):
        return IntervalVector([self.functions[r].eval(X) for r in rows])

    def diff(self, X, rows):
        J = IntervalMatrix(len(rows), self.n)
        for i, r in enumerate(rows):
            J.set_row(i, self.functions[r].diff(X))
        return J


def targets(geometry, reference, lengths, eps):
    lo = np.maximum(lengths - eps, 0.0) ** 2
    hi = (lengths + eps) ** 2
    d = np.array([reference.distances[p, q] for p, q in reference.pairs])
    return np.concatenate([lo, (d - eps) ** 2]), np.concatenate([hi, (d + eps) ** 2])


def to_numpy(m):
    return np.array([[m[i, j] for j in range(m.cols())] for i in range(m.rows())])


def box_of(array):
    return IntervalVector([[float(a), float(b)] for a, b in array])


def codac_proves(geometry, reference, lengths, solution, eps=1e-9):
    """Krawczyk in codac on our domain for a square subsystem chosen by codac's own midpoint
    Jacobian; then the remaining equations and the orientation on codac's enclosure."""
    n, M = 3 * reference.count, geometry.num_cables + len(reference.pairs)
    system = System(geometry, reference)
    lo, hi = targets(geometry, reference, lengths, eps)
    # Our domain is grown to the edge of what Krawczyk proves; codac re-proves on its inner half.
    centre, radius = solution.domain.mean(axis=1), 0.25 * (solution.domain[:, 1] - solution.domain[:, 0])
    Y = box_of(np.stack([centre - radius, centre + radius], axis=1))
    xt = np.array([Y[i].mid() for i in range(n)])
    J = to_numpy(system.diff(IntervalVector(Vector(list(xt))), range(M)).mid())
    rows = list(range(geometry.num_cables, M))  # every pair equation, then the best cables
    for _ in range(n - len(rows)):
        basis = np.linalg.qr(J[rows].T)[0]
        rest = [r for r in range(M) if r not in rows]
        scores = [np.linalg.norm(J[r] / np.linalg.norm(J[r]) - basis @ (basis.T @ (J[r] / np.linalg.norm(J[r])))) for r in rest]
        rows.append(rest[int(np.argmax(scores))])
    P = Matrix(np.linalg.inv(J[rows]).tolist())
    # Existence test with the given lengths themselves (squares enclosed by codac) and the exact
    # platform distances; the other equations are then checked against the tolerance.
    exact = [sqr(Interval(float(v))) for v in lengths] + [sqr(Interval(float(reference.distances[p, q]))) for p, q in reference.pairs]
    T = IntervalVector([exact[r] for r in rows])
    X = Y
    proved = False
    for _ in range(30):
        c = Vector([X[i].mid() for i in range(n)])
        Fc = system.eval(IntervalVector(c), rows) - T
        K = IntervalVector(c) - P * Fc + (Matrix.eye(n, n) - P * system.diff(X, rows)) * (X - IntervalVector(c))
        if X is Y:
            proved = K.is_strict_interior_subset(Y)
            if not proved:
                return False, None
        X = X & K
    E = np.array([[X[i].lb(), X[i].ub()] for i in range(n)])
    others = [r for r in range(M) if r not in rows]
    values = system.eval(X, range(M))
    filters_hold = all(lo[r] <= values[r].lb() and values[r].ub() <= hi[r] for r in others)
    return proved and filters_hold, E


CASES = [("ipanema3", 0), ("ipanema3", 1), ("cogiro", 2), ("segesta", 3)]


@pytest.mark.parametrize("name,seed", CASES)
def test_codac_agrees_on_existence_and_uniqueness(name, seed):
    geometry = cdprkit.Geometry.from_yaml(GEOMETRIES / f"{name}.yaml")
    reference, _ = interval_model(geometry)
    positions, angles = cdprkit.sample_poses(geometry.workspace, 3, seed=seed)
    for p, a in zip(positions, angles):
        R = cdprkit.rotation_xyz(a)
        lengths = geometry.inverse_kinematics(p, R)
        half = 0.02 if name != "segesta" else 0.002
        region = Workspace(p - half, p + half, a - np.radians(1), a + np.radians(1))
        result = cdprkit.solve(geometry, lengths, region=region)
        assert result.status == "unique"
        ok, E = codac_proves(geometry, reference, lengths, result.solutions[0])
        assert ok, "codac could not confirm the proven solution"
        # codac's enclosure is for the lengths exactly as given (a point problem): the pose computed
        # in double precision lies within rounding of it
        points = cdprkit.pose_to_points(reference, p, R).ravel()
        assert np.all((E[:, 0] - 1e-12 <= points) & (points <= E[:, 1] + 1e-12))
        # codac's enclosure and ours describe the same solution
        ours = result.solutions[0].box
        assert np.all(np.maximum(E[:, 0], ours[:, 0]) <= np.minimum(E[:, 1], ours[:, 1]))


def codac_excludes(geometry, reference, lengths, box, eps=1e-9, max_boxes=20000):
    system = System(geometry, reference)
    lo, hi = targets(geometry, reference, lengths, eps)
    ctcs = [CtcInverse(f, Interval(a, b)) for f, a, b in zip(system.functions, lo, hi)]
    stack, count = [box_of(box)], 0
    while stack:
        X = stack.pop()
        count += 1
        if count > max_boxes:
            return False
        for _ in range(20):
            before = X.max_diam()
            for ctc in ctcs:
                ctc.contract(X)
            if X.is_empty() or X.max_diam() > 0.9 * before:
                break
        if X.is_empty():
            continue
        if X.max_diam() < 1e-6:
            return False  # codac keeps a tiny box: it does not confirm "none"
        i = X.max_diam_index()
        left, right = X.bisect(i)
        stack += [left, right]
    return True


@pytest.mark.parametrize("name,seed", [("ipanema3", 4), ("cogiro", 5)])
def test_codac_agrees_on_none(name, seed):
    geometry = cdprkit.Geometry.from_yaml(GEOMETRIES / f"{name}.yaml")
    reference, _ = interval_model(geometry)
    positions, angles = cdprkit.sample_poses(geometry.workspace, 2, seed=seed)
    for p, a in zip(positions, angles):
        lengths = geometry.inverse_kinematics_xyz(p, a)
        lengths[3] += 0.01
        region = cdprkit.search_box(geometry, Workspace(p - 0.02, p + 0.02, a - np.radians(1), a + np.radians(1)))
        result = cdprkit.solve(geometry, lengths, region=region)
        assert result.status == "none"
        assert codac_excludes(geometry, reference, lengths, region)
        # and codac does not exclude the true lengths (the check can fail)
        assert not codac_excludes(geometry, reference, lengths - np.eye(geometry.num_cables)[3] * 0.01, region, max_boxes=300)


def test_codac_confirms_injectivity_behind_a_tolerance_proof():
    """With noisy lengths and a 0.5 mm tolerance, certified proves uniqueness by injectivity of all
    the equations on its domain (docs/interval.md). codac recomputes the interval Jacobian of all
    M equations over that domain with its own arithmetic and differentiation, and checks
    ||I - Z J(Y)||_inf < 1 for a least-squares left inverse Z of its midpoint Jacobian."""
    geometry = cdprkit.Geometry.from_yaml(GEOMETRIES / "ipanema3.yaml")
    reference, model = interval_model(geometry)
    system = System(geometry, reference)
    n, M = 3 * reference.count, geometry.num_cables + len(reference.pairs)
    positions, angles = cdprkit.sample_poses(geometry.workspace.centred_box(np.array([2.0, 2.0, 1.0]), 5), 3, seed=4)
    rng = np.random.default_rng(4)
    for p, a in zip(positions, angles):
        R = cdprkit.rotation_xyz(a)
        lengths = geometry.inverse_kinematics(p, R) + rng.normal(0, 1e-4, geometry.num_cables)
        points = cdprkit.pose_to_points(reference, p, R).ravel() + 3e-4
        region = np.stack([points - 7e-4, points + 7e-4], axis=1)
        result = model.solve(lengths, region, solver_params({"fast_proof": True, "tolerance": 5e-4}))
        assert result["status"] == "unique" and result["boxes"] == 1, result["reason"]
        domain = result["solutions"][0]["domain"]
        Y = box_of(domain)
        J = system.diff(Y, range(M))
        Jmid = to_numpy(J.mid())
        Z = Matrix(np.linalg.pinv(Jmid).tolist())
        B = Matrix.eye(n, n) - Z * J
        norm = max(sum(B[i, j].mag() for j in range(n)) for i in range(n))
        assert norm < 0.99, norm
        # the domain is wider than a parametric proof could use: the tolerance spreads the poses
        assert np.max(domain[:, 1] - domain[:, 0]) > 2 * 7e-4
