"""The training pipeline's memory: the polynomial term built in reused buffers and evaluated in row
chunks gives the same numbers as one piece, in a fraction of the memory (docs/pipeline.md, "Sizing")."""

from __future__ import annotations

import tracemalloc

import numpy as np
import pytest

from cdprkit.fk.network import MonomialBuffers, NetworkSpec, NumpyNetwork, _monomial_steps, monomial_matrix, polynomial_rows
from cdprkit.train.sizing import monomials
from cdprkit.train.training import _chunked_polynomial, least_squares_polynomial


def fresh_build(x: np.ndarray, degree: int) -> np.ndarray:
    """The monomials level by level in fresh arrays (the build before the buffers)."""
    extended = np.hstack([np.ones((len(x), 1)), x])
    values = extended
    for parent, last in _monomial_steps(x.shape[1], degree):
        values = values[:, parent] * extended[:, last]
    return values


@pytest.mark.parametrize("inputs,degree", [(3, 1), (4, 2), (6, 3), (8, 4), (5, 6)])
def test_buffered_build_is_bit_identical_and_reusable(inputs, degree):
    rng = np.random.default_rng(degree)
    x = rng.uniform(-1, 1, (700, inputs))
    buffers = MonomialBuffers(700, inputs, degree)
    for rows in (700, 333, 1):  # reused for a shorter chunk, as the last chunk of a fit is
        got = buffers.build(x[:rows])
        assert got.shape == (rows, monomials(inputs, degree)) and got.flags.c_contiguous
        assert np.array_equal(got, fresh_build(x[:rows], degree))
    assert np.array_equal(monomial_matrix(x, degree), fresh_build(x, degree))
    spare = buffers.spare(100)  # scratch that the next build does not overwrite before it is used
    assert spare.shape == (100, monomials(inputs, degree)) and not np.shares_memory(spare, buffers.build(x[:100]))


def test_chunked_least_squares_matches_a_dense_solve():
    rng = np.random.default_rng(3)
    x = rng.uniform(-1, 1, (2300, 4))
    y = np.sin(x @ rng.normal(size=(4, 5)))
    weights = rng.uniform(0.2, 3.0, len(x))
    design = fresh_build(x, 3)
    for w in (None, weights):
        root = np.ones(len(x)) if w is None else np.sqrt(w)
        want = np.linalg.lstsq(design * root[:, None], y * root[:, None], rcond=None)[0]
        got = least_squares_polynomial(x, y, 3, w, chunk=500)  # 5 chunks, the last one shorter
        assert np.allclose(got, want, rtol=0, atol=1e-8 * np.abs(want).max())
    coeffs = least_squares_polynomial(x, y, 3, weights, chunk=500)
    assert np.allclose(_chunked_polynomial(x, coeffs, 3, chunk=500), design @ coeffs, rtol=0, atol=1e-12)


def test_row_chunks_give_the_one_piece_values():
    rng = np.random.default_rng(5)
    x = rng.uniform(-1, 1, (9001, 5))
    weights = rng.normal(size=(2, monomials(5, 4), 3))
    want = np.matmul(fresh_build(x, 4), weights)
    got = polynomial_rows(x, weights, 4, chunk=1000)
    assert got.shape == want.shape and np.allclose(got, want, rtol=0, atol=1e-12 * np.abs(want).max())
    assert polynomial_rows(x[:0], weights, 4).shape == (2, 0, 3)


def _peak(call) -> int:
    tracemalloc.start()
    try:
        call()
        return tracemalloc.get_traced_memory()[1]
    finally:
        tracemalloc.stop()


def test_the_fit_holds_about_two_chunk_sized_arrays():
    # Fresh arrays per level held about 5 chunk x monomial arrays at the peak (sizing.py's old model, 5.5);
    # the buffers hold 2 plus a row block of temporaries (2.4 here, with the Gram matrices).
    rng = np.random.default_rng(0)
    x, chunk, degree = rng.uniform(-1, 1, (12000, 8)), 4000, 4
    y, weights = rng.normal(size=(12000, 12)), rng.uniform(0.5, 2, 12000)
    chunk_bytes = 8 * chunk * monomials(8, degree)
    peak = _peak(lambda: least_squares_polynomial(x, y, degree, weights, chunk=chunk))
    assert peak < 2.8 * chunk_bytes, peak / chunk_bytes
    old = _peak(lambda: [fresh_build(x[s:s + chunk], degree) * weights[s:s + chunk, None] for s in (0,)])
    assert old > 3.2 * chunk_bytes  # the check can tell the two apart


def test_evaluating_many_rows_does_not_build_their_monomials_at_once():
    spec = NetworkSpec(inputs=8, points=4, groups=1, hidden=(16,), skip_degree=3)
    rng = np.random.default_rng(1)
    count = monomials(8, 3)
    arrays = {"layers.0.weight": rng.normal(size=(1, 8, 16)), "layers.0.bias": rng.normal(size=(1, 1, 16)),
              "layers.1.weight": rng.normal(size=(1, 16, 12)), "layers.1.bias": rng.normal(size=(1, 1, 12)),
              "skip.weight": rng.normal(size=(1, count, 12)), "residual.scale": np.full((1, 1, 12), 0.1),
              "input.low": np.zeros(8), "input.high": np.full(8, 4.0), "output.mean": np.zeros(12),
              "output.std": np.ones(12)}
    network = NumpyNetwork(spec, arrays)
    lengths = rng.uniform(0, 4, (40_000, 8))
    whole = 8 * len(lengths) * count  # the (rows, monomials) matrix in one piece: 52.8 MB
    peak = _peak(lambda: network(lengths))
    assert peak < 0.5 * whole, peak / whole
    x = network.normalised_features(lengths[:2000])
    h = np.tanh(x @ arrays["layers.0.weight"][0] + arrays["layers.0.bias"][0]) @ arrays["layers.1.weight"][0]
    want = (h + arrays["layers.1.bias"][0]) * 0.1 + fresh_build(x, 3) @ arrays["skip.weight"][0]
    assert np.allclose(network(lengths[:2000]).reshape(2000, 12), want, rtol=0, atol=1e-12 * np.abs(want).max())
