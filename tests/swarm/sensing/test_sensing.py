"""Sensors against OpenCV and the geometry; observations never carry ground truth."""

from __future__ import annotations

import cv2
import msgspec
import numpy as np
import pytest
from hypothesis import given, settings, strategies as st
from scipy.spatial.transform import Rotation

from swarm import config
from swarm.runtime.tick import Simulation
from swarm.sensing.pinhole import intrinsics, project
from swarm.sensing.sensors import make_sensor
from swarm.world.so3 import rpy_to_R, make_T


@settings(max_examples=30, deadline=None)
@given(st.lists(st.floats(-0.5, 0.5), min_size=3, max_size=3), st.lists(st.floats(-1, 1), min_size=3, max_size=3))
def test_projection_matches_cv2_projectPoints(rpy, t):
    K = intrinsics(520.0, 480.0, 321.0, 239.0)  # OpenCV's model has no skew term
    T = make_T(rpy_to_R(np.array(rpy)), np.array(t))
    rng = np.random.default_rng(0)
    P = rng.uniform([-2, -2, 3], [2, 2, 8], (20, 3))
    uv, z = project(T[None], K, P)
    Tinv = np.linalg.inv(T)
    rvec = Rotation.from_matrix(Tinv[:3, :3]).as_rotvec()  # cv2.Rodrigues rounds tiny rotations to 0
    ref, _ = cv2.projectPoints(P, rvec, Tinv[:3, 3], K, None)
    ok = z[0] > 0
    assert np.allclose(uv[0][ok], ref[:, 0][ok], atol=1e-8)
    # the skew term: u = ax x + s y + u0 (Hartley-Zisserman's K)
    Ks = intrinsics(520.0, 480.0, 321.0, 239.0, skew=1.5)
    uvs, _ = project(T[None], Ks, P)
    pc = (Tinv[:3, :3] @ P.T + Tinv[:3, 3:4]).T
    assert np.allclose(uvs[0, :, 0] - uv[0, :, 0], 1.5 * pc[:, 1] / pc[:, 2])


def _sim(raw):
    sim = Simulation(config.validate(raw))
    sim.reset()
    return sim


def camera_raw(**cam):
    return {
        "name": "cam", "sim": {"steps": 2},
        "world": {"landmarks": [{"kind": "points", "points": [[2, 0, 0.3], [2, 0.5, 0.3], [-2, 0, 0.3], [2, 5, 0.3]]}]},
        "agents": [{"group": "r", "count": 1, "behaviour": "heading_consensus", "body": {"kind": "unicycle"},
                    "sensors": {"camera": {"kind": "pinhole", "mount": {"look": "forward", "position": [0, 0, 0.3]}, **cam},
                                "compass": {}},
                    "init": {"poses": [[0, 0, 0]]}, "goal": {"pose": [0, 0, 0]}}],
    }


def test_forward_camera_sees_point_ahead_at_principal_point_and_culls_behind_and_outside():
    sim = _sim(camera_raw())
    obs, truths = sim.sensing.observe(sim.world, sim.sensing_rng)
    cam = obs[0]["camera"]
    assert sorted(truths[0]["camera"]["ids"]) == [0, 1]  # the one behind and the one far left are culled
    uv = dict(zip(truths[0]["camera"]["ids"].tolist(), cam.uv))
    assert np.allclose(uv[0], [320, 240])
    assert uv[1][0] < 320  # a point to the left (north, +y) is at smaller u
    assert np.all(np.diff(np.floor(cam.uv[:, 1])) >= 0)  # raster order, not landmark order
    assert "ids" not in msgspec.structs.asdict(cam) and obs[0].oracle is None


def test_goal_view_equals_live_view_at_the_goal_pose_noise_free():
    sim = _sim(camera_raw())
    obs, _ = sim.sensing.observe(sim.world, sim.sensing_rng)
    goal = sim.specs[0].goal_views[0]["camera"]
    assert np.array_equal(goal.uv, obs[0]["camera"].uv) and np.array_equal(goal.desc, obs[0]["camera"].desc)


def test_goal_reference_is_its_own_view_apart_from_the_goal_views():
    """goal.reference gives AgentSpec.reference_view, the view at that pose; the goal views stay
    those of goal.pose (noise-free, so each equals the live view of a robot standing there)."""
    raw = camera_raw()
    raw["agents"][0]["goal"] = {"pose": [0, 0, 0], "reference": [0, 0, 3.14159265]}  # facing the point behind
    spec = _sim(raw).specs[0]
    assert len(spec.goal_views) == 1 and spec.reference_view is not None
    here = _sim(camera_raw()).specs[0].goal_views[0]["camera"]
    assert np.array_equal(spec.goal_views[0]["camera"].uv, here.uv)
    turned = camera_raw()
    turned["agents"][0]["init"] = {"poses": [[0, 0, 3.14159265]]}
    sim = _sim(turned)
    live = sim.sensing.observe(sim.world, sim.sensing_rng)[0][0]["camera"]
    assert len(live.uv) == 1 and np.array_equal(spec.reference_view["camera"].uv, live.uv)
    assert _sim(camera_raw()).specs[0].reference_view is None
    raw["agents"][0]["goal"]["reference"] = [0, 0]
    with pytest.raises(config.ConfigError, match=r"agents\[0\]\.goal\.reference: expected 3 numbers per unicycle pose"):
        config.validate(raw)


def test_pixel_noise_has_the_configured_std():
    raw = camera_raw(noise_px=0.5)
    raw["world"]["landmarks"] = [{"kind": "box", "count": 400, "low": [3, -1, 0], "high": [6, 1, 1]}]
    sim = _sim(raw)
    clean = _sim(camera_raw() | {"world": raw["world"]})
    a, ta = sim.sensing.observe(sim.world, sim.sensing_rng)
    b, tb = clean.sensing.observe(clean.world, clean.sensing_rng)
    common, ia, ib = np.intersect1d(ta[0]["camera"]["ids"], tb[0]["camera"]["ids"], return_indices=True)
    d = a[0]["camera"].uv[ia] - b[0]["camera"].uv[ib]
    assert len(common) > 200 and abs(d.std() - 0.5) < 0.05


def test_bearing_sensor_gives_ccw_angle_from_heading():
    s = make_sensor("bearing", {})

    class W:
        t = 0.0

        class landmarks:
            points = np.array([[1.0, 1.0, 0.0], [0.0, -2.0, 0.5]])
            desc = np.zeros((2, 4), np.float32)
            ids = np.arange(2)

    T = make_T(rpy_to_R(np.array([0, 0, np.pi / 2])), np.zeros(3))[None]
    (reading, truth), = s.observe(T, W, np.array([0]), np.random.default_rng(0))
    assert np.allclose(reading.bearings, [-np.pi / 4, np.pi])  # heading north: (1, 1) is 45 deg to the right
    assert list(truth["ids"]) == [0, 1]


def test_oracle_switch_is_the_only_way_to_ground_truth():
    raw = camera_raw()
    raw["agents"][0]["oracle"] = True
    sim = _sim(raw)
    obs, _ = sim.sensing.observe(sim.world, sim.sensing_rng)
    assert sorted(obs[0].oracle["truth"]["camera"]["ids"]) == [0, 1]
    assert np.allclose(obs[0].oracle["state"], [0, 0, 0])


def test_goal_images_show_groups_with_goal_poses_at_their_goals():
    raw = {
        "name": "goalworld", "sim": {"steps": 2},
        "agents": [
            {"group": "cam", "count": 1, "behaviour": "scripted_flight", "body": {"kind": "flying_camera"},
             "sensors": {"camera": {"kind": "pinhole", "sees": "robots", "mount": {"look": "down"}}, "compass": {}},
             "init": {"poses": [[0, 0, 4, 0]]}, "goal": {"pose": [0, 0, 4, 0]}},
            {"group": "robot", "count": 2, "behaviour": "heading_consensus", "body": {"kind": "unicycle"},
             "sensors": {"compass": {}}, "init": {"poses": [[3, 3, 0], [-3, 3, 0]]},
             "goal": {"poses": [[0.5, 0, 0], [-0.5, 0, 0]]}},
        ],
    }
    sim = _sim(raw)
    goal = sim.specs[0].goal_views[0]["camera"]
    K = goal.K
    # robots at their goals (+-0.5, 0, 0), seen from 4 m straight above by a down-looking camera
    # (image y = -body x): v = v0 -+ fy * 0.5 / 4, u = u0; not at their start poses (+-3, 3)
    assert np.allclose(goal.uv[:, 0], K[0, 2]) and len(goal.uv) == 2 and np.allclose(sorted(goal.uv[:, 1]), [K[1, 2] - K[1, 1] * 0.125, K[1, 2] + K[1, 1] * 0.125])
