"""The leader tracker (agents.multi.leader_tracker): its transition against numerical integration,
its lead terms against finite differences, its measurement covariance against the triangulation's
own Jacobian, and the filter on exact fixes (a rig ahead of the axle included)."""

import math

import numpy as np
from hypothesis import given
from hypothesis import strategies as st

from agents.multi.leader_tracker import LeaderTracker, lead_terms, planar, rectified_covariance, transition
from agents.multi.stereo_follower import relative_kinematics
from agents.vision.camera_geometry import intrinsics
from agents.vision.triangulation import triangulate_rectified
from stereo_world import PROPERTY
from swarm.world.bodies import unicycle_step

coord = st.floats(-2.0, 2.0)
speed = st.floats(-0.5, 0.5)
rate = st.floats(-1.0, 1.0)


def _rot(a: float) -> np.ndarray:
    return np.array([[math.cos(a), -math.sin(a)], [math.sin(a), math.cos(a)]])


def _in_rig(pose: np.ndarray, p_world: np.ndarray, ahead: float = 0.0) -> np.ndarray:
    """A world point (x, y) in the planar (forward, left) frame of a rig ``ahead`` of the axle."""
    rig = pose[:2] + ahead * np.array([math.cos(pose[2]), math.sin(pose[2])])
    return _rot(pose[2]).T @ (p_world - rig)


@PROPERTY
@given(qf=st.floats(0.3, 2.0), ql=coord, uf=speed, ul=speed, v=speed, w=rate, dt=st.floats(0.05, 0.5))
def test_transition_matches_the_integrated_motion(qf, ql, uf, ul, v, w, dt):
    """A follower on a unicycle arc, a leader whose velocity turns with the follower (u constant in
    its axes), integrated in 2000 small steps in the world: the closed form of the transition."""
    q0, u0 = np.array([qf, ql]), np.array([uf, ul])
    n, h = 2000, dt / 2000
    pose, leader = np.zeros(3), q0.copy()  # follower at the origin heading +x: world = rig axes at k
    for i in range(n):
        mid = (i + 0.5) * h * w  # the follower's heading at the midpoint of the small step
        leader = leader + h * _rot(mid) @ u0
    pose = unicycle_step(pose[None], np.array([v]), np.array([w]), dt)[0]
    A, b = transition(v, w, dt)
    x1 = A @ np.concatenate([q0, u0]) + b
    assert np.allclose(x1[:2], _in_rig(pose, leader), atol=1e-7)
    assert np.allclose(x1[2:], u0)  # turned with the rig: the same components


@PROPERTY
@given(qf=st.floats(0.3, 2.0), ql=coord, uf=speed, ul=speed, v=speed, w=rate)
def test_lead_terms_are_the_leader_s_part_of_d_dot_and_phi_dot(qf, ql, uf, ul, v, w):
    """Central differences of (d, phi) along the true motion (follower arc, leader at constant
    world velocity) = eq. (40) for a static target + (L_d, L_phi)."""
    q0, u = np.array([qf, ql]), np.array([uf, ul])
    h = 1e-6

    def d_phi(t):
        pose = unicycle_step(np.zeros((1, 3)), np.array([v]), np.array([w]), t)[0]
        q = _in_rig(pose, q0 + t * u)
        return math.hypot(*q), -math.atan2(q[1], q[0])

    (dp, pp), (dm, pm) = d_phi(h), d_phi(-h)
    d, phi = d_phi(0.0)
    static = relative_kinematics(d, phi, v, w)
    L_d, L_phi = lead_terms(q0, u)
    assert math.isclose((dp - dm) / (2 * h), static[0] + L_d, abs_tol=1e-6)
    assert math.isclose((pp - pm) / (2 * h), static[1] + L_phi, abs_tol=1e-6)


@PROPERTY
@given(x=st.floats(-0.6, 0.6), z=st.floats(0.3, 2.5))
def test_measurement_covariance_is_the_triangulation_jacobian(x, z):
    """R = sigma^2 J J^T with J the derivative of (q_f, q_l) with respect to the two centres'
    columns, checked by differentiating triangulate_rectified itself."""
    f, b, sigma = 246.0, 0.12, 0.3
    K = intrinsics(f, f, 159.5, 119.5)
    p = np.array([x, 0.05, z])
    uv_l = np.array([159.5 + f * (x + b / 2) / z, 119.5 + f * 0.05 / z])
    uv_r = uv_l - np.array([f * b / z, 0.0])
    assert np.allclose(triangulate_rectified(uv_l[None], uv_r[None], K, K, b, frame="mid")[0], p, atol=1e-12)
    J = np.zeros((2, 2))
    h = 1e-4
    for j, (dl, dr) in enumerate(((h, 0.0), (0.0, h))):
        e = np.array([1.0, 0.0])
        pp = triangulate_rectified((uv_l + dl * e)[None], (uv_r + dr * e)[None], K, K, b, frame="mid")[0]
        pm = triangulate_rectified((uv_l - dl * e)[None], (uv_r - dr * e)[None], K, K, b, frame="mid")[0]
        J[:, j] = (planar(pp) - planar(pm)) / (2 * h)
    R = rectified_covariance(p, f, b, sigma)
    assert np.allclose(R, sigma**2 * J @ J.T, rtol=1e-5, atol=1e-6 * R[0, 0])


def _track(leader_velocity, v, w, ahead, steps=200, dt=0.3):
    """Exact fixes of a leader point moving at a constant world velocity, from a follower driving
    (v, w) with its rig ``ahead`` of the axle; returns the tracker and the last rig-frame q."""
    tr = LeaderTracker(dt, accel_std=0.05, speed_std0=0.3)
    pose, leader = np.zeros(3), np.array([1.0, 0.2])
    R = np.diag([1e-6, 1e-6]) ** 2
    for _ in range(steps):
        q = _in_rig(pose, leader, ahead)
        tr.correct(q, R)
        tr.predict(v, w)
        pose = unicycle_step(pose[None], np.array([v]), np.array([w]), dt)[0]
        leader = leader + dt * np.asarray(leader_velocity)
    return tr, pose


def test_a_standing_leader_seen_from_a_turning_rig_ahead_of_the_axle():
    """The rig 0.15 m ahead moves at (v, a w): the filter's u absorbs it as (0, -a w), exactly the
    term the law's model (rig at the centre) misses, while w is constant."""
    a, w = 0.15, 0.1
    tr, _ = _track((0.0, 0.0), 0.0, w, a)
    assert np.allclose(tr.x[2:], [0.0, -a * w], atol=1e-6)


def test_velocity_estimate_of_a_leader_driving_straight():
    """Follower standing, leader driving at (0.2, 0.05) m/s: u converges to it."""
    tr, _ = _track((0.2, 0.05), 0.0, 0.0, 0.0)
    assert np.allclose(tr.x[2:], [0.2, 0.05], atol=1e-6)
    L_d, L_phi = tr.lead()
    assert math.isclose(L_d, float(tr.x[:2] @ [0.2, 0.05]) / math.hypot(*tr.x[:2]), rel_tol=1e-9)


def test_reset_forgets_the_leader_and_the_first_fix_starts_it_at_rest():
    tr = LeaderTracker(0.3, 0.05, 0.3)
    assert tr.lead() == (0.0, 0.0)
    tr.predict(0.2, 0.1)  # nothing to predict yet
    assert tr.x is None
    z = np.array([0.8, -0.1])
    tr.correct(z, np.eye(2) * 1e-6)
    assert np.array_equal(tr.x, [0.8, -0.1, 0.0, 0.0]) and tr.lead() == (0.0, 0.0)
    tr.reset()
    assert tr.x is None and tr.P is None
