"""Convergence table of the ground-robot servo laws (epipolar, homography, epipoles + homography,
1D trifocal tensor): final position and heading errors from several initial poses, noise-free,
with 0.5 px Gaussian pixel noise on the synthetic features, and with features extracted by SIFT
from rendered images (agents.vision.features on CameraReading.image, render: true).

For the trifocal law (bearing sensor) the 0.5 px condition is 0.5 px of a 1024 px panorama, i.e.
0.5 * 2 pi / 1024 = 0.0031 rad of bearing noise; its rendered+SIFT condition renders 1024 x 192 px
panoramas (swarm.sensing.render.render_panorama, cylindrical) of the scenario's textured walls and
matches SIFT features across the initial, current and target views (agents/servo/_omni_features.py).

    python benchmarks/bench_servo_laws.py               # full table (several minutes)
    python benchmarks/bench_servo_laws.py --quick       # one pose per law
"""

from __future__ import annotations

import argparse
import math
import sys
import time
from pathlib import Path

sys.path.insert(0, str(Path(__file__).resolve().parents[1] / "tests" / "agents" / "servo"))

from servo_run import run_servo  # noqa: E402

SING = math.atan2(-1.0, 4.0)
POSES = {
    "servo_epipolar": {"A": [-4, 1.5, -0.2], "B": [-5, -1, 0.3], "C": [-3, 2, 0.0], "D_sing": [-4, 1, SING], "E": [-4, 0.4, 0.2]},
    "servo_homography": {"A": [-4, 1.5, -0.2], "B": [-5, -1, 0.3], "D_sing": [-4, 1, SING], "E": [-4, 0.4, 0.2]},
    "servo_epipole_homography": {"A": [-4, 1.5, -0.2], "B": [-5, -1, 0.3], "C": [-3, 2, 0.0], "D_sing": [-4, 1, SING], "E": [-4, 0.4, 0.2]},
    "servo_trifocal": {"A": [-4, 1.5, -0.2], "B": [-5, -1, 0.3], "C": [-3, 2, 0.0], "D_sing": [-4, 1, SING], "E": [-4, 0.4, 0.2]},
}
STEPS = {"servo_epipolar": 400, "servo_homography": 400, "servo_epipole_homography": 420, "servo_trifocal": 420}


def conditions(law: str) -> dict[str, tuple[str, ...]]:
    if law == "servo_trifocal":
        return {"noise-free": (), "0.5 px": ("agents[0].sensors.bearing.noise=0.0031",),
                "rendered+SIFT": ("agents[0].sensors.bearing.render=true", "agents[0].params.features=image",
                                  "agents[0].sensors.bearing.image_noise=2.0")}
    return {
        "noise-free": (),
        "0.5 px": ("agents[0].sensors.camera.noise_px=0.5",),
        "rendered+SIFT": ("agents[0].sensors.camera.render=true", "agents[0].params.features=image",
                          "agents[0].sensors.camera.image_noise=2.0"),
    }


def main() -> None:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--quick", action="store_true", help="one pose per law")
    ap.add_argument("--laws", nargs="*", default=list(POSES))
    ap.add_argument("--rendered-poses", default="A,B", help="poses also run with rendered images")
    ap.add_argument("--seeds", type=int, default=1, help="noise seeds per noisy cell (worst is reported)")
    args = ap.parse_args()
    rendered = set(args.rendered_poses.split(","))
    print("| law | pose (x, y, theta) | condition | final position error [cm] | final heading error [deg] | modes | wall [s] |")
    print("|---|---|---|---|---|---|---|")
    for law in args.laws:
        poses = dict(list(POSES[law].items())[:1]) if args.quick else POSES[law]
        for key, pose in poses.items():
            for cond, ov in conditions(law).items():
                if cond == "rendered+SIFT" and key not in rendered:
                    continue
                seeds = [0] if cond == "noise-free" else range(args.seeds)
                worst, t0 = None, time.perf_counter()
                for s in seeds:
                    try:
                        r = run_servo(law, pose, steps=STEPS[law], overrides=ov + (f"seed={s}",))
                        res = (r.pos_err * 100, r.head_err, "-".join(r.modes))
                    except Exception as e:  # noqa: BLE001 - reported in the table
                        res = (float("nan"), float("nan"), f"failed: {str(e).splitlines()[-1][:60]}")
                    if worst is None or not (res[0] <= worst[0]):
                        worst = res
                dt = time.perf_counter() - t0
                p = f"{key} ({pose[0]:g}, {pose[1]:g}, {math.degrees(pose[2]):.1f} deg)"
                print(f"| {law} | {p} | {cond} | {worst[0]:.3f} | {worst[1]:.3f} | {worst[2]} | {dt:.1f} |", flush=True)


if __name__ == "__main__":
    main()
