"""Frames and the law's geometry: image -> deck frame, unicycle -> deck frame, the polar model
and the closed loop of steps 1-2 and 3, against synthetic cameras and finite differences."""

from __future__ import annotations

import numpy as np
from formation_case import PROPERTY
from hypothesis import given
from hypothesis import strategies as st

from agents.multi.flying_camera import deck_angle, image_to_slide, law_step3, law_steps12, wrap
from agents.multi.formation_robot import unicycle_to_slide
from swarm.sensing.formation_markers import marker_points
from swarm.sensing.pinhole import intrinsics, mount_transform, project
from swarm.world.bodies import unicycle_step
from swarm.world.so3 import make_T, rot_z

K = intrinsics(500.0, 500.0, 320.0, 240.0)
cams = st.tuples(st.floats(-2, 2), st.floats(-2, 2), st.floats(1.5, 6), st.floats(-np.pi, np.pi))


def camera(x: float, y: float, h: float, yaw: float) -> np.ndarray:
    T = make_T(rot_z(np.array([yaw])), np.array([[x, y, h]]))
    return T @ mount_transform("down")


@PROPERTY
@given(cams, st.integers(0, 10_000))
def test_image_to_slide_is_the_floor_rotated_and_scaled_by_one_over_height(cam, seed):
    x, y, h, yaw = cam
    P = np.random.default_rng(seed).uniform(-1, 1, (3, 2)) + [x, y]
    uv, z = project(camera(*cam), K, np.column_stack([P, np.zeros(3)]))
    p = image_to_slide(uv[0], K)
    assert np.allclose(z[0], h)
    d_img, d_floor = p[1:] - p[0], P[1:] - P[0]
    assert np.allclose(np.linalg.norm(d_img, axis=1) * h, np.linalg.norm(d_floor, axis=1))
    cross = lambda a: a[0, 0] * a[1, 1] - a[0, 1] * a[1, 0]
    assert np.isclose(cross(d_img) * h * h, cross(d_floor))  # orientation preserved (no mirror)


@PROPERTY
@given(cams, st.floats(-np.pi, np.pi), st.floats(-1, 1), st.floats(-1, 1))
def test_heading_from_the_nose_marker_is_theta_minus_camera_yaw(cam, theta, rx, ry):
    T = make_T(rot_z(np.array([theta])), np.array([[cam[0] + rx, cam[1] + ry, 0.0]]))
    c, n = marker_points(T, 0.15, 0.0)
    uv, _ = project(camera(*cam), K, np.vstack([c, n]))
    pc, pn = image_to_slide(uv[0], K)
    assert abs(wrap(deck_angle(pn - pc) - (theta - cam[3]))) < 1e-9


@PROPERTY
@given(st.floats(-3, 3), st.floats(-3, 3), st.floats(-np.pi, np.pi), st.floats(-1, 1), st.floats(-2, 2))
def test_deck_kinematics_are_the_unicycle_kinematics(x, y, th, v, w):
    h = 1e-6
    x0 = np.array([[x, y, th]])
    x1 = unicycle_step(x0, np.array([v]), np.array([w]), h)
    s0, s1 = unicycle_to_slide(x0)[0], unicycle_to_slide(x1)[0]
    rate = (s1 - s0) / h
    rate[2] = wrap(s1[2] - s0[2]) / h
    phi = s0[2]
    assert np.allclose(rate, [-v * np.sin(phi), v * np.cos(phi), w], atol=1e-5)


@PROPERTY
@given(st.floats(-1, 1), st.floats(-1, 1), st.floats(-np.pi, np.pi), st.floats(-1, 1), st.floats(-2, 2))
def test_polar_model_against_finite_differences(px, py, phi, v, w):
    p, pd = np.array([px, py]), np.array([0.1, -0.2])
    if np.linalg.norm(p - pd) < 0.1:
        return
    h = 1e-6

    def polar(p, phi):
        return np.linalg.norm(p - pd), wrap(phi - deck_angle(p - pd))

    rho, alpha = polar(p, phi)
    p1 = p + h * v * np.array([-np.sin(phi), np.cos(phi)])
    rho1, alpha1 = polar(p1, phi + h * w)
    assert np.isclose((rho1 - rho) / h, v * np.cos(alpha), atol=1e-4)  # deck: rhodot = v cos(alpha)
    assert np.isclose(wrap(alpha1 - alpha) / h, w - v / rho * np.sin(alpha), atol=1e-3)


@PROPERTY
@given(st.floats(-1, 1), st.floats(-1, 1), st.floats(-np.pi, np.pi))
def test_steps_1_2_drive_a_unicycle_to_its_target_and_step_3_turns_it(px, py, phi):
    """The sign-corrected law: rho decays from any start (the slide's literal sign would diverge)."""
    s, pd, dt = np.array([px, py, phi]), np.zeros(2), 0.02
    for _ in range(2000):
        rho = np.linalg.norm(s[:2] - pd)
        if rho < 1e-3:
            break
        v, w = law_steps12(rho, wrap(s[2] - deck_angle(s[:2] - pd)), k_v=1.0, k_w=3.0)
        s = s + dt * np.array([-v * np.sin(s[2]), v * np.cos(s[2]), w])
    assert np.linalg.norm(s[:2] - pd) < 1e-3
    # step 3: relative orientation to a neighbour's direction converges to the desired one
    psi_f, phi0, psi_f0 = 0.4, 1.0, -0.3
    for _ in range(500):
        _, w = law_step3(s[2], psi_f, phi0, psi_f0, k_w=3.0)
        s[2] += dt * w
    assert abs(wrap((s[2] - psi_f) - (phi0 - psi_f0))) < 1e-3
