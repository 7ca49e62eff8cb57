"""The mission (scenarios/mission.yaml): the three distributed methods in one pipeline on
per-agent processes, against ground truth; the acceptance of issue 18 on seeds 0-4."""

from __future__ import annotations

from pathlib import Path

import numpy as np
import pytest
from loopback import run_in_loopback
from swarm_factories import run_validated

from swarm import config
from swarm.config import goal_conditions
from swarm.verdict import judge

HERE = Path(__file__).resolve().parent
ASSOCIATE, ALIGN, FORM = 0, 1, 2

pytestmark = pytest.mark.slow  # closed-loop runs of 25-30 s each


def run(overrides: list[str], steps: int | None = None):
    """(scenario, per-step results) of the mission in one process."""
    sc = config.load("mission", ["sim.executor=inprocess", *overrides, *([f"sim.steps={steps}"] if steps else [])])
    return sc, run_validated(sc)[1]


def phases(results) -> np.ndarray:
    """(steps, robots) phase index of every mission robot."""
    return np.array([[d.info["phase"] for d in r.decisions[1:]] for r in results])


@pytest.mark.parametrize("seed", range(5))
def test_mission_meets_its_goal(seed):
    """Seeds 0-4: no inconsistency left, association precision >= 0.95 against the rendered
    depth, heading spread <= 1 deg, formation shape <= 2 % and orientation <= 2 deg, every
    robot formed, and the scenario's own verdict says met."""
    sc, res = run([f"seed={seed}"])
    m = res[-1].metrics
    assert m["assoc_consistent"] == 1.0 and m["assoc_done"] == 1.0
    assert m["assoc_precision_3d"] >= 0.95
    assert m["heading_spread"] <= 1.0
    assert m["formation_shape_error"] <= 2.0 and m["formation_orientation_error"] <= 2.0
    assert m["mission_formed"] == 1.0
    assert judge(goal_conditions(sc), {k: {"final": v} for k, v in m.items()}).met
    ph = phases(res)
    # each robot's phase only moves forward here (no withdrawal in these runs), through every phase
    assert (np.diff(ph, axis=0) >= 0).all() and (ph[0] == ASSOCIATE).all() and (ph[-1] == FORM).all()
    # by the robots' own conditions, not one clock: they do not all start forming at one step
    first_form = [int(np.argmax(ph[:, j] == FORM)) for j in range(ph.shape[1])]
    assert len(set(first_form)) > 1
    # each layer used the previous one's output: consensus links only once labels were done
    for r in res:
        for d in r.decisions[1:]:
            if d.info["phase"] == ASSOCIATE:
                assert "epipole_consensus.links" not in d.info


def test_robots_wait_while_the_flying_camera_is_cut_off_and_finish_after():
    """The camera's links down from 10 s to 14 s (comms.outages), while the robots form: a
    robot that hears no command stops where it is (it does not drive on stale commands), and
    the team completes the formation once the link is back."""
    sc, res = run(["comms.outages=[{agents: [camera], start: 10.0, end: 14.0}]"], steps=320)
    t = np.array([r.world.t for r in res])
    xy = np.stack([r.world.states[1][:, :3] for r in res])
    ph = phases(res)
    cut = np.flatnonzero((t >= 10.5) & (t < 14.0))          # one step after the cut: latency 1
    for j in range(ph.shape[1]):
        formed = cut[ph[cut, j] == FORM]
        if len(formed) > 1:
            assert np.abs(np.diff(xy[formed, j], axis=0)).max() < 1e-12   # standing still, waiting
            assert all(res[k].decisions[1 + j].info["formation_robot.waiting"] == 1.0 for k in formed[1:])
    assert (ph[cut[-1]] == FORM).sum() >= 3                  # most had formed when the link went down
    m = res[-1].metrics
    assert m["formation_shape_error"] <= 2.0 and m["formation_orientation_error"] <= 2.0 and m["heading_spread"] <= 1.0


def test_the_same_run_on_inprocess_processes_and_ray_to_the_bit():
    out = run_in_loopback(HERE / "mission_checks.py")
    assert out["steps"] == 71 and out["same"] == {"inprocess": True, "processes": True, "ray": True}
    assert ALIGN in out["phases"] or FORM in out["phases"]
