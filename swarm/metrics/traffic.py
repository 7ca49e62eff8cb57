"""Message counts of a run for the metrics: what the agents' decisions sent, at codec size."""

from __future__ import annotations

from swarm.metrics import MetricContext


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
