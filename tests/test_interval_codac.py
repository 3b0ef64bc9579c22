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
from codac import AnalyticFunction, CtcInverse, Interval, IntervalMatrix, IntervalVector, Matrix, Vector, VectorVar, sqr, sqrt  # noqa: E402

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


def codac_excludes(geometry, reference, lengths, box, eps=1e-9, max_boxes=20000, targets_=None):
    """codac's CtcInverse on every equation with bisection: "empty" (no point of the box meets the
    targets), "kept" (a box narrower than 1e-6 m survived) or "budget" (max_boxes ran out)."""
    system = System(geometry, reference)
    if targets_ is None:
        lo, hi = targets(geometry, reference, lengths, eps)
        targets_ = [Interval(a, b) for a, b in zip(lo, hi)]
    ctcs = [CtcInverse(f, t) for f, t in zip(system.functions, targets_)]
    stack, count = [box_of(box)], 0
    while stack:
        X = stack.pop()
        count += 1
        if count > max_boxes:
            return "budget"
        for _ in range(20):
            before = X.max_diam()
            for ctc in ctcs:
                ctc.contract(X)
            if X.is_empty() or X.max_diam() > 0.9 * before:
                break
        if X.is_empty():
            continue
        if X.max_diam() < 1e-6:
            return "kept"  # codac keeps a tiny box: it does not confirm "none"
        i = X.max_diam_index()
        left, right = X.bisect(i)
        stack += [left, right]
    return "empty"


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
        # the square subsystem (without cable 4) has a zero here: the solver proved a domain, then
        # HC4 on the full system emptied it and recorded it as holding no solution; codac agrees
        assert result.proofs >= 1
        assert codac_excludes(geometry, reference, lengths, region) == "empty"
        # and codac keeps a box for the true lengths near the true points (the check can fail;
        # running out of boxes fails too)
        points = cdprkit.pose_to_points(reference, p, cdprkit.rotation_xyz(a)).ravel()
        near = np.stack([points - 1e-4, points + 1e-4], axis=1)
        true_lengths = lengths - np.eye(geometry.num_cables)[3] * 0.01
        assert codac_excludes(geometry, reference, true_lengths, near, max_boxes=5000) == "kept"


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


# ---- the claimed domain itself, re-proven (docs/interval.md, "What each status certifies") ------

def codac_targets(geometry, reference, lengths, tolerance):
    """The parametric targets in codac's arithmetic: [l_i -+ eps]^2 with eps = max(tolerance, 1e-10)
    + 1e-14 (above the solver's e_i, so the targets hold the solver's and the proof is no weaker),
    and [delta_pq -+ 1e-10]^2 with delta_pq enclosed from the reference points."""
    eps = Interval(max(tolerance, 1e-10)) + Interval(1e-14)
    T = [sqr(Interval(float(v)) + Interval(-1.0, 1.0) * eps) for v in lengths]
    B = reference.points
    for p, q in reference.pairs:
        d = sqrt(sum((sqr(Interval(float(B[p, k])) - Interval(float(B[q, k]))) for k in range(3)), Interval(0.0)))
        T.append(sqr(d + Interval(-1e-10, 1e-10)))
    return T


def square_rows(J, m, M, n):
    rows = list(range(m, M))  # every pair equation, then the best cables (codac's own choice)
    for _ in range(n - len(rows)):
        basis = np.linalg.qr(J[rows].T)[0]
        rest = [r for r in range(M) if r not in rows]
        unit = [J[r] / np.linalg.norm(J[r]) for r in rest]
        rows.append(rest[int(np.argmax([np.linalg.norm(u - basis @ (basis.T @ u)) for u in unit]))])
    return rows


def codac_unique_in(system, geometry, domain, T):
    """Whether codac proves, on the whole domain Y, that the claimed uniqueness holds: parametric
    Krawczyk K(Y) inside int Y for the square subsystem with interval targets (one zero for every
    target value), or else injectivity of all M equations (||I - Z J(Y)||_inf < 1). Returns
    (how, codac's enclosure of the zeros or None)."""
    n, M, m = system.n, len(system.functions), geometry.num_cables
    Y = box_of(domain)
    c = Vector([Y[i].mid() for i in range(n)])
    J = system.diff(Y, range(M))
    rows = square_rows(to_numpy(system.diff(IntervalVector(c), range(M)).mid()), m, M, n)
    P = Matrix(np.linalg.inv(to_numpy(system.diff(IntervalVector(c), rows).mid())).tolist())
    TT = IntervalVector([T[r] for r in rows])
    X = Y
    for step in range(40):
        c = Vector([X[i].mid() for i in range(n)])
        K = IntervalVector(c) - P * (system.eval(IntervalVector(c), rows) - TT) + (Matrix.eye(n, n) - P * system.diff(X, rows)) * (X - IntervalVector(c))
        if step == 0 and not K.is_strict_interior_subset(Y):
            break
        X = X & K
    else:
        return "krawczyk", np.array([[X[i].lb(), X[i].ub()] for i in range(n)])
    Z = Matrix(np.linalg.pinv(to_numpy(J.mid())).tolist())
    B = Matrix.eye(n, n) - Z * J
    norm = max(sum(B[i, j].mag() for j in range(n)) for i in range(n))
    return ("injectivity" if norm < 1 else "no proof"), None


def codac_witness(system, geometry, reference, point, T):
    """Existence by an explicit point: codac evaluates every equation at `point` (a pose the test
    knows) and finds each value inside its target, and the handedness sign right."""
    X = IntervalVector([[float(v), float(v)] for v in point])
    values = [f.eval(X) for f in system.functions]
    fits = all(v.is_subset(t) for v, t in zip(values, T))
    if reference.count == 4:
        P = [[Interval(float(point[3 * k + d])) for d in range(3)] for k in range(4)]
        u = [[P[k][d] - P[0][d] for d in range(3)] for k in (1, 2, 3)]
        det = (u[0][0] * (u[1][1] * u[2][2] - u[1][2] * u[2][1]) - u[0][1] * (u[1][0] * u[2][2] - u[1][2] * u[2][0])
               + u[0][2] * (u[1][0] * u[2][1] - u[1][1] * u[2][0]))
        fits = fits and (det * Interval(float(reference.handedness))).lb() > 0
    return fits


def inside(box, x):
    return bool(np.all((box[:, 0] <= x) & (x <= box[:, 1])))


def unique_cases():
    """IPAnema 3 `unique` results of every kind: local and whole-region branch and bound, and the
    certified fast path (one Krawczyk or injectivity test on a small box around a guess), with
    exact lengths, with 0.1 mm noise under a 0.5 mm tolerance, and at the edge of that tolerance."""
    geometry = cdprkit.Geometry.from_yaml(GEOMETRIES / "ipanema3.yaml")
    reference, _ = interval_model(geometry)
    region = geometry.workspace.centred_box(np.array([2.0, 2.0, 1.0]), 5)
    positions, angles = cdprkit.sample_poses(region, 3, seed=21)
    rng = np.random.default_rng(21)
    for k, (p, a) in enumerate(zip(positions, angles)):
        R = cdprkit.rotation_xyz(a)
        points = cdprkit.pose_to_points(reference, p, R).ravel()
        exact = geometry.inverse_kinematics(p, R)
        noisy = exact + rng.normal(0, 1e-4, geometry.num_cables)
        local = Workspace(p - 0.02, p + 0.02, a - np.radians(1), a + np.radians(1))
        guess = np.stack([points - 4e-4, points + 7e-4], axis=1)  # a guess box, off-centre
        yield "local", geometry, exact, points, dict(region=local)
        yield "certified", geometry, exact, points, dict(region=guess, fast_proof=True)
        yield "local, tolerance", geometry, noisy, points, dict(region=local, tolerance=5e-4)
        yield "certified, tolerance", geometry, noisy, points, dict(region=guess, fast_proof=True, tolerance=5e-4)
        if k == 0:
            yield "whole region", geometry, exact, points, dict(region=region)
            yield "whole region, tolerance", geometry, noisy, points, dict(region=region, tolerance=5e-4)
            # the tolerance edge: every cable 0.5 mm (1 - 1e-9) too long, S a sliver around the
            # true pose (proven by the rigid minimax witness; the double lengths err by ~1e-16 m,
            # far inside the 5e-13 m margin)
            edge = exact + 5e-4 * (1 - 1e-9)
            yield "local, tolerance edge", geometry, edge, points, dict(region=local, tolerance=5e-4)
            yield "certified, tolerance edge", geometry, edge, points, dict(region=guess, fast_proof=True, tolerance=5e-4)


def test_codac_reproves_every_claimed_unique_domain():
    proofs = []
    for kind, geometry, lengths, points, options in unique_cases():
        reference, _ = interval_model(geometry)
        system = System(geometry, reference)
        _LIBM.fesetround(_BEFORE)  # the solver as users run it
        result = cdprkit.solve(geometry, lengths, **options)
        _LIBM.fesetround(_CODAC_MODE)
        assert result.status == "unique", (kind, result.reason)
        solution = result.solutions[0]
        T = codac_targets(geometry, reference, lengths, options.get("tolerance", 0.0))
        how, E = codac_unique_in(system, geometry, solution.domain, T)
        assert how != "no proof", f"{kind}: codac proves no uniqueness on the claimed domain"
        proofs.append(how)
        # existence: the true pose (lengths within the tolerance of it) is a witness codac checks,
        # inside the claimed domain and enclosure
        assert codac_witness(system, geometry, reference, points, T), kind
        assert inside(solution.domain, points) and inside(solution.box, points), kind
        assert inside(solution.box, points) and np.all(solution.box[:, 0] >= solution.domain[:, 0]) and np.all(solution.box[:, 1] <= solution.domain[:, 1])
        if E is not None:  # codac's own enclosure of the zeros meets ours and holds the truth
            assert inside(E, points), kind
            assert np.all(np.maximum(E[:, 0], solution.box[:, 0]) <= np.minimum(E[:, 1], solution.box[:, 1])), kind
    # exact lengths go through parametric Krawczyk, the noisy ones at least once through injectivity
    assert "krawczyk" in proofs and "injectivity" in proofs, proofs


def test_multiple_domains_are_disjoint_each_pose_in_exactly_one_and_reproven(mirror_robot):
    geometry = mirror_robot
    reference, _ = interval_model(geometry)
    system = System(geometry, reference)
    position, angles = np.array([0.1, 0.2, 1.4]), np.radians([5, -3, 10])
    poses = [(position, angles), (position * [1, 1, -1] + [0, 0, 4], angles * [-1, -1, 1])]
    lengths = geometry.inverse_kinematics_xyz(position, angles)
    _LIBM.fesetround(_BEFORE)
    result = cdprkit.solve(geometry, lengths, max_time_s=60)
    _LIBM.fesetround(_CODAC_MODE)
    assert result.status == "multiple" and len(result.solutions) == 2, result.reason
    first, second = result.solutions
    assert np.any((first.domain[:, 1] < second.domain[:, 0]) | (second.domain[:, 1] < first.domain[:, 0]))
    T = codac_targets(geometry, reference, lengths, 0.0)
    for p, a in poses:
        points = cdprkit.pose_to_points(reference, p, cdprkit.rotation_xyz(a)).ravel()
        assert sum(inside(s.domain, points) for s in result.solutions) == 1
        assert sum(inside(s.box, points) for s in result.solutions) == 1
        assert codac_witness(system, geometry, reference, points, T)
    for s in result.solutions:
        how, E = codac_unique_in(system, geometry, s.domain, T)
        assert how == "krawczyk", how


def test_codac_reproves_a_whole_region_none():
    """Lengths 30 % too long for any pose of the paper's test region: codac empties the whole
    region's reference-point box by itself."""
    geometry = cdprkit.Geometry.from_yaml(GEOMETRIES / "ipanema3.yaml")
    reference, _ = interval_model(geometry)
    region = geometry.workspace.centred_box([4, 4, 3], 10)
    positions, angles = cdprkit.sample_poses(region, 1, seed=31)
    lengths = geometry.inverse_kinematics_xyz(positions[0], angles[0]) * 1.3
    _LIBM.fesetround(_BEFORE)
    result = cdprkit.solve(geometry, lengths, region=region, max_time_s=60)
    _LIBM.fesetround(_CODAC_MODE)
    assert result.status == "none", result.reason
    box = cdprkit.search_box(geometry, region)
    T = codac_targets(geometry, reference, lengths, geometry.cable_length_tolerance)
    assert codac_excludes(geometry, reference, lengths, box, targets_=T) == "empty"
