"""The plain-double linear algebra of the compiled core (cpp/include/cdprkit/linalg.hpp): the
Gauss-Jordan inverse that gives Newton's steps and every Krawczyk preconditioner."""

import numpy as np
import pytest

from cdprkit._core import _testing


def lu_pivots(a: np.ndarray) -> np.ndarray:
    """|U_ii| of an LU factorisation with partial pivoting (the pivots Gauss-Jordan also picks)."""
    a = a.copy()
    n = len(a)
    for k in range(n):
        p = k + int(np.argmax(np.abs(a[k:, k])))
        a[[k, p]] = a[[p, k]]
        a[k + 1:, k:] -= np.outer(a[k + 1:, k] / a[k, k], a[k, k:])
    return np.abs(np.diag(a))


@pytest.mark.parametrize("n", [12, 6, 5, 2, 1])  # 12: the vector path; the others: the generic one
def test_inverse_inverts_and_reports_the_lu_pivot_ratio(n):
    rng = np.random.default_rng(n)
    for _ in range(50):
        a = rng.normal(size=(n, n))
        a[rng.random((n, n)) < 0.3] = 0.0  # zeros, as in the sparse Jacobians
        a += np.diag(rng.uniform(-3, 3, n))
        if np.linalg.cond(a) > 1e8:
            continue
        out = _testing.inverse(a)
        assert out is not None
        inv, ratio = out
        np.testing.assert_allclose(inv @ a, np.eye(n), atol=1e-12 * np.linalg.cond(a))
        np.testing.assert_allclose(inv, np.linalg.inv(a), rtol=0, atol=1e-12 * np.linalg.cond(a) * np.abs(inv).max())
        pivots = lu_pivots(a)
        assert ratio == pytest.approx(pivots.min() / pivots.max(), rel=1e-9)


def test_inverse_undoes_row_interchanges():
    """A permutation matrix needs an interchange at every step: its inverse is its transpose."""
    p = np.eye(12)[np.random.default_rng(0).permutation(12)]
    inv, ratio = _testing.inverse(p)
    np.testing.assert_array_equal(inv, p.T)
    assert ratio == 1.0


def test_inverse_refuses_singular_and_non_finite_matrices():
    a = np.random.default_rng(1).normal(size=(12, 12))
    singular = a.copy()
    singular[5] = 2.0 * singular[3] - singular[7]
    assert _testing.inverse(singular) is None
    assert _testing.inverse(np.zeros((12, 12))) is None
    for bad in (np.nan, np.inf):
        b = a.copy()
        b[4, 9] = bad
        assert _testing.inverse(b) is None
    huge = a * 1e300  # finite entries whose inverse's entries are fine, but whose steps overflow
    out = _testing.inverse(huge)
    assert out is None or np.all(np.isfinite(out[0]))
