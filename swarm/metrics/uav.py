"""Metrics of the UAV homography tracking (seed 001, sec. V), from ground truth.

The desired trajectory is the scenario's ``goal.path`` of the ``uav_adaptive`` group: one period
(``params.period``) of the desired path, interpolated by the same truncated Fourier series the
behaviour fits to its desired images (exact for a circle); ``goal.reference`` is F*.
True depth parameters: b = d* (height of F* above the target plane), rho = 1 / b.
"""

from __future__ import annotations

from typing import Any

import msgspec
import numpy as np

from agents.servo.uav_adaptive import UavAdaptiveTracking
from agents.servo.uav_homography_errors import DesiredErrorModel
from swarm.metrics import MetricContext, metric

BEHAVIOUR = "uav_adaptive"


class UavReference:
    """Desired world positions over time and the true b, rho of one uav_adaptive group (its
    ``period`` and ``harmonics`` as the behaviour reads them, defaults included)."""

    def __init__(self, group: Any, landmark_points: np.ndarray) -> None:
        path = np.asarray(group.goal.path, float)
        params = msgspec.convert(group.params, UavAdaptiveTracking.Params)
        self.period = float(params.period)
        self.model = DesiredErrorModel(path[:, :3], self.period, params.harmonics)
        self.reference = np.asarray(group.goal.reference, float)[:3]
        self.b = float(self.reference[2] - np.mean(np.asarray(landmark_points)[:, 2]))
        self.rho = 1.0 / self.b

    def position(self, t: float) -> np.ndarray:
        return self.model.derivatives(t)[0]


def uav_groups(scenario: Any) -> list[tuple[int, Any]]:
    """(agent offset, group) of every group running uav_adaptive."""
    out, offset = [], 0
    for g in scenario.agents:
        if g.runs(BEHAVIOUR):
            out.append((offset, g))
        offset += g.count
    return out


def _refs(ctx: MetricContext) -> list[tuple[int, int, UavReference]]:
    if "uav_refs" not in ctx.scratch:
        ctx.scratch["uav_refs"] = [(off, g.count, UavReference(g, ctx.world.landmarks.points))
                                   for off, g in uav_groups(ctx.scenario)]
    return ctx.scratch["uav_refs"]


def _positions(ctx: MetricContext) -> np.ndarray:
    return ctx.world.positions()


@metric("uav_tracking_error", unit="m", doc="mean distance of the UAVs to their desired position xi_d(t)")
def uav_tracking_error(ctx: MetricContext) -> float:
    pos = _positions(ctx)
    errs = [np.linalg.norm(pos[off + j] - ref.position(ctx.world.t)) for off, n, ref in _refs(ctx) for j in range(n)]
    return float(np.mean(errs)) if errs else float("nan")


def _estimate_error(ctx: MetricContext, key: str, attr: str) -> float:
    errs = []
    for off, n, ref in _refs(ctx):
        for j in range(n):
            d = ctx.decisions[off + j]
            if d is not None and key in d.info:
                true = getattr(ref, attr)
                errs.append(abs(float(d.info[key]) - true) / true)
    return float(np.mean(errs)) if errs else float("nan")


@metric("uav_rho_rel_error", unit="", doc="|rho_hat - rho| / rho (rho = 1 / d*)")
def uav_rho_rel_error(ctx: MetricContext) -> float:
    return _estimate_error(ctx, "rho_hat", "rho")


@metric("uav_b_rel_error", unit="", doc="|b_hat - b| / b (b = d*)")
def uav_b_rel_error(ctx: MetricContext) -> float:
    return _estimate_error(ctx, "b_hat", "b")
