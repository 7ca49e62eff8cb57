"""Convergence table of the servo_b laws (issue 4, laws 5-7): per law and initial pose, the final
pose error noise-free and with 0.5 px pixel noise, the largest number of target points out of the
image, the time to converge (2 cm / 1 deg) and the switching times.

    python benchmarks/bench_servo_fov.py            # markdown table on stdout
    python benchmarks/bench_servo_fov.py --quick    # fewer cases
"""

from __future__ import annotations

import argparse
import time

import numpy as np

from swarm.config import load
from swarm.runtime.tick import Simulation
from swarm.world.so3 import rpy_to_R


class Keep:
    def __init__(self) -> None:
        self.rows, self.steps = [], []

    def start(self, sim) -> None:
        self.sim = sim

    def record(self, r) -> None:
        self.rows.append((r.world.t, r.world.states[0].copy(), dict(r.metrics)))
        # the law's step (FoV laws) or key image (visual memory), from the typed info of each agent
        self.steps.append((r.world.t, [None if d is None else d.info.get("step", d.info.get("key")) for d in r.decisions]))

    def close(self, status: str) -> None:
        pass


def errors(kind: str, x: np.ndarray, goal: np.ndarray) -> tuple[float, float]:
    if kind == "free_camera":
        R, Rg = x[3:12].reshape(3, 3), rpy_to_R(goal[3:6])
        ang = np.degrees(np.arccos(np.clip((np.trace(Rg.T @ R) - 1) / 2, -1, 1)))
        return float(np.linalg.norm(x[:3] - goal[:3])), float(ang)
    dth = np.arctan2(np.sin(x[2] - goal[2]), np.cos(x[2] - goal[2]))
    return float(np.hypot(*(x[:2] - goal[:2]))), float(abs(np.degrees(dth)))


def case(name: str, overrides: list[str]) -> list[dict]:
    sc = load(name, overrides)
    keep = Keep()
    t0 = time.perf_counter()
    Simulation(sc, observers=[keep]).run()
    wall = time.perf_counter() - t0
    g = sc.agents[0]
    goal = np.asarray(g.goal.path[-1] if g.goal.path else g.goal.pose, float)
    kind = g.body["kind"]
    out = []
    fov = max(r[2].get("fov_violations", 0.0) for r in keep.rows) if "fov_violations" in sc.metrics else float("nan")
    for j in range(g.count):
        errs = [errors(kind, r[1][j], goal) for r in keep.rows]
        ok = [p < 0.02 and a < 1.0 for p, a in errs]
        t_conv = next((keep.rows[i][0] for i in range(len(ok)) if all(ok[i:])), float("nan"))
        i = j  # the first group's agents come first
        mark = "k" if name == "visual_memory_nav" else "s"
        sw, last = [], None
        for t, vals in keep.steps:
            v = vals[i]
            if v is not None and v != last:
                if last is not None:
                    sw.append(f"{mark}{int(v)}@{t:.1f}")
                last = v
        init = g.init.poses[j]
        out.append({"law": name, "init": "(" + ", ".join(f"{v:g}" for v in init) + ")", "pos": errs[-1][0],
                    "ang": errs[-1][1], "fov": fov, "t_conv": t_conv, "switch": " ".join(sw), "wall": wall})
    return out


CASES = {
    "servo_fov_3step": [[]],
    "servo_fov_5step": [[]],
    "visual_memory_nav": [[]],
    "ibvs": [[], ["agents[0].init.poses=[[0.1, -0.4, 1.05, -1.5708, 1.4, 0.0]]"],
             ["agents[0].init.poses=[[-0.05, -0.3, 1.0, -1.5708, 2.8, 0.05]]"]],
    "pbvs": [[], ["agents[0].init.poses=[[0.1, -0.4, 1.05, -1.5708, 1.4, 0.0]]"],
             ["agents[0].init.poses=[[-0.05, -0.3, 1.0, -1.5708, 2.8, 0.05]]"]],
}


def main() -> None:
    ap = argparse.ArgumentParser()
    ap.add_argument("--quick", action="store_true")
    args = ap.parse_args()
    print("| law | initial pose | final pos err noise-free | final ang err noise-free [deg] | max points out of image | t converge [s] | switches (step/key @ t s) | final pos err 0.5 px | final ang err 0.5 px [deg] | max out, 0.5 px |")
    print("|---|---|---|---|---|---|---|---|---|---|")
    for name, variants in CASES.items():
        for ov in (variants[:1] if args.quick else variants):
            clean = case(name, ov)
            noisy = case(name, ov + ["agents[0].sensors.camera.noise_px=0.5"])
            for c, n in zip(clean, noisy):
                print(f"| {name} | {c['init']} | {c['pos'] * 100:.2f} cm | {c['ang']:.2f} | {c['fov']:.0f} | {c['t_conv']:.1f} | "
                      f"{c['switch']} | {n['pos'] * 100:.2f} cm | {n['ang']:.2f} | {n['fov']:.0f} |", flush=True)


if __name__ == "__main__":
    main()
