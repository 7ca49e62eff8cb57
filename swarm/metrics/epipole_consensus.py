"""Metrics of the epipole-based attitude consensus (agents/multi/epipole_consensus.py).

They read the behaviours' ``Decision.info`` (the per-neighbour slots ``pair_*`` and ``w_i``) and
compare with ground truth kept by the framework: the true relative heading theta_ij (slides'
sign: theta_j - theta_i clockwise seen from above, i.e. minus the framework's difference) between
the two images each estimate was computed from. Camera headings come from the sensing truths
(``T_world_camera``), stored per step in the run's scratch space so that an estimate made from the
images of step k - 1 is checked against the poses of step k - 1.
"""

from __future__ import annotations

import numpy as np

from agents.multi.epipole_geometry import fold_half_pi, wrap
from comms.graph import CommGraph
from swarm.metrics import MetricContext, metric

_KEEP = 16


def _camera_headings(ctx: MetricContext) -> np.ndarray:
    """Framework yaw of each agent's camera optical axis at this step (NaN without a camera)."""
    out = np.full(len(ctx.truths), np.nan)
    for i, tr in enumerate(ctx.truths):
        for t in tr.values():
            if isinstance(t, dict) and "T_world_camera" in t:
                R = np.asarray(t["T_world_camera"])[:3, :3]
                out[i] = np.arctan2(R[1, 2], R[0, 2])
                break
    return out


def _history(ctx: MetricContext) -> dict[int, np.ndarray]:
    """Camera headings by step (last few steps), updated once per step."""
    hist = ctx.scratch.setdefault("epicons_headings", {})
    if ctx.k not in hist:
        hist[ctx.k] = _camera_headings(ctx)
        for k in [k for k in hist if k < ctx.k - _KEEP]:
            del hist[k]
    return hist


def _pairs(ctx: MetricContext) -> list[tuple[int, int, int, int, float, float]]:
    """(i, j, k_own, k_nbr, w_ij, d_ij) for every link a robot used at this step."""
    rows = []
    for i, d in enumerate(ctx.decisions):
        if d is None or "pair_nbr" not in d.info:
            continue
        info = d.info
        nbr = np.asarray(info["pair_nbr"], float)
        for c in np.flatnonzero(np.isfinite(nbr)):
            rows.append((i, int(nbr[c]), int(info["pair_k_own"][c]), int(info["pair_k"][c]),
                         float(info["pair_w"][c]), float(info["pair_d"][c])))
    return rows


def true_theta_ij(hist: dict[int, np.ndarray], i: int, j: int, k_own: int, k_nbr: int) -> float:
    """theta_ij of the slides between camera i at step k_own and camera j at step k_nbr."""
    if k_own not in hist or k_nbr not in hist:
        return float("nan")
    return float(wrap(-(hist[k_nbr][j] - hist[k_own][i])))


@metric("epipole_estimate_error", unit="deg", doc="largest error of w_ij against the true theta_ij (mod pi for the slides' geodesic)")
def epipole_estimate_error(ctx: MetricContext) -> float:
    hist = _history(ctx)
    mode = "oriented"
    for g in ctx.scenario.agents:
        if g.runs("epipole_consensus"):
            mode = g.params_of("epipole_consensus").get("ambiguity", "oriented")
    worst = 0.0
    for i, j, ko, kn, w, _ in _pairs(ctx):
        th = true_theta_ij(hist, i, j, ko, kn)
        err = fold_half_pi(w - th) if mode == "slides" else wrap(w - th)
        if np.isfinite(err):
            worst = max(worst, abs(float(err)))
    return float(np.degrees(worst))


@metric("epipole_antisymmetry", unit="deg", doc="largest |w_ij + w_ji| over links both robots used on the same images")
def epipole_antisymmetry(ctx: MetricContext) -> float:
    _history(ctx)
    by_pair = {(i, j, ko, kn): w for i, j, ko, kn, w, _ in _pairs(ctx)}
    worst = 0.0
    for (i, j, ko, kn), w in by_pair.items():
        other = by_pair.get((j, i, kn, ko))
        if other is not None:
            worst = max(worst, abs(float(wrap(w + other))))
    return float(np.degrees(worst))


@metric("epipole_sum_w", unit="rad/s", doc="|sum_i w_i| of the law (before the bodies' limits)")
def epipole_sum_w(ctx: MetricContext) -> float:
    return float(abs(sum(d.info["w_i"] for d in ctx.decisions if d is not None and "w_i" in d.info)))


def link_graph(ctx: MetricContext) -> CommGraph:
    """Undirected graph of the links some robot used this step (the 'vision graph')."""
    edges = [(i, j) for i, j, *_ in _pairs(ctx)]
    return CommGraph.from_edges(len(ctx.decisions), np.asarray(edges, dtype=np.int64).reshape(-1, 2))


@metric("epipole_links", unit="", doc="links with a usable F_ij this step (undirected)")
def epipole_links(ctx: MetricContext) -> float:
    return float(len(link_graph(ctx).edges))


@metric("epipole_connectivity", unit="", doc="algebraic connectivity of the graph of usable links")
def epipole_connectivity(ctx: MetricContext) -> float:
    return link_graph(ctx).algebraic_connectivity()
