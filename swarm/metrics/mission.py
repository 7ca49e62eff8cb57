"""Metrics of the mission (scenarios/mission.yaml, agents/multi/mission.py): where the robots
are in the pipeline, and what the network carried.

Phases are the composite's own ``info['phase']`` (index into ``MissionRobot.phases``:
0 associate, 1 align, 2 form); traffic (swarm/metrics/traffic.py) counts every message an
agent's decision sent, at its codec size (what the transports carry), before loss.
"""

from __future__ import annotations

import numpy as np

from swarm.metrics import MetricContext, metric
from swarm.metrics.traffic import sent_traffic

MISSION = "mission_robot"


def _phases(ctx: MetricContext) -> np.ndarray:
    """Phase index of every active mission robot."""
    out, i = [], 0
    for g in ctx.scenario.agents:
        for _ in range(g.count):
            d = ctx.decisions[i] if i < len(ctx.decisions) else None
            if g.behaviour == MISSION and d is not None and "phase" in d.info:
                out.append(float(d.info["phase"]))
            i += 1
    return np.asarray(out)


@metric("mission_phase", unit="", doc="mean phase of the mission robots (0 associate, 1 align, 2 form)")
def mission_phase(ctx: MetricContext) -> float:
    ph = _phases(ctx)
    return float(ph.mean()) if len(ph) else float("nan")


@metric("mission_formed", unit="", doc="share of the mission robots in their last phase (form)")
def mission_formed(ctx: MetricContext) -> float:
    ph = _phases(ctx)
    return float(np.mean(ph == 2)) if len(ph) else float("nan")


def _traffic(ctx: MetricContext) -> tuple[float, float]:
    return sent_traffic(ctx, "traffic")


@metric("msgs_sent", unit="", doc="messages sent per agent since the start (every type, before loss), mean")
def msgs_sent(ctx: MetricContext) -> float:
    return _traffic(ctx)[0]


@metric("kB_sent", unit="kB", doc="bytes (codec size) sent per agent since the start (every type, before loss), mean")
def kB_sent(ctx: MetricContext) -> float:
    return _traffic(ctx)[1] / 1e3
