"""Frame conversion into 003's frame, its kinematics eq. (40) and the wheel speeds of eq. (5)."""

import math

import numpy as np
from hypothesis import given
from hypothesis import strategies as st

from agents.multi.stereo_follower import paper_frame, relative_kinematics, wheel_speeds
from stereo_world import PROPERTY
from swarm.sensing.pinhole import mount_transform
from swarm.world.bodies import DiffDrive, unicycle_step
from swarm.world.so3 import make_T, rot_z

angle = st.floats(-math.pi, math.pi)


def _rig_point(robot, target, mount_pos=(0.15, 0.0, 0.4)):
    """Target (world) in the mid frame of a forward rig on a robot at (x, y, theta)."""
    T = make_T(rot_z(np.array([robot[2]])), np.array([[robot[0], robot[1], 0.0]]))[0] @ mount_transform("forward", mount_pos)
    return T[:3, :3].T @ (np.asarray(target) - T[:3, 3]), T


@PROPERTY
@given(x=st.floats(-3, 3), y=st.floats(-3, 3), th=angle, rng=st.floats(0.3, 3.0), beta=st.floats(-1.2, 1.2),
       h=st.floats(-0.3, 0.3))
def test_paper_frame_phi_is_minus_the_ccw_bearing(x, y, th, rng, beta, h):
    """A target at CCW bearing beta (body frame, from the rig) has phi = -beta and d = rng."""
    _, T = _rig_point((x, y, th), (0, 0, 0))
    rig = T[:3, 3]
    target = rig + rng * np.array([math.cos(th + beta), math.sin(th + beta), 0.0]) + np.array([0, 0, h])
    p, _ = _rig_point((x, y, th), target)
    d, phi = paper_frame(p)
    assert math.isclose(d, rng, rel_tol=1e-9)
    assert math.isclose(phi, -beta, abs_tol=1e-9)


@PROPERTY
@given(d=st.floats(0.3, 3.0), phi=st.floats(-1.0, 1.0), v=st.floats(-0.5, 0.5), w=st.floats(-1.0, 1.0))
def test_eq_40_matches_finite_differences_of_the_unicycle(d, phi, v, w):
    """d_dot = -v cos(phi), phi_dot = w + v sin(phi) / d for a static target (rig at the axle)."""
    target = np.array([d * math.cos(-phi), d * math.sin(-phi), 0.0])  # robot at origin, heading +x
    h = 1e-6
    x1 = unicycle_step(np.zeros((1, 3)), np.array([v]), np.array([w]), h)[0]
    x0 = unicycle_step(np.zeros((1, 3)), np.array([v]), np.array([w]), -h)[0]
    (dp, php), (dm, phm) = (paper_frame(_rig_point(s, target, (0, 0, 0))[0]) for s in (x1, x0))
    dd, dphi = relative_kinematics(d, phi, v, w)
    assert math.isclose((dp - dm) / (2 * h), dd, abs_tol=1e-6)
    assert math.isclose((php - phm) / (2 * h), dphi, abs_tol=1e-6)


@PROPERTY
@given(v=st.floats(-1, 1), w=st.floats(-2, 2))
def test_wheel_speeds_invert_eq_5(v, w):
    body = DiffDrive(DiffDrive.Params())
    u = np.array([wheel_speeds(v, w, body.p.wheel_radius, body.p.axle_length)])
    v1, w1 = body.body_velocity(u)
    assert math.isclose(v1[0], v, abs_tol=1e-12) and math.isclose(w1[0], w, abs_tol=1e-12)
    assert np.allclose(u, body.wheel_speeds(np.array([v]), np.array([w])))


def test_turning_left_moves_a_fixed_target_to_the_right():
    """Both frames take w > 0 counter-clockwise: phi grows (target drifts right) when turning left."""
    _, dphi = relative_kinematics(1.0, 0.0, 0.0, 0.3)
    assert dphi > 0
    p0, _ = _rig_point((0, 0, 0.0), (2.0, 0.0, 0.4))
    p1, _ = _rig_point((0, 0, 0.1), (2.0, 0.0, 0.4))
    assert paper_frame(p0)[1] == 0.0 and paper_frame(p1)[1] > 0 and p1[0] > 0  # OpenCV x right
