import numpy as np
import pytest
from hypothesis import given
from hypothesis import strategies as st

from agents.vision.camera_geometry import (
    hartley_normalization,
    intrinsics,
    invert_pose,
    look_at,
    normalize_pixels,
    project_points,
    relative_pose,
    skew,
)
from vision_synth import PROPERTY, seeds, two_views

vec = st.lists(st.floats(-10, 10), min_size=3, max_size=3).map(np.array)


@PROPERTY
@given(vec, vec)
def test_skew_is_the_cross_product(a, b):
    assert np.allclose(skew(a) @ b, np.cross(a, b))
    assert np.allclose(skew(a), -skew(a).T)


def test_look_at_is_an_opencv_camera():
    T = look_at(np.array([0.0, -3.0, 1.0]), np.array([0.0, 0.0, 1.0]))
    R = T[:3, :3]
    assert np.allclose(R.T @ R, np.eye(3)) and np.isclose(np.linalg.det(R), 1.0)
    assert np.allclose(R[:, 2], [0, 1, 0])  # optical axis towards the target (north)
    assert np.allclose(R[:, 1], [0, 0, -1])  # image y down = world -z
    assert np.allclose(R[:, 0], [1, 0, 0])  # image x right = east
    K = intrinsics(500, 500, 320, 240)
    uv, z = project_points(K, T, np.array([[0.0, 0.0, 1.0], [0.5, 0.0, 2.0]]))
    assert np.allclose(uv[0], [320, 240]) and np.isclose(z[0], 3.0)
    assert uv[1, 0] > 320 and uv[1, 1] < 240  # east -> right, up -> up in the image
    with pytest.raises(ValueError, match="coincide"):
        look_at(np.zeros(3), np.zeros(3))


@PROPERTY
@given(seeds)
def test_relative_pose_maps_camera_frames(seed):
    K, T1, T2, X, uv1, uv2 = two_views(seed, n=5)
    T21 = relative_pose(T1, T2)
    X1 = (invert_pose(T1) @ np.c_[X, np.ones(5)].T).T[:, :3]
    X2 = (invert_pose(T2) @ np.c_[X, np.ones(5)].T).T[:, :3]
    assert np.allclose(X1 @ T21[:3, :3].T + T21[:3, 3], X2)
    m = normalize_pixels(K, uv2)
    assert np.allclose(m, X2[:, :2] / X2[:, 2:])


def test_hartley_normalization():
    rng = np.random.default_rng(0)
    p = rng.uniform(0, 600, (50, 2))
    n, T = hartley_normalization(p)
    assert np.allclose(n.mean(axis=0), 0) and np.isclose(np.linalg.norm(n, axis=1).mean(), np.sqrt(2))
    assert np.allclose((np.c_[p, np.ones(50)] @ T.T)[:, :2], n)
    with pytest.raises(ValueError, match="coincide"):
        hartley_normalization(np.ones((5, 2)))
    with pytest.raises(ValueError, match=r"shape \(N, 3\)"):
        project_points(np.eye(3), np.eye(4), np.zeros((4, 2)))
