"""Helpers for the flying-camera formation tests: a small scenario dict and a run that keeps the
camera's info and the final world."""

from __future__ import annotations

import copy
from typing import Any

import numpy as np
from hypothesis import HealthCheck, settings

from swarm import config
from swarm.runtime.tick import Simulation

PROPERTY = settings(max_examples=25, deadline=None, derandomize=True, suppress_health_check=[HealthCheck.too_slow])

SHAPES: dict[str, list[list[float]]] = {
    "square": [[0.6, 0.6, 0.0], [-0.6, 0.6, 1.5708], [-0.6, -0.6, 3.1416], [0.6, -0.6, -1.5708]],
    "line": [[-0.9, 0.0, 1.5708], [-0.3, 0.0, 1.5708], [0.3, 0.0, 1.5708], [0.9, 0.0, 1.5708]],
    "vee": [[0.0, 0.6, 0.0], [-0.4, 0.2, 0.5], [0.4, 0.2, -0.5], [-0.8, -0.2, 1.0], [0.8, -0.2, -1.0]],
    "hexagon": [[0.8, 0.0, 1.5708], [0.4, 0.69, 3.1416], [-0.4, 0.69, 3.1416],
                [-0.8, 0.0, -1.5708], [-0.4, -0.69, 0.0], [0.4, -0.69, 0.0]],
}


def grid(n: int, spacing: float = 0.5) -> list[list[float]]:
    """n robots on a grid (headings alternate): formations of any size."""
    side = int(np.ceil(np.sqrt(n)))
    return [[spacing * (j % side - (side - 1) / 2), spacing * (j // side - (side - 1) / 2), 0.7 * (j % 3 - 1)] for j in range(n)]


def raw(formation: list[list[float]], steps: int = 200, seed: int = 1, cam_init=(0.2, -0.1, 0.3),
        robot_init: dict | None = None, noise_px: float = 0.0, params: dict | None = None,
        comms: dict | None = None, cam_height: float = 3.5, motion: dict | None = None, **sensor: Any) -> dict:
    """A scenario dict; ``motion`` (scripted_flight params) composes the law with a scripted
    flight of the camera (behaviour: [flying_camera_formation, scripted_flight])."""
    n = len(formation)
    behaviour: Any = "flying_camera_formation"
    if motion is not None:
        behaviour = ["flying_camera_formation", "scripted_flight"]
        params = {"flying_camera_formation": params or {}, "scripted_flight": motion}
    return {
        "name": "tiny_flycam", "seed": seed, "sim": {"dt": 0.1, "steps": steps},
        "comms": comms or {"range": 5.0},
        "agents": [
            {"group": "camera", "count": 1, "behaviour": behaviour,
             "body": {"kind": "flying_camera"},
             "sensors": {"camera": {"kind": "formation_markers", "group": "robot", "mount": {"look": "down"},
                                    "noise_px": noise_px, "goal_formation": copy.deepcopy(formation), **sensor}},
             "params": params or {}, "init": {"poses": [[cam_init[0], cam_init[1], cam_height, cam_init[2]]]},
             "goal": {"pose": [0.0, 0.0, cam_height, 0.0]}},
            {"group": "robot", "count": n, "behaviour": "formation_robot", "body": {"kind": "unicycle", "v_max": 0.5},
             "init": robot_init or {"random": {"low": [-1.1, -0.9, -3.14], "high": [1.1, 0.9, 3.14], "min_separation": 0.3}}},
        ],
        "metrics": ["formation_shape_error", "formation_orientation_error", "formation_scale"],
    }


def run(r: dict, executor: str | None = None) -> dict[str, Any]:
    """Run the scenario; returns the camera's info per step, the events, each robot's
    ``info["waiting"]`` per step (agent id -> 0/1), metrics and states."""
    if executor:
        r = {**r, "sim": {**r["sim"], "executor": executor}}
    sim = Simulation(config.validate(r))
    sim.reset()
    out: dict[str, Any] = {"info": [], "events": [], "waiting": [], "metrics": [], "cam": [], "robots": []}
    try:
        for _ in range(r["sim"]["steps"]):
            s = sim.step()
            out["info"].append(law_info(s.decisions[0].info))
            out["events"].extend(s.events)
            out["waiting"].append({a: d.info["waiting"] for a, d in zip(sim.ids, s.decisions)
                                   if d is not None and "waiting" in d.info})
            out["metrics"].append(s.metrics)
            out["cam"].append(s.world.states[0][0].copy())
            out["robots"].append(s.world.states[1].copy())
    finally:
        sim.close()
    out["final"] = out["metrics"][-1]
    return out


def waiting_switches(out: dict[str, Any]) -> tuple[list[str], list[str]]:
    """(robots that stopped to wait, robots that moved again), once per switch of their
    ``info["waiting"]`` (a robot starts not waiting)."""
    stops, resumes, was = [], [], {}
    for step in out["waiting"]:
        for a, w in step.items():
            if w != was.get(a, 0.0):
                (stops if w else resumes).append(a)
            was[a] = w
    return stops, resumes


def law_info(info: dict[str, Any]) -> dict[str, Any]:
    """The formation law's own info, alone or as the first layer of a composition."""
    prefix = "flying_camera_formation."
    if not any(k.startswith(prefix) for k in info):
        return info
    return {k[len(prefix):]: v for k, v in info.items() if k.startswith(prefix)}


def moved(formation: list[list[float]], dx: float, dy: float, dth: float) -> list[list[float]]:
    """The formation after a rigid motion (rotation dth about the origin, then (dx, dy))."""
    c, s = np.cos(dth), np.sin(dth)
    return [[float(c * x - s * y + dx), float(s * x + c * y + dy), float(th + dth)] for x, y, th in formation]
