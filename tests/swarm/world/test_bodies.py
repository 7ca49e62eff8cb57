"""Body models against closed forms, fine integration and conservation laws."""

from __future__ import annotations

import numpy as np
import pytest
from hypothesis import given, settings, strategies as st

from swarm.world.bodies import make_body
from swarm.world.so3 import wrap


@pytest.mark.slow
@settings(max_examples=40, deadline=None)
@given(st.floats(-1, 1), st.floats(-2, 2), st.floats(-3, 3))
def test_unicycle_exact_step_matches_fine_euler(v, w, th):
    b = make_body("unicycle", {})
    x0 = np.array([[0.3, -0.2, th]])
    x = b.step(x0, np.array([[v, w]]), 0.5)
    y = x0.copy()
    h = 0.5 / 20000
    for _ in range(20000):
        y = y + h * np.array([[v * np.cos(y[0, 2]), v * np.sin(y[0, 2]), w]])
    assert np.allclose(x[0, :2], y[0, :2], atol=1e-4)
    assert abs(wrap(x[0, 2] - y[0, 2])) < 1e-6


def test_diffdrive_wheel_speeds_follow_eq5_and_invert():
    b = make_body("diffdrive", {"wheel_radius": 0.1, "axle_length": 0.4})
    u = np.array([[2.0, 4.0]])  # omega_l, omega_r
    v, w = b.body_velocity(u)
    assert np.isclose(v[0], 0.1 * 6 / 2) and np.isclose(w[0], 0.1 * 2 / 0.4)
    assert np.allclose(b.wheel_speeds(v, w), u)


def test_actions_are_clipped_to_limits():
    b = make_body("unicycle", {"v_max": 0.5, "w_max": 1.0, "reverse": False})
    assert np.allclose(b.clip(np.array([[2.0, -3.0], [-1.0, np.nan]])), [[0.5, -1.0], [0.0, 0.0]])


def test_quadrotor_hovers_with_mg_and_falls_freely_without_thrust():
    q = make_body("quadrotor", {"mass": 1.5, "gravity": 10.0})
    x0 = q.initial_state(np.array([[5.0, 4.0, 12.0, 0.3]]))
    x = x0.copy()
    for _ in range(100):
        x = q.step(x, np.array([[15.0, 0, 0, 0]]), 0.01)
    assert np.allclose(x[:, :3], x0[:, :3], atol=1e-9)
    x = x0.copy()
    for _ in range(100):
        x = q.step(x, np.array([[0.0, 0, 0, 0]]), 0.01)
    assert np.isclose(x[0, 2], 12.0 - 0.5 * 10.0 * 1.0**2, atol=1e-6)  # z up, g = 10


@pytest.mark.slow
def test_quadrotor_torque_free_motion_keeps_R_on_SO3_and_conserves_momentum():
    q = make_body("quadrotor", {"inertia": (0.4, 0.5, 0.6)})
    x = q.initial_state(np.array([[0.0, 0.0, 5.0, 0.0]]))
    x[0, 15:18] = [1.0, 0.2, 0.5]
    I = np.array([0.4, 0.5, 0.6])
    u = np.array([[15.0, 0, 0, 0]])

    def momentum(x):
        R = x[0, 6:15].reshape(3, 3)
        return R @ (I * x[0, 15:18]), 0.5 * np.sum(I * x[0, 15:18] ** 2)

    L0, E0 = momentum(x)
    for _ in range(2000):
        x = q.step(x, u, 0.005)
    R = x[0, 6:15].reshape(3, 3)
    assert np.allclose(R.T @ R, np.eye(3), atol=1e-12) and np.isclose(np.linalg.det(R), 1.0)
    L1, E1 = momentum(x)
    assert np.allclose(L0, L1, atol=1e-6) and np.isclose(E0, E1, rtol=1e-6)


def test_quadrotor_thrust_rate_input_integrates_thrust():
    q = make_body("quadrotor", {"input": "thrust_rate"})
    x = q.initial_state(np.array([[0.0, 0.0, 5.0, 0.0]]))
    x = q.step(x, np.array([[2.0, 0, 0, 0]]), 0.5)
    assert np.isclose(x[0, 18], 15.0 + 1.0)


def test_flying_camera_moves_in_its_yawed_frame():
    c = make_body("flying_camera", {})
    x = c.initial_state(np.array([[0.0, 0.0, 3.0, np.pi / 2]]))
    x = c.step(x, np.array([[0.5, 0.0, 0.0, 0.0]]), 2.0)
    assert np.allclose(x[0], [0.0, 1.0, 3.0, np.pi / 2], atol=1e-12)


def test_free_camera_twist_integration_matches_small_steps():
    c = make_body("free_camera", {})
    x0 = c.initial_state(np.array([[0.1, 0.2, 1.0, 0.1, -0.2, 0.3]]))
    u = np.array([[0.3, -0.1, 0.2, 0.4, 0.1, -0.5]])
    big = c.step(x0, u, 1.0)
    small = x0
    for _ in range(1000):
        small = c.step(small, u, 0.001)
    assert np.allclose(big, small, atol=1e-9)
