import cv2
import numpy as np
import pytest
from hypothesis import given

from agents.vision.camera_geometry import project_points, relative_pose, to_homogeneous
from agents.vision.fundamental import (
    eight_point,
    eight_point_many,
    epipolar_residuals,
    epipoles,
    estimate_fundamental_robust,
    fundamental_from_pose,
    sampson_distance,
)
from vision_synth import PROPERTY, proportional_error, seeds, two_views


def _centre_image(K, T_w_cam, centre_world):
    uv, _ = project_points(K, T_w_cam, centre_world[None])
    return uv[0]


@PROPERTY
@given(seeds)
def test_f_from_pose_satisfies_epipolar_constraint_and_epipoles(seed):
    K, T1, T2, X, uv1, uv2 = two_views(seed)
    F = fundamental_from_pose(K, K, relative_pose(T1, T2))
    r = epipolar_residuals(F, uv1, uv2)
    assert np.max(np.abs(r)) < 1e-9
    e1, e2 = epipoles(F)
    # e1 is the image of camera 2's centre in image 1 and vice versa
    c2_in_1 = to_homogeneous(_centre_image(K, T1, T2[:3, 3])[None])[0]
    c1_in_2 = to_homogeneous(_centre_image(K, T2, T1[:3, 3])[None])[0]
    assert proportional_error(e1, c2_in_1) < 1e-8
    assert proportional_error(e2, c1_in_2) < 1e-8


@PROPERTY
@given(seeds)
def test_eight_point_recovers_f_noise_free(seed):
    K, T1, T2, X, uv1, uv2 = two_views(seed, n=20)
    F_true = fundamental_from_pose(K, K, relative_pose(T1, T2))
    F = eight_point(uv1, uv2)
    assert proportional_error(F, F_true) < 1e-6
    assert abs(np.linalg.det(F)) < 1e-12


@PROPERTY
@given(seeds)
def test_eight_point_graceful_with_half_pixel_noise(seed):
    K, T1, T2, X, uv1, uv2 = two_views(seed, n=100, noise=0.5)
    F = eight_point(uv1, uv2)
    # noise-free projections must lie close to the estimated epipolar lines
    _, _, _, _, u1, u2 = two_views(seed, n=100, noise=0.0)
    d = sampson_distance(F, u1, u2)
    assert np.median(d) < 0.5
    assert np.max(d) < 3.0


@pytest.mark.parametrize("method", ["ransac", "magsac"])
def test_robust_fundamental_rejects_outliers(method):
    K, T1, T2, X, uv1, uv2 = two_views(3, n=150, noise=0.3)
    rng = np.random.default_rng(0)
    bad = rng.choice(150, 40, replace=False)
    uv2 = uv2.copy()
    uv2[bad] = rng.uniform([0, 0], [640, 480], (40, 2))
    F, inl = estimate_fundamental_robust(uv1, uv2, method=method, threshold=1.0)
    _, _, _, _, u1, u2 = two_views(3, n=150)
    good = np.setdiff1d(np.arange(150), bad)
    assert np.median(sampson_distance(F, u1[good], u2[good])) < 0.5
    assert inl[good].mean() > 0.85
    assert inl[bad].mean() < 0.2


def test_eight_point_matches_opencv_8point():
    K, T1, T2, X, uv1, uv2 = two_views(11, n=40, noise=0.2)
    F = eight_point(uv1, uv2)
    Fcv, _ = cv2.findFundamentalMat(uv1, uv2, cv2.FM_8POINT)
    assert proportional_error(F, Fcv) < 1e-3


def test_degenerate_inputs_raise():
    K, T1, T2, X, uv1, uv2 = two_views(5, n=20)
    with pytest.raises(ValueError, match="too few"):
        eight_point(uv1[:7], uv2[:7])
    bad = uv1.copy()
    bad[3, 0] = np.nan
    with pytest.raises(ValueError, match="NaN"):
        eight_point(bad, uv2)
    t = np.linspace(0, 1, 20)
    line = np.column_stack([100 + 300 * t, 50 + 200 * t])
    with pytest.raises(ValueError, match="degenerate|collinear"):
        eight_point(line, line + 5.0)
    # coincident camera centres: pure rotation gives a homography, not an F
    with pytest.raises(ValueError, match="coincident"):
        fundamental_from_pose(K, K, np.eye(4))
    T2r = T1.copy()
    T2r[:3, :3] = T1[:3, :3] @ cv2.Rodrigues(np.array([0.05, -0.1, 0.02]))[0]
    u2r, _ = project_points(K, T2r, X)
    with pytest.raises(ValueError, match="degenerate"):
        eight_point(uv1, u2r)
    with pytest.raises(ValueError, match="shape"):
        eight_point(uv1, uv2[:10])


@PROPERTY
@given(seeds)
def test_eight_point_many_is_the_eight_point_of_each_pair(seed):
    """The batched normal-equation 8-point agrees with the SVD one, pair by pair, noisy or not,
    and a pair's result does not depend on the other pairs of the batch."""
    pairs = [two_views(seed + k, n=30 + 7 * k, noise=0.3 * (k % 2)) for k in range(4)]
    x1s, x2s = [p[4] for p in pairs], [p[5] for p in pairs]
    F, ok = eight_point_many(x1s, x2s)
    assert ok.all()
    for k in range(4):
        assert proportional_error(F[k], eight_point(x1s[k], x2s[k])) < 1e-9
    F2, _ = eight_point_many(x1s[2:3], x2s[2:3])
    np.testing.assert_array_equal(F2[0], F[2])


def test_eight_point_many_flags_degenerate_pairs():
    _, _, _, _, uv1, uv2 = two_views(5, n=40)
    line = np.column_stack([np.linspace(10, 600, 20), np.linspace(20, 400, 20)])  # collinear in both images
    F, ok = eight_point_many([uv1, uv1[:7], line, np.repeat(uv1[:1], 12, axis=0)], [uv2, uv2[:7], line[::-1], uv2[:12]])
    assert ok.tolist() == [True, False, False, False]
    assert not F[1:].any()


def test_robust_fundamental_is_seeded_by_the_generator_and_leaves_opencv_rng_alone():
    K, T1, T2, X, uv1, uv2 = two_views(3, n=150, noise=0.3)
    rng = np.random.default_rng(0)
    uv2 = uv2.copy()
    uv2[rng.choice(150, 40, replace=False)] = rng.uniform([0, 0], [640, 480], (40, 2))
    cv2.setRNGSeed(7)
    before = cv2.randu(np.zeros(4), 0, 1).copy()
    cv2.setRNGSeed(7)
    runs = [estimate_fundamental_robust(uv1, uv2, m, 1.0, rng=np.random.default_rng(11)) for m in ("ransac", "ransac", "lmeds")]
    assert np.array_equal(cv2.randu(np.zeros(4), 0, 1), before)  # OpenCV's global RNG did not move
    np.testing.assert_array_equal(runs[0][0], runs[1][0])
    np.testing.assert_array_equal(runs[0][1], runs[1][1])
    assert runs[2][1].sum() > 100
    # the generator advances: a second call from the same generator draws a new sample stream
    g = np.random.default_rng(11)
    estimate_fundamental_robust(uv1, uv2, "ransac", 1.0, rng=g)
    assert g.integers(1 << 30) != np.random.default_rng(11).integers(1 << 30)
    with pytest.raises(ValueError, match="method"):
        estimate_fundamental_robust(uv1, uv2, "prosac")
