"""UR5 (CB3) kinematics: FK against the DH product, the 8 analytic IK solutions, nearest choice, TCP speed."""

import numpy as np
import pytest
from hypothesis import assume, given, settings
from hypothesis import strategies as st

from inference.kinematics import UR5, UR5_A, UR5_ALPHA, UR5_D, IKError, choose_nearest, pose, top_down

SETTINGS = settings(max_examples=40, deadline=None, derandomize=True)
joint_vectors = st.lists(st.floats(-np.pi, np.pi), min_size=6, max_size=6).map(np.array)


def _dh(theta, d, a, alpha):  # written out independently of inference.kinematics.dh_transform
    ct, st_, ca, sa = np.cos(theta), np.sin(theta), np.cos(alpha), np.sin(alpha)
    rz = np.array([[ct, -st_, 0, 0], [st_, ct, 0, 0], [0, 0, 1, 0], [0, 0, 0, 1]])
    tz = np.eye(4)
    tz[2, 3] = d
    tx = np.eye(4)
    tx[0, 3] = a
    rx = np.array([[1, 0, 0, 0], [0, ca, -sa, 0], [0, sa, ca, 0], [0, 0, 0, 1]])
    return rz @ tz @ tx @ rx


def test_zero_pose_matches_the_dh_table():
    p = UR5().forward(np.zeros(6))[:3, 3]
    d1, _, _, d4, d5, d6 = UR5_D
    np.testing.assert_allclose(p, [UR5_A[1] + UR5_A[2], -(d4 + d6), d1 - d5], atol=1e-12)


@SETTINGS
@given(joint_vectors)
def test_forward_matches_the_dh_product(q):
    kin = UR5.with_tool_offset([0.01, -0.02, 0.15])
    T = np.eye(4)
    for i in range(6):
        T = T @ _dh(q[i], UR5_D[i], UR5_A[i], UR5_ALPHA[i])
    T = T @ pose([0.01, -0.02, 0.15])
    np.testing.assert_allclose(kin.forward(q), T, atol=1e-12)


@SETTINGS
@given(joint_vectors)
def test_every_ik_solution_reproduces_the_pose(q):
    # away from the singularities (wrist: θ5 = 0, elbow: θ3 = 0 or π), where IK loses ~sqrt(eps) precision
    assume(abs(np.sin(q[4])) > 0.05 and abs(np.sin(q[2])) > 0.05)
    kin = UR5.with_tool_offset([0, 0, 0.15])
    target = kin.forward(q)
    solutions = kin.inverse(target)
    assert 1 <= len(solutions) <= 8
    for s in solutions:
        np.testing.assert_allclose(kin.forward(s), target, atol=1e-9)
    # the generating configuration is among them
    wrapped = np.angle(np.exp(1j * (solutions - q)))
    assert np.abs(wrapped).max(axis=1).min() < 1e-6


def test_generic_pose_has_eight_distinct_solutions():
    kin = UR5()
    q = np.array([0.3, -1.2, 1.4, -1.6, -1.3, 0.4])
    sols = kin.inverse(kin.forward(q))
    assert len(sols) == 8
    assert len({tuple(np.round(s, 6)) for s in sols}) == 8


def test_choose_nearest_picks_the_closest_equivalent():
    kin = UR5()
    q = np.array([np.pi - 0.2, -1.4, 1.8, -1.9, -1.57, -0.3])
    near = kin.nearest(kin.forward(q), q + 0.01)
    np.testing.assert_allclose(near, q, atol=1e-9)
    # a reference one turn away on joint 6 gets the angle shifted by 2π, inside ±2π
    ref = q.copy()
    ref[5] += 2 * np.pi
    np.testing.assert_allclose(
        choose_nearest(kin.inverse(kin.forward(q)), ref)[5], q[5] + 2 * np.pi, atol=1e-9
    )
    with pytest.raises(IKError, match="within the joint limits"):
        choose_nearest(np.full((1, 6), 3.0), np.zeros(6), -1.0, 1.0)


def test_unreachable_pose_raises():
    with pytest.raises(IKError, match="out of reach"):
        UR5().inverse(pose([2.0, 0.0, 0.3], top_down(0.0)))


def test_tcp_velocity_matches_finite_differences():
    kin = UR5.with_tool_offset([0, 0, 0.15])
    rng = np.random.default_rng(0)
    q, dq, h = rng.uniform(-np.pi, np.pi, 6), rng.standard_normal(6), 1e-6
    fd = (kin.forward(q + h * dq)[:3, 3] - kin.forward(q - h * dq)[:3, 3]) / (2 * h)
    np.testing.assert_allclose(kin.tcp_velocity(q, dq), fd, atol=1e-8)
    assert kin.tcp_speed(q[None], dq[None])[0] == pytest.approx(np.linalg.norm(fd), rel=1e-7)
    with pytest.raises(ValueError, match="6 joint values"):
        kin.forward(np.zeros(5))
