"""Closed loop through the whole framework: from random poses the robots reach the formation of
the desired image up to a rigid motion (ground-truth shape error after optimal rigid alignment),
with pixel noise, with the camera drifting and yawing, from the rendered image, and robots that
hear nothing stop and say so."""

from __future__ import annotations

import numpy as np
import pytest
from formation_case import SHAPES, grid, raw, run, waiting_switches

from agents.events import CAMERA_BLIND

NOISE_FREE_SHAPE = 2.0  # % of the formation's rms radius (issue 9)
NOISE_FREE_ORIENT = 3.0  # deg
NOISY_SHAPE, NOISY_ORIENT = 3.0, 8.0  # bounds stated for 0.5 px pixel noise


def _converged(out, shape=NOISE_FREE_SHAPE, orient=NOISE_FREE_ORIENT):
    f = out["final"]
    assert out["metrics"][0]["formation_shape_error"] > 10 * shape  # it started far away
    assert f["formation_shape_error"] < shape, f
    assert f["formation_orientation_error"] < orient, f
    assert abs(f["formation_scale"] - 1) < 0.02, f


@pytest.mark.slow
@pytest.mark.parametrize("shape,seed", [("square", 2), ("vee", 3), ("hexagon", 4)])
def test_noise_free_robots_reach_the_formation_up_to_a_rigid_motion(shape, seed):
    out = run(raw(SHAPES[shape], steps=250, seed=seed))
    _converged(out)
    last = out["info"][-1]
    assert abs(last["s"] - 1) < 0.01 and last["residual"] < 0.01  # the homography became rigid


@pytest.mark.slow
def test_twelve_robots_reach_a_grid_formation():
    f = grid(12, 0.5)
    out = run(raw(f, steps=250, seed=5, robot_init={"random": {"low": [-1.3, -1.0, -3.1], "high": [1.3, 1.0, 3.1], "min_separation": 0.3}}))
    _converged(out)


@pytest.mark.slow
def test_with_half_a_pixel_of_noise_the_error_stays_within_the_stated_bound():
    out = run(raw(SHAPES["hexagon"], steps=250, seed=4, noise_px=0.5, params={"eps_rho": 0.003}))
    _converged(out, NOISY_SHAPE, NOISY_ORIENT)


@pytest.mark.slow
def test_the_cameras_own_drift_and_yaw_do_not_prevent_convergence():
    motion = {"velocity": [0.2, 0.1, 0.0], "period": 12.0, "yaw_rate": 0.35}
    out = run(raw(SHAPES["hexagon"], steps=250, seed=4, motion=motion))
    cam = np.asarray(out["cam"])
    assert np.linalg.norm(cam[:, :2] - cam[0, :2], axis=1).max() > 0.3  # it did drift
    assert np.abs(np.unwrap(cam[:, 3]) - cam[0, 3]).max() > 5.0  # and yaw
    _converged(out)


@pytest.mark.slow
@pytest.mark.parametrize("motion", [{"yaw_rate": 0.5}, {"velocity": [0.15, 0.1, 0.0], "period": 8.0, "yaw_rate": 0.3}])
def test_a_drifting_or_yawing_camera_leaves_the_robots_paths_unchanged(motion):
    """H^d, with the scale removed about the robots' centroid, absorbs the camera's horizontal
    motion and yaw exactly: with every robot in view the paths equal those under a static camera."""
    ri = {"random": {"low": [-0.9, -0.9, -3.1], "high": [0.9, 0.9, 3.1], "min_separation": 0.35}}
    common = dict(steps=200, seed=2, cam_init=(0.0, 0.0, 0.3), robot_init=ri)
    a = run(raw(SHAPES["square"], **common))
    b = run(raw(SHAPES["square"], motion=motion, **common))
    cam = np.asarray(b["cam"])
    assert np.abs(np.unwrap(cam[:, 3]) - cam[0, 3]).max() > 3.0  # the camera did turn
    if "velocity" in motion:
        assert np.linalg.norm(cam[:, :2] - cam[0, :2], axis=1).max() > 0.4  # and drift
    assert min(i["seen"] for i in b["info"]) == 4
    assert np.abs(np.asarray(a["robots"]) - np.asarray(b["robots"])).max() < 1e-9
    _converged(b)


@pytest.mark.slow
def test_convergence_from_the_rendered_image_path():
    small = dict(fx=250.0, fy=250.0, u0=160.0, v0=120.0, width=320, height=240)  # a quarter of the pixels
    out = run(raw(SHAPES["square"], steps=50, seed=2, render=True, params={"detect": "image"}, **small))
    e = [m["formation_shape_error"] for m in out["metrics"]]
    assert e[-1] < 0.35 * e[0] and np.all(np.asarray([i["seen"] for i in out["info"]]) == 4)


@pytest.mark.parametrize("why", ["out of range", "out of view"])
def test_robots_that_hear_nothing_stop_and_wait_with_an_event(why):
    if why == "out of range":  # the camera at 3.5 m is beyond a 3 m range
        out = run(raw(SHAPES["square"], steps=20, comms={"range": 3.0}))
    else:  # the camera looks at an empty patch of floor: no homography, no commands
        out = run(raw(SHAPES["square"], steps=20, cam_init=(6.0, 6.0, 0.0)))
        assert [CAMERA_BLIND.fields(e) for a, e in out["events"] if a == "camera_0"] == [{"seen": 0, "k": 0}]
    r = np.asarray(out["robots"])
    assert np.array_equal(r[0], r[-1])
    stops, resumes = waiting_switches(out)
    assert sorted(stops) == [f"robot_{j}" for j in range(4)] and resumes == []  # once each, not every step


@pytest.mark.slow
def test_lost_messages_make_robots_wait_but_the_formation_is_still_reached():
    out = run(raw(SHAPES["vee"], steps=300, seed=3, comms={"range": 5.0, "loss": 0.3}))
    stops, resumes = waiting_switches(out)
    assert len(stops) > 20 and len(resumes) > 20
    _converged(out)


def test_both_executors_give_identical_trajectories():
    r = raw(SHAPES["square"], steps=15, seed=3, noise_px=0.3)
    a, b = run(r, "inprocess"), run(r, "processes")
    assert np.array_equal(np.asarray(a["robots"]), np.asarray(b["robots"]))
    assert np.array_equal(np.asarray(a["cam"]), np.asarray(b["cam"]))
    assert a["events"] == b["events"]


def test_both_behaviours_pass_the_conformance_kit():
    from swarm.check import check_behaviour

    assert check_behaviour("flying_camera_formation", steps=8, overrides=("agents[0].sensors.camera.noise_px=0.5",)) > 0
