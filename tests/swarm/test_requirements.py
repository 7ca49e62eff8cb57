"""Declared requirements (agents.spec.Needs) checked by `swarm validate`: every unmet need is one
line naming the group, the behaviour and what is missing, exit 2, before any agent starts."""

from __future__ import annotations

import subprocess
import sys

import numpy as np
import pytest

from agents.spec import BodySpec, CameraSpec, CompassSpec, StereoSpec
from swarm import config
from swarm.cli import main
from swarm.registry import behaviours
from swarm.requirements import body_record, sensor_records
from swarm.runtime import Simulation

CASES = {
    # a sensor the behaviour needs is missing (its name comes from params.camera)
    "missing sensor": (["servo_epipolar", "--set", "agents[0].params.camera=cam2"],
                       r"agents[0] (group robot, servo_epipolar): needs camera sensor (params.camera = 'cam2'); "
                       r"the group's sensors: camera (pinhole)"),
    # a sensor of the wrong kind under the name the behaviour reads
    "wrongly typed sensor": (["heading_consensus", "--set", "agents[0].sensors={compass: {kind: odometry}}"],
                             "agents[0] (group robot, heading_consensus): needs compass sensor (a sensor named 'compass'); "
                             "sensors.compass is of kind 'odometry'"),
    "sensor without images": (["epipole_consensus", "--set", "agents[0].params.features=image"],
                              "agents[0] (group robot, epipole_consensus): needs sensors.camera.render: true (it works from images)"),
    "wrong body kind": (["servo_homography", "--set", "agents[0].body={kind: diffdrive}"],
                        "agents[0] (group robot, servo_homography): needs body.kind unicycle, got 'diffdrive'"),
    "missing goal": (["servo_homography", "--set", "agents[0].goal=null"],
                     "agents[0] (group robot, servo_homography): needs a goal view (goal.pose, goal.poses or goal.path), "
                     "got 0 (goal: {pose: [x, y, theta]})"),
    "too short a route": (["visual_memory_nav", "--set", "agents[0].goal={path: [[0, 0, 0]]}"],
                          "agents[0] (group robot, visual_memory_nav): needs at least 2 goal views (goal.pose, goal.poses or "
                          "goal.path), got 1 (a taught route: goal: {path: [[x, y, theta], ...]}, >= 2 key poses)"),
    "params key of the wrong type": (["heading_consensus", "--set", "agents[0].params.K=fast"],
                                     "agents[0].params.K: expected a number, got 'fast'"),
    "exclusive goal fields": (["servo_homography", "--set", "agents[0].goal.path=[[0, 0, 0]]"],
                              "agents[0].goal: pose and path exclude each other: give one of them"),
    "camera mounted the wrong way": (["uav_adaptive_tracking", "--set", "agents[0].sensors.camera.mount.look=forward"],
                                     "agents[0] (group uav, uav_adaptive): needs sensors.camera.mount.look: down (got 'forward')"),
    "a layer that reads another's products without it": (
        ["data_association", "--set", "agents[0].behaviour=[epipole_consensus]",
         "--set", "agents[0].params={epipole_consensus: {correspondences: labels}}"],
        "agents[0] (group robot, epipole_consensus): needs the layer data_association before it on the same robot "
        "(e.g. behaviour: [data_association, ...])"),
    "a params block that names no layer": (
        ["data_association", "--set", "agents[0].behaviour=[data_association, epipole_consensus]",
         "--set", "agents[0].params={data_asociation: {}}"],
        "agents[0].params.data_asociation: not a layer of this group (its layers: data_association, epipole_consensus)"),
    "a layer param of the wrong type": (
        ["data_association", "--set", "agents[0].behaviour=[data_association, epipole_consensus]",
         "--set", "agents[0].params={epipole_consensus: {K: -1}}"],
        "agents[0].params.epipole_consensus.K: expected a number > 0.0, got -1"),
}


@pytest.mark.parametrize("case", sorted(CASES))
def test_validate_names_what_is_missing_in_one_line(case, capsys):
    args, message = CASES[case]
    assert main(["validate", *args]) == 2
    err = capsys.readouterr().err
    assert err == f"swarm: error: {message}\n"


@pytest.mark.slow
def test_through_the_real_entry_point_and_before_any_agent_starts(tmp_path):
    for args in (["validate", *CASES["missing sensor"][0]], ["run", *CASES["missing sensor"][0], "--quiet", "--executor", "processes"]):
        r = subprocess.run([sys.executable, "-m", "swarm.cli", *args], capture_output=True, text=True, cwd=tmp_path, timeout=60)
        assert r.returncode == 2 and r.stderr == f"swarm: error: {CASES['missing sensor'][1]}\n", r.stderr
    assert not (tmp_path / "runs").exists() or not any((tmp_path / "runs").iterdir())


def test_every_shipped_behaviour_declares_its_needs_and_gets_typed_records():
    """Every shipped scenario validates, and what each behaviour is handed are the records of
    agents.spec, equal to those validation checked (one conversion of the YAML)."""
    from swarm.registry import scenario_files

    for name in sorted(scenario_files()):
        sc = config.load(name)
        for g in sc.agents:
            sensors = sensor_records(g)
            assert all(type(s).__module__ == "agents.spec" for s in sensors.values()), name
            assert isinstance(body_record(g), BodySpec)
    from agents.base import Behaviour
    from agents.compose import Composite

    shipped = {n: c for n, c in behaviours().items() if c.__module__.startswith("agents.")}
    for name, cls in shipped.items():  # every shipped behaviour drives some body: each says which
        if issubclass(cls, Composite):  # a composite's needs are its layers'
            assert cls.layer_classes and all(c in shipped.values() for c in cls.layer_classes), name
            continue
        assert cls.needs.__func__ is not Behaviour.needs.__func__, name
        assert cls.needs(cls.Params()).body, name
    assert len(shipped) >= 19


def test_the_records_say_what_the_sensor_is():
    sc = config.load("servo_homography")
    cam = sensor_records(sc.agents[0])["camera"]
    assert isinstance(cam, CameraSpec) and cam.kind == "pinhole"
    assert np.allclose(cam.K, [[cam.K[0, 0], 0, cam.K[0, 2]], [0, cam.K[1, 1], cam.K[1, 2]], [0, 0, 1]])
    w, h = cam.size
    # the horizontal field of view spans the image: the rays through its edges
    half_l, half_r = np.arctan2(cam.K[0, 2], cam.K[0, 0]), np.arctan2(w - cam.K[0, 2], cam.K[0, 0])
    assert cam.fov[0] == pytest.approx(half_l + half_r)
    # forward mount: the optical axis (camera z) is the body's x
    assert np.allclose(cam.T_body_camera[:3, 2], [1, 0, 0])
    rig = sensor_records(config.load("stereo_follow_circle").agents[1])["stereo"]
    assert isinstance(rig, StereoSpec) and rig.render
    # the two eyes are a baseline apart along the camera's x axis
    d = rig.right.T_body_camera[:3, 3] - rig.left.T_body_camera[:3, 3]
    assert np.allclose(d, rig.baseline * rig.T_body_rig[:3, 0])
    assert isinstance(sensor_records(config.load("heading_consensus").agents[0])["compass"], CompassSpec)


def test_a_behaviour_reads_typed_records_in_every_executor():
    sim = Simulation(config.load("pbvs", ["sim.steps=2"]))
    specs = sim.reset()
    try:
        assert isinstance(specs[0].sensors["camera"], CameraSpec)
        assert np.array_equal(sim.executor.behaviours[0].T_body_camera, specs[0].sensors["camera"].T_body_camera)
    finally:
        sim.close()
