import numpy as np
import pytest
from hypothesis import given

from agents.vision.camera_geometry import planar_pose_in_target_frame
from agents.vision.trifocal1d import (
    bearing_vectors_from_angles,
    bearings_from_world,
    estimate_trifocal1d_calibrated,
    estimate_trifocal1d_linear,
    trifocal1d_determinant,
    trifocal1d_from_poses,
    trifocal1d_from_world,
    trifocal1d_residuals,
)
from vision_synth import PROPERTY, proportional_error, seeds


def R2(p):
    return np.array([[np.cos(p), -np.sin(p)], [np.sin(p), np.cos(p)]])


def P_of(C):
    x, y, p = C
    Rt = R2(p).T
    return np.hstack([Rt, (-Rt @ [x, y])[:, None]])


def random_setup(rng, n=12):
    """Three framework poses and landmarks around them."""
    poses = [np.array([rng.uniform(-2, 2), rng.uniform(-2, 2), rng.uniform(-np.pi, np.pi)]) for _ in range(3)]
    L = rng.uniform(-6, 6, (n, 2))
    for p in poses:
        L = L[np.linalg.norm(L - p[:2], axis=1) > 0.3]
    return poses, L


@PROPERTY
@given(seeds)
def test_closed_form_equals_determinant_expansion(seed):
    rng = np.random.default_rng(seed)
    C1 = np.array([rng.uniform(-3, 3), rng.uniform(-3, 3), rng.uniform(-np.pi, np.pi)])
    C2 = np.array([rng.uniform(-3, 3), rng.uniform(-3, 3), rng.uniform(-np.pi, np.pi)])
    Td = trifocal1d_determinant(P_of(C1), P_of(C2), P_of([0.0, 0.0, 0.0]))
    T = trifocal1d_from_poses(C1, C2)
    assert proportional_error(T, Td) < 1e-10


@PROPERTY
@given(seeds)
def test_linear_estimate_matches_closed_form_from_world_bearings(seed):
    rng = np.random.default_rng(seed)
    poses, L = random_setup(rng, 12)
    r = [bearings_from_world(p, L) for p in poses]
    T_lin = estimate_trifocal1d_linear(*r)
    T_cf = trifocal1d_from_world(*poses)
    assert proportional_error(T_lin, T_cf) < 1e-6
    assert np.max(np.abs(trifocal1d_residuals(T_cf, *r))) < 1e-9 * np.linalg.norm(T_cf)


def test_linear_estimate_graceful_with_bearing_noise():
    rng = np.random.default_rng(3)
    errs = []
    for _ in range(10):
        poses, L = random_setup(rng, 40)
        T_cf = trifocal1d_from_world(*poses)
        # 0.5 px on a 1024 px wide omnidirectional image: 2 pi / 1024 * 0.5 rad
        sig = 2 * np.pi / 1024 * 0.5
        r = []
        for p in poses:
            b = bearings_from_world(p, L)
            ang = np.arctan2(-b[:, 0], b[:, 1]) + rng.normal(0, sig, len(L))
            r.append(bearing_vectors_from_angles(ang))
        errs.append(proportional_error(estimate_trifocal1d_linear(*r), T_cf))
    assert np.median(errs) < 0.02


@PROPERTY
@given(seeds)
def test_identities_of_000(seed):
    rng = np.random.default_rng(seed)
    C1 = np.array([rng.uniform(-3, 3), rng.uniform(-3, 3), rng.uniform(-np.pi, np.pi)])
    T = trifocal1d_from_poses(C1, C1)  # C2 = C1
    t = lambda i, j, k: T[i - 1, j - 1, k - 1]  # noqa: E731
    for v in (t(1, 1, 1), t(1, 1, 2), t(1, 2, 1) + t(2, 1, 1), t(2, 2, 1), t(2, 2, 2), t(1, 2, 2) + t(2, 1, 2)):
        assert abs(v) < 1e-12
    T = trifocal1d_from_poses(C1, np.zeros(3))  # C2 = C3
    for v in (t(1, 1, 1), t(1, 2, 2), t(1, 1, 2) + t(1, 2, 1), t(2, 1, 1), t(2, 2, 2), t(2, 1, 2) + t(2, 2, 1)):
        assert abs(v) < 1e-12
    assert np.linalg.norm(T) > 1e-3  # the tensor itself is not zero


def test_position_correction_outputs_of_000():
    """xi1 = T112 + T121 = [sin phi1, cos phi1] . (tx2, ty2), xi2 = T212 + T221 (000)."""
    C1 = np.array([1.0, -2.0, 0.4])
    C2 = np.array([0.5, -1.0, -0.2])
    T = trifocal1d_from_poses(C1, C2)
    s1, c1 = np.sin(C1[2]), np.cos(C1[2])
    x2, y2, p2 = C2
    tx2, ty2 = -(np.array([[np.cos(p2), np.sin(p2)], [-np.sin(p2), np.cos(p2)]]) @ [x2, y2])
    assert np.isclose(T[0, 0, 1] + T[0, 1, 0], s1 * tx2 + c1 * ty2)
    assert np.isclose(T[1, 0, 1] + T[1, 1, 0], c1 * tx2 - s1 * ty2)


def test_frame_conversion():
    # robot 1 m ahead of the target and 0.5 m to its left, turned 0.3 rad counter-clockwise
    target = np.array([2.0, 1.0, np.pi / 2])  # facing north
    robot = np.array([2.0 - 0.5, 2.0, np.pi / 2 + 0.3])
    x, z, phi = planar_pose_in_target_frame(robot, target)
    assert np.allclose([x, z, phi], [-0.5, 1.0, 0.3])
    # unicycle: xdot = -v sin phi, zdot = v cos phi in the deck frame
    v, dt = 1.0, 1e-6
    th = robot[2]
    moved = robot + dt * np.array([v * np.cos(th), v * np.sin(th), 0.0])
    x2, z2, _ = planar_pose_in_target_frame(moved, target)
    assert np.allclose([(x2 - x) / dt, (z2 - z) / dt], [-v * np.sin(phi), v * np.cos(phi)], atol=1e-6)


def test_calibrated_five_point_estimate():
    rng = np.random.default_rng(7)
    ok = 0
    for _ in range(5):
        poses, L = random_setup(rng, 8)
        L = L[:5]  # the minimal case
        r = [bearings_from_world(p, L) for p in poses]
        T_cf = trifocal1d_from_world(*poses)
        T, C1, C2 = estimate_trifocal1d_calibrated(*r, n_starts=30, seed=1)
        ok += proportional_error(T, T_cf) < 1e-5
    assert ok >= 4


def test_degenerate_inputs():
    rng = np.random.default_rng(1)
    poses, L = random_setup(rng, 12)
    r = [bearings_from_world(p, L) for p in poses]
    with pytest.raises(ValueError, match="too few"):
        estimate_trifocal1d_linear(r[0][:6], r[1][:6], r[2][:6])
    bad = r[0].copy()
    bad[0, 0] = np.nan
    with pytest.raises(ValueError, match="NaN"):
        estimate_trifocal1d_linear(bad, r[1], r[2])
    with pytest.raises(ValueError, match="zero bearing"):
        estimate_trifocal1d_linear(np.zeros_like(r[0]), r[1], r[2])
    # all three cameras at one place: any tensor vanishing on the data fits: rank deficient
    same = [bearings_from_world(poses[0], L)] * 3
    with pytest.raises(ValueError, match="degenerate"):
        estimate_trifocal1d_linear(*same)
    with pytest.raises(ValueError, match="coincides"):
        bearings_from_world(np.array([1.0, 1.0, 0.0]), np.array([[1.0, 1.0]]))


@PROPERTY
@given(seeds)
def test_time_derivatives_of_000_with_framework_unicycle(seed):
    """T111' = sin(phi1) v + T121 w, T112' = -cos(phi1) v + T122 w, T211' = cos(phi1) v + T221 w,
    T212' = sin(phi1) v + T222 w, T121' = -T111 w, ..., T222' = -T212 w (000, "Time-derivatives of
    the elements of the tensor", T_N = 1), for view 2 driven by the framework's unicycle."""
    rng = np.random.default_rng(seed)
    p1, p2 = rng.uniform(-2, 2, 3), rng.uniform(-2, 2, 3)
    p3 = rng.uniform(-1, 1, 3)
    v, w, dt = rng.uniform(-1, 1), rng.uniform(-1, 1), 1e-6
    step = np.array([v * np.cos(p2[2]), v * np.sin(p2[2]), w]) * dt
    T = trifocal1d_from_world(p1, p2, p3)
    dT = (trifocal1d_from_world(p1, p2 + step / 2, p3) - trifocal1d_from_world(p1, p2 - step / 2, p3)) / dt
    phi1 = planar_pose_in_target_frame(p1, p3)[2]
    s1, c1 = np.sin(phi1), np.cos(phi1)
    t = lambda A, i, j, k: A[i - 1, j - 1, k - 1]  # noqa: E731
    expect = {
        (1, 1, 1): s1 * v + t(T, 1, 2, 1) * w, (1, 1, 2): -c1 * v + t(T, 1, 2, 2) * w,
        (2, 1, 1): c1 * v + t(T, 2, 2, 1) * w, (2, 1, 2): s1 * v + t(T, 2, 2, 2) * w,
        (1, 2, 1): -t(T, 1, 1, 1) * w, (1, 2, 2): -t(T, 1, 1, 2) * w,
        (2, 2, 1): -t(T, 2, 1, 1) * w, (2, 2, 2): -t(T, 2, 1, 2) * w,
    }
    for idx, e in expect.items():
        assert np.isclose(t(dT, *idx), e, atol=1e-6), idx
