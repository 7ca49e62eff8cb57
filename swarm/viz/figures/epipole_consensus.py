"""Figures of the epipole-based attitude consensus (``swarm plot`` of a run using it).

* ``epicons_headings.png``: every robot's heading (about the final mean) and the spread (log scale);
* ``epicons_pairs.png``: d_ij and w_ij of every used link over time, and the error of w_ij against
  the true theta_ij (slides' sign) of the images it was computed from;
* ``epicons_epipoles.png``: e_ij against e_ji (pixels from the principal point, scaled to beta),
  coloured by |d_ij|: the slides' property sign(e_ij) = sign(e_ji) => |d_ij| < pi/2 shows as the
  first and third quadrants holding only |d_ij| < 90 deg.
"""

from __future__ import annotations

from pathlib import Path

import numpy as np

from agents.multi.epipole_geometry import wrap
from swarm.metrics.core import circular_spread
from swarm.runtime.runlog import RunData
from swarm.viz.plots import agent_colours, figure_for, legend_outside, params_of, pyplot, run_config, runs, save


def _planar_group(run: RunData) -> tuple[str, int]:
    for g in run.meta["groups"]:
        if g["body"] in ("unicycle", "diffdrive"):
            return g["name"], g["offset"]
    g = run.meta["groups"][0]
    return g["name"], g["offset"]


def _focal(run: RunData) -> float:
    """beta of the run (or the camera's fx when calibrated), to scale the epipoles."""
    for g in run_config(run)["agents"]:
        if runs(g, "epipole_consensus"):
            p = params_of(g, "epipole_consensus")
            beta = p.get("beta")
            cam = g["sensors"].get(p.get("camera", "camera"), {})
            return float(beta if beta else cam.get("fx", 500.0))
    return 500.0


def true_pair_error(run: RunData) -> tuple[np.ndarray, np.ndarray]:
    """(t, error in deg) of every logged w_ij against the true theta_ij of its images."""
    name, off = _planar_group(run)
    th = run.states(name)[:, :, 2]
    row_of = {int(k): r for r, k in enumerate(run["k"])}
    t_out, e_out = [], []
    nbr, w = run["info_pair_nbr"], run["info_pair_w"]
    kn, ko = run["info_pair_k"], run["info_pair_k_own"]
    for r in range(len(run["k"])):
        ii, cc = np.nonzero(np.isfinite(nbr[r]))
        for i, c in zip(ii, cc):
            a, b = row_of.get(int(ko[r, i, c]) - 1), row_of.get(int(kn[r, i, c]) - 1)  # pre-step state
            j = int(nbr[r, i, c]) - off
            if a is None or b is None or not 0 <= j < th.shape[1]:
                continue
            truth = wrap(-(th[b, j] - th[a, i - off]))
            t_out.append(run["t"][r])
            e_out.append(np.degrees(abs(wrap(w[r, i, c] - truth))))
    return np.asarray(t_out), np.asarray(e_out)


@figure_for("epipole_consensus")
def epicons_figures(run: RunData, out: Path) -> list[Path]:
    if "info_pair_w" not in run.arrays:
        return []
    plt = pyplot()
    name, off = _planar_group(run)
    t = run["t"]
    th = run.states(name)[:, :, 2]
    colour = agent_colours(run)
    ids = run.meta["ids"]
    paths = []

    fig, (a1, a2) = plt.subplots(2, 1, figsize=(7, 5.5), sharex=True)
    final = np.arctan2(np.sin(th[-1]).mean(), np.cos(th[-1]).mean())
    for j in range(th.shape[1]):
        a1.plot(t, np.degrees(wrap(th[:, j] - final)), lw=0.9, color=colour[ids[off + j]], label=ids[off + j])
    a1.set_ylabel("heading - final mean [deg]")
    a1.grid(alpha=0.3)
    legend_outside(a1)
    spread = np.array([np.degrees(circular_spread(row)) for row in th])
    a2.semilogy(t, np.maximum(spread, 1e-6), color="k")
    a2.axhline(1.0, color="r", ls="--", lw=0.8, label="1 deg")
    a2.set_ylabel("heading spread [deg]")
    a2.set_xlabel("t [s]")
    a2.legend()
    a2.grid(alpha=0.3, which="both")
    a1.set_title(f"{run.meta['name']}: epipole-based attitude consensus")
    paths.append(save(fig, out / "epicons_headings.png"))

    nbr, d, w = run["info_pair_nbr"], run["info_pair_d"], run["info_pair_w"]
    fig, axes = plt.subplots(3, 1, figsize=(7, 7.5), sharex=True)
    n, slots = nbr.shape[1], nbr.shape[2]
    for i in range(n):
        named = False
        for c in range(slots):
            if np.isfinite(nbr[:, i, c]).any():
                label = None if named else ids[i]
                axes[0].plot(t, np.degrees(d[:, i, c]), lw=0.5, color=colour[ids[i]], label=label)
                axes[1].plot(t, np.degrees(w[:, i, c]), lw=0.5, color=colour[ids[i]], label=label)
                named = True
    axes[0].set_ylabel("d_ij [deg]")
    axes[1].set_ylabel("w_ij [deg]")
    te, err = true_pair_error(run)
    if len(te):
        axes[2].semilogy(te, np.maximum(err, 1e-9), ".", ms=1.5, color="k")
    axes[2].set_ylabel("|w_ij - theta_ij| [deg]")
    axes[2].set_xlabel("t [s]")
    for a in axes:
        a.grid(alpha=0.3)
    legend_outside(axes[0])
    axes[0].set_title(f"{run.meta['name']}: per-link quantities (robot i's colour, one line per neighbour slot)")
    paths.append(save(fig, out / "epicons_pairs.png"))

    scale = _focal(run)
    eij, eji = run["info_pair_e_ij"].ravel(), run["info_pair_e_ji"].ravel()
    dd = np.abs(d.ravel())
    ok = np.isfinite(eij) & np.isfinite(eji) & np.isfinite(dd)
    fig, ax = plt.subplots(figsize=(5.5, 5))
    sc = ax.scatter(np.degrees(np.arctan(eij[ok] / scale)), np.degrees(np.arctan(eji[ok] / scale)), c=np.degrees(dd[ok]), s=3, cmap="viridis",
                    vmin=0, vmax=180)
    fig.colorbar(sc, ax=ax, label="|d_ij| [deg]")
    ax.axhline(0, color="k", lw=0.5)
    ax.axvline(0, color="k", lw=0.5)
    ax.set_xlabel(f"epipole of j in i's image: arctan(e_ij / {scale:g} px) [deg]")
    ax.set_ylabel(f"epipole of i in j's image: arctan(e_ji / {scale:g} px) [deg]")
    ax.set_title(f"{run.meta['name']}: epipoles of each link (same sign => |d_ij| < 90 deg)")
    paths.append(save(fig, out / "epicons_epipoles.png"))
    return paths
