"""Figures of the six-dof camera servoing laws (ibvs, pbvs): the camera path in 3D, the Lyapunov
value, the image trajectories of the target points and the camera twist."""

from __future__ import annotations

from pathlib import Path

import numpy as np

from swarm.runtime.runlog import RunData
from swarm.viz.colours import distinct
from swarm.viz.figures.servo.common import figures_for, first_group, image_tracks, save_as
from swarm.viz.info_units import info_unit
from swarm.viz.plots import goal_pose, params_of, pyplot, unit_label


@figures_for("ibvs", "pbvs")
def six_dof_figure(run: RunData, out: Path, behaviour: str) -> list[Path]:
    plt = pyplot()
    name, off, cnt, cfg, gcfg = first_group(run, behaviour)
    t, s = run["t"], run.states(name)
    col = distinct(9)  # path, V, six twist components, image tracks
    fig = plt.figure(figsize=(12, 7))
    ax3 = fig.add_subplot(2, 2, 1, projection="3d")
    for j in range(cnt):
        ax3.plot(s[:, j, 0], s[:, j, 1], s[:, j, 2], lw=1.2, color=col[0], label="camera path" if j == 0 else None)
        ax3.scatter(*s[0, j, :3], marker="^", color="k", label="start" if j == 0 else None)
    g = goal_pose(gcfg, 0)
    ax3.scatter(g[0], g[1], g[2], marker="*", s=80, color="gold", edgecolor="k", label="goal")
    ax3.set_xlabel("x [m]")
    ax3.set_ylabel("y [m]")
    ax3.set_zlabel("z [m]")
    ax3.legend(fontsize=7)
    ax3.set_title("camera path (^ start, * goal)", fontsize=9)
    axV = fig.add_subplot(2, 2, 2)
    for j in range(cnt):
        axV.semilogy(t, np.maximum(run["info_V"][:, off + j], 1e-16), lw=1, color=col[1])
    axV.set_ylabel(unit_label("Lyapunov V = |e|^2 / 2", info_unit("V", [behaviour])))
    axV.set_xlabel("t [s]")
    axV.grid(alpha=0.3)
    axT = fig.add_subplot(2, 2, 4)
    tw = run["info_twist"][:, off]
    for k, lab in enumerate(("vx [m/s]", "vy [m/s]", "vz [m/s]", "wx [rad/s]", "wy [rad/s]", "wz [rad/s]")):
        axT.plot(t, tw[:, k], lw=1, ls="-" if k < 3 else "--", color=col[2 + k], label=lab)
    axT.legend(fontsize=7, ncol=2)
    axT.set_xlabel("t [s]")
    axT.set_ylabel("camera twist [m/s, rad/s]")
    axT.grid(alpha=0.3)
    axI = fig.add_subplot(2, 2, 3)
    cam = gcfg["sensors"][params_of(gcfg, behaviour).get("camera", "camera")]
    image_tracks(axI, run["info_uv"][:, off], cam, lw=0.7, colour=col[8])
    axI.set_title("image trajectories of the target points (o start, x end)", fontsize=9)
    fig.suptitle(f"{run.meta['name']}: {behaviour} (path, Lyapunov value, image points, twist)")
    return [save_as(fig, out, f"{behaviour}_servo.png")]
