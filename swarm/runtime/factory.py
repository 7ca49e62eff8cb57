"""Executors by name: the one module that knows all three (executors.py holds the base and
inprocess; processes.py and ray_executor.py build on it and never import each other's factory)."""

from __future__ import annotations

from swarm.runtime.executors import Executor, InProcess


def make_executor(name: str, **options) -> Executor:
    """Executor by name: inprocess, processes, ray (``options`` go to its constructor)."""
    if name == "inprocess":
        return InProcess()
    if name == "processes":
        from swarm.runtime.processes import Processes

        return Processes(**options)
    if name == "ray":
        from swarm.runtime.ray_executor import RayExecutor

        return RayExecutor(**options)
    raise ValueError(f"sim.executor: expected inprocess, processes or ray, got {name!r}")
