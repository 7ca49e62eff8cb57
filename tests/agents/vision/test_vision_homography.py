import cv2
import numpy as np
import pytest
from hypothesis import given
from hypothesis import strategies as st

from agents.vision.camera_geometry import (
    intrinsics,
    invert_pose,
    make_pose,
    normalize_pixels,
    planar_pose_in_target_frame,
    project_points,
    relative_pose,
)
from agents.vision.homography import (
    decompose_homography,
    estimate_homography_robust,
    homography_dlt,
    homography_from_pose,
    planar_motion_from_homography,
    planar_motion_homography,
    relative_depths,
    similarity_homography,
    similarity_parameters,
    transfer,
)
from vision_synth import K_DEFAULT, PROPERTY, proportional_error, seeds
from vision_synth import random_camera


def plane_views(seed, n=30, noise=0.0):
    """Two cameras looking at a random plane; returns K, T1, T2, n1, d1 (camera-1 frame), X, uv1, uv2."""
    rng = np.random.default_rng(seed)
    K = K_DEFAULT
    while True:
        T1, T2 = random_camera(rng), random_camera(rng)
        normal_w = rng.normal(size=3)
        normal_w /= np.linalg.norm(normal_w)
        a = np.cross(normal_w, [1.0, 0.3, 0.1])
        a /= np.linalg.norm(a)
        b = np.cross(normal_w, a)
        X = rng.uniform(-1.5, 1.5, (n, 1)) * a + rng.uniform(-1.5, 1.5, (n, 1)) * b
        uv1, z1 = project_points(K, T1, X)
        uv2, z2 = project_points(K, T2, X)
        T_c1_w = invert_pose(T1)
        n1 = T_c1_w[:3, :3] @ normal_w
        d1 = float(n1 @ T_c1_w[:3, 3])  # plane through the world origin
        if d1 < 0:
            n1, d1 = -n1, -d1
        n2 = invert_pose(T2)[:3, :3] @ normal_w
        oblique = min(abs(n1[2]), abs(n2[2]))  # cos of the viewing angle of the plane
        same_side = (normal_w @ T1[:3, 3]) * (normal_w @ T2[:3, 3]) > 0  # both see the same face
        if (same_side and np.all(z1 > 0.5) and np.all(z2 > 0.5) and d1 > 0.5 and oblique > 0.5
                and np.linalg.norm(T1[:3, 3] - T2[:3, 3]) > 0.5):
            break
    if noise:
        uv1 = uv1 + rng.normal(0, noise, uv1.shape)
        uv2 = uv2 + rng.normal(0, noise, uv2.shape)
    return K, T1, T2, n1, d1, X, uv1, uv2


@PROPERTY
@given(seeds)
def test_h_from_pose_maps_plane_points_and_dlt_recovers_it(seed):
    K, T1, T2, n1, d1, X, uv1, uv2 = plane_views(seed)
    H = homography_from_pose(K, K, relative_pose(T1, T2), n1, d1)
    assert np.max(np.abs(transfer(H, uv1) - uv2)) < 1e-7
    for form in ("svd", "h33"):
        Hd = homography_dlt(uv1[:4], uv2[:4], form=form)
        assert proportional_error(Hd, H) < 1e-7
        Hd = homography_dlt(uv1, uv2, form=form)
        assert proportional_error(Hd, H) < 1e-7


@PROPERTY
@given(seeds)
def test_dlt_graceful_with_half_pixel_noise(seed):
    K, T1, T2, n1, d1, X, uv1, uv2 = plane_views(seed, n=60, noise=0.5)
    _, _, _, _, _, _, u1, u2 = plane_views(seed, n=60)
    for form in ("svd", "h33"):
        Hd = homography_dlt(uv1, uv2, form=form)
        err = np.linalg.norm(transfer(Hd, u1) - u2, axis=1)
        assert np.median(err) < 0.5 and np.max(err) < 2.5


def test_robust_homography_with_outliers():
    K, T1, T2, n1, d1, X, uv1, uv2 = plane_views(2, n=100, noise=0.3)
    _, _, _, _, _, _, u1, u2 = plane_views(2, n=100)
    uv2 = uv2.copy()
    uv2[:25] += 80.0
    for method in ("ransac", "magsac"):
        H, inl = estimate_homography_robust(uv1, uv2, method=method, threshold=2.0)
        assert not inl[:25].any() and inl[25:].mean() > 0.9
        assert np.median(np.linalg.norm(transfer(H, u1) - u2, axis=1)) < 0.5


@PROPERTY
@given(seeds)
def test_decomposition_recovers_pose_and_normal(seed):
    K, T1, T2, n1, d1, X, uv1, uv2 = plane_views(seed)
    T21 = relative_pose(T1, T2)
    H = homography_from_pose(K, K, T21, n1, d1)
    m1 = normalize_pixels(K, uv1)
    sols_all = decompose_homography(H, K)
    sols = decompose_homography(H, K, m_ref=m1)
    assert 1 <= len(sols) <= 2 <= len(sols_all)
    errs = [
        np.linalg.norm(R - T21[:3, :3]) + np.linalg.norm(t - T21[:3, 3] / d1) + np.linalg.norm(n - n1)
        for R, t, n in sols
    ]
    assert min(errs) < 1e-6
    # depths 1/(m^T n) are the camera-1 depths in units of d (004)
    z1 = project_points(K, T1, X)[1]
    assert np.allclose(relative_depths(m1, n1) * d1, z1, rtol=1e-9)


def framework_camera(pose, height):
    """Forward-looking OpenCV camera of a ground robot at (x, y, theta), at ``height``."""
    x, y, th = pose
    R = np.column_stack([[np.sin(th), -np.cos(th), 0.0], [0.0, 0.0, -1.0], [np.cos(th), np.sin(th), 0.0]])
    return make_pose(R, [x, y, height])


@PROPERTY
@given(seeds)
def test_planar_motion_homography_is_geometric(seed):
    """The deck's h_ij (000) map the target image to the current image for a plane
    n^T X_target = -d, with (x, z, phi) from planar_pose_in_target_frame."""
    rng = np.random.default_rng(seed)
    ax, ay = 500.0, 480.0
    K = intrinsics(ax, ay, 320.0, 240.0)
    target = np.array([rng.uniform(-1, 1), rng.uniform(-1, 1), rng.uniform(-np.pi, np.pi)])
    fwd = np.array([np.cos(target[2]), np.sin(target[2])])
    back = rng.uniform(0.5, 2.0)
    lat = rng.uniform(-0.8, 0.8)
    left = np.array([-fwd[1], fwd[0]])
    cur_xy = target[:2] - back * fwd + lat * left
    current = np.array([cur_xy[0], cur_xy[1], target[2] + rng.uniform(-0.4, 0.4)])
    T_tgt, T_cur = framework_camera(target, 0.4), framework_camera(current, 0.4)
    # a random plane in front of the target camera (in its frame)
    n = rng.normal(size=3) * [0.4, 0.4, 1.0]
    n[2] = -abs(n[2]) - 0.5
    n /= np.linalg.norm(n)
    d = rng.uniform(2.0, 5.0)
    # points on n^T X = -d in the target camera frame
    a = np.cross(n, [1.0, 0.0, 0.0]); a /= np.linalg.norm(a)
    b = np.cross(n, a)
    Xc = -d * n + rng.uniform(-0.5, 0.5, (20, 1)) * a + rng.uniform(-0.5, 0.5, (20, 1)) * b
    Xw = Xc @ T_tgt[:3, :3].T + T_tgt[:3, 3]
    p_tgt, z_t = project_points(K, T_tgt, Xw)
    p_cur, z_c = project_points(K, T_cur, Xw)
    assert np.all(z_t > 0) and np.all(z_c > 0)
    c = np.array([320.0, 240.0])
    x, z, phi = planar_pose_in_target_frame(current, target)
    H = planar_motion_homography(x, z, phi, n, d, ax, ay)
    assert np.max(np.abs(transfer(H, p_tgt - c) - (p_cur - c))) < 1e-6
    # and the general formula K (R - t n^T / d) K^-1 of 000 with R = R_y(phi), t = -R (x, 0, z)
    Ry = np.array([[np.cos(phi), 0, np.sin(phi)], [0, 1, 0], [-np.sin(phi), 0, np.cos(phi)]])
    t = -Ry @ np.array([x, 0.0, z])
    Kc = np.diag([ax, ay, 1.0])
    assert np.allclose(H, Kc @ (Ry - np.outer(t, n) / d) @ np.linalg.inv(Kc))
    # and back
    xb, zb, pb = planar_motion_from_homography(3.7 * H, n, d, ax, ay)
    assert np.allclose([xb, zb, pb], [x, z, phi], atol=1e-9)


def test_planar_motion_particular_cases_of_000():
    ax, ay = 500.0, 500.0
    n, d = np.array([0.2, 0.1, -0.97]), 3.0
    assert np.allclose(planar_motion_homography(0, 0, 0, n, d, ax, ay), np.eye(3))
    phi = 0.3
    H = planar_motion_homography(0, 0, phi, n, d, ax, ay)
    expect = np.array([[np.cos(phi), 0, ax * np.sin(phi)], [0, 1, 0], [-np.sin(phi) / ax, 0, np.cos(phi)]])
    assert np.allclose(H, expect)
    # wall facing the camera (n_y = 0) still invertible
    nw = np.array([0.0, 0.0, -1.0])
    Hw = planar_motion_homography(0.3, -1.2, -0.2, nw, 4.0, ax, ay)
    assert np.allclose(planar_motion_from_homography(Hw, nw, 4.0, ax, ay), (0.3, -1.2, -0.2))


@PROPERTY
@given(seeds, st.integers(2, 12))
def test_similarity_homography_closed_form(seed, npts):
    rng = np.random.default_rng(seed)
    s, phi = rng.uniform(0.5, 2.0), rng.uniform(-np.pi, np.pi)
    h13, h23 = rng.uniform(-1, 1, 2)
    H = np.array([[s * np.cos(phi), s * np.sin(phi), h13], [-s * np.sin(phi), s * np.cos(phi), h23], [0, 0, 1]])
    x1 = rng.uniform(-1, 1, (npts, 2))
    x2 = transfer(H, x1)
    He = similarity_homography(x1, x2)
    assert np.allclose(He, H, atol=1e-9)
    assert np.allclose(similarity_parameters(He), (s, phi, h13, h23), atol=1e-9)
    # least squares agrees with OpenCV's partial affine on noisy points
    if npts >= 4:
        x2n = x2 + rng.normal(0, 1e-3, x2.shape)
        Hn = similarity_homography(x1, x2n)
        A, _ = cv2.estimateAffinePartial2D(x1, x2n, method=cv2.LMEDS)
        r_ours = np.sum((transfer(Hn, x1) - x2n) ** 2)
        r_cv = np.sum((x1 @ A[:, :2].T + A[:, 2] - x2n) ** 2)
        assert r_ours <= r_cv + 1e-12


def test_degenerate_homography_inputs():
    x = np.array([[0.0, 0.0], [1.0, 1.0], [2.0, 2.0], [3.0, 3.0], [4.0, 4.0]])
    with pytest.raises(ValueError, match="collinear"):
        homography_dlt(x, x + 1)
    with pytest.raises(ValueError, match="too few"):
        homography_dlt(x[:3], x[:3])
    bad = np.array([[0.0, 0.0], [1.0, 0.0], [0.0, 1.0], [np.nan, 1.0]])
    with pytest.raises(ValueError, match="NaN"):
        homography_dlt(bad, bad)
    with pytest.raises(ValueError, match="too few"):
        similarity_homography(x[:1], x[:1])
    with pytest.raises(ValueError, match="coincide"):
        similarity_homography(np.zeros((3, 2)), np.ones((3, 2)))
    with pytest.raises(ValueError, match="d must be > 0"):
        homography_from_pose(np.eye(3), np.eye(3), np.eye(4), [0, 0, 1], 0.0)


@PROPERTY
@given(seeds)
def test_planar_motion_output_derivatives_of_000(seed):
    """h13' = ax h33 w and h33' = nz/d v - h13/ax w (000, "Nonholonomic Homography based VS"),
    by finite differences of a framework unicycle (xdot = v cos theta, ...) run through
    planar_pose_in_target_frame: checks that the frames agree with the deck's kinematics."""
    rng = np.random.default_rng(seed)
    ax, ay = 500.0, 480.0
    n = np.array([rng.normal() * 0.3, rng.normal() * 0.3, -1.0])
    n /= np.linalg.norm(n)
    d = rng.uniform(2, 6)
    target = rng.uniform([-1, -1, -np.pi], [1, 1, np.pi])
    robot = rng.uniform([-2, -2, -np.pi], [2, 2, np.pi])
    v, w, dt = rng.uniform(-1, 1), rng.uniform(-1, 1), 1e-6

    def h(pose):
        return planar_motion_homography(*planar_pose_in_target_frame(pose, target), n, d, ax, ay)

    step = np.array([v * np.cos(robot[2]), v * np.sin(robot[2]), w]) * dt
    H0, H1 = h(robot - step / 2), h(robot + step / 2)
    Hm = h(robot)
    dh = (H1 - H0) / dt
    assert np.isclose(dh[0, 2], ax * Hm[2, 2] * w, atol=1e-5 * ax)
    assert np.isclose(dh[2, 2], n[2] / d * v - Hm[0, 2] / ax * w, atol=1e-6)


def test_robust_homography_is_seeded_by_the_generator_without_global_state():
    K, T1, T2, n1, d1, X, uv1, uv2 = plane_views(4, n=80, noise=0.3)
    uv2 = uv2.copy()
    uv2[:20] += 60.0
    cv2.setRNGSeed(3)
    before = cv2.randu(np.zeros(4), 0, 1).copy()
    cv2.setRNGSeed(3)
    a = estimate_homography_robust(uv1, uv2, "ransac", 2.0, rng=np.random.default_rng(5))
    b = estimate_homography_robust(uv1, uv2, "ransac", 2.0, rng=np.random.default_rng(5))
    assert np.array_equal(cv2.randu(np.zeros(4), 0, 1), before)
    np.testing.assert_array_equal(a[0], b[0])
    np.testing.assert_array_equal(a[1], b[1])
    assert not a[1][:20].any() and a[1][20:].all()
    H, inl = estimate_homography_robust(uv1, uv2, "lmeds", 2.0)
    assert inl[20:].mean() > 0.9
