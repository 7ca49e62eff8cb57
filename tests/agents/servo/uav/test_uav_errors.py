"""Image errors of seed 001 (eqs 8-13) on a synthetic down camera with a known pose."""

import numpy as np
from hypothesis import given, settings, strategies as st

from agents.servo.uav_homography_errors import (
    DesiredErrorModel, calibrated, epsilon_eq10, epsilon_known_attitude, euclidean_homography, framework_to_paper,
    match_to_reference, paper_position,
)
from swarm.sensing.pinhole import MOUNTS, intrinsics, project
from swarm.world.so3 import rpy_to_R

K = intrinsics(300, 300, 800, 600)
TARGET = np.array([[-0.5, -0.5, 0], [0.5, -0.5, 0], [0.5, 0.5, 0], [-0.5, 0.5, 0], [0, 0, 0.0]])
REF = np.array([0.0, 0.0, 3.0])  # F*: 3 m above the target, looking down, heading 0 -> rho = 1/3


def image(position, R_world_body):
    T = np.eye(4)
    T[:3, :3] = R_world_body @ MOUNTS["down"]
    T[:3, 3] = position
    uv, z = project(T[None], K, TARGET)
    assert np.all(z > 0)
    return uv[0]


P_REF = calibrated(image(REF, np.eye(3)), K)


@settings(max_examples=40, deadline=None)
@given(st.floats(-2, 2), st.floats(-2, 2), st.floats(4, 12), st.floats(-0.3, 0.3), st.floats(-0.3, 0.3), st.floats(-3, 3))
def test_eq10_is_rho_t_and_det_h_is_r(x, y, z, roll, pitch, yaw):
    Rb = rpy_to_R(np.array([roll, pitch, yaw]))
    p_cur = calibrated(image(np.array([x, y, z]), Rb), K)
    R, _, _ = framework_to_paper(Rb, np.zeros(3), np.zeros(3))
    H = euclidean_homography(P_REF, p_cur)
    eps, r = epsilon_eq10(H, p_cur, P_REF, R)
    xi = paper_position(np.array([x, y, z]), REF)
    t = -R.T @ xi
    assert np.allclose(eps, t / 3.0, atol=1e-8)  # eps = rho t, rho = 1 / d* = 1/3
    assert np.isclose(r, z / 3.0, rtol=1e-8)  # r = det(H) = d / d*
    # eq (8): H = R^T + t n*^T / d*
    assert np.allclose(H, R.T + np.outer(t, [0, 0, 1]) / 3.0, atol=1e-8)


def test_eq12_error_dynamics_finite_difference():
    """eps_dot = -Omega x eps - rho V along a rigid motion (RK-free: exact exponential map)."""
    from swarm.world.so3 import expm_so3

    Rb, pos = rpy_to_R(np.array([0.1, -0.2, 0.5])), np.array([1.0, -0.5, 7.0])
    Om_b, V_b = np.array([0.2, -0.3, 0.4]), np.array([0.5, 0.1, -0.3])
    h = 1e-6

    def eps_at(s):
        R_s = Rb @ expm_so3(s * Om_b)
        p_s = pos + s * Rb @ V_b  # first order is enough for a central difference of order h^2 in eps
        pc = calibrated(image(p_s, R_s), K)
        R, _, _ = framework_to_paper(R_s, np.zeros(3), np.zeros(3))
        return epsilon_eq10(euclidean_homography(P_REF, pc), pc, P_REF, R)[0]

    d_eps = (eps_at(h) - eps_at(-h)) / (2 * h)
    R, Om, V = framework_to_paper(Rb, Om_b, V_b)
    assert np.allclose(d_eps, -np.cross(Om, eps_at(0.0)) - V / 3.0, atol=1e-5)


def test_desired_model_derivatives_match_the_circle():
    w, P = 2 * np.pi / 10, 10.0
    tj = np.arange(12) * P / 12
    samples = np.stack([np.sin(w * tj), np.cos(w * tj), np.full_like(tj, 2.0)], -1) / 3
    m = DesiredErrorModel(samples, P, harmonics=2)
    t = 3.7
    want = np.array([[np.sin(w * t), np.cos(w * t), 2.0],
                     [w * np.cos(w * t), -w * np.sin(w * t), 0.0],
                     [-w**2 * np.sin(w * t), -w**2 * np.cos(w * t), 0.0],
                     [-w**3 * np.cos(w * t), w**3 * np.sin(w * t), 0.0]]) / 3
    assert np.allclose(m.derivatives(t), want, atol=1e-10)


def test_desired_model_rejects_bad_input():
    import pytest

    with pytest.raises(ValueError, match="harmonics"):
        DesiredErrorModel(np.zeros((4, 3)), 10.0, harmonics=2)
    with pytest.raises(ValueError, match="period"):
        DesiredErrorModel(np.zeros((12, 3)), 0.0, harmonics=2)


def test_matching_by_descriptor_recovers_the_permutation():
    rng = np.random.default_rng(3)
    d = rng.standard_normal((5, 32))
    perm = np.array([3, 0, 4, 1, 2])
    idx = match_to_reference(d[perm] + 0.01 * rng.standard_normal((5, 32)), d)
    assert np.array_equal(perm[idx], np.arange(5))
    assert np.all(match_to_reference(d[:0], d) == -1)


@settings(max_examples=40, deadline=None)
@given(st.floats(-2, 2), st.floats(-2, 2), st.floats(4, 12), st.floats(-0.3, 0.3), st.floats(-0.3, 0.3), st.floats(-3, 3))
def test_eps_with_the_ins_attitude_is_eq10_on_exact_points(x, y, z, roll, pitch, yaw):
    Rb = rpy_to_R(np.array([roll, pitch, yaw]))
    p_cur = calibrated(image(np.array([x, y, z]), Rb), K)
    R, _, _ = framework_to_paper(Rb, np.zeros(3), np.zeros(3))
    t = -R.T @ paper_position(np.array([x, y, z]), REF)
    assert np.allclose(epsilon_known_attitude(p_cur, P_REF, R), t / 3.0, atol=1e-9)


def test_eps_with_the_ins_attitude_is_less_noisy_and_less_biased_than_eq10():
    """1 px white noise at 5 m above the target (the circle's height): the 3-parameter fit against
    the 8-parameter homography of eq (10), over 1000 draws (measured: depth std 0.019 vs 0.052,
    bias 0.0025 vs 0.022 in eps units)."""
    rng = np.random.default_rng(0)
    pos, Rb = np.array([0.7, 0.3, 5.0]), rpy_to_R(np.array([0.05, -0.03, 0.2]))
    R, _, _ = framework_to_paper(Rb, np.zeros(3), np.zeros(3))
    t = -R.T @ paper_position(pos, REF)
    uv = image(pos, Rb)
    e10, att = [], []
    for _ in range(1000):
        pc = calibrated(uv + rng.normal(0.0, 1.0, uv.shape), K)
        e10.append(epsilon_eq10(euclidean_homography(P_REF, pc), pc, P_REF, R)[0] - t / 3)
        att.append(epsilon_known_attitude(pc, P_REF, R) - t / 3)
    e10, att = np.array(e10), np.array(att)
    assert np.all(att.std(0) < 0.7 * e10.std(0)) and att.std(0)[2] < 0.45 * e10.std(0)[2]
    assert abs(att.mean(0)[2]) < 0.2 * abs(e10.mean(0)[2])
