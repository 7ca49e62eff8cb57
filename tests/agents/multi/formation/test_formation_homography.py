"""The constrained homography of the flying camera: s = 1 and rigid in formation, not out of it;
marker identification by code and by colour; all against the synthetic camera's ground truth."""

from __future__ import annotations

import numpy as np
import pytest
from formation_case import PROPERTY, SHAPES, moved, raw, run
from hypothesis import given
from hypothesis import strategies as st

from agents.multi.flying_camera import decode_markers, detect_markers_image, estimate_formation, image_to_slide
from swarm import config
from swarm.runtime.tick import Simulation
from swarm.sensing.pinhole import intrinsics, mount_transform, project
from swarm.world.so3 import make_T, rot_z

K = intrinsics(500.0, 500.0, 320.0, 240.0)


def image(points_xy: np.ndarray, x: float, y: float, h: float, yaw: float) -> np.ndarray:
    T = make_T(rot_z(np.array([yaw])), np.array([[x, y, h]])) @ mount_transform("down")
    uv, _ = project(T, K, np.column_stack([points_xy, np.zeros(len(points_xy))]))
    return image_to_slide(uv[0], K)


motions = st.tuples(st.floats(-1, 1), st.floats(-1, 1), st.floats(-np.pi, np.pi))


@PROPERTY
@given(st.sampled_from(sorted(SHAPES)), motions, motions, st.sampled_from(["centroid", "principal_point"]))
def test_in_formation_s_is_one_the_homography_is_rigid_and_pd_is_p(shape, rigid, cam, origin):
    form = np.asarray(SHAPES[shape])[:, :2]
    goal = image(form, 0.0, 0.0, 3.0, 0.0)
    cur = image(np.asarray(moved(SHAPES[shape], *rigid))[:, :2], cam[0], cam[1], 3.0, cam[2])
    est = estimate_formation(cur, goal, origin=origin)
    assert abs(est.s - 1.0) < 1e-9 and est.residual < 1e-9 and est.rigid
    assert np.allclose(est.pd, cur, atol=1e-9)
    assert np.allclose(est.H[2], [0, 0, 1])  # constrained form: h31 = h32 = 0


@PROPERTY
@given(st.sampled_from(sorted(SHAPES)), motions, st.integers(0, 1000))
def test_out_of_formation_the_homography_is_not_rigid(shape, cam, seed):
    form = np.asarray(SHAPES[shape])[:, :2]
    goal = image(form, 0.0, 0.0, 3.0, 0.0)
    rng = np.random.default_rng(seed)
    bent = form.copy()
    bent[rng.integers(len(form))] += rng.choice([-1, 1], 2) * rng.uniform(0.15, 0.3, 2)
    assert not estimate_formation(image(bent, cam[0], cam[1], 3.0, cam[2]), goal).rigid
    scaled = estimate_formation(image(1.3 * form, cam[0], cam[1], 3.0, cam[2]), goal)
    assert abs(scaled.s - 1 / 1.3) < 1e-9 and not scaled.rigid  # a similar but larger formation: s != 1


def test_scale_measures_the_height_ratio_when_the_camera_climbs():
    """In formation, at height h instead of the goal image's h0 = 3 m, s = h / h0: the method
    assumes the camera keeps the height of the desired image (deck: h33 = 1)."""
    form = np.asarray(SHAPES["vee"])[:, :2]
    est = estimate_formation(image(form, 0.3, 0.1, 4.0, 0.5), image(form, 0.0, 0.0, 3.0, 0.0))
    assert abs(est.s - 4.0 / 3.0) < 1e-9 and est.residual < 1e-9


@pytest.mark.parametrize("placed", [True, False])
def test_camera_reports_rigid_in_formation_and_non_rigid_out_of_it(placed):
    f = SHAPES["hexagon"]
    init = {"poses": moved(f, 0.3, -0.2, 0.7)} if placed else None
    out = run(raw(f, steps=1, robot_init=init))
    info = out["info"][0]
    assert info["seen"] == len(f)
    if placed:
        assert abs(info["s"] - 1.0) < 1e-9 and info["rigid"] == 1.0 and np.nanmax(info["rho"]) < 1e-9
    else:
        assert info["rigid"] == 0.0 and (abs(info["s"] - 1) > 0.01 or info["residual"] > 0.05)


def _first_view(r: dict):
    sim = Simulation(config.validate(r))
    sim.reset()
    obs, truths = sim.sensing.observe(sim.world, sim.sensing_rng)
    sim.close()
    return obs[0]["camera"], truths[0]["camera"]


def test_markers_are_told_apart_by_their_codes_under_descriptor_noise():
    reading, truth = _first_view(raw(SHAPES["hexagon"], desc_noise=0.08))
    found = decode_markers(reading.uv, reading.desc, 32)
    for i, (j, role) in enumerate(zip(truth["ids"], truth["role"])):
        assert np.array_equal(found[int(j)][int(role)], reading.uv[i])
    assert sorted(found) == sorted(set(truth["ids"].tolist()))


def test_markers_are_found_by_colour_in_the_rendered_image():
    reading, truth = _first_view(raw(SHAPES["hexagon"], render=True))
    found = detect_markers_image(reading.image, 12)
    assert sorted(found) == list(range(6))
    for i, (j, role) in enumerate(zip(truth["ids"], truth["role"])):
        assert np.linalg.norm(found[int(j)][int(role)] - reading.uv[i]) < 2.0  # px
