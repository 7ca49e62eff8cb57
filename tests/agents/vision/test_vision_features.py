import cv2
import numpy as np
import pytest

from agents.vision.features import (
    FeatureUnavailableError,
    _lsd_output_to_array,
    available_methods,
    detect_and_describe,
    detect_line_segments,
    harris_corners,
    match_features,
    matched_points,
)
from agents.vision.fundamental import estimate_fundamental_robust, fundamental_from_pose, sampson_distance
from agents.vision.camera_geometry import relative_pose
from vision_scenes import K_IMG, pair


def checkerboard(cell=40, n=(8, 6), border=40):
    img = np.full((n[1] * cell + 2 * border, n[0] * cell + 2 * border), 255, np.uint8)
    for i in range(n[0]):
        for j in range(n[1]):
            if (i + j) % 2 == 0:
                img[border + j * cell : border + (j + 1) * cell, border + i * cell : border + (i + 1) * cell] = 0
    return img


def test_harris_finds_checkerboard_corners():
    img = checkerboard()
    c = harris_corners(img, max_corners=200, min_distance=10)
    inner = np.array([[40 + 40 * i - 0.5, 40 + 40 * j - 0.5] for i in range(1, 8) for j in range(1, 6)])
    d = np.min(np.linalg.norm(inner[:, None] - c[None], axis=2), axis=1)
    assert np.all(d < 2.0)


def test_lsd_shapes_of_opencv_4_and_5_and_none():
    a = np.arange(12, dtype=np.float32).reshape(3, 4)
    assert _lsd_output_to_array(a).shape == (3, 4)  # OpenCV 5
    assert np.array_equal(_lsd_output_to_array(a.reshape(3, 1, 4)), a)  # OpenCV 4
    assert _lsd_output_to_array(None).shape == (0, 4)
    with pytest.raises(ValueError):
        _lsd_output_to_array(np.zeros((3, 5)))


def test_lsd_finds_the_edges_of_a_square():
    img = np.zeros((200, 200), np.uint8)
    img[50:150, 60:160] = 255
    lines = detect_line_segments(img, min_length=30)
    assert lines.ndim == 2 and lines.shape[1] == 4 and len(lines) >= 4
    length = np.hypot(lines[:, 2] - lines[:, 0], lines[:, 3] - lines[:, 1])
    assert np.all(length >= 30) and np.max(length) > 80
    assert detect_line_segments(np.zeros((50, 50), np.uint8)).shape == (0, 4)


def test_surf_gives_a_clear_error_and_akaze_follows_the_build():
    img = pair()[2]
    with pytest.raises(FeatureUnavailableError, match=r"(?s)SURF.*free build.*sift.*orb"):
        detect_and_describe(img, "surf")
    assert issubclass(FeatureUnavailableError, ValueError)
    if hasattr(cv2, "AKAZE_create"):
        assert "akaze" in available_methods()
        assert len(detect_and_describe(img, "akaze")) > 50
    else:
        with pytest.raises(FeatureUnavailableError, match="AKAZE"):
            detect_and_describe(img, "akaze")
    with pytest.raises(ValueError, match="unknown"):
        detect_and_describe(img, "brisk-ish")


@pytest.mark.parametrize("method", ["sift", "orb"])
@pytest.mark.parametrize("strategy", ["crosscheck", "ratio"])
def test_matches_on_rendered_pair_obey_true_epipolar_geometry(method, strategy):
    T1, T2, im1, im2 = pair()
    f1 = detect_and_describe(im1, method, max_features=1500)
    f2 = detect_and_describe(im2, method, max_features=1500)
    assert len(f1) > 300
    m = match_features(f1, f2, strategy, ratio=0.75)
    assert len(m) > 100
    assert np.all(np.diff(m.distance) >= 0)  # sorted, quality = descriptor distance
    x1, x2 = matched_points(f1, f2, m)
    F_true = fundamental_from_pose(K_IMG, K_IMG, relative_pose(T1, T2))
    d = sampson_distance(F_true, x1, x2)
    good = d < 2.0
    assert good.mean() > (0.8 if strategy == "ratio" or method == "sift" else 0.6)
    # correct matches have smaller descriptor distances than wrong ones (link error)
    if (~good).sum() > 5:
        assert np.median(m.distance[good]) < np.median(m.distance[~good])
    F, inl = estimate_fundamental_robust(x1, x2, "magsac", threshold=1.0)
    assert np.median(sampson_distance(F, x1[good], x2[good])) < 1.0


def test_empty_and_invalid_images():
    blank = np.zeros((100, 100, 3), np.uint8)
    f = detect_and_describe(blank, "orb")
    assert len(f) == 0 and f.points.shape == (0, 2)
    assert len(match_features(f, f)) == 0
    with pytest.raises(ValueError, match="uint8"):
        detect_and_describe(np.zeros((10, 10), np.float32))
    g = detect_and_describe(pair()[2], "sift")
    with pytest.raises(ValueError, match="norms"):
        match_features(f, g)
