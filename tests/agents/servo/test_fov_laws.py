"""Homography control with FoV constraints (000, "Visual control with FoV constraints"): the 3-step
and 5-step switched laws reach the goal, in the slides' step order, and never lose a target point."""

from __future__ import annotations

import re

import numpy as np
import pytest

from servo_fixtures import run


def _final_errors(tr, goal=(0.0, 0.0, 0.0)):
    s = tr.states[-1]
    pos = np.hypot(s[:, 0] - goal[0], s[:, 1] - goal[1])
    head = np.degrees(np.abs(np.arctan2(np.sin(s[:, 2] - goal[2]), np.cos(s[:, 2] - goal[2]))))
    return pos, head


def _step_sequence(tr, agent: str) -> list[int]:
    return [int(m.group(1)) for e in tr.events_of(agent) if (m := re.search(r"step (\d)", e))]


@pytest.mark.slow
def test_three_step_converges_in_order_and_keeps_the_target_in_view():
    """Three starts, the third on the goal's optical axis (5 cm off), where the slide's f has a double
    root (the singular start): all end within 2 cm and 1 deg, steps 1 -> 2 -> 3."""
    tr = run("servo_fov_3step")
    pos, head = _final_errors(tr)
    assert np.all(pos < 0.02) and np.all(head < 1.0), (pos, head)
    for j in range(3):
        assert _step_sequence(tr, f"robot_{j}") == [2, 3]
    assert tr.metric("fov_violations").max() == 0
    assert tr.metric("fov_min_margin").min() > 0


@pytest.mark.slow
def test_five_step_converges_through_the_subgoals_and_keeps_the_target_in_view():
    tr = run("servo_fov_5step")
    pos, head = _final_errors(tr)
    assert np.all(pos < 0.02) and np.all(head < 1.0), (pos, head)
    for j in range(3):
        assert _step_sequence(tr, f"robot_{j}") == [2, 3, 4, 5]
    assert tr.metric("fov_violations").max() == 0
    # the T-curves hold the target at the image edge: the margin gets close to the planned one
    assert tr.metric("fov_min_margin").min() < 80


def test_three_step_from_the_five_step_starts_loses_the_target():
    """Why the 5-step exists: from 40-50 deg around the target, rotating to the goal and driving
    straight takes target points out of the image (the 3-step alone: ``choose`` off, else it hands
    these starts to the 5-step)."""
    tr = run("servo_fov_5step", "agents[0].behaviour=servo_fov_3step", "agents[0].params={}",
             "agents[0].params.choose=false", "sim.steps=500")
    assert tr.metric("fov_violations").max() > 0


@pytest.mark.slow
def test_three_step_with_pixel_noise():
    """0.5 px noise on the 40 target points: within 3 cm and 1 deg (measured: 1.5 cm, 0.25 deg)."""
    tr = run("servo_fov_3step", "agents[0].sensors.camera.noise_px=0.5")
    pos, head = _final_errors(tr)
    assert np.all(pos < 0.03) and np.all(head < 1.0), (pos, head)
    assert tr.metric("fov_violations").max() == 0


def test_no_goal_image_is_a_clear_error():
    from swarm.config import ConfigError, load

    with pytest.raises(ConfigError, match=r"^agents\[0\] \(group robot, servo_fov_3step\): needs a goal view"):
        load("servo_fov_3step", ["agents[0].goal=null"])
