"""Run inside a loopback-only network namespace by test_mission.py (Ray binds beyond loopback):
the mission's first steps on inprocess, processes and ray; prints one JSON line."""

from __future__ import annotations

import json
import sys
import tempfile
from pathlib import Path

from swarm import config
from swarm.runtime import RunLog, Simulation, load_run

STEPS = 70  # associate and align (the heavy part: six renders and SIFT per tick), the first robots forming
KEYS = ("state_robot", "action_robot", "state_camera", "edges", "dropped", "info_phase")


def run(executor: str, folder: Path):
    sc = config.load("mission", [f"sim.executor={executor}", f"sim.steps={STEPS}"])
    s = Simulation(sc, observers=[RunLog(folder, flush_every=50)])
    s.reset()
    s.run()
    return load_run(folder)


def main() -> None:
    tmp = Path(tempfile.mkdtemp())
    runs = {e: run(e, tmp / e) for e in ("inprocess", "processes", "ray")}
    a = runs["inprocess"]
    same = {e: all(a[k].tobytes() == r[k].tobytes() for k in KEYS) for e, r in runs.items()}
    print(json.dumps({"same": same, "steps": int(len(a["k"])), "phases": sorted(set(a["info_phase"][-1, 1:].astype(int).tolist()))}))


if __name__ == "__main__":
    sys.exit(main())
