"""Run inside a loopback-only network namespace by test_ray_faults.py (Ray binds beyond loopback).

``actors``, in this process: four agents, one Ray actor each, ``on_agent_failure: continue``; after
three steps the actor of robot_1 is killed (SIGKILL) and that of robot_2 stopped (SIGSTOP), and
robot_3 returns an action of the wrong shape from step 2. ``coordinator``: `swarm run --executor
ray` as a child process, killed (SIGKILL) mid-run. Also checks the address probe against the live cluster.
Prints one JSON line with what it found.
"""

from __future__ import annotations

import json
import os
import signal
import socket
import subprocess
import sys
import tempfile
import time
from pathlib import Path

import yaml

import misbehaving  # noqa: F401 - registers test_misbehaving
from proc_tree import descendants, wait_gone
from swarm_factories import consensus_raw
from swarm import config
from swarm.runtime import RunLog, Simulation, load_run
from swarm.runtime.events import AGENT_FAILED
from swarm.runtime.ray_executor import ClusterUnreachable, check_address

HERE = Path(__file__).resolve().parent


def raw(steps: int, **params) -> dict:
    r = consensus_raw(n=4, steps=steps, executor="ray", on_agent_failure="continue", agent_timeout=3.0, agents_per_actor=1)
    r["agents"][0].update(behaviour="test_misbehaving", sensors={}, params=params)
    r["metrics"] = []
    return r


def part_a(tmp: Path) -> dict:
    import ray

    sim = Simulation(config.validate(raw(10, victim=3, at=2, how="shape")), observers=[RunLog(tmp / "a", flush_every=2)])
    sim.reset()
    ray_procs = descendants(os.getpid())
    pids = [ray.get(a.__ray_call__.remote(lambda self: os.getpid())) for a in sim.executor.actors]
    probe = {"live": "", "silent": ""}
    try:
        check_address(ray.get_runtime_context().gcs_address)
    except ClusterUnreachable as e:
        probe["live"] = str(e)
    with socket.socket() as s:  # accepts connections, answers nothing
        s.bind(("127.0.0.1", 0))
        s.listen()
        try:
            check_address(f"127.0.0.1:{s.getsockname()[1]}", timeout=1.0)
        except ClusterUnreachable as e:
            probe["silent"] = str(e)
    for _ in range(3):
        sim.step()
    os.kill(pids[1], signal.SIGKILL)
    os.kill(pids[2], signal.SIGSTOP)
    status = sim.run(7)  # closes: the actors and the local Ray end
    run = load_run(tmp / "a")
    failed = {e["agent"]: [e["k"], f["error"]] for e in run.events if (f := AGENT_FAILED.fields(e["event"]))}
    x = run["state_robot"]
    moved = [bool((x[-1, i] != x[4, i]).any()) for i in range(4)]
    return {"status": status, "rows": len(run["k"]), "failed": failed, "moved_after_step_3": moved,
            "left": wait_gone(ray_procs + pids, timeout=20), "probe": probe}


RAY_AGENTS = ("ray::DashboardAgent", "ray::RuntimeEnvAgent")


def _cmdline(pid: int) -> str:
    try:
        return Path(f"/proc/{pid}/cmdline").read_bytes().replace(b"\0", b" ").decode().strip()
    except OSError:
        return ""


def part_b(tmp: Path) -> dict:
    f = tmp / "b.yaml"
    r = raw(100000, victim=-1, sleep=0.02)
    r["record"] = {"flush_every": 5}
    f.write_text(yaml.safe_dump(r))
    out = tmp / "b"
    code = "import sys, misbehaving; from swarm.cli import main; sys.exit(main(sys.argv[1:]))"
    p = subprocess.Popen([sys.executable, "-c", code, "run", str(f), "--quiet", "--out", str(out)],
                         stdout=subprocess.DEVNULL, stderr=subprocess.PIPE, text=True)
    deadline = time.monotonic() + 120
    while len(list((out / "chunks").glob("0*.npz")) if (out / "chunks").is_dir() else []) < 2:
        if time.monotonic() > deadline or p.poll() is not None:
            return {"error": "no chunks: " + (p.stderr.read() if p.poll() is not None else "timeout")[-2000:]}
        time.sleep(0.05)
    procs = descendants(p.pid)
    p.kill()
    p.wait(10)
    run = load_run(out)
    left = wait_gone(procs, timeout=15)
    # Ray's two agents wait up to 60 s to report the raylet's death to the (dead) GCS, then exit:
    # Ray's own limit (docs/reliability.md); ended here so that the test leaves nothing behind
    agents = [pid for pid in left if _cmdline(pid).startswith(RAY_AGENTS)]
    for pid in agents:
        os.kill(pid, signal.SIGKILL)
    return {"procs": len(procs), "left": [_cmdline(pid)[:80] for pid in left if pid not in agents],
            "ray_agents_lingering": len(agents), "rows": len(run["k"]), "damaged": run.damaged}


def main() -> None:
    tmp = Path(tempfile.mkdtemp())
    part = {"actors": part_a, "coordinator": part_b}[sys.argv[1]]
    print(json.dumps(part(tmp)))


if __name__ == "__main__":
    sys.exit(main())
