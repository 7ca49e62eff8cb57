"""The one conversion between the framework's frames and the paper's (E_z down), seed 001."""

import numpy as np
from hypothesis import given, settings, strategies as st

from agents.servo.uav_homography_errors import (
    M_DOWN, framework_to_paper, paper_frame_of_reference, paper_position, paper_torque_to_framework,
)
from swarm.sensing.pinhole import MOUNTS
from swarm.world.bodies import make_body
from swarm.world.so3 import rpy_to_R

angles = st.floats(-1.2, 1.2)


def test_paper_body_frame_is_the_down_camera():
    assert np.array_equal(M_DOWN, MOUNTS["down"])
    assert np.isclose(np.linalg.det(M_DOWN), 1.0)
    # F* at heading 0: E_z points down, E_x = -north (image right), E_y = -east (image down)
    W = paper_frame_of_reference(0.0)
    assert np.allclose(W[:, 2], [0, 0, -1])


@settings(max_examples=30, deadline=None)
@given(angles, angles, angles, st.floats(5.0, 30.0), st.floats(-1, 1), st.floats(-1, 1), st.floats(-1, 1))
def test_force_eq5_maps_to_the_framework_quadrotor(r, p, y, T, w1, w2, w3):
    """V_dot of the framework's quadrotor (z up) equals eq (2), (5) of the paper (E_z down)."""
    body = make_body("quadrotor", {"input": "thrust"})
    m, g = body.p.mass, body.p.gravity
    Rb = rpy_to_R(np.array([r, p, y]))
    Om_b, V_b = np.array([w1, w2, w3]), np.array([w2, w3, w1])
    _, V_dot_b, _, _ = body._rates(V_b[None], Rb[None], Om_b[None], np.array([T]), np.zeros(1), np.zeros((1, 3)))
    R, Om, V = framework_to_paper(Rb, Om_b, V_b)
    e3 = np.array([0, 0, 1.0])
    F = m * g * R.T @ e3 - T * e3  # eq (5)
    V_dot = -np.cross(Om, V) + F / m  # eq (2)
    assert np.allclose(M_DOWN.T @ V_dot_b[0], V_dot, atol=1e-9)


@settings(max_examples=30, deadline=None)
@given(angles, angles, angles, st.floats(-2, 2), st.floats(-2, 2), st.floats(0, 10))
def test_position_and_attitude_kinematics_eq1(r, p, y, x0, y0, z0):
    """xi_dot = R V (eq 1) in the paper's frames matches the world velocity R_world_body V_body."""
    Rb = rpy_to_R(np.array([r, p, y]))
    V_b = np.array([0.3, -0.2, 0.5])
    R, _, V = framework_to_paper(Rb, np.zeros(3), V_b, reference_yaw=0.4)
    xi_dot_world = Rb @ V_b
    h = 1e-6
    c = np.array([0.1, 0.2, 3.0])
    xi0 = paper_position(np.array([x0, y0, z0]), c, 0.4)
    xi1 = paper_position(np.array([x0, y0, z0]) + h * xi_dot_world, c, 0.4)
    assert np.allclose((xi1 - xi0) / h, R @ V, atol=1e-6)


def test_torque_round_trip_and_inertia():
    Ib = np.diag([0.4, 0.5, 0.6])
    Om_b = np.array([0.3, -0.1, 0.2])
    dOm_b = np.array([1.0, 2.0, -0.5])
    gamma_b = Ib @ dOm_b + np.cross(Om_b, Ib @ Om_b)
    Ip = M_DOWN.T @ Ib @ M_DOWN
    Om, dOm = M_DOWN.T @ Om_b, M_DOWN.T @ dOm_b
    gamma_p = Ip @ dOm + np.cross(Om, Ip @ Om)  # eq (27) in the paper's axes
    assert np.allclose(paper_torque_to_framework(gamma_p), gamma_b)
