"""Faults of the coordinator (the `swarm run` process) on the processes executor, through the
real command line: killed, stopped and resumed, Ctrl-C from the terminal at start-up and mid-run.
Each ends as documented (docs/reliability.md) with no process left behind and the run log
readable up to its last flush."""

from __future__ import annotations

import json
import os
import signal
import subprocess
import sys
import time
from pathlib import Path

import numpy as np
import pytest
import yaml

from proc_tree import descendants, wait_gone
from swarm_factories import consensus_raw
from swarm import config
from swarm.runtime import RunLog, Simulation, load_run

SUPPORT = Path(__file__).resolve().parents[2] / "support"  # misbehaving.py


def cli(tmp_path: Path, raw: dict, *extra: str) -> tuple[subprocess.Popen, Path]:
    """`swarm run` in a session of its own (so a test can Ctrl-C its whole process group, as a
    terminal does); test_misbehaving is registered first, the rest is the real entry point."""
    f = tmp_path / "s.yaml"
    f.write_text(yaml.safe_dump(raw))
    out = tmp_path / "run"
    code = "import sys, misbehaving; from swarm.cli import main; sys.exit(main(sys.argv[1:]))"
    env = dict(os.environ, PYTHONPATH=os.pathsep.join([str(SUPPORT), os.environ.get("PYTHONPATH", "")]))
    p = subprocess.Popen([sys.executable, "-c", code, "run", str(f), "--quiet", "--out", str(out), *extra],
                         stdout=subprocess.PIPE, stderr=subprocess.PIPE, text=True, cwd=tmp_path, env=env,
                         start_new_session=True)
    return p, out


def slow_raw(n: int = 3, steps: int = 100000, sleep: float = 0.01) -> dict:
    """Straight-driving agents that take ``sleep`` s a step: a run that lasts while a test acts."""
    raw = consensus_raw(n=n, steps=steps, executor="processes")
    raw["agents"][0].update(behaviour="test_misbehaving", sensors={}, params={"victim": -1, "sleep": sleep})
    raw["metrics"], raw["record"] = [], {"flush_every": 5}
    return raw


def chunks(out: Path) -> int:
    return len([p for p in (out / "chunks").glob("*.npz") if ".tmp" not in p.name]) if (out / "chunks").is_dir() else 0


def wait_for(cond, timeout: float = 40.0) -> None:
    deadline = time.monotonic() + timeout
    while not cond():
        if time.monotonic() > deadline:
            raise AssertionError("timed out waiting")
        time.sleep(0.01)


def reference_states(tmp_path: Path, raw: dict, steps: int) -> np.ndarray:
    raw = json.loads(json.dumps(raw))
    raw["sim"].update(steps=steps, executor="inprocess")
    raw["agents"][0]["params"]["sleep"] = 0.0
    sim = Simulation(config.validate(raw), observers=[RunLog(tmp_path / "ref")])
    sim.reset()
    sim.run()
    return load_run(tmp_path / "ref")["state_robot"]


@pytest.mark.slow
def test_sigkill_of_the_coordinator_leaves_no_process_and_the_log_up_to_its_last_flush(tmp_path):
    import misbehaving  # noqa: F401 - for the reference run

    raw = slow_raw()
    p, out = cli(tmp_path, raw)
    wait_for(lambda: chunks(out) >= 2)
    kids = descendants(p.pid)
    assert len(kids) >= 3 + 1  # the agents and the template they were forked from
    p.kill()
    p.wait(10)
    assert wait_gone(kids) == []  # agents see their pipe close; the template sees the coordinator gone
    run = load_run(out)
    n = len(run["k"])
    assert n >= 10 and n % 5 == 0 and run.damaged == [] and run.summary is None
    assert np.array_equal(run["state_robot"], reference_states(tmp_path, raw, n - 1))


@pytest.mark.slow
def test_sigstop_of_the_coordinator_pauses_the_run_and_sigcont_finishes_it_unchanged(tmp_path):
    import misbehaving  # noqa: F401

    raw = slow_raw(steps=150)
    p, out = cli(tmp_path, raw)
    wait_for(lambda: chunks(out) >= 2)
    p.send_signal(signal.SIGSTOP)
    time.sleep(0.3)
    paused = chunks(out)
    time.sleep(1.5)
    assert chunks(out) == paused  # stopped: nothing moves (the agents wait for their next frame)
    p.send_signal(signal.SIGCONT)
    _, err = p.communicate(timeout=60)
    assert p.returncode == 0, err
    run = load_run(out)
    assert run.summary["status"] == "completed" and len(run["k"]) == 151
    assert np.array_equal(run["state_robot"], reference_states(tmp_path, raw, 150))


def _one_interrupted_line(p: subprocess.Popen) -> None:
    _, err = p.communicate(timeout=60)
    assert p.returncode == 130, err
    lines = [x for x in err.splitlines() if x.strip()]
    assert len(lines) == 1 and lines[0].startswith("swarm: interrupted"), err
    assert "Fatal Python error" not in err and "Traceback" not in err


@pytest.mark.slow
@pytest.mark.parametrize("moment", ["template starting", "agents starting"])
def test_ctrl_c_while_the_agent_processes_start_is_one_line_and_leaves_nothing(tmp_path, moment):
    """12 agents (heading_consensus); Ctrl-C to the whole process group as soon as the first
    helper process exists, or once every agent process exists (they are importing, resetting)."""
    raw = consensus_raw(n=12, steps=100000, executor="processes")
    p, out = cli(tmp_path, raw)
    want = 1 if moment == "template starting" else 12 + 2  # + the template and its resource tracker
    seen: list[int] = []

    def started() -> bool:
        seen[:] = descendants(p.pid)
        return len(seen) >= want

    wait_for(started, timeout=60)
    os.killpg(p.pid, signal.SIGINT)
    _one_interrupted_line(p)
    assert wait_gone(seen + descendants(p.pid)) == []


@pytest.mark.slow
def test_ctrl_c_from_the_terminal_mid_run(tmp_path):
    p, out = cli(tmp_path, slow_raw())
    wait_for(lambda: chunks(out) >= 2)
    kids = descendants(p.pid)
    os.killpg(p.pid, signal.SIGINT)  # what a terminal's Ctrl-C does: every process of the group
    _one_interrupted_line(p)
    assert wait_gone(kids) == []
    run = load_run(out)
    assert run.summary["status"] == "interrupted" and run.damaged == [] and len(run["k"]) >= 10
