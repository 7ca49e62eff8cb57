"""Flying-camera formation (issue 9): convergence tables over formation size, camera motion,
pixel noise, feedforward, message loss and the rendered-image path.

    python benchmarks/bench_formation.py            # every table (a few minutes)
    python benchmarks/bench_formation.py --quick    # one seed per cell

Each cell runs the `flying_camera_formation` scenario with overrides and reports, over seeds, the
final shape error after optimal rigid alignment (% of the formation's rms radius), the worst
final relative-orientation error (deg), the time the shape error falls below 2 % for good, and
the fraction of robot-steps spent waiting for a command.
"""

from __future__ import annotations

import argparse
import time

import numpy as np
import yaml

from swarm import config
from swarm.runtime.tick import Simulation

HEX = [[0.8, 0.0, 1.5708], [0.4, 0.69, 3.1416], [-0.4, 0.69, 3.1416], [-0.8, 0.0, -1.5708], [-0.4, -0.69, 0.0], [0.4, -0.69, 0.0]]


def ring(n: int, r: float = 0.8) -> list[list[float]]:
    a = 2 * np.pi * np.arange(n) / n
    return [[float(r * np.cos(t)), float(r * np.sin(t)), float(t + np.pi / 2)] for t in a]


def grid(n: int, spacing: float = 0.5) -> list[list[float]]:
    side = int(np.ceil(np.sqrt(n)))
    return [[spacing * (j % side - (side - 1) / 2), spacing * (j // side - (side - 1) / 2), 0.7 * (j % 3 - 1)] for j in range(n)]


# the law composed with a scripted flight of the camera (agents/multi/scripted_flight.py)
MOVING = ("agents[0].behaviour=[flying_camera_formation,scripted_flight]", "agents[0].params={}")
DRIFT_YAW = (*MOVING, "agents[0].params.scripted_flight.velocity=[0.2,0.1,0.0]", "agents[0].params.scripted_flight.period=12",
             "agents[0].params.scripted_flight.yaw_rate=0.35")


def run_cell(formation: list[list[float]], seed: int, steps: int = 400, extra: tuple[str, ...] = ()) -> dict[str, float]:
    over = [f"seed={seed}", f"sim.steps={steps}", f"agents[1].count={len(formation)}",
            f"agents[0].sensors.camera.goal_formation={yaml.safe_dump(formation, default_flow_style=True).strip()}", *extra]
    sim = Simulation(config.load("flying_camera_formation", over))
    sim.reset()
    shape, waiting, t0 = [], 0, time.perf_counter()
    try:
        for _ in range(steps):
            r = sim.step()
            shape.append(r.metrics["formation_shape_error"])
            waiting += sum(1 for d in r.decisions[1:] if d is not None and d.info.get("waiting", 0) > 0)
        final = r.metrics
    finally:
        sim.close()
    shape = np.asarray(shape)
    above = np.flatnonzero(shape >= 2.0)
    t2 = (above[-1] + 1) * sim.scenario.sim.dt if len(above) else 0.0
    if len(above) and above[-1] == steps - 1:
        t2 = np.inf
    return {"shape": final["formation_shape_error"], "orient": final["formation_orientation_error"], "t2": t2,
            "wait": waiting / (steps * len(formation)), "sec_per_step": (time.perf_counter() - t0) / steps}


def table(title: str, rows: list[tuple[str, list[list[float]], tuple[str, ...]]], seeds: list[int], steps: int = 400) -> None:
    print(f"\n### {title}\n")
    print("| case | shape err % (mean / max) | orient err deg (mean / max) | t < 2 % [s] (max) | waiting | s/step |")
    print("|---|---|---|---|---|---|")
    for name, form, extra in rows:
        cells = [run_cell(form, s, steps, extra) for s in seeds]
        sh = [c["shape"] for c in cells]
        orr = [c["orient"] for c in cells]
        print(f"| {name} | {np.mean(sh):.2f} / {np.max(sh):.2f} | {np.mean(orr):.2f} / {np.max(orr):.2f} | "
              f"{max(c['t2'] for c in cells):.1f} | {np.mean([c['wait'] for c in cells]):.3f} | {np.mean([c['sec_per_step'] for c in cells]):.4f} |", flush=True)


def main() -> None:
    ap = argparse.ArgumentParser()
    ap.add_argument("--quick", action="store_true")
    args = ap.parse_args()
    seeds = [0] if args.quick else [0, 1, 2]
    table("Formation size (static camera, noise-free, hexagon / rings / grid)", [
        ("4 robots, ring", ring(4), ()), ("6 robots, hexagon", HEX, ()),
        ("8 robots, ring r=1.0", ring(8, 1.0), ()), ("12 robots, grid 0.5 m", grid(12), ()),
    ], seeds)
    table("Camera motion (6 robots, hexagon, noise-free; the law never reads the motion)", [
        ("static", HEX, ()),
        ("drift 0.2 m/s, period 12 s", HEX, (*MOVING, "agents[0].params.scripted_flight.velocity=[0.2,0.1,0.0]", "agents[0].params.scripted_flight.period=12")),
        ("yaw 0.35 rad/s", HEX, (*MOVING, "agents[0].params.scripted_flight.yaw_rate=0.35")),
        ("drift + yaw", HEX, DRIFT_YAW),
        ("climb 0.0125 m/s, 3.5 -> 4.0 m (s != 1)", HEX, (*MOVING, "agents[0].params.scripted_flight.velocity=[0.0,0.0,0.0125]", "agents[0].params.scripted_flight.period=0")),
    ], seeds, steps=400)
    table("Pixel noise (6 robots, hexagon, static camera)", [
        ("0 px, eps_rho 0.0015", HEX, ()),
        ("0.5 px, eps_rho 0.003", HEX, ("agents[0].sensors.camera.noise_px=0.5", "agents[0].params.eps_rho=0.003")),
        ("1 px, eps_rho 0.003", HEX, ("agents[0].sensors.camera.noise_px=1.0", "agents[0].params.eps_rho=0.003")),
        ("1 px, eps_rho 0.005", HEX, ("agents[0].sensors.camera.noise_px=1.0", "agents[0].params.eps_rho=0.005")),
    ], seeds)
    table("Feedforward, message loss, origin of the scale removal (6 robots, hexagon)", [
        ("feedforward off", HEX, ()),
        ("feedforward on", HEX, ("agents[0].params.feedforward=true",)),
        ("feedforward on, drift + yaw", HEX, (*DRIFT_YAW, "agents[0].params.flying_camera_formation.feedforward=true")),
        ("loss 0.3", HEX, ("comms.loss=0.3",)),
        ("scale removed about the principal point", HEX, ("agents[0].params.scale_origin=principal_point",)),
        ("  ... with drift + yaw", HEX, (*DRIFT_YAW, "agents[0].params.flying_camera_formation.scale_origin=principal_point")),
    ], seeds)
    table("Rendered image, colour detection (6 robots, hexagon, 320x240, f=250)", [
        ("points 320x240", HEX, ("agents[0].sensors.camera.fx=250", "agents[0].sensors.camera.fy=250", "agents[0].sensors.camera.u0=160",
                                 "agents[0].sensors.camera.v0=120", "agents[0].sensors.camera.width=320", "agents[0].sensors.camera.height=240")),
        ("rendered 320x240", HEX, ("agents[0].sensors.camera.render=true", "agents[0].params.detect=image",
                                   "agents[0].sensors.camera.fx=250", "agents[0].sensors.camera.fy=250", "agents[0].sensors.camera.u0=160",
                                   "agents[0].sensors.camera.v0=120", "agents[0].sensors.camera.width=320", "agents[0].sensors.camera.height=240")),
    ], seeds[:1], steps=300)


if __name__ == "__main__":
    main()
