"""Epipoles + homography: the weight delta, the combined law against the slide's 2x4 matrix, and
closed-loop convergence (epipoles far, homography near)."""

from __future__ import annotations

import numpy as np
import pytest
from hypothesis import given, settings
from hypothesis import strategies as st

from agents.servo.epipolar import decoupling_control
from agents.servo.epipole_homography import blend_weight
from agents.servo.homography_law import homography_control
from servo_run import run_servo

ALPHA = 500.0


def test_delta_goes_from_one_to_zero():
    ts = np.linspace(0, 40, 401)
    d = np.array([blend_weight(t, 20.0, 6.0) for t in ts])
    assert d[0] == 1.0 and d[ts < 20].min() == 1.0 and d[ts >= 26].max() == 0.0
    assert np.all(np.diff(d) <= 1e-12)


@settings(max_examples=25, deadline=None)
@given(st.floats(0, 1), st.floats(0.05, 1.0), st.floats(-0.8, 0.8), st.floats(2, 6), st.floats(-200, 200),
       st.floats(0.8, 2.0), st.lists(st.floats(-5, 5), min_size=4, max_size=4))
def test_combined_law_is_the_slides_matrix(delta, phi_psi, psi, rho, h13, h33, nu):
    d_pi_nz = -5.0
    d = -rho  # the slide's signed distance (see agents/servo/epipolar.py)
    M = np.array([
        [0.0, -delta * d * np.cos(psi) ** 2 / (ALPHA * np.sin(phi_psi)),
         (1 - delta) * h13 * d_pi_nz / (ALPHA**2 * h33), (1 - delta) * d_pi_nz],
        [delta * np.cos(phi_psi) ** 2 / ALPHA, -delta * np.cos(psi) ** 2 / ALPHA, (1 - delta) / (ALPHA * h33), 0.0],
    ])
    vF, wF = decoupling_control(nu[0], nu[1], phi_psi, psi, ALPHA, rho)
    vH, wH = homography_control(nu[2], nu[3], h13, h33, ALPHA, d_pi_nz)
    np.testing.assert_allclose([delta * vF + (1 - delta) * vH, delta * wF + (1 - delta) * wH], M @ nu, rtol=1e-9, atol=1e-9)


POSES = {
    "A": ([-4.0, 1.5, -0.2], ["decoupling", "bounded", "decoupling", "bounded", "blend", "homography"]),
    "C": ([-3.0, 2.0, 0.0], ["decoupling", "bounded", "decoupling", "bounded", "blend", "homography"]),
    "D_singular": ([-4.0, 1.0, float(np.arctan2(-1.0, 4.0))], ["bounded", "decoupling", "bounded", "blend", "homography"]),
}


@pytest.mark.slow
@pytest.mark.parametrize("key", sorted(POSES))
def test_converges_noise_free(key):
    pose, modes = POSES[key]
    r = run_servo("servo_epipole_homography", pose, steps=420)
    assert r.pos_err < 0.02 and r.head_err < 1.0, (r.pos_err, r.head_err)
    assert r.modes == modes
    assert r.infos[-1]["delta"] == 0.0 and np.isnan(r.infos[-1]["e23"])  # no epipoles at the goal


@pytest.mark.slow
def test_homography_block_fixes_the_heading_step_1_leaves():
    # step 1 cut to 1 s leaves the robot 0.17 rad off heading: a block that only drives h13 -> 0,
    # h33 -> 1 would stop on the circle through the goal, 5 m x sin(0.17) = 0.85 m away; g_t chosen
    # from the heading measured from H brings it to the goal
    r = run_servo("servo_epipole_homography", [-4.0, 0.4, 0.2], steps=240,
                  overrides=("agents[0].params.tau=1.0", "agents[0].params.tau_blend=1.0", "agents[0].params.tau_h=20"))
    assert r.pos_err < 0.02 and r.head_err < 0.5, (r.pos_err, r.head_err)
    assert r.modes == ["decoupling", "blend", "homography"]
    assert abs(r.infos[20]["gt"]) > 50.0  # px: the heading correction is not small


@pytest.mark.slow
def test_converges_with_half_pixel_noise_to_the_stated_bound():
    # measured (benchmarks/bench_servo_laws.py, worst of 2 seeds, 5 poses): 0.3-1.9 cm, <= 0.24 deg
    # (1.9 cm at A); rendered images + SIFT from A, B: 0.03-0.48 cm. Before g_t was chosen from H
    # (module docstring): 1.1-7.3 cm and 11.8-19 cm
    r = run_servo("servo_epipole_homography", POSES["A"][0], steps=420, overrides=("agents[0].sensors.camera.noise_px=0.5",))
    assert r.pos_err < 0.04 and r.head_err < 0.5, (r.pos_err, r.head_err)
    assert r.modes[-2:] == ["blend", "homography"]
