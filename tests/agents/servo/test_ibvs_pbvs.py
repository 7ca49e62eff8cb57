"""IBVS and PBVS (004) on a free camera looking at a planar target: convergence, Lyapunov decrease,
the known failure cases (IBVS camera retreat near a rotation of pi about the optical axis, PBVS
losing features), both executors giving the same bits."""

from __future__ import annotations

import numpy as np
import pytest

from servo_fixtures import run

DEFAULT = "[0.25, -0.6, 1.15, -1.4708, 0.1, 0.25]"
ROT80 = "[0.1, -0.4, 1.05, -1.5708, 1.4, 0.0]"     # 80 deg about the optical axis + offsets
ROT160 = "[-0.05, -0.3, 1.0, -1.5708, 2.8, 0.05]"  # 160 deg about the optical axis: near IBVS's singular pi


@pytest.mark.slow
@pytest.mark.parametrize("law", ["ibvs", "pbvs"])
@pytest.mark.parametrize("pose", [DEFAULT, ROT80])
def test_converges_noise_free(law, pose):
    tr = run(law, f"agents[0].init.poses=[{pose}]", "sim.steps=250")
    assert tr.metric("final_pose_error_6dof")[-1] < 0.02
    assert tr.metric("final_rotation_error_6dof")[-1] < 1.0


@pytest.mark.parametrize("law", ["ibvs", "pbvs"])
def test_lyapunov_function_never_increases(law):
    """V = |e|^2/2 of the law, step to step, while the same features are matched."""
    tr = run(law, "sim.steps=120")
    assert tr.metric("lyapunov_increase").max() < 1e-9
    V = tr.info_of(0, "V")
    assert V[-1] < 1e-3 * V[0]
    assert tr.metric("fov_violations").max() == 0


@pytest.mark.slow
def test_pbvs_straight_line_can_lose_features_ibvs_keeps_them():
    """004: 'PBVS's drawback: the features may leave the field of view'. From an 80 deg rotation about
    the optical axis PBVS's straight-line motion pushes target points out of the image; IBVS keeps
    them all, and both converge."""
    p = run("pbvs", f"agents[0].init.poses=[{ROT80}]", "sim.steps=250")
    i = run("ibvs", f"agents[0].init.poses=[{ROT80}]", "sim.steps=250")
    assert p.metric("fov_violations").max() > 0
    assert i.metric("fov_violations").max() == 0
    assert p.metric("final_pose_error_6dof")[-1] < 0.02 and i.metric("final_pose_error_6dof")[-1] < 0.02


@pytest.mark.slow
def test_ibvs_retreats_near_a_rotation_of_pi_pbvs_does_not():
    """Near a rotation of pi about the optical axis the IBVS point trajectories are straight lines
    through the image centre, and the law drives the camera backwards (the known camera retreat):
    after 250 steps IBVS is far from the goal while PBVS has converged."""
    i = run("ibvs", f"agents[0].init.poses=[{ROT160}]", "sim.steps=250")
    p = run("pbvs", f"agents[0].init.poses=[{ROT160}]", "sim.steps=250")
    assert i.metric("final_pose_error_6dof")[-1] > 0.5
    assert p.metric("final_pose_error_6dof")[-1] < 0.02


@pytest.mark.slow
@pytest.mark.parametrize("law", ["ibvs", "pbvs"])
def test_pixel_noise_bound(law):
    """0.5 px noise: the final error stays within 3 cm and 2 deg (measured about 1.3 cm, 0.7 deg)."""
    tr = run(law, "agents[0].sensors.camera.noise_px=0.5", "sim.steps=250")
    assert tr.metric("final_pose_error_6dof")[-150:].max() < 0.03
    assert tr.metric("final_rotation_error_6dof")[-150:].max() < 2.0


@pytest.mark.parametrize("law,pose", [("ibvs", DEFAULT), ("servo_fov_3step", "[-2.5, 0.5, -0.25]")])
def test_executors_give_identical_trajectories(law, pose):
    one = ("agents[0].count=1", f"agents[0].init.poses=[{pose}]", "sim.steps=25")
    a = run(law, "sim.executor=inprocess", *one)
    b = run(law, "sim.executor=processes", *one)
    np.testing.assert_array_equal(np.stack(a.states), np.stack(b.states))


def test_bad_parameter_is_a_one_line_error_naming_the_field():
    from swarm.config import ConfigError, load

    with pytest.raises(ConfigError, match=r"agents\[0\]\.params\.lam") as e:
        load("ibvs", ["agents[0].params.lam=-1"])
    assert "\n" not in str(e.value)
    with pytest.raises(ConfigError, match=r"agents\[0\]\.params\.depth"):
        load("ibvs", ["agents[0].params.depth=sideways"])
