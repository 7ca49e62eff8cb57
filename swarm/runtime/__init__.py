"""Runtime: the tick loop, executors (inprocess, processes, ray) and run logs.

The names below are imported on first use, so that importing one submodule (a worker's, the
transport floors') does not import the whole runtime.
"""

from __future__ import annotations

_HOMES = {
    "Executor": "executors", "InProcess": "executors", "make_executor": "factory",
    "RunLog": "runlog", "load_run": "runlog",
    "AgentFailed": "tick", "Simulation": "tick", "StepResult": "tick",
}

__all__ = sorted(_HOMES)


def __getattr__(name: str):
    if name not in _HOMES:
        raise AttributeError(f"module 'swarm.runtime' has no attribute {name!r}")
    from importlib import import_module

    return getattr(import_module(f"swarm.runtime.{_HOMES[name]}"), name)
