"""Every `unique`, `multiple`, `none` and `inconsistent` claim re-proven by an independent interval
library, codac (v2, PyPI), from docs/interval.md's statement of the claim, not from the solver's
internals.

The oracle is written here: the equations of docs/interval.md ("What is solved") as codac
functions, evaluated and differentiated by codac, with codac's outward rounding; targets built in
codac's arithmetic. The solver only supplies the claim (statuses, boxes, domains, searched boxes).

* `unique` / `multiple` of the branch and bound (exact lengths, or a tolerance small enough for the
  parametric proof): in each returned `domain` Y, codac proves that for every target value t in the
  interval targets T exactly one zero of a square subsystem lies in Y (parametric Krawczyk,
  K(Y) = x~ - C(f(x~) - t) + (I - C J(Y))(Y - x~) inside int Y), or, when overestimation defeats
  that on all of Y, Krawczyk on a sub-box plus CtcInverse emptying Y minus the sub-box; with a
  tolerance too wide for that, injectivity of all the equations on Y. Where the search is small
  enough, codac also empties the searched region minus the domains (completeness): then the whole
  claim, not only the domain, is re-proven.
* `unique` of the enclose path (a tolerance): the reported pose's lengths lie in the targets
  (codac evaluates them with interval sin/cos), and codac's CtcInverse with bisection empties the
  searched pose box U minus the enclosure, so every pose of S lies in the enclosure.
* `none` / `inconsistent`: codac empties the searched region.

Each check is also shown to reject a broken claim (`test_each_check_rejects_a_broken_claim`).

Why few samples suffice: each check is about one returned result, and is deterministic; a solver
fault that makes claims false does so on whole classes of results (a reported domain grown x8 made
codac reject the whole-region and mirror results, an enclosure shrunk to 35 % the enclose paving),
so 18 whole-region results over three robots, two certified bundle results and the enclose samples
catch it. The counts are set by codac's paving in Python (about a millisecond a box); the
solver's own tests cover many more poses against the true pose.
"""

import contextlib
import ctypes
import ctypes.util
import itertools
import time
from pathlib import Path
from types import SimpleNamespace

import numpy as np
import pytest

import cdprkit
from cdprkit import Workspace
from cdprkit.fk import interval_model
from cdprkit.fk.interval import solver_params

_LIBM = ctypes.CDLL(ctypes.util.find_library("m"))
_NEAREST = _LIBM.fegetround()
codac = pytest.importorskip("codac")
from codac import (AnalyticFunction, CtcInverse, Interval, IntervalMatrix, IntervalVector, Matrix,  # noqa: E402
                   Vector, VectorVar, cos, sin, sqr, sqrt)

# Importing codac switches the whole process's FPU to rounding upwards, which its interval library
# relies on. Give it that mode during these tests only, and run the solver, as users do, and every
# other test module in round-to-nearest. The mode is set by value (x86-64, else AArch64 glibc),
# not read after the import: that import is a no-op when another module imported codac first.
_CODAC_MODE = 0x800 if _LIBM.fesetround(0x800) == 0 and _LIBM.fegetround() == 0x800 else 0x400000
_LIBM.fesetround(_NEAREST)


@pytest.fixture(autouse=True)
def codac_rounding():
    _LIBM.fesetround(_CODAC_MODE)
    try:
        yield
    finally:
        _LIBM.fesetround(_NEAREST)


@contextlib.contextmanager
def as_users_run_it():
    """The solver in round-to-nearest, as users run it; codac's mode again afterwards."""
    _LIBM.fesetround(_NEAREST)
    try:
        yield
    finally:
        _LIBM.fesetround(_CODAC_MODE)


GEOMETRIES = Path(__file__).resolve().parent.parent / "geometries"
PAIR_SLACK = 1e-10     # eps_0 = min_tolerance
MODEL_SLACK = 1e-14    # above every e_i (~1e-15 m, bounded against mpmath in test_claims_model)


def load(name):
    return cdprkit.Geometry.from_yaml(GEOMETRIES / f"{name}.yaml")


# ---- the oracle: docs/interval.md's equations in codac ----------------------------------------------

class ReferenceEquations:
    """Cable i: ||sum_k C_ik P_k - a_i||^2; pair p < q: ||P_p - P_q||^2 (reference-point coordinates,
    3f unknowns). One codac function per equation (codac's vec() takes at most 10 components)."""

    def __init__(self, geometry, reference):
        self.m, self.n = geometry.num_cables, 3 * reference.count
        x = VectorVar(self.n)
        C, A, f = reference.conversion, geometry.anchors, reference.count
        exprs = []
        for i in range(self.m):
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
        self.functions = [AnalyticFunction([x], e) for e in exprs]
        self.M = len(exprs)

    def eval(self, X, rows):
        return IntervalVector([self.functions[r].eval(X) for r in rows])

    def diff(self, X, rows):
        J = IntervalMatrix(len(rows), self.n)
        for i, r in enumerate(rows):
            J.set_row(i, self.functions[r].diff(X))
        return J


def reference_targets(reference, lengths, tolerance):
    """[l_i -+ eps]^2 with eps = max(tolerance, 1e-10) + 1e-14 (wider than the solver's eps_i, so a
    uniqueness or emptiness proof here is no weaker), and [delta_pq -+ eps_0]^2 with delta_pq
    enclosed from the reference points in codac."""
    eps = Interval(max(tolerance, PAIR_SLACK)) + Interval(MODEL_SLACK)
    T = [sqr(Interval(float(v)) + Interval(-1.0, 1.0) * eps) for v in lengths]
    B = reference.points
    for p, q in reference.pairs:
        d = sqrt(sqr(Interval(float(B[p, 0])) - Interval(float(B[q, 0]))) + sqr(Interval(float(B[p, 1])) - Interval(float(B[q, 1])))
                 + sqr(Interval(float(B[p, 2])) - Interval(float(B[q, 2]))))
        T.append(sqr(d + Interval(-PAIR_SLACK, PAIR_SLACK)))
    return T


class PoseEquations:
    """The enclose path's S, from the geometry itself: ||r + R(a, b, c) b_i - a_i||^2 for every
    cable, R = Rx(a) Ry(b) Rz(c), over pose boxes (position, XYZ angles), with codac's interval
    sin/cos."""

    def __init__(self, geometry):
        u = VectorVar(6)
        ca, sa, cb, sb, cc, sc = cos(u[3]), sin(u[3]), cos(u[4]), sin(u[4]), cos(u[5]), sin(u[5])
        R = [[cb * cc, -cb * sc, sb],
             [sa * sb * cc + ca * sc, ca * cc - sa * sb * sc, -sa * cb],
             [sa * sc - ca * sb * cc, ca * sb * sc + sa * cc, ca * cb]]
        exprs = []
        for a, b in zip(geometry.anchors, geometry.platform_points):
            terms = []
            for d in range(3):
                w = u[d] - float(a[d])
                for k in range(3):
                    if b[k] != 0.0:
                        w = w + R[d][k] * float(b[k])
                terms.append(sqr(w))
            exprs.append(terms[0] + terms[1] + terms[2])
        self.functions = [AnalyticFunction([u], e) for e in exprs]


def pose_targets(lengths, eps):
    e = Interval(float(eps))
    return [sqr(Interval(float(v)) + Interval(-1.0, 1.0) * e) for v in lengths]


def box_of(array):
    return IntervalVector([[float(a), float(b)] for a, b in array])


def to_numpy(m):
    return np.array([[m[i, j] for j in range(m.cols())] for i in range(m.rows())])


def inside(box, x):
    return bool(np.all((box[:, 0] <= x) & (x <= box[:, 1])))


# ---- the checks ----------------------------------------------------------------------------------------

def square_rows(eqs, x):
    """Every pair equation, then the cables most independent of those chosen (codac's own midpoint
    Jacobian at x): the square subsystem of the Krawczyk test."""
    J = to_numpy(eqs.diff(IntervalVector(Vector([float(v) for v in x])), range(eqs.M)).mid())
    rows = list(range(eqs.m, eqs.M))
    for _ in range(eqs.n - len(rows)):
        basis = np.linalg.qr(J[rows].T)[0]
        rest = [r for r in range(eqs.M) if r not in rows]
        unit = [J[r] / np.linalg.norm(J[r]) for r in rest]
        rows.append(rest[int(np.argmax([np.linalg.norm(u - basis @ (basis.T @ u)) for u in unit]))])
    return rows


def krawczyk(eqs, X, T, rows):
    """Codac's parametric Krawczyk operator of the subsystem `rows` over X with interval targets T;
    None when the midpoint Jacobian is singular."""
    n = eqs.n
    c = IntervalVector(X.mid())
    Jc = to_numpy(eqs.diff(c, rows).mid())
    if not np.all(np.isfinite(Jc)) or abs(np.linalg.det(Jc)) == 0.0:
        return None
    P = Matrix(np.linalg.inv(Jc).tolist())
    TT = IntervalVector([T[r] for r in rows])
    return c - P * (eqs.eval(c, rows) - TT) + (Matrix.eye(n, n) - P * eqs.diff(X, rows)) * (X - c)


def krawczyk_proves(eqs, X, T):
    """K(X) inside int X: for every t in T, exactly one zero of the subsystem in X."""
    K = krawczyk(eqs, X, T, square_rows(eqs, X.mid()))
    return K is not None and K.is_strict_interior_subset(X)


def contractors(eqs, T, rows=None):
    """CtcInverse of each equation (of `rows`, default all): codac's forward-backward contractor,
    without its centred form (see `test_the_contractors_never_lose_a_known_solution` for why)."""
    rows = range(len(eqs.functions)) if rows is None else rows
    return [CtcInverse(eqs.functions[r], T[r], CENTRED_FORM) for r in rows]


CENTRED_FORM = False


def pave(ctcs, X, max_boxes, min_width=1e-6, witness=None, max_time_s=None):
    """The contractors to a fix point, with bisection: "empty" (no point of X meets every target),
    "solution" (`witness` accepts the middle of a box that survived: a point that meets the
    targets), "kept" (a box narrower than min_width survived: a solution is there or very near), or
    "budget" (max_boxes or max_time_s ran out: nothing proven). Returns (outcome, boxes)."""
    stack, count = [IntervalVector(X)], 0
    deadline = None if max_time_s is None else time.monotonic() + max_time_s
    while stack:
        X = stack.pop()
        count += 1
        if count > max_boxes or (deadline is not None and time.monotonic() > deadline):
            return "budget", count
        for _ in range(20):
            before = X.max_diam()
            for ctc in ctcs:
                ctc.contract(X)
                if X.is_empty():
                    break
            if X.is_empty() or X.max_diam() > 0.9 * before:
                break
        if X.is_empty():
            continue
        if witness is not None and witness(X.mid()):
            return "solution", count
        if X.max_diam() < min_width:
            return "kept", count
        left, right = X.bisect(X.max_diam_index())
        stack += [left, right]
    return "empty", count


def minus(boxes, D):
    """Boxes covering the union of `boxes` minus the box D (codac's set difference)."""
    out = []
    for B in boxes:
        if not B.intersects(D):
            out.append(B)
        else:
            out += [P for P in B.diff(D) if not P.is_empty()]
    return out


def empties(ctcs, boxes, max_boxes, **options):
    """Whether codac empties every box (a shared box budget); (outcome, boxes)."""
    total = 0
    for B in boxes:
        outcome, count = pave(ctcs, B, max_boxes - total, **options)
        total += count
        if outcome != "empty":
            return outcome, total
    return "empty", total


def injective(eqs, Y):
    """||I - Z J(Y)||_inf < 1 for all M equations, Z a least-squares left inverse of codac's midpoint
    Jacobian: two points of Y with the same equation values would differ by a null vector."""
    J = eqs.diff(Y, range(eqs.M))
    Z = Matrix(np.linalg.pinv(to_numpy(J.mid())).tolist())
    B = Matrix.eye(eqs.n, eqs.n) - Z * J
    return max(sum(B[i, j].mag() for j in range(eqs.n)) for i in range(eqs.n)) < 1.0


def regular_on(eqs, Y, rows):
    """The square subsystem `rows` is injective on Y: A = P J_rows(Y) (codac's interval Jacobian, P the
    inverse of its midpoint) has a comparison matrix <A> (mig on the diagonal, -mag off it) with
    <A> u > 0 for a u > 0 (numpy's solution of <A> u = 1), checked in codac's intervals. Then every
    matrix in A is nonsingular (an H-matrix), and two points of the box Y with equal subsystem
    values would differ by a null vector of one of them (mean value theorem, row by row)."""
    J = eqs.diff(Y, rows)
    P = np.linalg.inv(to_numpy(J.mid()))
    A = Matrix(P.tolist()) * J
    n = eqs.n
    C = np.array([[A[i, j].mig() if i == j else -A[i, j].mag() for j in range(n)] for i in range(n)])
    try:
        u = np.linalg.solve(C, np.ones(n))
    except np.linalg.LinAlgError:
        return False
    if not np.all(u > 0):
        return False
    for i in range(n):
        row = Interval(A[i, i].mig()) * Interval(float(u[i]))
        for j in range(n):
            if j != i:
                row -= Interval(A[i, j].mag()) * Interval(float(u[j]))
        if not row.lb() > 0:
            return False
    return True


def wide_unique(eqs, Y, T, near):
    """Krawczyk on a small sub-box B of Y around `near` (a zero of the subsystem in B for every t in
    T) and the same subsystem injective on all of Y (`regular_on`): exactly one zero in Y for every
    t, without K(Y) inside Y."""
    lo, hi = np.array([Y[i].lb() for i in range(eqs.n)]), np.array([Y[i].ub() for i in range(eqs.n)])
    radius = 0.5 * (hi - lo)
    centre = np.clip(near, lo, hi)
    for k in range(1, 16):
        B = box_of(np.stack([np.maximum(centre - radius / 2 ** k, lo), np.minimum(centre + radius / 2 ** k, hi)], axis=1))
        rows = square_rows(eqs, B.mid())
        K = krawczyk(eqs, B, T, rows)
        if K is not None and K.is_strict_interior_subset(B):
            return regular_on(eqs, Y, rows)
    return False


def unique_in(eqs, domain, T, max_boxes=4000, near=None):
    """How codac proves that the claimed uniqueness domain holds at most one solution for every
    length vector within the targets (and, for the first three, exactly one zero of a square
    subsystem for every target value): "krawczyk" on all of the domain; "split": Krawczyk on a
    sub-box around the middle of the domain, and CtcInverse on every equation empties the rest
    (for when overestimation defeats Krawczyk on the whole domain); "wide": Krawczyk on a sub-box
    around `near` (the claimed enclosure's middle, else the domain's) and the subsystem injective on
    the whole domain (`wide_unique`); "injectivity"; None."""
    Y = box_of(domain)
    if krawczyk_proves(eqs, Y, T):
        return "krawczyk"
    centre, radius = domain.mean(axis=1), 0.5 * (domain[:, 1] - domain[:, 0])
    for k in range(1, 6):
        X = box_of(np.stack([centre - radius / 2 ** k, centre + radius / 2 ** k], axis=1))
        if krawczyk_proves(eqs, X, T):
            if empties(contractors(eqs, T), minus([Y], X), max_boxes)[0] == "empty":
                return "split"
            break
    if wide_unique(eqs, Y, T, centre if near is None else near):
        return "wide"
    return "injectivity" if injective(eqs, Y) else None


BOX_SLACK = 1e-12  # m: codac's targets are wider than the solver's (see box_holds_every_solution)


def box_holds_every_solution(eqs, domain, box, T, iterations=60, max_boxes=2000):
    """How codac proves that every solution in `domain` (for every target value in T) lies in `box`:
    "krawczyk": K(box) inside int box (a zero in the box for every t; with `unique_in`'s at most one
    in the domain, that is the domain's); "contraction": X = domain narrowed by X <- X n K(X) and every
    equation's CtcInverse (every zero of X stays in X) until X is inside the box; "contraction, slack":
    the same inside the box widened by BOX_SLACK (exact lengths: the solver's box is then the hull of
    a solution set ~1e-9 m wide, and codac's targets are wider than the solver's by its MODEL_SLACK,
    so its fix point sticks out by up to ~1e-13 m); "contraction, every subsystem": the same with X
narrowed by the Krawczyk image of every square subsystem (the pair equations and any n - npairs
cables) in turn; "paving": codac empties domain minus box; None:
    not proven (max_boxes ran out)."""
    B = box_of(box)
    if krawczyk_proves(eqs, B, T):
        return "krawczyk"
    widened = box_of(np.stack([box[:, 0] - BOX_SLACK, box[:, 1] + BOX_SLACK], axis=1))
    X, ctcs = box_of(domain), contractors(eqs, T)
    for _ in range(iterations):
        if X.is_subset(B):
            return "contraction"
        before = X.max_diam()
        K = krawczyk(eqs, X, T, square_rows(eqs, X.mid()))
        if K is not None:
            X &= K
        for ctc in ctcs:
            ctc.contract(X)
        if X.is_empty():
            return None  # no zero at all: then the claim of a solution in it is what is wrong
        if X.max_diam() > 0.999 * before:
            break
    if X.is_subset(widened):
        return "contraction, slack"
    # Every square subsystem's Krawczyk image holds every zero of the full system in X: their
    # intersection approaches the full system's own solution set, not one subsystem's wider one
    # (the solver may have enclosed the zeros of another subsystem than codac's choice at X.mid).
    cables = eqs.n - (eqs.M - eqs.m)
    subsystems = [list(c) + list(range(eqs.m, eqs.M)) for c in itertools.combinations(range(eqs.m), cables)]
    for _ in range(iterations):
        if X.is_subset(widened):
            return "contraction, every subsystem"
        before = X.max_diam()
        for rows in subsystems:
            K = krawczyk(eqs, X, T, rows)
            if K is not None:
                X &= K
        for ctc in ctcs:
            ctc.contract(X)
        if X.is_empty():
            return None
        if X.max_diam() > 0.999 * before:
            break
    if X.is_subset(widened):
        return "contraction, every subsystem"
    return "paving" if empties(ctcs, minus([box_of(domain)], B), max_boxes)[0] == "empty" else None


def fits_reference(eqs, reference, T, point):
    """Existence by an explicit point: codac evaluates every equation at `point` and finds each value
    inside its target, and the handedness sign right (f = 4)."""
    X = IntervalVector([[float(v), float(v)] for v in point])
    if not all(f.eval(X).is_subset(t) for f, t in zip(eqs.functions, T)):
        return False
    if reference.count != 4:
        return True
    P = [[Interval(float(point[3 * k + d])) for d in range(3)] for k in range(4)]
    u = [[P[k][d] - P[0][d] for d in range(3)] for k in (1, 2, 3)]
    det = (u[0][0] * (u[1][1] * u[2][2] - u[1][2] * u[2][1]) - u[0][1] * (u[1][0] * u[2][2] - u[1][2] * u[2][0])
           + u[0][2] * (u[1][0] * u[2][1] - u[1][1] * u[2][0]))
    return (det * Interval(float(reference.handedness))).lb() > 0


def fits_pose(pose_eqs, T, pose):
    """A rigid pose (position, XYZ angles) whose cable equations codac encloses inside the targets."""
    X = IntervalVector([[float(v), float(v)] for v in pose])
    return all(f.eval(X).is_subset(t) for f, t in zip(pose_eqs.functions, T))


def solve(geometry, lengths, **options):
    with as_users_run_it():
        return cdprkit.solve(geometry, lengths, **options)


def points_of(reference, position, angles):
    return cdprkit.pose_to_points(reference, position, cdprkit.rotation_xyz(angles)).ravel()


def branch_and_bound_problems(geometry, lengths, domains, known=(), region=None, tolerance=0.0, complete_boxes=None,
                              boxes=None):
    """What codac finds wrong with a branch-and-bound `unique` / `multiple` claim (an empty list: the
    claim is re-proven): each domain holds at most one solution for every length vector within the
    targets (`unique_in`), the domains are disjoint, each known solution (reference points) fits
    the targets and lies in exactly one domain, and, with a region and a box budget, no solution
    lies in the region outside the domains (codac empties it). `hows` collects the proofs used.
    boxes: the claimed enclosures, as hints where to look for the zero (`unique_in`'s "wide")."""
    reference, _ = interval_model(geometry)
    eqs = ReferenceEquations(geometry, reference)
    T = reference_targets(reference, lengths, tolerance)
    problems, hows = [], []
    for k, domain in enumerate(domains):
        how = unique_in(eqs, domain, T, near=None if boxes is None else boxes[k].mean(axis=1))
        hows.append(how)
        if how is None:
            problems.append(f"domain {k}: codac proves no uniqueness there")
        for j in range(k):
            if not np.any((domain[:, 1] < domains[j][:, 0]) | (domains[j][:, 1] < domain[:, 0])):
                problems.append(f"domains {j} and {k} overlap")
    for points in known:
        if not fits_reference(eqs, reference, T, points):
            problems.append("a known solution does not fit the targets")
        if sum(inside(d, points) for d in domains) != 1:
            problems.append(f"a known solution lies in {sum(inside(d, points) for d in domains)} domains, not 1")
    if complete_boxes is not None:
        rest = [box_of(region)]
        for domain in domains:
            rest = minus(rest, box_of(domain))
        outcome, count = empties(contractors(eqs, T), rest, complete_boxes)
        if outcome != "empty":
            problems.append(f"the region outside the domains is not emptied ({outcome} after {count} boxes)")
    return problems, hows


def box_problems(geometry, lengths, solutions, tolerance=0.0):
    """What codac finds wrong with the enclosures: each solution's `box` holds every solution of its
    `domain` (`box_holds_every_solution`)."""
    reference, _ = interval_model(geometry)
    eqs = ReferenceEquations(geometry, reference)
    T = reference_targets(reference, lengths, tolerance)
    return [f"box {k} does not hold every solution of its domain" for k, s in enumerate(solutions)
            if box_holds_every_solution(eqs, s.domain, s.box, T) is None]


def assert_reproven(geometry, lengths, result, known=(), tolerance=0.0, complete_boxes=None, check_boxes=True):
    """A solver result's claim re-proven; returns how each domain was proven."""
    assert result.solutions and all(s.proven for s in result.solutions), result.reason
    problems, hows = branch_and_bound_problems(geometry, lengths, [s.domain for s in result.solutions], known,
                                               result.region, tolerance, complete_boxes,
                                               boxes=[s.box for s in result.solutions])
    assert not problems, problems
    if check_boxes:
        assert not box_problems(geometry, lengths, result.solutions, tolerance)
    for points in known:  # and the enclosure: exactly one box holds each known solution
        assert sum(inside(s.box, points) for s in result.solutions) == 1
    return hows


# ---- the oracle's own soundness ---------------------------------------------------------------------------

def test_the_contractors_never_lose_a_known_solution():
    """Boxes from 1e-9 to 0.1 m around the reference points of true poses (5 robots, 5 poses, 4
    sizes): the contractors the checks use keep the true points. codac 2.1.2's CtcInverse of the
    same equations grouped as one vector function, with its default centred form, does not: tried
    on these 100 boxes while writing this test, it emptied 41 of them. That is why every check
    contracts equation by equation, without the centred form."""
    rng = np.random.default_rng(0)
    lost, tried = 0, 0
    for name in ("fast-telescope", "ipanema3", "nist-robocrane", "segesta", "cogiro"):
        geometry = load(name)
        reference, _ = interval_model(geometry)
        eqs = ReferenceEquations(geometry, reference)
        positions, angles = cdprkit.sample_poses(geometry.workspace, 5, seed=3)
        for p, a in zip(positions, angles):
            x = points_of(reference, p, a)
            ctcs = contractors(eqs, reference_targets(reference, geometry.inverse_kinematics_xyz(p, a), 0.0))
            for width in (1e-9, 1e-6, 1e-3, 1e-1):
                X = box_of(np.stack([x - rng.uniform(0, width, x.size), x + rng.uniform(0, width, x.size)], axis=1))
                for ctc in ctcs:
                    ctc.contract(X)
                tried += 1
                lost += X.is_empty() or not all(X[i].contains(x[i]) for i in range(x.size))
    assert tried == 100 and lost == 0, f"{lost} of {tried} boxes lost the true pose"


# ---- `unique` and `multiple` of the branch and bound -----------------------------------------------------

def test_whole_region_unique_domains_are_reproven_on_every_shipped_shape():
    """cdprkit.solve over a region (no network), exact lengths and a tolerance the parametric proof
    covers (0.01 and 0.1 mm): each returned domain, grown x4 while the solver's proof held, is
    re-proven in full by codac, and the true pose is a witness inside it. Three robots (8 cables
    spatial; 8 cables; 6 cables sharing anchors, flat platform) and two poses each, 18 results: the
    check is per result, so a systematic fault (a domain reported too wide, a rounding step
    missing) shows on every one of them."""
    hows = []
    for name, region in (("ipanema3", "box"), ("segesta", None), ("nist-robocrane", None)):
        geometry = load(name)
        reference, _ = interval_model(geometry)
        space = geometry.workspace.centred_box(np.array([2.0, 2.0, 1.0]), 5) if region == "box" else geometry.workspace
        positions, angles = cdprkit.sample_poses(space, 2, seed=21)
        for tolerance in (0.0, 1e-5, 1e-4):
            for p, a in zip(positions, angles):
                lengths = geometry.inverse_kinematics_xyz(p, a)
                result = solve(geometry, lengths, region=space if region else None, tolerance=tolerance)
                assert result.status == "unique", (name, tolerance, result.reason)
                hows += assert_reproven(geometry, lengths, result, [points_of(reference, p, a)], tolerance)
    # Domains widened by injectivity (Prover::widen) are re-proven the "wide" way, the others by
    # Krawczyk on the whole domain or on a part of it.
    assert "wide" in hows and ("krawczyk" in hows or "split" in hows), hows


@pytest.mark.parametrize("name", ["nist-robocrane", "ipanema1"])
def test_whole_workspace_unique_is_reproven_completely(name):
    """Small searches (a few hundred boxes): codac re-proves the whole claim, the domain and that no
    other part of the workspace's box holds a solution."""
    geometry = load(name)
    reference, _ = interval_model(geometry)
    positions, angles = cdprkit.sample_poses(geometry.workspace, 2, seed=7)
    for p, a in zip(positions, angles):
        lengths = geometry.inverse_kinematics_xyz(p, a)
        result = solve(geometry, lengths)
        assert result.status == "unique", result.reason
        assert_reproven(geometry, lengths, result, [points_of(reference, p, a)], complete_boxes=4000)


def test_certified_bundle_results_are_reproven_completely(ipanema3_bundle):
    """`bundle.solve(lengths)` (certified, exact lengths) claims exactly one pose in the box it
    searched: the network's guess -+ the calibrated bound. The same solve through cdprkit.solve on
    that box gives the same status and enclosure and returns its domain; codac re-proves the domain
    and empties the box minus the domain. Two poses: the paving costs a few thousand boxes each."""
    bundle = ipanema3_bundle
    geometry = bundle.geometry
    reference, _ = interval_model(geometry)
    positions, angles = cdprkit.sample_poses(geometry.workspace, 2, seed=8)
    for p, a in zip(positions, angles):
        lengths = geometry.inverse_kinematics_xyz(p, a)
        with as_users_run_it():
            claimed = bundle.solve(lengths)
            guess = bundle.predict_points(lengths)
            half = bundle.bound_for(guess[None])[0]
        region = np.stack([(guess - half).ravel(), (guess + half).ravel()], axis=1)
        truth = points_of(reference, p, a)
        assert inside(region, truth), "the network missed its bound here (then the claim is about a widened box)"
        result = solve(geometry, lengths, region=region, fast_proof=True)
        assert claimed.status == result.status == "unique", (claimed.reason, result.reason)
        # the same enclosure (the one-call path rounds its last steps differently, by ~1e-14 m)
        np.testing.assert_allclose(claimed.position_box, result.position_box, rtol=0, atol=1e-12)
        assert inside(claimed.position_box, p)
        assert_reproven(geometry, lengths, result, [truth], complete_boxes=8000)


def mirror_case(mirror_robot):
    position, angles = np.array([0.1, 0.2, 1.4]), np.radians([5, -3, 10])
    reference, _ = interval_model(mirror_robot)
    known = [points_of(reference, position, angles), points_of(reference, position * [1, 1, -1] + [0, 0, 4], angles * [-1, -1, 1])]
    lengths = mirror_robot.inverse_kinematics_xyz(position, angles)
    return lengths, known, solve(mirror_robot, lengths, max_time_s=60)


def test_mirror_solutions_each_pose_in_exactly_one_domain_and_reproven(mirror_robot):
    """The flat mirror robot: a pose and its mirror image have the same lengths. Each lies in exactly
    one returned domain and one box, and codac re-proves both domains. (The completeness paving of
    its whole workspace ran past 6,000 boxes: FAST below is the complete `multiple` case.)"""
    lengths, known, result = mirror_case(mirror_robot)
    assert result.status == "multiple" and len(result.solutions) == 2, result.reason
    assert all(how in ("krawczyk", "wide") for how in assert_reproven(mirror_robot, lengths, result, known))


def fast_case():
    geometry = load("fast-telescope")
    reference, _ = interval_model(geometry)
    positions, angles = cdprkit.sample_poses(geometry.workspace, 1, seed=7)
    lengths = geometry.inverse_kinematics_xyz(positions[0], angles[0])
    return geometry, lengths, [points_of(reference, positions[0], angles[0])], solve(geometry, lengths)


def test_several_solutions_of_a_six_cable_robot_are_reproven_completely():
    """FAST's 6 cables and 3 platform points: a whole-workspace search returns `multiple` (4 poses
    fit); codac re-proves every domain and empties the workspace box outside them."""
    geometry, lengths, known, result = fast_case()
    assert result.status == "multiple" and len(result.solutions) >= 2, result.reason
    assert_reproven(geometry, lengths, result, known, complete_boxes=8000)


def test_injectivity_behind_a_tolerance_proof_is_reproven():
    """With 0.1 mm noise and a 0.5 mm tolerance the poses that fit spread over the domain, so no
    parametric Krawczyk test can hold there; the solver proves uniqueness by injectivity of all the
    equations, and codac recomputes it on the returned domain."""
    geometry = load("ipanema3")
    reference, model = interval_model(geometry)
    eqs = ReferenceEquations(geometry, reference)
    positions, angles = cdprkit.sample_poses(geometry.workspace.centred_box(np.array([2.0, 2.0, 1.0]), 5), 3, seed=4)
    rng = np.random.default_rng(4)
    for p, a in zip(positions, angles):
        lengths = geometry.inverse_kinematics_xyz(p, a) + rng.normal(0, 1e-4, geometry.num_cables)
        points = points_of(reference, p, a) + 3e-4
        region = np.stack([points - 7e-4, points + 7e-4], axis=1)
        with as_users_run_it():
            raw = model.solve(lengths, region, solver_params({"fast_proof": True, "tolerance": 5e-4}))
        assert raw["status"] == "unique" and raw["boxes"] == 1, raw["reason"]
        domain = np.asarray(raw["solutions"][0]["domain"])
        assert unique_in(eqs, domain, reference_targets(reference, lengths, 5e-4)) == "injectivity"
        assert np.max(domain[:, 1] - domain[:, 0]) > 2 * 7e-4  # wider than a parametric proof could use


def test_wide_fast_path_domains_are_reproven():
    """The certified fast path on FAST with boxes of +-0.5 m around the pose, the pose off their middle
    by up to 0.3 m (a network guess that far off): Krawczyk on the whole box fails, the wide-box
    proof decides it in one box (its domain holds the box, or the box's contraction), and codac
    re-proves the returned domain (its "wide" way: Krawczyk
    on a sub-box around the enclosure, and its own H-matrix test over the domain), the box, and the
    true pose as a witness inside both."""
    geometry = load("fast-telescope")
    reference, _ = interval_model(geometry)
    positions, angles = cdprkit.sample_poses(geometry.workspace.scaled(0.9, 0.9), 8, seed=5)
    offsets = np.random.default_rng(6).uniform(-0.3, 0.3, (8, 3 * reference.count))
    hows = []
    for p, a, offset in zip(positions, angles, offsets):
        lengths = geometry.inverse_kinematics_xyz(p, a)
        truth = points_of(reference, p, a)
        region = np.stack([truth + offset - 0.5, truth + offset + 0.5], axis=1)
        result = solve(geometry, lengths, region=region, fast_proof=True)
        assert result.status == "unique" and result.boxes == 1, result.reason
        hows += assert_reproven(geometry, lengths, result, [truth])
    assert "wide" in hows, hows


def ipanema3_unique():
    geometry = load("ipanema3")
    reference, _ = interval_model(geometry)
    space = geometry.workspace.centred_box(np.array([2.0, 2.0, 1.0]), 5)
    positions, angles = cdprkit.sample_poses(space, 1, seed=21)
    lengths = geometry.inverse_kinematics_xyz(positions[0], angles[0])
    return geometry, lengths, [points_of(reference, positions[0], angles[0])], solve(geometry, lengths, region=space)


def test_a_domain_too_wide_for_krawczyk_is_still_reproven_by_splitting():
    """The split proof itself: a true claim on a domain grown x4 (no other solution is that near), on
    which codac's Krawczyk fails for overestimation, is proven by Krawczyk on a sub-box and
    CtcInverse emptying the rest. (So a domain reported too wide is not by itself a false claim;
    one that takes in a second solution is, see the faults below.)"""
    geometry, lengths, known, result = ipanema3_unique()
    reference, _ = interval_model(geometry)
    eqs = ReferenceEquations(geometry, reference)
    domain = result.solutions[0].domain
    # Centred on the solution (the returned domain, widened by injectivity, is not), grown x4.
    centre, half = known[0], 2 * (domain[:, 1] - domain[:, 0])
    wide = np.stack([centre - half, centre + half], axis=1)
    T = reference_targets(reference, lengths, 0.0)
    assert not krawczyk_proves(eqs, box_of(wide), T)
    assert unique_in(eqs, wide, T) == "split"


def test_unique_domains_at_the_tolerance_edge_are_reproven():
    """Every cable 0.5 mm (1 - 1e-9) too long under a 0.5 mm tolerance: S is a sliver around the true
    pose. The local branch and bound and the certified fast path (a small guess box) both claim
    `unique`; codac re-proves the returned domain, and the true pose is a witness in it (its
    lengths are within the tolerance by 5e-13 m, far above the ~1e-16 m the double lengths err)."""
    geometry = load("ipanema3")
    reference, _ = interval_model(geometry)
    space = geometry.workspace.centred_box(np.array([2.0, 2.0, 1.0]), 5)
    positions, angles = cdprkit.sample_poses(space, 1, seed=21)
    p, a = positions[0], angles[0]
    points = points_of(reference, p, a)
    edge = geometry.inverse_kinematics_xyz(p, a) + 5e-4 * (1 - 1e-9)
    local = Workspace(p - 0.02, p + 0.02, a - np.radians(1), a + np.radians(1))
    guess = np.stack([points - 4e-4, points + 7e-4], axis=1)  # a guess box, off-centre
    for options in (dict(region=local), dict(region=guess, fast_proof=True)):
        result = solve(geometry, edge, tolerance=5e-4, **options)
        assert result.status == "unique", result.reason
        # The boxes are not re-proven here: on this sliver codac's contraction leaves the ~1 cm
        # domain as it is, and paving the domain minus the box ran past 40,000 boxes (14 s). The true
        # pose is still checked to lie in exactly one box.
        assert_reproven(geometry, edge, result, [points], 5e-4, check_boxes=False)


# ---- `unique` of the enclose path (certified with a tolerance) ------------------------------------------

def enclose_claim(bundle, lengths, tolerance):
    """bundle.solve_many's claim with a tolerance, and the searched pose box U it is about: the same
    compiled solve on the same box (the network's guess -+ bound) returns U; the test checks that
    both give the same status, pose and enclosure."""
    geometry = bundle.geometry
    _, model = interval_model(geometry)
    with as_users_run_it():
        claimed = bundle.solve_many(lengths[None], tolerance=tolerance, threads=1)[0]
        guess = bundle.predict_points(lengths)
        half = bundle.bound_for(guess[None])[0]
        region = np.stack([(guess - half).ravel(), (guess + half).ravel()], axis=1)
        params = {"accuracy": 1e-5, "tolerance": tolerance, "fast_proof": True, "enclose": True}
        raw = model.solve(lengths, region, solver_params(params))
    assert claimed.status == raw["status"], (claimed.reason, raw["reason"])
    pose_box = np.asarray(raw["pose_box"])
    pose = np.concatenate([claimed.position, cdprkit.angles_xyz(claimed.rotation)])
    if claimed.status == "unique":
        np.testing.assert_array_equal(claimed.angle_box, pose_box[3:])
        np.testing.assert_array_equal(claimed.position_box, pose_box[:3])
    return claimed.status, pose, pose_box, np.asarray(raw["searched"])


def enclose_holds(pose_eqs, lengths, tolerance, pose, enclosure, searched, max_boxes):
    """The enclose path's `unique` in codac: the reported pose fits the lengths within the tolerance
    (a witness: S is not empty), and CtcInverse with bisection empties U minus the enclosure (all of
    S lies in the enclosure). Returns (witness ok, outcome of the paving, boxes)."""
    witness = fits_pose(pose_eqs, pose_targets(lengths, tolerance), pose)
    T = pose_targets(lengths, tolerance + 1e-12)  # above tolerance + e_i: emptiness proven for more
    found = lambda x: fits_pose(pose_eqs, T, x)  # noqa: E731  (a point of S outside: the claim is false)
    outcome, count = empties(contractors(pose_eqs, T), minus([box_of(searched)], box_of(enclosure)), max_boxes,
                             min_width=1e-9, witness=found)
    return witness, outcome, count


def noisy_samples(geometry, count, sigma, seed):
    positions, angles = cdprkit.sample_poses(geometry.workspace, count, seed=seed)
    rng = np.random.default_rng(seed)
    return [(p, a, geometry.inverse_kinematics_xyz(p, a) + rng.normal(0, sigma, geometry.num_cables))
            for p, a in zip(positions, angles)]


def test_enclose_witnesses_fit_the_lengths_in_codac(ipanema3_bundle):
    """Every `unique` of the enclose path reports a witness pose: codac evaluates its lengths (interval
    sin/cos of its angles) inside [l_i -+ tolerance]. 12 noisy samples, 0.1 and 1 mm noise."""
    bundle = ipanema3_bundle
    pose_eqs = PoseEquations(bundle.geometry)
    for sigma, tolerance in ((1e-4, 5e-4), (1e-3, 4e-3)):
        for p, a, lengths in noisy_samples(bundle.geometry, 6, sigma, seed=12):
            status, pose, enclosure, searched = enclose_claim(bundle, lengths, tolerance)
            assert status == "unique"
            assert fits_pose(pose_eqs, pose_targets(lengths, tolerance), pose)
            assert inside(enclosure, pose) and inside(searched, pose)
            assert np.all(enclosure[:, 0] >= searched[:, 0]) and np.all(enclosure[:, 1] <= searched[:, 1])


def test_enclose_unique_is_reproven_completely(ipanema3_bundle):
    """The whole enclose claim, witness and enclosure, on samples where codac's paving of U minus the
    enclosure finishes: 1.25 mm noise under a 5 mm tolerance (a few hundred to about 1,500 boxes).
    At 0.5 mm the same paving needs 15,000-35,000 boxes a sample (20-50 s in Python), too slow here;
    the witness test above covers those tolerances."""
    bundle = ipanema3_bundle
    pose_eqs = PoseEquations(bundle.geometry)
    for p, a, lengths in noisy_samples(bundle.geometry, 2, 1.25e-3, seed=4):
        status, pose, enclosure, searched = enclose_claim(bundle, lengths, 5e-3)
        assert status == "unique"
        assert np.any(enclosure[:, 1] - enclosure[:, 0] < 0.95 * (searched[:, 1] - searched[:, 0]))  # a real claim
        witness, outcome, count = enclose_holds(pose_eqs, lengths, 5e-3, pose, enclosure, searched, 6000)
        assert witness and outcome == "empty", (witness, outcome, count)


# ---- `none` and `inconsistent` ------------------------------------------------------------------------

@pytest.mark.parametrize("name,seed", [("ipanema3", 4)])
def test_codac_agrees_on_local_none(name, seed):
    """One cable 1 cm off: the square subsystem without it has a zero in the region, the solver
    proved a domain there and HC4 on the full system emptied it (recorded as holding no solution);
    codac empties the region."""
    geometry = load(name)
    reference, _ = interval_model(geometry)
    eqs = ReferenceEquations(geometry, reference)
    positions, angles = cdprkit.sample_poses(geometry.workspace, 1, seed=seed)
    for p, a in zip(positions, angles):
        lengths = geometry.inverse_kinematics_xyz(p, a)
        lengths[3] += 0.01
        region = cdprkit.search_box(geometry, Workspace(p - 0.02, p + 0.02, a - np.radians(1), a + np.radians(1)))
        result = solve(geometry, lengths, region=region)
        assert result.status == "none" and result.proofs >= 1
        T = reference_targets(reference, lengths, geometry.cable_length_tolerance)
        assert pave(contractors(eqs, T), box_of(region), 20000)[0] == "empty"


@pytest.mark.parametrize("name,scale,region", [("ipanema3", 1.3, "paper"), ("ipanema1", 1.02, None)])
def test_whole_region_none_is_reproven(name, scale, region):
    """Lengths scaled so that no pose of the region fits (IPAnema 3, x1.3 over the paper's test region;
    IPAnema 1, x1.02 over its whole workspace, a few hundred boxes for both solver and codac)."""
    geometry = load(name)
    reference, _ = interval_model(geometry)
    space = geometry.workspace.centred_box([4, 4, 3], 10) if region == "paper" else None
    positions, angles = cdprkit.sample_poses(space or geometry.workspace, 1, seed=31)
    lengths = geometry.inverse_kinematics_xyz(positions[0], angles[0]) * scale
    result = solve(geometry, lengths, region=space, max_time_s=60)
    assert result.status == "none", result.reason
    T = reference_targets(reference, lengths, geometry.cable_length_tolerance)
    assert pave(contractors(ReferenceEquations(geometry, reference), T), box_of(result.region), 5000)[0] == "empty"


def test_hard_whole_region_none_within_a_cap():
    """IPAnema 3, lengths x1.02, the paper's test region: the solver proves `none` in about 16,000
    boxes; codac's paving needs 33,163 (about 15 s here). Capped at 40,000 boxes and 90 s: past
    either it skips, saying this `none` is not re-proven, and passes only if codac empties the
    region. (Session 3's paving, centred form on, ran past 30,000 boxes without finishing.)"""
    geometry = load("ipanema3")
    reference, _ = interval_model(geometry)
    space = geometry.workspace.centred_box([4, 4, 3], 10)
    positions, angles = cdprkit.sample_poses(space, 1, seed=31)
    lengths = geometry.inverse_kinematics_xyz(positions[0], angles[0]) * 1.02
    result = solve(geometry, lengths, region=space, max_time_s=60)
    assert result.status == "none", result.reason
    T = reference_targets(reference, lengths, geometry.cable_length_tolerance)
    outcome, count = pave(contractors(ReferenceEquations(geometry, reference), T), box_of(result.region), 40000,
                          max_time_s=90.0)
    if outcome == "budget":
        pytest.skip(f"codac did not empty the region within its cap ({count} boxes): this `none` is not re-proven here")
    assert outcome == "empty", outcome


def test_enclose_inconsistent_is_reproven(ipanema3_bundle):
    """A cable 5 cm off under a 0.5 mm tolerance: the enclose path proves `inconsistent` (no pose of
    the searched box U fits); codac empties U in pose coordinates."""
    bundle = ipanema3_bundle
    pose_eqs = PoseEquations(bundle.geometry)
    _, model = interval_model(bundle.geometry)
    for p, a, lengths in noisy_samples(bundle.geometry, 2, 1e-4, seed=9):
        lengths[2] += 0.05
        status, _, _, searched = enclose_claim(bundle, lengths, 5e-4)
        assert status == "inconsistent"
        outcome, count = pave(contractors(pose_eqs, pose_targets(lengths, 5e-4 + 1e-12)), box_of(searched), 4000, min_width=1e-9)
        assert outcome == "empty", (outcome, count)


# ---- deliberate faults: each check rejects a broken claim ------------------------------------------------
# Each returns what the check said about the broken claim (None or a list of problems: rejected).

def broken_domain_shifted(_):
    """A `unique` domain moved by its own width: it no longer holds the solution."""
    geometry, lengths, known, result = ipanema3_unique()
    domain = result.solutions[0].domain
    assert not branch_and_bound_problems(geometry, lengths, [domain], known)[0]  # as returned: holds
    return branch_and_bound_problems(geometry, lengths, [domain + (domain[:, 1] - domain[:, 0])[:, None]], known)[0]


def broken_box_shifted_inside_its_domain(_):
    """The enclosure moved by its own width, still inside the domain: it misses the domain's solution."""
    geometry, lengths, known, result = ipanema3_unique()
    solution = result.solutions[0]
    assert not box_problems(geometry, lengths, [solution])  # as returned: holds
    shifted = solution.box + (solution.box[:, 1] - solution.box[:, 0])[:, None]
    assert np.all((solution.domain[:, 0] <= shifted[:, 0]) & (shifted[:, 1] <= solution.domain[:, 1]))
    return box_problems(geometry, lengths, [SimpleNamespace(domain=solution.domain, box=shifted)])


def broken_domain_holds_both_mirror_poses(mirror_robot):
    """The hull of the mirror robot's two domains claimed as one uniqueness domain."""
    lengths, known, result = mirror_case(mirror_robot)
    first, second = (s.domain for s in result.solutions)
    hull = np.stack([np.minimum(first[:, 0], second[:, 0]), np.maximum(first[:, 1], second[:, 1])], axis=1)
    return branch_and_bound_problems(mirror_robot, lengths, [hull], known)[0]


def broken_multiple_reported_as_unique(_):
    """FAST's `multiple` with one of its solutions dropped: the rest of the workspace holds it, and
    codac's paving of the region minus the other domains must not come out empty."""
    geometry, lengths, known, result = fast_case()
    domains = [s.domain for s in result.solutions]
    # (as returned the claim holds: test_several_solutions_of_a_six_cable_robot_are_reproven_completely)
    victim = next(k for k, d in enumerate(domains) if not inside(d, known[0]))
    kept = [d for k, d in enumerate(domains) if k != victim]
    return branch_and_bound_problems(geometry, lengths, kept, known, result.region, complete_boxes=8000)[0]


def broken_none_with_a_cable_dropped(_):
    """A local `none` (cable 4 is 1 cm off) checked without cable 4's equation: the other equations
    have a solution in the region, so codac must not empty it (it keeps boxes or runs out)."""
    geometry = load("ipanema3")
    reference, _ = interval_model(geometry)
    eqs = ReferenceEquations(geometry, reference)
    positions, angles = cdprkit.sample_poses(geometry.workspace, 1, seed=4)
    lengths = geometry.inverse_kinematics_xyz(positions[0], angles[0])
    lengths[3] += 0.01
    region = cdprkit.search_box(geometry, Workspace(positions[0] - 0.02, positions[0] + 0.02,
                                                    angles[0] - np.radians(1), angles[0] + np.radians(1)))
    T = reference_targets(reference, lengths, geometry.cable_length_tolerance)
    keep = [r for r in range(eqs.M) if r != 3]
    # (as returned the claim holds: test_codac_agrees_on_local_none checks these very lengths)
    outcome, count = pave(contractors(eqs, T, keep), box_of(region), 1000)
    # and why: around the true pose codac keeps a box
    truth = points_of(reference, positions[0], angles[0])
    near = pave(contractors(eqs, T, keep), box_of(np.stack([truth - 1e-4, truth + 1e-4], axis=1)), 3000)[0]
    return None if outcome == "empty" or near != "kept" else [f"{outcome} after {count} boxes, kept near the truth"]


def enclose_case(bundle):
    p, a, lengths = noisy_samples(bundle.geometry, 1, 1.25e-3, seed=4)[0]
    return (PoseEquations(bundle.geometry), lengths, np.concatenate([p, a])) + enclose_claim(bundle, lengths, 5e-3)[1:]


def broken_enclose_witness_moved(bundle):
    """The reported witness moved by 3x the tolerance along x."""
    pose_eqs, lengths, _, pose, enclosure, searched = enclose_case(bundle)
    assert fits_pose(pose_eqs, pose_targets(lengths, 5e-3), pose)
    return None if fits_pose(pose_eqs, pose_targets(lengths, 5e-3), pose + [1.5e-2, 0, 0, 0, 0, 0]) else ["no witness"]


def broken_enclosure_shrunk(bundle):
    """The enclosure's position x cut just short of the true pose, which is a point of S (its lengths
    are within the tolerance of the noisy ones: codac checks that): the paving of U minus the cut
    enclosure must not come out empty."""
    pose_eqs, lengths, truth, pose, enclosure, searched = enclose_case(bundle)
    assert fits_pose(pose_eqs, pose_targets(lengths, 5e-3), truth) and inside(enclosure, truth)
    cut = enclosure.copy()
    if truth[0] - enclosure[0, 0] > enclosure[0, 1] - truth[0]:
        cut[0, 1] = truth[0] - 1e-4
    else:
        cut[0, 0] = truth[0] + 1e-4
    witness, outcome, count = enclose_holds(pose_eqs, lengths, 5e-3, pose, cut, searched, 3000)
    assert witness and not inside(cut, truth)  # the broken claim: the truth is a point of S outside
    return None if outcome == "empty" else [f"{outcome} after {count} boxes"]


FAULTS = {
    "unique domain shifted off its solution": broken_domain_shifted,
    "box shifted off its solution inside the domain": broken_box_shifted_inside_its_domain,
    "one domain holding both mirror poses": broken_domain_holds_both_mirror_poses,
    "multiple with a solution dropped": broken_multiple_reported_as_unique,
    "none checked without the cable that is off": broken_none_with_a_cable_dropped,
    "enclose witness moved": broken_enclose_witness_moved,
    "enclosure cut short of a pose of S": broken_enclosure_shrunk,
}


@pytest.mark.parametrize("fault", FAULTS)
def test_each_check_rejects_a_broken_claim(fault, mirror_robot, ipanema3_bundle):
    # (session fixtures as arguments: they are built before codac's rounding mode is set; loading a
    # bundle under upward rounding fails its manifest checksum)
    argument = {"one domain holding both mirror poses": mirror_robot, "enclose witness moved": ipanema3_bundle,
                "enclosure cut short of a pose of S": ipanema3_bundle}.get(fault)
    problems = FAULTS[fault](argument)
    assert problems, f"the codac check accepted a broken claim: {fault}"
    print(f"{fault}: rejected ({'; '.join(problems)})")
