"""Run a servo scenario from a pose and read the ground truth (tests and benchmarks)."""

from __future__ import annotations

from dataclasses import dataclass, field

import numpy as np


@dataclass
class ServoRun:
    """Final position error (m), heading error (deg), the sequence of modes, every step's info and
    the true states (n, 3)."""

    pos_err: float
    head_err: float
    modes: list[str]
    infos: list[dict] = field(default_factory=list)
    states: np.ndarray | None = None


def run_servo(name: str, pose: list[float], steps: int | None = None, overrides: tuple[str, ...] = (),
              executor: str = "inprocess") -> ServoRun:
    """Run scenario ``name`` from ``pose`` (world x, y, theta); errors against its goal pose."""
    from agents.servo.modes import MODE_NAMES
    from swarm import config
    from swarm.runtime import Simulation

    ov = [f"agents[0].init.poses=[[{pose[0]}, {pose[1]}, {pose[2]}]]", f"sim.executor={executor}", *overrides]
    if steps is not None:
        ov.append(f"sim.steps={steps}")
    sc = config.load(name, ov)
    sim = Simulation(sc)
    sim.reset()
    modes, infos, states = [], [], []
    try:
        for _ in range(sc.sim.steps):
            r = sim.step()
            d = r.decisions[0]
            infos.append(dict(d.info))
            m = MODE_NAMES[int(d.info["mode"])]
            if not modes or modes[-1] != m:
                modes.append(m)
            states.append(r.world.states[0][0].copy())
    finally:
        sim.close()
    x = states[-1]
    g = np.asarray(sc.agents[0].goal.pose, float)
    dth = np.arctan2(np.sin(x[2] - g[2]), np.cos(x[2] - g[2]))
    return ServoRun(float(np.hypot(*(x[:2] - g[:2]))), float(abs(np.degrees(dth))), modes, infos, np.array(states))
