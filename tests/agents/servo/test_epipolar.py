"""Epipolar (FM) law: frame conversion, epipoles against the geometry, L against finite
differences, and closed-loop convergence with the slides' switching sequence."""

from __future__ import annotations

import numpy as np
import pytest
from hypothesis import given, settings
from hypothesis import strategies as st

from agents.events import SERVO_SWITCH
from agents.servo.frames import centred_pixels, deck_pose
from agents.servo.modes import MODE_NAMES
from agents.vision.planar_motion import (fit_planar_fundamental, planar_epipoles, planar_fundamental,
                                         refine_planar_fundamental)
from agents.servo.epipolar import (decoupling_control, depth_sensitivity, epipole_angles, epipole_jacobian,
                                   initial_e23_desired)
from servo_run import run_servo
from servo_synth import ALPHA, K, box_points, pixels, unicycle_move

PROP = settings(max_examples=25, deadline=None)
behind = st.tuples(st.floats(-6, -2.5), st.floats(-2, 2), st.floats(-0.4, 0.4))


def closed_form_epipoles(pose) -> tuple[float, float]:
    """e_23 = ax tan(phi - psi), e_32 = ax x / z from the deck pose (module docstring)."""
    x, z, phi = deck_pose(pose, (0, 0, 0))
    psi = np.arctan2(x, -z)
    return ALPHA * np.tan(phi - psi), ALPHA * x / z


@PROP
@given(behind, st.floats(-1, 1), st.floats(-1, 1))
def test_deck_pose_moves_as_the_slides_unicycle(pose, v, w):
    h = 1e-6
    a = np.array(deck_pose(pose, (0, 0, 0)))
    b = np.array(deck_pose(unicycle_move(pose, v, w, h), (0, 0, 0)))
    phi = a[2]
    np.testing.assert_allclose((b - a) / h, [-v * np.sin(phi), v * np.cos(phi), w], atol=1e-5)


@PROP
@given(behind)
def test_planar_epipoles_from_pixels_match_the_geometry(pose):
    P = box_points(40)
    ug, zg = pixels((0, 0, 0), P)
    uc, zc = pixels(pose, P)
    ok = (zg > 0) & (zc > 0)
    F, inl = planar_fundamental(centred_pixels(ug[ok], K), centred_pixels(uc[ok], K), np.random.default_rng(0))
    e32, e23 = planar_epipoles(F)
    e23_true, e32_true = closed_form_epipoles(pose)
    assert inl.all()
    np.testing.assert_allclose([e23, e32], [e23_true, e32_true], rtol=1e-6, atol=1e-6)


def test_sampson_refit_removes_most_of_the_linear_bias_and_keeps_exact_matches():
    # 0.5 px noise, 60 points, the pair (pose A, target): the linear fit's e_32 is biased towards
    # the image centre (measured -11 px over 100 draws); the Sampson refit on the inliers is not
    P = box_points(60, 1)
    pose = (-4.0, 1.5, -0.2)
    ug, _ = pixels((0, 0, 0), P)
    uc, _ = pixels(pose, P)
    e32_true = closed_form_epipoles(pose)[1]
    rng = np.random.default_rng(3)
    lin, ref = [], []
    for _ in range(60):
        a = centred_pixels(ug + rng.normal(0, 0.5, ug.shape), K)
        b = centred_pixels(uc + rng.normal(0, 0.5, uc.shape), K)
        F0 = fit_planar_fundamental(a, b)
        lin.append(planar_epipoles(F0)[0] - e32_true)
        ref.append(planar_epipoles(refine_planar_fundamental(F0, a, b))[0] - e32_true)
    assert np.mean(lin) < -6.0 and abs(np.mean(ref)) < 3.0, (np.mean(lin), np.mean(ref))
    assert np.std(ref) < np.std(lin)
    F = fit_planar_fundamental(centred_pixels(ug, K), centred_pixels(uc, K))
    np.testing.assert_allclose(planar_epipoles(refine_planar_fundamental(F, centred_pixels(ug, K), centred_pixels(uc, K))),
                               planar_epipoles(F), atol=1e-6)


@PROP
@given(behind, st.tuples(st.floats(-2.0, -0.2), st.floats(-0.3, 0.3), st.floats(-0.3, 0.3)))
def test_depth_sensitivity_against_finite_differences(p1, p2):
    # de_12/dv of the pair (initial p1, current p2) from e_12, e_21 and the true distance, with its sign
    P = box_points(40)
    rng = np.random.default_rng(0)

    def e12_e21(a, b):
        u1, z1 = pixels(a, P)
        u2, z2 = pixels(b, P)
        ok = (z1 > 0) & (z2 > 0)
        F, _ = planar_fundamental(centred_pixels(u1[ok], K), centred_pixels(u2[ok], K), rng)
        return planar_epipoles(F)

    h = 1e-5
    e12, e21 = e12_e21(p1, p2)
    e12b, _ = e12_e21(p1, unicycle_move(p2, 1.0, 0.0, h))
    rho12 = float(np.hypot(p1[0] - p2[0], p1[1] - p2[1]))
    assert (e12b - e12) / h == pytest.approx(depth_sensitivity(e12, e21, ALPHA, rho12, 1e-12), rel=1e-3, abs=1e-3)


@PROP
@given(behind, st.floats(-0.5, 0.5), st.floats(-0.5, 0.5))
def test_epipole_jacobian_against_finite_differences(pose, v, w):
    h = 1e-6
    e0 = np.array(closed_form_epipoles(pose))
    e1 = np.array(closed_form_epipoles(unicycle_move(pose, v, w, h)))
    x, z, _ = deck_pose(pose, (0, 0, 0))
    pp, psi = epipole_angles(*e0, ALPHA)
    L = epipole_jacobian(pp, psi, ALPHA, float(np.hypot(x, z)))
    np.testing.assert_allclose((e1 - e0) / h, L @ [v, w], rtol=1e-4, atol=1e-4)


@PROP
@given(st.floats(0.05, 1.2) | st.floats(-1.2, -0.05), st.floats(-1, 1), st.floats(1, 8), st.floats(-20, 20), st.floats(-20, 20))
def test_decoupling_controller_inverts_L(phi_psi, psi, rho, uc, ut):
    v, w = decoupling_control(uc, ut, phi_psi, psi, ALPHA, rho)
    np.testing.assert_allclose(epipole_jacobian(phi_psi, psi, ALPHA, rho) @ [v, w], [uc, ut], rtol=1e-9, atol=1e-9)


def test_desired_e23_drives_forward_and_leaves_a_singular_start():
    assert initial_e23_desired(80.0, 187.0, 5.0) == -80.0      # sigma = -1: cross the singularity
    assert initial_e23_desired(-30.0, 100.0, 5.0) == -30.0     # sigma = +1
    assert initial_e23_desired(0.0, 120.0, 5.0) == -120.0      # singular start: circle heading


# closed loop: (pose, expected mode sequence). D is the singular start phi - psi = 0 (the robot
# faces the target's centre, e_23 = 0).
POSES = {
    "A": ([-4.0, 1.5, -0.2], ["decoupling", "bounded", "decoupling", "bounded", "depth"]),
    "B": ([-5.0, -1.0, 0.3], ["decoupling", "bounded", "depth"]),
    "D_singular": ([-4.0, 1.0, float(np.arctan2(-1.0, 4.0))], ["bounded", "decoupling", "bounded", "depth"]),
}


@pytest.mark.slow
@pytest.mark.parametrize("key", sorted(POSES))
def test_converges_noise_free_with_the_switching_sequence(key):
    pose, modes = POSES[key]
    r = run_servo("servo_epipolar", pose, steps=400)
    assert r.pos_err < 0.02 and r.head_err < 1.0, (r.pos_err, r.head_err)
    assert r.modes == modes
    # the decoupling controller never divides by a sine below that of the switching threshold
    sines = [abs(i["sin_phi_psi"]) for i in r.infos if i["mode"] == 1]
    assert min(sines) >= np.sin(np.arctan(5.0 / ALPHA)) * 0.999
    assert r.infos[0]["e23"] * r.infos[0]["e32"] != 0


def test_singular_start_is_really_singular():
    pose = POSES["D_singular"][0]
    e23, _ = closed_form_epipoles(pose)
    assert abs(e23) < 1e-6


def test_both_executors_give_identical_trajectories():
    a = run_servo("servo_epipolar", POSES["A"][0], steps=12, executor="inprocess")
    b = run_servo("servo_epipolar", POSES["A"][0], steps=12, executor="processes")
    np.testing.assert_array_equal(a.states, b.states)
    assert [i["e23"] for i in a.infos] == [i["e23"] for i in b.infos]


def test_metrics_report_the_ground_truth_errors_and_switches(tmp_path):
    from swarm import config
    from swarm.runtime import RunLog, Simulation, load_run

    sc = config.load("servo_epipolar", ["sim.steps=60"])
    sim = Simulation(sc, observers=[RunLog(tmp_path)])
    sim.run()
    run = load_run(tmp_path)
    x = run["state_robot"][-1, 0]
    assert run["metric_servo_mean_position_error"][-1] == np.hypot(x[0], x[1])
    assert run["metric_servo_mean_heading_error"][-1] == pytest.approx(abs(np.degrees(x[2])), rel=1e-12)  # atan2 wrap
    modes = run["info_mode"][1:, 0]
    n_sw = int(np.sum(np.diff(modes) != 0))
    assert run["metric_servo_switches"][-1] == n_sw > 0
    said = [(f["old"], f["new"]) for e in run.events if (f := SERVO_SWITCH.fields(e["event"]))]
    names = ["start"] + [MODE_NAMES[int(m)] for m in run["info_mode"][:, 0] if np.isfinite(m)]  # NaN: no mode logged
    assert said == [(a, b) for a, b in zip(names, names[1:]) if a != b]  # the first: "start -> ..."
    assert len(said) == n_sw + 1


# with 0.5 px noise the final error is bounded by the goal image's noise through e_13 (module
# docstring, "Noise"): 1-sigma floor 2.7 cm from A, 4.7 cm from D along the axis; measured
# (benchmarks/bench_servo_laws.py, 2 seeds): A 2.7-5.5 cm, D 2.0-4.7 cm, heading <= 0.25 deg
NOISY = {"A": (POSES["A"][0], 0.08), "D_singular": (POSES["D_singular"][0], 0.10)}


@pytest.mark.slow
@pytest.mark.parametrize("key", sorted(NOISY))
def test_half_pixel_noise_stays_within_the_stated_bound(key):
    pose, bound = NOISY[key]
    r = run_servo("servo_epipolar", pose, steps=400, overrides=("agents[0].sensors.camera.noise_px=0.5",))
    assert r.pos_err < bound and r.head_err < 1.0, (r.pos_err, r.head_err)
    assert r.modes[-1] == "depth"


RENDERED = ("agents[0].sensors.camera.render=true", "agents[0].params.features=image",
            "agents[0].sensors.camera.image_noise=2.0", "seed=0")


@pytest.mark.slow
def test_converges_from_rendered_images_with_sift():
    # SIFT on rendered 640x480 images with 2 grey levels of noise (the Vision pipeline, no true
    # ids): measured 0.74 cm / 0.24 deg from B (2 min); from A 8.8 cm / 1.6 deg (the note's table)
    r = run_servo("servo_epipolar", [-5.0, -1.0, 0.3], steps=400, overrides=RENDERED)
    assert r.pos_err < 0.03 and r.head_err < 1.0, (r.pos_err, r.head_err)
    assert r.modes[0] == "decoupling" and r.modes[-1] == "depth"
