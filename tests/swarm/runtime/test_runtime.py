"""The tick on both executors: bit-identical runs, agent failures, kills and Ctrl-C."""

from __future__ import annotations

import json
import signal
import subprocess
import sys
import time
from pathlib import Path

import numpy as np
import pytest
import yaml

import faulty_behaviours  # noqa: F401 - registers test_faulty
from swarm_factories import consensus_raw
from swarm import config
from swarm.runtime import AgentFailed, RunLog, Simulation, load_run
from swarm.runtime.events import AGENT_FAILED
from swarm.runtime.runlog import RunData


def run_to(folder: Path, raw: dict, executor: str) -> RunData:
    raw = json.loads(json.dumps(raw))
    raw["sim"]["executor"] = executor
    sc = config.validate(raw)
    sim = Simulation(sc, observers=[RunLog(folder, flush_every=7)])
    sim.reset()
    sim.run()
    return load_run(folder)


def test_same_scenario_and_seed_give_identical_runs_on_both_executors(tmp_path):
    raw = consensus_raw(n=5, steps=30)
    raw["comms"]["loss"] = 0.3
    raw["comms"]["latency"] = 1
    a = run_to(tmp_path / "a", raw, "inprocess")
    b = run_to(tmp_path / "b", raw, "processes")
    for key in ("state_robot", "action_robot", "edges", "dropped", "metric_heading_spread", "info_w"):
        assert a[key].tobytes() == b[key].tobytes(), key
    assert a["state_robot"].shape == (31, 5, 3)
    c = run_to(tmp_path / "c", raw | {"seed": 4}, "inprocess")
    assert not np.array_equal(a["state_robot"], c["state_robot"])


def faulty_raw(how="raise", policy="stop", executor="inprocess"):
    raw = consensus_raw(n=3, steps=8, executor=executor, on_agent_failure=policy)
    raw["agents"][0].update(behaviour="test_faulty", params={"victim": 1, "at": 3, "how": how}, sensors={})
    raw["metrics"] = []
    return raw


@pytest.mark.parametrize("executor,how", [("inprocess", "raise"), ("processes", "raise"), ("processes", "exit")])
def test_failed_agent_stops_the_run_naming_the_agent(tmp_path, executor, how):
    sim = Simulation(config.validate(faulty_raw(how, "stop", executor)), observers=[RunLog(tmp_path)])
    sim.reset()
    with pytest.raises(AgentFailed, match="agent robot_1 failed at step 3"):
        sim.run()
    events = load_run(tmp_path).events
    assert events and events[0]["agent"] == "robot_1"
    error = AGENT_FAILED.fields(events[0]["event"])["error"]
    assert ("deliberate failure" in error) if how == "raise" else ("exit" in error and "7" in error)
    if executor == "processes":
        assert not sim.executor.procs  # closed


@pytest.mark.parametrize("executor", ["inprocess", "processes"])
def test_failed_agent_can_be_left_behind_and_the_run_carries_on(tmp_path, executor):
    sim = Simulation(config.validate(faulty_raw("raise", "continue", executor)), observers=[RunLog(tmp_path)])
    sim.reset()
    assert sim.run() == "completed"
    run = load_run(tmp_path)
    x = run["state_robot"]
    assert x.shape[0] == 9
    assert np.allclose(x[5:, 1], x[4, 1])  # robot_1 stopped after its failure at step 3
    assert not np.allclose(x[5:, 0], x[4, 0])  # the others go on
    assert "Traceback" in AGENT_FAILED.fields(run.events[0]["event"])["error"]


def _spawn_run(tmp_path, raw, extra=()):
    f = tmp_path / "s.yaml"
    f.write_text(yaml.safe_dump(raw))
    out = tmp_path / "run"
    p = subprocess.Popen([sys.executable, "-m", "swarm.cli", "run", str(f), "--quiet", "--out", str(out), *extra],
                         stdout=subprocess.PIPE, stderr=subprocess.PIPE, text=True, cwd=tmp_path)
    return p, out


def _wait_for_chunks(out: Path, n: int, timeout=60.0):
    t0 = time.time()
    while time.time() - t0 < timeout:
        if len([p for p in (out / "chunks").glob("*.npz") if ".tmp" not in p.name]) >= n:  # complete chunks only
            return
        time.sleep(0.05)
    raise AssertionError("no chunks written")


@pytest.mark.slow
def test_sigkill_keeps_everything_up_to_the_last_flush(tmp_path):
    raw = consensus_raw(n=4, steps=100000)
    raw["record"] = {"flush_every": 5}
    p, out = _spawn_run(tmp_path, raw)
    _wait_for_chunks(out, 3)
    p.send_signal(signal.SIGKILL)
    p.wait(10)
    run = load_run(out)
    n = len(run["k"])
    assert n >= 15 and n % 5 == 0
    assert np.array_equal(run["k"], np.arange(-1, n - 1))
    ref = run_to(tmp_path / "ref", consensus_raw(n=4, steps=n) | {"record": {"flush_every": 5}}, "inprocess")
    assert np.array_equal(ref["state_robot"][:n], run["state_robot"])


def _children(pid: int) -> list[int]:
    """Every descendant of pid (the agents are the forkserver's children, not the coordinator's)."""
    out = subprocess.run(["pgrep", "-P", str(pid)], capture_output=True, text=True).stdout
    kids = [int(x) for x in out.split()]
    return kids + [g for k in kids for g in _children(k)]


@pytest.mark.slow
def test_ctrl_c_leaves_no_process_behind_and_a_readable_log(tmp_path):
    raw = consensus_raw(n=3, steps=100000, executor="processes")
    raw["record"] = {"flush_every": 5}
    p, out = _spawn_run(tmp_path, raw)
    _wait_for_chunks(out, 2)
    kids = _children(p.pid)
    assert len(kids) >= 3
    p.send_signal(signal.SIGINT)
    _, err = p.communicate(timeout=30)
    assert p.returncode == 130 and "interrupted" in err
    time.sleep(0.5)
    for k in kids:
        assert not Path(f"/proc/{k}").exists() or "zombie" in Path(f"/proc/{k}/status").read_text().lower(), k
    run = load_run(out)
    assert run.summary["status"] == "interrupted" and len(run["k"]) >= 10


def test_a_quantity_that_appears_later_is_nan_padded_to_every_step(tmp_path):
    from agents.base import Decision

    sc = config.validate(consensus_raw(n=2, steps=12))
    log = RunLog(tmp_path, flush_every=4)
    sim = Simulation(sc, observers=[log])
    sim.reset()
    for k in range(12):
        p = sim.decide()
        if k >= 6:
            p.decisions[0] = Decision(action=p.decisions[0].action, outbox=p.decisions[0].outbox,
                                      info={**p.decisions[0].info, "late": float(k)})
        sim.finish(p)
    sim.close("completed")
    run = load_run(tmp_path)
    late = run["info_late"]
    assert late.shape == (len(run["k"]), 2)
    assert np.all(np.isnan(late[run["k"] < 6])) and np.array_equal(late[run["k"] >= 6, 0], np.arange(6, 12))
