"""Agent faults on the inprocess and processes executors: a behaviour that raises, exits, hangs
or returns an action its body cannot take, an agent process killed or stopped. Each is an agent
failure handled by ``sim.on_agent_failure``: ``stop`` ends the run naming the agent, ``continue``
leaves the agent behind (stopped where it was) while the others go on; no process is left."""

from __future__ import annotations

import os
import signal
import time

import numpy as np
import pytest

import misbehaving  # noqa: F401 - registers test_misbehaving
from proc_tree import is_stopped, wait_gone
from swarm_factories import consensus_raw
from swarm import config
from swarm.runtime import AgentFailed, RunLog, Simulation, load_run
from swarm.runtime.events import AGENT_FAILED

STEPS = 8


def misbehaving_raw(how: str, policy: str, executor: str, **params) -> dict:
    raw = consensus_raw(n=3, steps=STEPS, executor=executor, on_agent_failure=policy)
    raw["agents"][0].update(behaviour="test_misbehaving", sensors={},
                            params={"victim": 1, "at": 3, "how": how, **params})
    raw["metrics"] = []
    return raw


def run_folder(tmp_path, raw: dict, **sim):
    raw["sim"].update(sim)
    s = Simulation(config.validate(raw), observers=[RunLog(tmp_path / "run", flush_every=2)])
    s.reset()
    return s


def assert_left_behind(run, at: int = 3) -> None:
    """robot_1 took no action from step ``at`` on (it stands where step at-1 left it); the others
    drove on; the log holds every step."""
    x = run["state_robot"]
    assert len(run["k"]) == STEPS + 1
    assert np.array_equal(x[at + 1:, 1], np.repeat(x[at:at + 1, 1], STEPS - at, axis=0))
    assert not np.allclose(x[-1, 0], x[at, 0]) and not np.allclose(x[-1, 2], x[at, 2])
    assert np.isfinite(x).all()


EXPECTED = {
    "raise": "deliberate failure for the test",
    "exit": "agent process exited with code 7",
    "hang": "no answer within 1 s (agent timeout)",
    "shape": "returned an action of shape (3,); a unicycle takes 2 finite numbers (v, w)",
    "nan": "returned a non-finite action [nan  0.]; a unicycle takes 2 finite numbers (v, w)",
    "inf": "returned a non-finite action [0.1 inf]; a unicycle takes 2 finite numbers (v, w)",
    "words": "returned an action that is not numbers (str); a unicycle takes 2 finite numbers (v, w)",
}
CASES = [("inprocess", h) for h in ("raise", "shape", "nan", "inf", "words")] + \
        [("processes", h) for h in ("raise", "exit", "hang", "shape", "nan")]


@pytest.mark.parametrize("executor,how", CASES)
def test_a_misbehaving_agent_is_left_behind_under_continue(tmp_path, executor, how):
    sim = run_folder(tmp_path, misbehaving_raw(how, "continue", executor), agent_timeout=1.0)
    procs = [p.pid for p in getattr(sim.executor, "procs", [])]
    assert sim.run() == "completed"
    run = load_run(tmp_path / "run")
    assert_left_behind(run)
    failed = [e for e in run.events if AGENT_FAILED.matches(e["event"])]
    assert [(e["k"], e["agent"]) for e in failed] == [(3, "robot_1")]
    assert EXPECTED[how] in AGENT_FAILED.fields(failed[0]["event"])["error"]
    assert run.summary["status"] == "completed"
    assert wait_gone(procs) == []  # no agent process outlives the run


@pytest.mark.parametrize("executor,how", [("inprocess", "shape"), ("processes", "nan"), ("processes", "hang")])
def test_a_misbehaving_agent_stops_the_run_under_stop(tmp_path, executor, how):
    sim = run_folder(tmp_path, misbehaving_raw(how, "stop", executor), agent_timeout=1.0)
    procs = [p.pid for p in getattr(sim.executor, "procs", [])]
    with pytest.raises(AgentFailed) as e:
        sim.run()
    assert str(e.value) == f"agent robot_1 failed at step 3: {EXPECTED[how]}"
    run = load_run(tmp_path / "run")
    assert run.summary["status"] == "agent_failed"
    assert run["k"].tolist() == [-1, 0, 1, 2]  # every step before the failure, flushed
    assert wait_gone(procs) == []


@pytest.mark.parametrize("sig", ["SIGKILL", "SIGSTOP"])
def test_an_agent_process_killed_or_stopped_is_an_agent_failure(tmp_path, sig):
    sim = run_folder(tmp_path, misbehaving_raw("raise", "continue", "processes", victim=-1), agent_timeout=1.0)
    for _ in range(3):
        sim.step()
    victim = sim.executor.procs[1].pid
    os.kill(victim, getattr(signal, sig))
    if sig == "SIGSTOP":
        deadline = time.monotonic() + 5
        while not is_stopped(victim) and time.monotonic() < deadline:
            time.sleep(0.01)
    procs = [p.pid for p in sim.executor.procs]
    assert sim.run(STEPS - 3) == "completed"
    run = load_run(tmp_path / "run")
    assert_left_behind(run)
    failed = [e for e in run.events if AGENT_FAILED.matches(e["event"])]
    assert [(e["k"], e["agent"]) for e in failed] == [(3, "robot_1")]
    want = "exited with code -9" if sig == "SIGKILL" else "no answer within 1 s (agent timeout)"
    assert want in AGENT_FAILED.fields(failed[0]["event"])["error"]
    assert wait_gone(procs) == []  # the stopped one was killed and reaped too
