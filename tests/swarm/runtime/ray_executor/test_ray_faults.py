"""Ray faults, on a local Ray kept to loopback in a network namespace of its own (as
tests/swarm/runtime/ray_executor does): an actor killed, an actor stopped, a wrong-shape action, the
coordinator killed; the address probe against a live cluster and a silent port."""

from __future__ import annotations

from pathlib import Path

import pytest
from loopback import run_in_loopback

HERE = Path(__file__).resolve().parent


def run_checks(part: str) -> dict:
    return run_in_loopback(HERE / "ray_fault_checks.py", part, path=(HERE,), timeout=300)


@pytest.mark.slow
def test_a_killed_or_stopped_actor_and_a_wrong_shape_action_are_agent_failures():
    a = run_checks("actors")
    assert a["status"] == "completed" and a["rows"] == 11
    failed = a["failed"]
    assert sorted(failed) == ["robot_1", "robot_2", "robot_3"]
    assert failed["robot_1"][0] == 3 and "died" in failed["robot_1"][1]  # SIGKILL
    assert failed["robot_2"][0] == 3 and "timed out" in failed["robot_2"][1]  # SIGSTOP: its timeout
    assert failed["robot_3"][0] == 2 and "returned an action of shape (3,)" in failed["robot_3"][1]
    assert a["moved_after_step_3"] == [True, False, False, False]  # robot_0 alone drove on
    assert a["left"] == []  # the stopped actor, the killed one and Ray's own processes are gone
    assert a["probe"]["live"] == "" and "not a Ray cluster" in a["probe"]["silent"]


@pytest.mark.slow
def test_sigkill_of_a_ray_coordinator_keeps_the_log_and_ends_its_local_ray():
    b = run_checks("coordinator")
    assert "error" not in b, b
    assert b["procs"] >= 3 and b["left"] == []  # all but Ray's two agents end within 15 s
    assert b["ray_agents_lingering"] <= 2
    assert b["rows"] >= 10 and b["rows"] % 5 == 0 and b["damaged"] == []
