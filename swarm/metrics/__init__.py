"""Metrics: per-step figures of a run, computed by the framework from ground truth.

A metric is a function of a :class:`MetricContext` returning a float, registered with
``@metric(name, unit=..., doc=...)`` in any module of this package (modules are discovered).
A scenario lists the metrics it wants; the run log stores each one per recorded step and the
summary reports its final, mean and max values.
"""

from __future__ import annotations

import importlib
import pkgutil
from dataclasses import dataclass
from typing import Any, Callable

import numpy as np


@dataclass
class MetricContext:
    """What a metric may read: the world after the step, the graph and link report of the step,
    the decisions, the truths kept by sensing, the scenario, and a per-run scratch dict."""

    k: int
    world: Any
    graph: Any
    decisions: list[Any]
    truths: list[dict[str, Any]]
    scenario: Any
    links: Any
    scratch: dict[str, Any]
    active: np.ndarray

    def infos(self, layer: str) -> list[dict[str, Any] | None]:
        """Per agent, the ``Decision.info`` of behaviour ``layer`` (None for an agent that does
        not run it or has no decision): the info itself for an agent that runs it alone, its
        ``<layer>.`` keys (unprefixed) when it runs it as a layer of a composition."""
        out: list[dict[str, Any] | None] = []
        for g in self.scenario.agents:
            alone, runs = g.behaviour == layer, g.runs(layer)
            for _ in range(g.count):
                d = self.decisions[len(out)] if len(out) < len(self.decisions) else None
                if d is None or not runs:
                    out.append(None)
                elif alone:
                    out.append(d.info)
                else:
                    prefix = layer + "."
                    out.append({k[len(prefix):]: v for k, v in d.info.items() if k.startswith(prefix)})
        return out


@dataclass(frozen=True)
class Metric:
    name: str
    fn: Callable[[MetricContext], float]
    unit: str = ""
    doc: str = ""


METRICS: dict[str, Metric] = {}


def metric(name: str, unit: str = "", doc: str = "") -> Callable:
    def deco(fn: Callable[[MetricContext], float]) -> Callable[[MetricContext], float]:
        if name in METRICS and METRICS[name].fn.__module__ != fn.__module__:
            raise TypeError(f"metric {name!r} defined twice")
        METRICS[name] = Metric(name, fn, unit, doc or ((fn.__doc__ or "").strip().splitlines() or [""])[0])
        return fn

    return deco


for _info in pkgutil.iter_modules(__path__, prefix=__name__ + "."):
    importlib.import_module(_info.name)
