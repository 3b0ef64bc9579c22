"""Levenberg-Marquardt baseline: casadi-generated residual and Jacobian, compiled LM loop."""

import numpy as np
import pytest

import cdprkit
from cdprkit.fk.lm import LMSolver, cache_dir, geometric_start


@pytest.fixture(scope="module")
def lm(ipanema3, tmp_path_factory):
    with pytest.MonkeyPatch.context() as patch:
        patch.setenv("CDPRKIT_CACHE_DIR", str(tmp_path_factory.mktemp("cache")))
        yield LMSolver(ipanema3)


def _poses(geometry, n, seed):
    positions, angles = cdprkit.sample_poses(geometry.workspace.centred_box(
        0.6 * (geometry.workspace.position_max - geometry.workspace.position_min), 10), n, seed)
    return positions, angles, geometry.inverse_kinematics_xyz(positions, angles)


def test_compiled_solver_recovers_poses_from_a_near_start(lm, ipanema3):
    positions, angles, lengths = _poses(ipanema3, 300, 1)
    rng = np.random.default_rng(0)
    start = np.hstack([positions + rng.normal(0, 2e-3, positions.shape), angles + rng.normal(0, 2e-3, angles.shape)])
    result = lm.solve_batch(lengths, start)
    assert lm.backend == "compiled"
    assert (result.status == 0).all()
    np.testing.assert_allclose(result.position, positions, atol=1e-7)
    np.testing.assert_allclose(result.angles, angles, atol=1e-7)
    assert result.iterations.mean() <= 4
    assert (result.error < 1e-9).all() and (result.time_s > 0).all()


def test_geometric_start_without_a_network(lm, ipanema3):
    positions, angles, lengths = _poses(ipanema3, 200, 2)
    start = geometric_start(ipanema3, lengths)
    assert ipanema3.workspace.contains(start[:, :3], start[:, 3:]).all()
    result = lm.solve_batch(lengths)
    assert (result.status == 0).all()
    np.testing.assert_allclose(result.position, positions, atol=1e-7)


def test_lengths_from_no_pose_do_not_converge(lm, ipanema3):
    _, _, lengths = _poses(ipanema3, 5, 3)
    lengths[:, 0] += 0.5  # half a metre more on one cable: no pose fits
    result = lm.solve_batch(lengths)
    assert all(result.status_name(k) == "not_converged" for k in range(5))
    assert (result.error > 1e-3).all()


def test_invalid_lengths(lm, ipanema3):
    _, _, lengths = _poses(ipanema3, 3, 4)
    lengths[0, 2] = np.nan
    lengths[1, 0] = -1.0
    result = lm.solve_batch(lengths)
    assert [result.status_name(k) for k in range(3)] == ["invalid_input", "invalid_input", "converged"]
    with pytest.raises(ValueError, match="lengths must be"):
        lm.solve_batch(lengths[:, :5])


def test_casadi_evaluator_fallback_agrees(ipanema3, lm):
    fallback = LMSolver(ipanema3, compiler="")
    assert fallback.backend == "casadi"
    positions, angles, lengths = _poses(ipanema3, 5, 5)
    start = np.hstack([positions + 1e-3, angles - 1e-3])
    a, b = fallback.solve_batch(lengths, start), lm.solve_batch(lengths, start)
    assert (a.status == 0).all()
    np.testing.assert_allclose(a.position, b.position, atol=1e-8)


def test_compiled_library_is_cached(ipanema3, tmp_path, monkeypatch):
    monkeypatch.setenv("CDPRKIT_CACHE_DIR", str(tmp_path))
    LMSolver(ipanema3)
    libraries = sorted(cache_dir().glob("lm_*.so"))
    assert len(libraries) == 1
    mtime = libraries[0].stat().st_mtime_ns
    LMSolver(ipanema3)
    assert sorted(cache_dir().glob("lm_*.so")) == libraries
    assert libraries[0].stat().st_mtime_ns == mtime


def test_other_robot_with_ten_cables(geometry_dir):
    segesta = cdprkit.Geometry.from_yaml(geometry_dir / "segesta.yaml")
    positions, angles, lengths = _poses(segesta, 100, 6)
    start = np.hstack([positions + 1e-3, angles + 1e-2])
    result = LMSolver(segesta).solve_batch(lengths, start)
    assert (result.status == 0).all()
    np.testing.assert_allclose(result.position, positions, atol=1e-7)
