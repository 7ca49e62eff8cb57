"""Geometry and frame conversions of the FoV, visual-memory and 6-dof laws, against synthetic cameras and finite differences."""

from __future__ import annotations

import numpy as np
import pytest
from hypothesis import given, settings
from hypothesis import strategies as st

from agents.geometry import normalize_pixels
from agents.servo.frames import centred_pixels
from agents.servo.matching import match_descriptors, target_homography
from agents.servo.six_dof import camera_twist_to_body, lift_to_plane, planar_pose, rotation_log
from agents.servo.fov_homography import (bearing_of, heading_vector, plan_five_step, subgoal_entries,
                                         subgoal_entries_slide, t_curve_heading)
from agents.servo.ibvs import interaction_matrix
from agents.servo.visual_memory import derotated_error, epipole_bearing, key_pose, planar_key_pose
from agents.vision.camera_geometry import planar_pose_in_target_frame
from agents.vision.homography import planar_motion_homography
from swarm.sensing.pinhole import intrinsics, mount_transform, project
from swarm.world.bodies import FreeCamera, Unicycle
from swarm.world.so3 import expm_so3, rpy_to_R

PROP = settings(max_examples=25, deadline=None)
K = intrinsics(500.0, 500.0, 320.0, 240.0)
T_BC = mount_transform("forward", (0.0, 0.0, 0.4))
UNI = Unicycle(Unicycle.Params())
# the servo_fov_3step target: vertical plane 2 m east of the goal (0, 0, 0)
RNG = np.random.default_rng(3)
PLANE = np.column_stack([np.full(30, 2.0), RNG.uniform(-0.4, 0.4, 30), RNG.uniform(0.15, 0.65, 30)])


def cam_pose(pose):
    return UNI.pose(UNI.initial_state(np.asarray([pose], float)))[0] @ T_BC


def pixels(pose, pts=PLANE):
    uv, z = project(cam_pose(pose)[None], K, pts)
    return uv[0], z[0]


@PROP
@given(x=st.floats(-3.0, -0.5), y=st.floats(-1.0, 1.0), th=st.floats(-0.5, 0.5))
def test_measured_homography_is_the_decks_planar_form(x, y, th):
    """Framework poses -> deck (x, z, phi) by planar_pose_in_target_frame; pixels -> centred pixels:
    the H estimated from projected points equals the slide's h11 ... h33 with n = (0, 0, -1), d = 2."""
    p_goal, _ = pixels((0.0, 0.0, 0.0))
    p_cur, z = pixels((x, y, th))
    assert np.all(z > 0)
    H = target_homography(centred_pixels(p_goal, K), centred_pixels(p_cur, K))
    xd, zd, phi = planar_pose_in_target_frame(np.array([x, y, th]), np.zeros(3))
    H_deck = planar_motion_homography(xd, zd, phi, np.array([0.0, 0.0, -1.0]), 2.0, 500.0, 500.0)
    np.testing.assert_allclose(H, H_deck / H_deck[1, 1], rtol=1e-6, atol=1e-6 * 500)


@PROP
@given(x=st.floats(-2, 2), z=st.floats(-3, -0.2), phi=st.floats(-1.0, 1.0), d=st.floats(0.5, 4))
def test_alignment_error_and_f_factorisation(x, z, phi, d):
    """e_a = h13/ax + ax h31 = a nz/d and f = h11^2 + h13^2/ax^2 - 1 = e_a (h13/ax - ax h31)."""
    ax = 500.0
    H = planar_motion_homography(x, z, phi, np.array([0.0, 0.0, -1.0]), d, ax, ax)
    a = x * np.cos(phi) + z * np.sin(phi)
    e_a = H[0, 2] / ax + ax * H[2, 0]
    assert e_a == pytest.approx(-a / d, abs=1e-9)
    f = H[0, 0] ** 2 + H[0, 2] ** 2 / ax**2 - 1
    assert f == pytest.approx(e_a * (H[0, 2] / ax - ax * H[2, 0]), abs=1e-9)


@PROP
@given(x=st.floats(-2, 2), z=st.floats(-3, -0.2), phi=st.floats(-1.0, 1.0))
def test_entry_rates_by_finite_differences(x, z, phi):
    """h13_dot = ax h33 w, h33_dot = (nz/d) v - h13/ax w, e_a_dot = (h33 - h11) w under the deck's
    unicycle (xdot = -v sin phi, zdot = v cos phi, phidot = w)."""
    ax, d, n, h = 500.0, 2.0, np.array([0.0, 0.0, -1.0]), 1e-6
    H = planar_motion_homography(x, z, phi, n, d, ax, ax)
    Hw = planar_motion_homography(x, z, phi + h, n, d, ax, ax)
    Hv = planar_motion_homography(x - h * np.sin(phi), z + h * np.cos(phi), phi, n, d, ax, ax)
    dw, dv = (Hw - H) / h, (Hv - H) / h
    assert dw[0, 2] == pytest.approx(ax * H[2, 2], rel=1e-4, abs=1e-3)
    assert dw[2, 2] == pytest.approx(-H[0, 2] / ax, rel=1e-4, abs=1e-5)
    assert dv[2, 2] == pytest.approx(n[2] / d, rel=1e-4, abs=1e-5)
    e = lambda M: M[0, 2] / ax + ax * M[2, 0]
    assert (e(Hw) - e(H)) / h == pytest.approx(H[2, 2] - H[0, 0], rel=1e-4, abs=1e-5)


@PROP
@given(x=st.floats(-2, 2), z=st.floats(-3, -0.3), phi=st.floats(-1, 1), xg=st.floats(-2, 2), zg=st.floats(-3, -0.3),
       phig=st.floats(-1, 1))
def test_subgoal_formula_of_the_slide_equals_the_direct_entries(x, z, phi, xg, zg, phig):
    n, ax = np.array([0.0, 0.0, -1.0]), 500.0
    _, h13, h33 = subgoal_entries(np.array([x, z]), phi, n, ax, ax)
    _, h13g, h33g = subgoal_entries(np.array([xg, zg]), phig, n, ax, ax)
    if abs(x / z * np.cos(phi) + np.sin(phi)) < 1e-2 or abs(-x / z * np.sin(phi) + np.cos(phi)) < 1e-2:
        return  # the slide's ratio form is 0/0 there
    s13, s33 = subgoal_entries_slide(h13, h33, x, z, phi, xg, zg, phig, ax)
    assert s13 == pytest.approx(h13g, rel=1e-6, abs=1e-6)
    assert s33 == pytest.approx(h33g, rel=1e-6, abs=1e-9)


@pytest.mark.parametrize("side", [1.0, -1.0])
def test_t_curve_is_the_log_spiral_of_the_plan(side):
    """Driving forward with the heading of ``t_curve_heading`` keeps O at the bearing and traces
    ln r = ln r0 - side cot(beta) (alpha - alpha0)."""
    O, beta = np.array([0.0, 1.0]), np.radians(28.0)
    p = np.array([1.2, 0.1])
    r0, a0 = np.hypot(*(p - O)), np.arctan2(*(p - O)[::-1])
    for _ in range(2000):
        phi = t_curve_heading(p, O, side * beta)
        assert bearing_of(p, phi, O) == pytest.approx(side * beta, abs=1e-9)
        p = p + 2e-4 * heading_vector(phi)
    r, a = np.hypot(*(p - O)), np.arctan2(*(p - O)[::-1])
    assert np.log(r) == pytest.approx(np.log(r0) - side / np.tan(beta) * (a - a0), abs=2e-3)
    assert r < r0


@pytest.mark.parametrize("p0", [(-0.64, 0.23), (0.64, 0.23), (0.5, -0.1)])
def test_five_step_meeting_point_lies_on_both_spirals(p0):
    O, beta = np.array([0.0, 1.0]), np.radians(30.0)
    pl = plan_five_step(np.array(p0), O, beta)
    k, s = 1 / np.tan(beta), np.sign(pl.alpha0 - pl.alpha_G)
    r0 = np.hypot(*(np.array(p0) - O))
    assert np.log(pl.r_I) == pytest.approx(np.log(r0) + s * k * (pl.alpha_I - pl.alpha0))
    assert np.log(pl.r_I) == pytest.approx(np.log(np.hypot(*O)) - s * k * (pl.alpha_I - pl.alpha_G))
    assert pl.r_I < min(r0, 1.0)
    with pytest.raises(ValueError, match="do not meet"):
        plan_five_step(np.array([0.0, -2.0]), O, beta)  # straight behind: no S-path


def test_epipole_bearing_and_its_rate():
    """t from E between a key view and the current view gives the key's true bearing, and the
    epipole moves as the slide's e_c_dot = -ax sin(phi-psi)/(d cos^2) v + ax/cos^2 w."""
    rng = np.random.default_rng(0)
    pts = rng.uniform([-4, -4, 0], [4, 4, 1.5], (200, 3))
    pts = pts[np.hypot(pts[:, 0], pts[:, 1]) > 2.5]
    key, cur = np.array([0.8, 0.3, 0.2]), np.array([0.0, 0.0, 0.1])
    ax = K[0, 0]

    def epi(pose):
        uk, zk = pixels(key, pts)
        uc, zc = pixels(pose, pts)
        m = (zk > 0.1) & (zc > 0.1)
        R, t = key_pose(uk[m], uc[m], K)
        return epipole_bearing(t, ax)

    e, b = epi(cur)
    dxy = key[:2] - cur[:2]
    true_b = np.arctan2(dxy[1], dxy[0]) - cur[2]
    assert b == pytest.approx(true_b, abs=1e-6)
    assert e == pytest.approx(-ax * np.tan(true_b), rel=1e-6)
    d = np.hypot(*dxy)
    v, w, h = 0.3, 0.2, 1e-4
    nxt = UNI.step(UNI.initial_state(cur[None]), np.array([[v, w]]), h)[0]
    rate = (epi(nxt)[0] - e) / h
    slide = -ax * np.sin(b) / (d * np.cos(b) ** 2) * v + ax / np.cos(b) ** 2 * w
    assert rate == pytest.approx(slide, rel=1e-3)


@pytest.mark.parametrize("key,cur", [((0.6, 0.1, 0.2), (0.0, 0.0, 0.1)), ((0.6, -0.2, 0.0), (0.0, 0.0, 0.3)),
                                     ((-0.5, 0.1, 3.0), (0.0, 0.0, 3.1)), ((0.3, 0.0, 0.0), (0.0, 0.05, -0.2))])
def test_planar_essential_gives_the_true_relative_pose(key, cur):
    """The 4-parameter E of planar motion: R and t of T_cur_key equal the true ones (noise-free), and
    with 0.5 px noise the key's bearing stays within 1 deg."""
    rng = np.random.default_rng(0)
    pts = rng.uniform([-4, -4, 0], [4, 4, 1.5], (300, 3))
    pts = pts[np.hypot(pts[:, 0], pts[:, 1]) > 2.5]
    uk, zk = pixels(key, pts)
    uc, zc = pixels(cur, pts)
    m = (zk > 0.1) & (zc > 0.1)
    T_true = np.linalg.inv(cam_pose(cur)) @ cam_pose(key)
    R, t = planar_key_pose(uk[m], uc[m], K)
    np.testing.assert_allclose(R, T_true[:3, :3], atol=1e-9)
    np.testing.assert_allclose(t, T_true[:3, 3] / np.linalg.norm(T_true[:3, 3]), atol=1e-9)
    noisy = uc[m] + rng.normal(0, 0.5, uc[m].shape)
    _, tn = planar_key_pose(uk[m] + rng.normal(0, 0.5, uk[m].shape), noisy, K)
    assert abs(epipole_bearing(tn, 500.0)[1] - epipole_bearing(t, 500.0)[1]) < np.radians(1.0)


def test_derotated_error_ignores_rotation():
    rng = np.random.default_rng(1)
    pts = rng.uniform([-3, -1, 2], [3, 1, 6], (60, 3))
    Tk = np.eye(4)
    out = []
    for ang in (0.0, 0.15, -0.3):
        Tc = np.eye(4)
        Tc[:3, :3], Tc[:3, 3] = rpy_to_R(np.array([0, ang, 0])), (0.05, 0, 0.3)
        xk, _ = project(Tk[None], K, pts)
        xc, _ = project(Tc[None], K, pts)
        R, _ = key_pose(xk[0], xc[0], K)
        out.append(derotated_error(xk[0], xc[0], K, R))
    np.testing.assert_allclose(out, out[0], rtol=1e-6)


@PROP
@given(xy=st.lists(st.floats(-0.5, 0.5), min_size=2, max_size=2), Z=st.floats(0.5, 3),
       tw=st.lists(st.floats(-1, 1), min_size=6, max_size=6))
def test_interaction_matrix_by_finite_differences(xy, Z, tw):
    """s_dot = L(s, Z) xi for a point seen by a camera moving with twist xi (its own frame)."""
    P = np.array([xy[0] * Z, xy[1] * Z, Z])
    xi, h = np.array(tw), 1e-6
    # the camera moves by exp(h xi): P' = R^T (P - t)
    R = expm_so3(h * xi[3:])
    P1 = R.T @ (P - h * xi[:3])
    s1 = P1[:2] / P1[2]
    L = interaction_matrix(np.array([xy]), np.array([Z]))
    np.testing.assert_allclose((s1 - np.array(xy)) / h, L @ xi, rtol=1e-4, atol=1e-5)


@PROP
@given(tw=st.lists(st.floats(-1, 1), min_size=6, max_size=6), rpy=st.lists(st.floats(-1, 1), min_size=3, max_size=3))
def test_camera_twist_to_body_moves_the_camera_with_that_twist(tw, rpy):
    body = FreeCamera(FreeCamera.Params(v_max=10, w_max=10))
    T_bc = mount_transform("forward", (0.1, -0.05, 0.3), rpy_to_R(np.array(rpy)))
    x0 = body.initial_state(np.array([[0.3, -0.2, 1.0, 0.2, -0.1, 0.5]]))
    tw_c, h = np.array(tw), 1e-5
    u = camera_twist_to_body(tw_c, T_bc)
    x1 = body.step(x0, u[None], h)
    Tc0, Tc1 = body.pose(x0)[0] @ T_bc, body.pose(x1)[0] @ T_bc
    D = np.linalg.inv(Tc0) @ Tc1
    np.testing.assert_allclose(D[:3, 3] / h, tw_c[:3], atol=1e-3)
    np.testing.assert_allclose(rotation_log(D[:3, :3]) / h, tw_c[3:], atol=1e-3)


@PROP
@given(rv=st.lists(st.floats(-2, 2), min_size=3, max_size=3))
def test_rotation_log_inverts_exp(rv):
    w = np.array(rv)
    if np.linalg.norm(w) >= np.pi - 1e-3:
        return
    np.testing.assert_allclose(rotation_log(expm_so3(w)), w, atol=1e-9)


def test_planar_pose_from_lifted_goal_points():
    """Goal points lifted to the known plane (n*, d*) and the current image give the true T_cur_goal."""
    rng = np.random.default_rng(2)
    X = np.column_stack([rng.uniform(-0.25, 0.25, 12), rng.uniform(-0.25, 0.25, 12), np.ones(12)])  # z = 1 plane
    m_goal = X[:, :2] / X[:, 2:]
    Xg = lift_to_plane(m_goal, np.array([0, 0, 1.0]), 1.0)
    np.testing.assert_allclose(Xg, X, atol=1e-12)
    T = np.eye(4)
    T[:3, :3], T[:3, 3] = rpy_to_R(np.array([0.2, -0.1, 0.3])), (0.1, -0.05, 0.4)
    Xc = X @ T[:3, :3].T + T[:3, 3]
    T_est = planar_pose(Xg, Xc[:, :2] / Xc[:, 2:])
    np.testing.assert_allclose(T_est, T, atol=1e-6)
    np.testing.assert_allclose(normalize_pixels(intrinsics(500, 500, 320, 320), Xc[:, :2] / Xc[:, 2:] * 500 + 320),
                               Xc[:, :2] / Xc[:, 2:], atol=1e-12)


def test_descriptor_matching_recovers_a_permutation():
    rng = np.random.default_rng(4)
    d = rng.standard_normal((40, 32)).astype(np.float32)
    perm = rng.permutation(40)
    i1, i2 = match_descriptors(d, d[perm] + 0.01 * rng.standard_normal((40, 32)))
    assert len(i1) == 40
    np.testing.assert_array_equal(perm[i2], i1)
