"""The geometry of the slides against a synthetic camera with known poses."""

from __future__ import annotations

import numpy as np
import pytest
from epicons_helpers import K_CAM, PROPERTY, SIZE, camera_pose, shared_view
from hypothesis import assume, given
from hypothesis import strategies as st

from agents.multi.epipole_geometry import (
    assumed_intrinsics,
    d_ij,
    epipoles_from_polar,
    fold_half_pi,
    framework_to_slides,
    geodesic,
    mutual_nearest,
    oriented_epipoles,
    relative_heading,
    relative_polar,
    slides_to_framework_rate,
    wrap,
)
from agents.vision.fundamental import fundamental_from_pose
from swarm.sensing.pinhole import project
from swarm.world.bodies import unicycle_step

coord = st.floats(-3, 3, allow_nan=False)
angle = st.floats(-np.pi, np.pi, allow_nan=False)
pose = st.tuples(coord, coord, angle).map(np.array)


def F_true(pose_i, pose_j, K_i=K_CAM, K_j=K_CAM) -> np.ndarray:
    """F with x_j^T F x_i = 0 (image 1 = robot i), oriented as in the FM slide."""
    return fundamental_from_pose(K_i, K_j, np.linalg.inv(camera_pose(pose_j)) @ camera_pose(pose_i))


def test_framework_to_slides_matches_the_slides_kinematics():
    """xdot = sin(theta) v, zdot = cos(theta) v, thetadot = w in the slides' frame, when the
    framework's unicycle is driven with the converted yaw rate (finite differences)."""
    x = np.array([[0.3, -1.2, 0.7]])
    v, w, dt = 0.4, 0.25, 1e-6
    x1 = unicycle_step(x, np.array([v]), np.array([slides_to_framework_rate(w)]), dt)
    s0, s1 = framework_to_slides(x[0]), framework_to_slides(x1[0])
    assert np.allclose((s1[:2] - s0[:2]) / dt, [np.sin(s0[2]) * v, np.cos(s0[2]) * v], atol=1e-5)
    assert (s1[2] - s0[2]) / dt == pytest.approx(w, abs=1e-5)
    assert np.allclose(framework_to_slides(np.array([1.0, 2.0, 0.5])), [-2.0, 1.0, -0.5])


def test_framework_to_slides_rejects_bad_shape():
    with pytest.raises(ValueError, match="pose"):
        framework_to_slides(np.zeros(2))


@PROPERTY
@given(pose, pose)
def test_epipoles_of_the_slides_are_the_projected_camera_centres(pi, pj):
    r, psi, th, x, z = relative_polar(pi, pj)
    assume(r > 0.2 and abs(z) > 1e-3)
    e_ij, e_ji = epipoles_from_polar(psi, th, K_CAM[0, 0])
    Ti, Tj = camera_pose(pi), camera_pose(pj)
    uv_j_in_i, _ = project(Ti[None], K_CAM, Tj[:3, 3][None])
    uv_i_in_j, zji = project(Tj[None], K_CAM, Ti[:3, 3][None])
    assume(abs(zji[0, 0]) > 1e-3)
    assert uv_j_in_i[0, 0, 0] - K_CAM[0, 2] == pytest.approx(e_ij, rel=1e-6, abs=1e-6)
    assert uv_i_in_j[0, 0, 0] - K_CAM[0, 2] == pytest.approx(e_ji, rel=1e-6, abs=1e-6)
    # the epipoles lie on the horizon row (planar motion, cameras at the same height)
    assert uv_j_in_i[0, 0, 1] == pytest.approx(K_CAM[1, 2], abs=1e-6)
    # polar coordinates: r and the lateral/forward split
    assert np.hypot(x, z) == pytest.approx(r)
    assert -np.pi / 2 < psi <= np.pi / 2


@PROPERTY
@given(pose, pose)
def test_d_ij_with_beta_alpha_is_theta_modulo_pi(pi, pj):
    r, psi, th, x, z = relative_polar(pi, pj)
    assume(r > 0.2 and abs(z) > 1e-3 and abs(np.cos(psi - th)) > 1e-3)
    e_ij, e_ji = epipoles_from_polar(psi, th, 200.0)
    d = d_ij(e_ij, e_ji, 200.0)
    assert -np.pi < d < np.pi
    assert fold_half_pi(d - th) == pytest.approx(0.0, abs=1e-9) or abs(fold_half_pi(d - th)) == pytest.approx(np.pi / 2)
    # the geodesic is theta_ij modulo pi, in [-pi/2, pi/2]
    g = geodesic(d)
    assert abs(g) <= np.pi / 2 + 1e-12
    assert abs(fold_half_pi(g - th)) < 1e-9 or abs(abs(fold_half_pi(g - th)) - np.pi / 2) < 1e-9
    # the slides' property
    if np.sign(e_ij) == np.sign(e_ji):
        assert abs(d) < np.pi / 2
    # the slides' warning: theta_ij = pi gives the same epipoles as theta_ij = 0
    e0 = epipoles_from_polar(psi, 0.0, 200.0)
    epi = epipoles_from_polar(psi, np.pi, 200.0)
    assert e0[0] == pytest.approx(e0[1]) and epi[0] == pytest.approx(epi[1], abs=1e-6 * (1 + abs(epi[0])))


def test_geodesic_of_the_slides():
    assert geodesic(0.3) == pytest.approx(0.3)
    assert geodesic(-np.pi / 2) == pytest.approx(-np.pi / 2)
    assert geodesic(2.0) == pytest.approx(-(np.pi - 2.0))
    assert geodesic(-2.5) == pytest.approx(np.pi - 2.5)
    with pytest.raises(ValueError, match="beta"):
        d_ij(1.0, 2.0, 0.0)


@PROPERTY
@given(pose, pose, st.sampled_from([1.0, -1.0]))
def test_oriented_epipoles_give_the_depth_signs(pi, pj, sign):
    r, *_ = relative_polar(pi, pj)
    assume(r > 0.3)
    rng = np.random.default_rng(1)
    xi, xj = shared_view(pi, pj, rng, n=800)
    assume(len(xi) >= 12)
    F = sign * F_true(pi, pj)
    e1, e2 = oriented_epipoles(F, xi, xj)
    Ti, Tj = camera_pose(pi), camera_pose(pj)
    depth_j_in_i = (np.linalg.inv(Ti) @ np.append(Tj[:3, 3], 1.0))[2]
    depth_i_in_j = (np.linalg.inv(Tj) @ np.append(Ti[:3, 3], 1.0))[2]
    assume(abs(depth_j_in_i) > 1e-2 and abs(depth_i_in_j) > 1e-2)
    assert np.sign(e1[2] * e2[2]) == np.sign(depth_j_in_i * depth_i_in_j)
    assert np.allclose(F @ e1, 0, atol=1e-9) and np.allclose(F.T @ e2, 0, atol=1e-9)


@PROPERTY
@given(pose, pose)
def test_relative_heading_is_exact_on_the_full_circle(pi, pj):
    """Calibrated (beta = alpha): theta_ij exactly, for any sign of F; antisymmetric."""
    r, psi, th, x, z = relative_polar(pi, pj)
    assume(r > 0.3 and abs(z) > 1e-3 and abs(np.cos(psi - th)) > 1e-3)   # epipoles not at infinity (d on a branch)
    xi, xj = shared_view(pi, pj, np.random.default_rng(2), n=800)
    assume(len(xi) >= 12)
    est = relative_heading(-F_true(pi, pj), xi, xj, K_CAM, K_CAM)
    assert wrap(est.w_oriented - th) == pytest.approx(0.0, abs=1e-7)
    back = relative_heading(F_true(pj, pi), xj, xi, K_CAM, K_CAM)
    assert est.w_oriented + back.w_oriented == pytest.approx(0.0, abs=1e-7) or abs(est.w_oriented) == pytest.approx(np.pi)
    assert est.d + back.d == pytest.approx(0.0, abs=1e-7)
    # (B): the oriented estimate is d_ij, shifted by pi when each camera sees the other in front
    assert wrap(est.w_oriented - (est.d + np.pi * (est.s > 0))) == pytest.approx(0.0, abs=1e-7)


@PROPERTY
@given(pose, pose, st.floats(120.0, 400.0))
def test_uncalibrated_estimate_is_antisymmetric_and_zero_only_at_consensus(pi, pj, beta):
    r, psi, th, x, z = relative_polar(pi, pj)
    assume(r > 0.3 and abs(z) > 1e-2 and abs(np.cos(psi - th)) > 1e-2)
    xi, xj = shared_view(pi, pj, np.random.default_rng(3), n=800)
    assume(len(xi) >= 12)
    Kb = assumed_intrinsics(beta, SIZE)
    est = relative_heading(F_true(pi, pj), xi, xj, Kb, Kb)
    back = relative_heading(F_true(pj, pi), xj, xi, Kb, Kb)
    assert abs(wrap(est.w_oriented + back.w_oriented)) < 1e-7          # w_ij = -w_ji
    assert est.s == back.s
    # the pixel epipoles do not depend on beta: e_ij = alpha tan(psi_ij), e_ji = alpha tan(psi_ij - theta_ij)
    e_ij, e_ji = epipoles_from_polar(psi, th, K_CAM[0, 0])
    assert est.e_ij == pytest.approx(e_ij, rel=1e-6, abs=1e-6)
    assert est.e_ji == pytest.approx(e_ji, rel=1e-6, abs=1e-6)
    assert est.d == pytest.approx(d_ij(e_ij, e_ji, beta), abs=1e-7)
    # zero only at consensus
    if abs(th) > 1e-3:
        assert abs(est.w_oriented) > 1e-6


def test_uncalibrated_estimate_keeps_the_sign_of_theta():
    """For beta within a factor 2 of alpha the estimate has the sign of theta_ij (a consensus
    direction), checked on a grid of relative headings at fixed positions."""
    rng = np.random.default_rng(4)
    pi = np.array([0.0, 0.0, 0.3])
    for beta in (110.0, 200.0, 380.0):
        Kb = assumed_intrinsics(beta, SIZE)
        for th_fw in np.linspace(-2.8, 2.8, 14):
            pj = np.array([2.0, 1.0, 0.3 + th_fw])
            xi, xj = shared_view(pi, pj, rng, n=800)
            if len(xi) < 12:
                continue
            est = relative_heading(F_true(pi, pj), xi, xj, Kb, Kb)
            th = relative_polar(pi, pj)[2]
            assert np.sign(est.w_oriented) == np.sign(th), (beta, th, est)


def test_mutual_nearest_is_symmetric_and_thresholded():
    rng = np.random.default_rng(5)
    a = rng.standard_normal((60, 16))
    b = np.concatenate([a[10:40] + 1e-3, rng.standard_normal((25, 16))])
    i1, i2 = mutual_nearest(a, b, 0.5)
    j2, j1 = mutual_nearest(b, a, 0.5)
    assert sorted(zip(i1, i2)) == sorted(zip(j1, j2))
    assert np.array_equal(i1, np.arange(10, 40)) and np.array_equal(i2, np.arange(30))
    assert mutual_nearest(a[:0], b)[0].size == 0


@PROPERTY
@given(st.lists(st.tuples(pose, pose), min_size=1, max_size=5))
def test_headings_of_a_batch_are_those_of_each_pair(pairs):
    """relative_headings of several pairs at once (one robot and its neighbours) gives each pair's
    relative_heading, whatever else is in the batch."""
    from agents.multi.epipole_geometry import relative_headings

    rng = np.random.default_rng(3)
    F, xs, ys = [], [], []
    for pi, pj in pairs:
        r, *_ = relative_polar(pi, pj)
        assume(r > 0.3)
        xi, xj = shared_view(pi, pj, rng, n=800)
        assume(len(xi) >= 12)
        F.append(F_true(pi, pj))
        xs.append(xi)
        ys.append(xj)
    Ks = np.stack([K_CAM] * len(F))
    batch = relative_headings(np.stack(F), xs, ys, Ks, Ks)
    for b in range(len(F)):
        one = relative_heading(F[b], xs[b], ys[b], K_CAM, K_CAM)
        for key in ("d", "w_slides", "w_oriented", "s"):
            assert batch[key][b] == pytest.approx(getattr(one, key), abs=1e-12)


@PROPERTY
@given(pose, pose)
def test_planar_model_gives_the_true_fundamental_matrix_in_pixels(pi, pj):
    """``model: planar``: the planar-motion F fitted in centred pixels and turned back to pixels
    (C2^-T Fc C1^-1) is the true F up to scale, for cameras at one height turning about the
    vertical, so its epipoles are the projected camera centres."""

    from agents.multi.epipole_consensus import EpipoleConsensus

    assume(np.hypot(*(pi[:2] - pj[:2])) > 0.5)
    xi, xj = shared_view(pi, pj, np.random.default_rng(0))
    assume(len(xi) >= 30)
    law = EpipoleConsensus()
    law.params = EpipoleConsensus.Params(model="planar")
    c = K_CAM[:2, 2]
    (F,), (inl,) = law._planar_fundamentals([(xi, xj)], [1], [(c, c)])
    Ft = F_true(pi, pj)
    F, Ft = F / np.linalg.norm(F), Ft / np.linalg.norm(Ft)
    assert inl.all()
    assert min(np.abs(F - Ft).max(), np.abs(F + Ft).max()) < 1e-6
