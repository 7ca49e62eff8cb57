"""Run inside a loopback-only network namespace by test_ray_executor.py (Ray binds beyond loopback).

Prints one JSON line with what the checks found.
"""

from __future__ import annotations

import json
import sys
import tempfile
from pathlib import Path

from swarm_factories import composed_raw, consensus_raw
import faulty_behaviours  # noqa: F401 - registers test_faulty
from swarm import config
from swarm.runtime import AgentFailed, RunLog, Simulation, load_run


def run(raw: dict, executor: str, folder: Path, **sim):
    raw = json.loads(json.dumps(raw))
    raw["sim"].update(executor=executor, **sim)
    s = Simulation(config.validate(raw), observers=[RunLog(folder, flush_every=5)])
    s.reset()
    s.run()
    return load_run(folder)


def main() -> None:
    tmp = Path(tempfile.mkdtemp())
    raw = consensus_raw(n=6, steps=25)
    raw["comms"].update(loss=0.2, latency=1)
    a = run(raw, "inprocess", tmp / "a")
    b = run(raw, "ray", tmp / "b", agents_per_actor=2)
    c = run(raw, "ray", tmp / "c", agents_per_actor=1)
    same = all(a[k].tobytes() == b[k].tobytes() == c[k].tobytes()
               for k in ("state_robot", "action_robot", "edges", "dropped", "info_w"))
    faulty = consensus_raw(n=3, steps=8)
    faulty["agents"][0].update(behaviour="test_faulty", params={"victim": 1, "at": 3, "how": "exit"}, sensors={})
    faulty["metrics"] = []
    faulty["sim"].update(executor="ray", agents_per_actor=1)
    s = Simulation(config.validate(faulty))
    s.reset()
    error = ""
    try:
        s.run()
    except AgentFailed as e:
        error = str(e)
    composed = composed_raw(steps=20)  # a composition (association + a consumer of its labels)
    ca = run(composed, "inprocess", tmp / "ca")
    cb = run(composed, "ray", tmp / "cb", agents_per_actor=2)
    composed_same = all(ca[k].tobytes() == cb[k].tobytes() for k in ("state_robot", "action_robot", "edges"))
    print(json.dumps({"same": same, "steps": int(len(a["k"])), "failure": error, "composed_same": composed_same}))


if __name__ == "__main__":
    sys.exit(main())
