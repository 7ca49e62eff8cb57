"""Homography (H) law: H from pixels against the deck's planar-motion form, the output dynamics
against finite differences, the trajectories, g_t fixing the remaining degree of freedom, and
closed-loop convergence."""

from __future__ import annotations

import numpy as np
import pytest
from hypothesis import given, settings
from hypothesis import strategies as st

from agents.servo.frames import centred_pixels, deck_pose
from agents.vision.planar_motion import planar_homography
from agents.servo.homography_law import (_desired_rates, choose_gt, desired_h, h_outputs_jacobian, heading_from_h,
                                         homography_control)
from agents.vision.homography import planar_motion_homography
from servo_run import run_servo
from servo_synth import ALPHA, K, pixels, unicycle_move, wall_points
from swarm import config

PROP = settings(max_examples=25, deadline=None)
behind = st.tuples(st.floats(-6, -2.5), st.floats(-2, 2), st.floats(-0.4, 0.4))
N_WALL = np.array([0.0, 0.0, -1.0])  # the wall x = 5 seen from the target camera
D_WALL = 5.0


def deck_H(pose) -> np.ndarray:
    x, z, phi = deck_pose(pose, (0, 0, 0))
    return planar_motion_homography(x, z, phi, N_WALL, D_WALL, ALPHA, ALPHA)


@PROP
@given(behind)
def test_planar_homography_from_pixels_is_the_decks_form(pose):
    P = wall_points(30)
    ug, _ = pixels((0, 0, 0), P)
    uc, zc = pixels(pose, P)
    H, inl = planar_homography(centred_pixels(ug, K), centred_pixels(uc, K), np.random.default_rng(0))
    assert inl.all()
    np.testing.assert_allclose(H, deck_H(pose), rtol=1e-6, atol=1e-8)
    x, z, phi = deck_pose(pose, (0, 0, 0))
    assert heading_from_h(H, N_WALL, ALPHA, ALPHA) == pytest.approx(phi, abs=1e-9)


@PROP
@given(behind)
def test_ransac_separates_the_plane_from_off_plane_points(pose):
    # 30 wall points and 15 points in front of it (1/3 outliers): RANSAC finds the wall's H and
    # exactly its points
    rng = np.random.default_rng(2)
    off = np.column_stack([rng.uniform(1.5, 3.0, 15), rng.uniform(-2, 2, 15), rng.uniform(0.1, 1.5, 15)])
    P = np.concatenate([wall_points(30), off])
    ug, zg = pixels((0, 0, 0), P)
    uc, zc = pixels(pose, P)
    H, inl = planar_homography(centred_pixels(ug, K), centred_pixels(uc, K), np.random.default_rng(0))
    wall = np.arange(len(P)) < 30
    assert np.array_equal(inl, wall)
    np.testing.assert_allclose(H, deck_H(pose), rtol=1e-6, atol=1e-6)


@PROP
@given(behind, st.floats(-0.5, 0.5), st.floats(-0.5, 0.5))
def test_h13_h33_dynamics_against_finite_differences(pose, v, w):
    h = 1e-6
    H0, H1 = deck_H(pose), deck_H(unicycle_move(pose, v, w, h))
    d = (np.array([H1[0, 2], H1[2, 2]]) - [H0[0, 2], H0[2, 2]]) / h
    L = h_outputs_jacobian(H0[0, 2], H0[2, 2], ALPHA, N_WALL[2] / D_WALL)
    np.testing.assert_allclose(d, L @ [v, w], rtol=1e-4, atol=1e-4)


@PROP
@given(st.floats(-300, 300), st.floats(0.5, 3), st.floats(-5, 5), st.floats(-0.1, 0.1))
def test_control_inverts_L(h13, h33, nu13, nu33):
    v, w = homography_control(nu13, nu33, h13, h33, ALPHA, -D_WALL)
    np.testing.assert_allclose(h_outputs_jacobian(h13, h33, ALPHA, -1 / D_WALL) @ [v, w], [nu13, nu33], atol=1e-9)


def test_goal_has_identity_homography_and_the_circle_keeps_h13_h33():
    np.testing.assert_allclose(deck_H((0, 0, 0)), np.eye(3), atol=1e-12)
    # the remaining degree of freedom: h13 = 0, h33 = 1 on the circle (D sin phi, D (1 - cos phi))
    for phi in (-0.3, 0.2, 0.5):
        H = planar_motion_homography(D_WALL * np.sin(phi), D_WALL * (1 - np.cos(phi)), phi, N_WALL, D_WALL, ALPHA, ALPHA)
        assert H[0, 2] == pytest.approx(0, abs=1e-9) and H[2, 2] == pytest.approx(1, abs=1e-12)


def test_trajectories_are_continuous_and_reach_the_goal():
    h13_0, h33_0, gt, T1, T2 = 150.0, 1.8, -40.0, 15.0, 30.0
    for t in (T1, T2):  # values and slopes continuous (T2 = 2 T1)
        a, b = desired_h(t - 1e-9, h13_0, h33_0, gt, T1, T2), desired_h(t + 1e-9, h13_0, h33_0, gt, T1, T2)
        np.testing.assert_allclose(a[:4], b[:4], atol=1e-6)
    assert desired_h(0, h13_0, h33_0, gt, T1, T2)[:4:2] == pytest.approx((h13_0, h33_0))
    assert desired_h(T2, h13_0, h33_0, gt, T1, T2)[:4:2] == pytest.approx((0.0, 1.0))
    # derivative against finite differences
    for t in (3.0, 20.0):
        e = 1e-6
        f = [desired_h(s, h13_0, h33_0, gt, T1, T2) for s in (t, t + e)]
        assert (f[1][0] - f[0][0]) / e == pytest.approx(f[0][1], rel=1e-4)
        assert (f[1][2] - f[0][2]) / e == pytest.approx(f[0][3], rel=1e-4)


def test_vectorised_rates_are_the_trajectories():
    ts = np.linspace(0.0, 30.0, 97)
    ref = np.array([desired_h(t, 150.0, 1.8, -40.0, 15.0, 30.0)[:4] for t in ts])
    dh13, h33 = _desired_rates(ts, 150.0, 1.8, -40.0, 15.0, 30.0)
    np.testing.assert_allclose(dh13, ref[:, 1], atol=1e-12)
    np.testing.assert_allclose(h33, ref[:, 2], atol=1e-12)


def test_gt_makes_the_predicted_final_heading_zero():
    phi0, h13_0, h33_0, T1, T2 = 0.3, 120.0, 1.7, 15.0, 30.0
    gt = choose_gt(phi0, h13_0, h33_0, ALPHA, T1, T2)
    ts = np.linspace(0, T2, 20001)
    vals = np.array([desired_h(t, h13_0, h33_0, gt, T1, T2)[:4] for t in ts], dtype=float)
    phi_T2 = phi0 + np.trapezoid(vals[:, 1] / vals[:, 2], ts) / ALPHA
    assert abs(phi_T2) < 1e-4  # rad; choose_gt integrates on 301 points


POSES = {"A": [-4.0, 1.5, -0.2], "B": [-5.0, -1.0, 0.3], "E": [-4.0, 0.4, 0.2]}


@pytest.mark.slow
@pytest.mark.parametrize("key", sorted(POSES))
def test_converges_noise_free(key):
    r = run_servo("servo_homography", POSES[key], steps=360)
    assert r.pos_err < 0.02 and r.head_err < 1.0, (r.pos_err, r.head_err)
    assert r.modes in (["track_T1", "track_T2", "hold"], ["search", "track_T1", "track_T2", "hold"])  # search: centres the target first (default)
    assert min(abs(i["h33"]) for i in r.infos if i["h33"] == i["h33"]) > 0.5  # L stays far from its singularity h33 = 0 (NaN: search)


def test_bad_trajectory_times_are_a_one_line_error():
    with pytest.raises(config.ConfigError, match=r"agents\[0\]\.params: the time T2 must be greater than T1"):
        config.load("servo_homography", ["agents[0].params.T2=10"])


@pytest.mark.slow
def test_converges_with_half_pixel_noise_to_the_stated_bound():
    # measured (benchmarks/bench_servo_laws.py): 1.9-2.4 cm, 0.18-0.23 deg from four poses
    r = run_servo("servo_homography", POSES["A"], steps=330, overrides=("agents[0].sensors.camera.noise_px=0.5",))
    assert r.pos_err < 0.04 and r.head_err < 0.5, (r.pos_err, r.head_err)


@pytest.mark.slow
def test_converges_from_rendered_images_with_sift():
    # SIFT on rendered 640x480 images of the textured wall with 2 grey levels of noise: measured
    # 0.42 cm / 0.05 deg from A
    r = run_servo("servo_homography", POSES["A"], steps=400,
                  overrides=("agents[0].sensors.camera.render=true", "agents[0].params.features=image",
                             "agents[0].sensors.camera.image_noise=2.0", "seed=0"))
    assert r.pos_err < 0.02 and r.head_err < 0.5, (r.pos_err, r.head_err)
    assert r.modes in (["track_T1", "track_T2", "hold"], ["search", "track_T1", "track_T2", "hold"])  # search: centres the target first (default)
