"""The enclose path's cable equations over pose boxes (fk_model.hpp, pose_equations): one rotation
per box, the angle columns of the Jacobian from the rotation axes. Checked against mpmath at 40
digits, with the Jacobian from the product rule on Rx Ry Rz (the form it replaced): every exact
value at poses inside a box lies in the enclosure over that box."""

from pathlib import Path

import mpmath
import numpy as np
import pytest

import cdprkit
from cdprkit._core import _testing
from cdprkit.fk import interval_model

GEOMETRIES = Path(__file__).resolve().parents[1] / "geometries"
mpmath.mp.dps = 40


def rotations(angles):
    """R = Rx Ry Rz and its derivatives by each angle (mpmath matrices), by the product rule."""
    a, b, c = (mpmath.mpf(float(v)) for v in angles)
    ca, sa, cb, sb, cc, sc = mpmath.cos(a), mpmath.sin(a), mpmath.cos(b), mpmath.sin(b), mpmath.cos(c), mpmath.sin(c)
    X = mpmath.matrix([[1, 0, 0], [0, ca, -sa], [0, sa, ca]])
    Y = mpmath.matrix([[cb, 0, sb], [0, 1, 0], [-sb, 0, cb]])
    Z = mpmath.matrix([[cc, -sc, 0], [sc, cc, 0], [0, 0, 1]])
    dX = mpmath.matrix([[0, 0, 0], [0, -sa, -ca], [0, ca, -sa]])
    dY = mpmath.matrix([[-sb, 0, cb], [0, 0, 0], [-cb, 0, -sb]])
    dZ = mpmath.matrix([[-sc, -cc, 0], [cc, -sc, 0], [0, 0, 0]])
    return X * Y * Z, [dX * Y * Z, X * dY * Z, X * Y * dZ]


def exact(geometry, reference, pose):
    """g_i = |sum_k C_ik (r + R b_k) - a_i|^2 and its gradient in (r, angles), exactly enough."""
    R, dR = rotations(pose[3:])
    r = mpmath.matrix([mpmath.mpf(float(v)) for v in pose[:3]])
    g, J = [], []
    for i in range(geometry.num_cables):
        C = [mpmath.mpf(float(v)) for v in reference.conversion[i]]
        s = mpmath.fsum(C)
        q = mpmath.matrix([mpmath.fsum(C[k] * mpmath.mpf(float(reference.points[k][d])) for k in range(len(C)))
                           for d in range(3)])
        w = s * r + R * q - mpmath.matrix([mpmath.mpf(float(v)) for v in geometry.anchors[i]])
        g.append(mpmath.fsum(w[d] ** 2 for d in range(3)))
        J.append([2 * s * w[d] for d in range(3)] + [2 * mpmath.fsum(w[d] * (D * q)[d] for d in range(3)) for D in dR])
    return g, J


def inside(value, lo, hi):
    return mpmath.mpf(float(lo)) <= value <= mpmath.mpf(float(hi))


@pytest.mark.parametrize("scalar", ["interval", "ball"])
@pytest.mark.parametrize("name", ["ipanema3", "segesta"])
def test_pose_equations_enclose_g_and_jacobian(name, scalar):
    geometry = cdprkit.Geometry.from_yaml(GEOMETRIES / f"{name}.yaml")
    reference, model = interval_model(geometry)
    rng = np.random.default_rng(3)
    positions, angles = cdprkit.sample_poses(geometry.workspace, 6, seed=4)
    checked = 0
    for centre in np.hstack([positions, angles]):
        for half in (np.zeros(6), np.r_[np.full(3, 2e-3), np.full(3, 2e-3)], np.r_[np.full(3, 0.05), np.full(3, 0.1)]):
            box = np.stack([centre - half, centre + half], axis=1)
            G, JJ = _testing.pose_equations(model, box, scalar)
            assert G.shape == (geometry.num_cables, 2) and JJ.shape == (geometry.num_cables, 6, 2)
            if not half.any():  # a point box: thin enclosures
                assert np.all(G[:, 1] - G[:, 0] <= 1e-12 * (1 + np.abs(G[:, 0])))
            for t in rng.uniform(0, 1, (3, 6)) if half.any() else [np.full(6, 0.5)]:
                g, J = exact(geometry, reference, box[:, 0] + t * (box[:, 1] - box[:, 0]))
                for i in range(geometry.num_cables):
                    assert inside(g[i], *G[i]), (name, i)
                    for a in range(6):
                        assert inside(J[i][a], *JJ[i, a]), (name, i, a)
                checked += 1
    assert checked == 6 * 7


def test_ball_pose_equations_are_as_tight_as_the_interval_ones_on_small_boxes():
    """The enclose path evaluates the equations as balls: on its boxes (mm and mrad wide) they are
    as wide as the interval ones up to second-order terms (at most 5 x the half-width, relative:
    0.5 % for 1 mm / 1 mrad, measured 0.3 %), and a point box stays thin."""
    geometry = cdprkit.Geometry.from_yaml(GEOMETRIES / "ipanema3.yaml")
    _, model = interval_model(geometry)
    positions, angles = cdprkit.sample_poses(geometry.workspace, 5, seed=7)
    for centre in np.hstack([positions, angles]):
        for half in (np.r_[np.full(3, 1e-3), np.full(3, 1e-3)], np.r_[np.full(3, 5e-3), np.full(3, 5e-3)]):
            box = np.stack([centre - half, centre + half], axis=1)
            (G, JJ), (Gb, JJb) = (_testing.pose_equations(model, box, s) for s in ("interval", "ball"))
            width, width_ball = G[:, 1] - G[:, 0], Gb[:, 1] - Gb[:, 0]
            ratio = 1 + 5 * half[0]
            assert np.all(width_ball <= ratio * width + 1e-12)
            jw, jwb = JJ[..., 1] - JJ[..., 0], JJb[..., 1] - JJb[..., 0]
            assert np.all(jwb <= ratio * jw + 1e-12)
        point = np.stack([centre, centre], axis=1)
        Gb, _ = _testing.pose_equations(model, point, "ball")
        assert np.all(Gb[:, 1] - Gb[:, 0] <= 1e-12 * (1 + np.abs(Gb[:, 0])))


@pytest.mark.parametrize("name", ["ipanema3", "segesta", "nist-robocrane"])  # 8, 10 and 6 cables
def test_ball_equations_four_cables_at_a_time_are_the_scalar_ones_bit_for_bit(name):
    """The enclose path evaluates the balls of four cables as one vector value (the last group
    padded): lane by lane the scalar operations, so the same enclosures, for any number of cables."""
    geometry = cdprkit.Geometry.from_yaml(GEOMETRIES / f"{name}.yaml")
    _, model = interval_model(geometry)
    positions, angles = cdprkit.sample_poses(geometry.workspace, 8, seed=11)
    for centre in np.hstack([positions, angles]):
        for half in (np.zeros(6), np.full(6, 1e-4), np.r_[np.full(3, 0.05), np.full(3, 0.1)], np.full(6, 2.0)):
            box = np.stack([centre - half, centre + half], axis=1)
            (G, JJ), (G1, JJ1) = (_testing.pose_equations(model, box, s) for s in ("ball", "ball_one_by_one"))
            np.testing.assert_array_equal(G, G1)
            np.testing.assert_array_equal(JJ, JJ1)
