"""The compiled forward pass (cdprkit/cpp/include/cdprkit/network.hpp) against the numpy reference.

Every architecture option the pipeline can save: one joint network or one per reference point,
each activation, plain or squared features, with and without the polynomial skip term.
"""

import itertools

import numpy as np
import pytest

from cdprkit.fk.network import NetworkSpec, NumpyNetwork, monomials, weight_names


def random_network(spec: NetworkSpec, seed: int) -> NumpyNetwork:
    rng = np.random.default_rng(seed)
    widths = spec.widths
    arrays = {}
    for j in range(len(widths) - 1):
        arrays[f"layers.{j}.weight"] = rng.normal(0, 1 / np.sqrt(widths[j]), (spec.groups, widths[j], widths[j + 1]))
        arrays[f"layers.{j}.bias"] = rng.normal(0, 0.1, (spec.groups, 1, widths[j + 1]))
    if spec.skip_degree:
        count = len(monomials(spec.inputs, spec.skip_degree))
        arrays["skip.weight"] = rng.normal(0, 1, (spec.groups, count, spec.outputs_per_group))
        arrays["residual.scale"] = rng.uniform(0.01, 1, (spec.groups, 1, spec.outputs_per_group))
    arrays["input.low"] = rng.uniform(1, 2, spec.inputs)
    arrays["input.high"] = arrays["input.low"] + rng.uniform(1, 3, spec.inputs)
    arrays["output.mean"] = rng.normal(0, 1, spec.outputs)
    arrays["output.std"] = rng.uniform(0.1, 2, spec.outputs)
    assert sorted(arrays) == sorted(weight_names(spec))
    return NumpyNetwork(spec, arrays)


CASES = list(itertools.product((1, 4), ("tanh", "relu", "silu", "gelu", "logistic"), ("lengths", "squared"), (0, 3)))


@pytest.mark.parametrize("groups, activation, features, skip", CASES)
def test_compiled_forward_pass_matches_numpy(groups, activation, features, skip):
    spec = NetworkSpec(inputs=8, points=4, groups=groups, hidden=(16, 9), activation=activation,
                       features=features, skip_degree=skip)  # fmt: skip
    net = random_network(spec, seed=len(activation) + 10 * groups + skip)
    lengths = np.random.default_rng(1).uniform(1.5, 4.5, (257, 8))
    expected = net(lengths)
    for threads in (1, 2):
        got = net.predict(lengths, threads=threads)
        assert got.shape == (257, 4, 3)
        np.testing.assert_allclose(got, expected, rtol=1e-12, atol=1e-12 * np.abs(expected).max())


def test_the_bundle_network_matches_numpy(ipanema3_bundle):
    lengths = np.random.default_rng(2).uniform(2, 5, (100, ipanema3_bundle.geometry.num_cables))
    expected = ipanema3_bundle.network(lengths)
    np.testing.assert_allclose(ipanema3_bundle.network.predict(lengths), expected, rtol=0, atol=1e-12 * np.abs(expected).max())


def test_a_planar_three_point_network_and_an_empty_batch():
    spec = NetworkSpec(inputs=3, points=3, groups=3, hidden=(5,), skip_degree=2)
    net = random_network(spec, seed=3)
    lengths = np.random.default_rng(3).uniform(1, 3, (5, 3))
    np.testing.assert_allclose(net.predict(lengths), net(lengths), rtol=1e-12, atol=1e-12)
    assert net.predict(np.zeros((0, 3))).shape == (0, 3, 3)


def test_wrong_lengths_shape_is_a_clear_error():
    net = random_network(NetworkSpec(inputs=8, points=4, groups=1, hidden=(4,)), seed=0)
    with pytest.raises(ValueError, match=r"\(N, 8\)"):
        net.predict(np.zeros((2, 7)))
