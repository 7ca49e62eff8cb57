import cv2
import numpy as np
import pytest
from hypothesis import given

from agents.vision.camera_geometry import intrinsics, make_pose, project_points, projection_matrix
from agents.vision.triangulation import distance_and_deviation, triangulate_linear, triangulate_rectified
from vision_synth import PROPERTY, seeds, two_views


@PROPERTY
@given(seeds)
def test_linear_triangulation_exact_and_matches_opencv(seed):
    K, T1, T2, X, uv1, uv2 = two_views(seed, n=25)
    P1, P2 = projection_matrix(K, T1), projection_matrix(K, T2)
    Xe = triangulate_linear(P1, P2, uv1, uv2)
    assert np.max(np.abs(Xe - X)) < 1e-7
    # cv2.triangulatePoints wants 2xN inputs and returns 4xN homogeneous points
    Xh = cv2.triangulatePoints(P1, P2, uv1.T, uv2.T)
    Xcv = (Xh[:3] / Xh[3]).T
    assert np.max(np.abs(Xcv - X)) < 1e-6


@PROPERTY
@given(seeds)
def test_linear_triangulation_graceful_with_noise(seed):
    K, T1, T2, X, uv1, uv2 = two_views(seed, n=40, noise=0.5, min_baseline=2.0)
    Xe = triangulate_linear(projection_matrix(K, T1), projection_matrix(K, T2), uv1, uv2)
    depth = np.linalg.norm(X - T1[:3, 3], axis=1)
    rel = np.linalg.norm(Xe - X, axis=1) / depth
    assert np.median(rel) < 0.01


def stereo_rig(b=0.12):
    K = intrinsics(400.0, 400.0, 160.0, 120.0)
    T_l = np.eye(4)  # world = left camera frame (OpenCV axes)
    T_r = make_pose(np.eye(3), [b, 0.0, 0.0])
    return K, T_l, T_r


def test_rectified_equations_25_to_28():
    K, T_l, T_r = stereo_rig(0.12)
    rng = np.random.default_rng(0)
    X = np.column_stack([rng.uniform(-1, 1, 30), rng.uniform(-0.3, 0.3, 30), rng.uniform(1, 6, 30)])
    ul, _ = project_points(K, T_l, X)
    ur, _ = project_points(K, T_r, X)
    Xl = triangulate_rectified(ul, ur, K, K, 0.12)
    assert np.allclose(Xl, X, atol=1e-9)
    Xm = triangulate_rectified(ul, ur, K, K, 0.12, frame="mid")
    assert np.allclose(Xm, X - [0.06, 0, 0], atol=1e-9)
    d, phi = distance_and_deviation(Xm)
    assert np.allclose(d, np.hypot(X[:, 0] - 0.06, X[:, 2]))
    assert np.allclose(phi, np.arctan2(X[:, 0] - 0.06, X[:, 2]))
    # the general linear method agrees on the rectified rig
    Xg = triangulate_linear(projection_matrix(K, T_l), projection_matrix(K, T_r), ul, ur)
    assert np.allclose(Xg, X, atol=1e-8)


def test_degenerate():
    K, T_l, T_r = stereo_rig()
    P = projection_matrix(K, T_l)
    uv = np.array([[100.0, 100.0]])
    with pytest.raises(ValueError, match="coincident"):
        triangulate_linear(P, P, uv, uv)
    with pytest.raises(ValueError, match="baseline"):
        triangulate_rectified(uv, uv, K, K, 0.0)
    with pytest.raises(ValueError, match="disparity"):
        triangulate_rectified(uv, uv + [5.0, 0.0], K, K, 0.1)
    with pytest.raises(ValueError, match="NaN"):
        triangulate_linear(P, projection_matrix(K, T_r), np.array([[np.nan, 1.0]]), uv)
