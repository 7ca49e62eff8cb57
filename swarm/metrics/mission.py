"""Metrics of the mission (scenarios/mission.yaml, agents/multi/mission.py): where the robots
are in the pipeline, and what the network carried.

Phases are the composite's own ``info['phase']`` (index into ``MissionRobot.phases``:
0 associate, 1 align, 2 form); traffic counts every message an agent's decision sent, at its
codec size (what the transports carry), before loss.
"""

from __future__ import annotations

import numpy as np

from swarm.metrics import MetricContext, metric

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


def sent_traffic(ctx: MetricContext, key: str, agents: list | None = None, types: tuple = ()) -> tuple[float, float]:
    """(messages, codec bytes) sent since the start, mean per agent that decided this step;
    ``agents`` (per agent, falsy: not counted) and ``types`` (empty: every type) restrict it;
    ``key`` names its running totals in the run's scratch."""
    from comms.messages import encode

    st = ctx.scratch.setdefault(key, {"msgs": 0, "bytes": 0, "n": 1})
    if st.get("k") != ctx.k:
        n = 0
        for i, d in enumerate(ctx.decisions):
            if d is None or (agents is not None and not agents[i]):
                continue
            n += 1
            for m in d.outbox:
                if not types or isinstance(m, types):
                    st["msgs"] += 1
                    st["bytes"] += len(encode(m))
        st["k"], st["n"] = ctx.k, max(n, 1)
    return st["msgs"] / st["n"], st["bytes"] / st["n"]


def _traffic(ctx: MetricContext) -> tuple[float, float]:
    return sent_traffic(ctx, "traffic")


@metric("msgs_sent", unit="", doc="messages sent per agent since the start (every type, before loss), mean")
def msgs_sent(ctx: MetricContext) -> float:
    return _traffic(ctx)[0]


@metric("kB_sent", unit="kB", doc="bytes (codec size) sent per agent since the start (every type, before loss), mean")
def kB_sent(ctx: MetricContext) -> float:
    return _traffic(ctx)[1] / 1e3
