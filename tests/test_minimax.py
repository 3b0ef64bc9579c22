"""The minimax (discrete Chebyshev) step behind the enclose path's witness and the branch and
bound's rigid witness (cpp/include/cdprkit/minimax.hpp): min over d of max_i |r_i + A_i d|,
checked against an independent oracle, the enumeration of every vertex of the LP."""

from itertools import combinations, product

import numpy as np
import pytest

from cdprkit import _core


def vertex_enumeration(r, A):
    """The LP optimum by brute force: every n + 1 active constraints r_i + A_i d = s_i t, solved,
    the best feasible one kept."""
    m, n = A.shape
    best = np.inf
    for rows in combinations(range(m), n + 1):
        for signs in product((-1.0, 1.0), repeat=n + 1):
            S = np.hstack([A[list(rows)], -np.array(signs)[:, None]])
            if abs(np.linalg.det(S)) < 1e-12:
                continue
            x = np.linalg.solve(S, -r[list(rows)])
            d = x[:n]
            best = min(best, np.max(np.abs(r + A @ d)))
    return best


@pytest.mark.parametrize("m,n,seed", [(5, 2, 0), (7, 3, 1), (8, 3, 2), (8, 4, 3), (9, 2, 4)])
def test_chebyshev_step_reaches_the_lp_optimum(m, n, seed):
    rng = np.random.default_rng(seed)
    for _ in range(10):
        A = rng.normal(size=(m, n))
        r = rng.normal(size=m)
        ok, d, t = _core._testing.chebyshev_step(r, A)
        assert ok
        assert t == pytest.approx(np.max(np.abs(r + A @ d)), rel=1e-12)  # t is what d attains
        assert t == pytest.approx(vertex_enumeration(r, A), rel=1e-9, abs=1e-12)


def test_chebyshev_step_on_degenerate_and_exact_cases():
    rng = np.random.default_rng(7)
    A = rng.normal(size=(8, 6))
    # every residual the same: the degenerate vertex of the tolerance edge (Bland's rule must not cycle)
    positive = np.abs(np.linalg.svd(A.T)[2][-1])  # a positive combination of the rows vanishes ...
    A = A - np.outer(np.ones(8), (positive @ A) / positive.sum())  # ... so no d lowers all residuals
    ok, d, t = _core._testing.chebyshev_step(-np.ones(8), A)
    assert ok and t == pytest.approx(vertex_enumeration(-np.ones(8), A), rel=1e-9)
    # a consistent system: the residuals can all be cancelled
    x = rng.normal(size=6)
    ok, d, t = _core._testing.chebyshev_step(-A @ x, A)
    assert ok and t < 1e-12 and np.allclose(d, x)
    # too few rows for the unknowns: no vertex, no step
    ok, _, _ = _core._testing.chebyshev_step(np.ones(3), rng.normal(size=(3, 6)))
    assert not ok
