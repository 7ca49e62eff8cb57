import cv2
import numpy as np
import pytest
from hypothesis import given

from agents.vision.camera_geometry import normalize_pixels, relative_pose
from agents.vision.essential import (
    decompose_essential,
    essential_eight_point,
    essential_from_fundamental,
    essential_from_pose,
    recover_pose_from_essential,
)
from agents.vision.fundamental import fundamental_from_pose
from vision_synth import PROPERTY, proportional_error, seeds, two_views


def _rot_err(Ra, Rb):
    return float(np.degrees(np.linalg.norm(cv2.Rodrigues(Ra @ Rb.T)[0])))


@PROPERTY
@given(seeds)
def test_essential_decomposition_and_cheirality_recover_pose(seed):
    K, T1, T2, X, uv1, uv2 = two_views(seed, n=30)
    T21 = relative_pose(T1, T2)
    m1, m2 = normalize_pixels(K, uv1), normalize_pixels(K, uv2)
    E = essential_eight_point(m1, m2)
    assert proportional_error(E, essential_from_pose(T21)) < 1e-6
    cands = decompose_essential(E)
    assert len(cands) == 4
    t_true = T21[:3, 3] / np.linalg.norm(T21[:3, 3])
    assert min(_rot_err(R, T21[:3, :3]) + np.linalg.norm(t - t_true) for R, t in cands) < 1e-5
    R, t, front = recover_pose_from_essential(E, m1, m2)
    assert _rot_err(R, T21[:3, :3]) < 1e-5
    assert np.linalg.norm(t - t_true) < 1e-6
    assert front.all()


@PROPERTY
@given(seeds)
def test_matches_cv2_recover_pose(seed):
    K, T1, T2, X, uv1, uv2 = two_views(seed, n=40, noise=0.5)
    m1, m2 = normalize_pixels(K, uv1), normalize_pixels(K, uv2)
    E = essential_eight_point(m1, m2)
    R, t, _ = recover_pose_from_essential(E, m1, m2)
    _, Rcv, tcv, _ = cv2.recoverPose(E, m1, m2, np.eye(3))
    assert _rot_err(R, Rcv) < 1e-6
    assert np.linalg.norm(t - tcv.ravel()) < 1e-6
    # and 0.5 px noise keeps the pose close to the truth
    T21 = relative_pose(T1, T2)
    assert _rot_err(R, T21[:3, :3]) < 1.5
    assert np.degrees(np.arccos(np.clip(t @ T21[:3, 3] / np.linalg.norm(T21[:3, 3]), -1, 1))) < 5.0


def test_essential_from_fundamental():
    K, T1, T2, X, uv1, uv2 = two_views(4)
    T21 = relative_pose(T1, T2)
    E = essential_from_fundamental(fundamental_from_pose(K, K, T21), K, K)
    assert proportional_error(E, essential_from_pose(T21)) < 1e-9
    s = np.linalg.svd(E, compute_uv=False)
    assert abs(s[0] - s[1]) < 1e-12 and s[2] < 1e-12


def test_degenerate():
    with pytest.raises(ValueError, match="coincident"):
        essential_from_pose(np.eye(4))
    with pytest.raises(ValueError, match="too few"):
        essential_eight_point(np.zeros((5, 2)), np.zeros((5, 2)))
