"""Discovery from the folders: behaviours in ``agents``, metrics in ``swarm.metrics``, scenario
files in ``scenarios``. There is no hand-kept list; tests check that everything was found."""

from __future__ import annotations

import importlib
import importlib.resources
import inspect
import pkgutil
from functools import lru_cache
from pathlib import Path
from typing import Any

from agents.base import AgentSpec, Behaviour
from agents.compose import Composite, Stack, load_layer_class
from agents.spec import LayerRef


def _walk(package: str) -> list[str]:
    pkg = importlib.import_module(package)
    names = [package]
    for info in pkgutil.walk_packages(pkg.__path__, prefix=package + ".", onerror=lambda n: IMPORT_ERRORS.setdefault(n, "cannot import package")):
        names.append(info.name)
    return names


IMPORT_ERRORS: dict[str, str] = {}


@lru_cache(maxsize=1)
def behaviours() -> dict[str, type[Behaviour]]:
    """Every Behaviour subclass with a ``name`` defined in a module under ``agents``.

    A module that fails to import is recorded in ``IMPORT_ERRORS`` (a test asserts it is empty)
    rather than breaking every other behaviour.
    """
    found: dict[str, type[Behaviour]] = {}
    for modname in _walk("agents"):
        try:
            mod = importlib.import_module(modname)
        except Exception as e:  # noqa: BLE001 - reported by name below and by the discovery test
            IMPORT_ERRORS[modname] = f"{type(e).__name__}: {e}"
            continue
        for _, obj in inspect.getmembers(mod, inspect.isclass):
            if issubclass(obj, Behaviour) and obj.name and obj.__module__ == modname:
                if obj.name in found and found[obj.name] is not obj:
                    raise TypeError(f"behaviour name {obj.name!r} defined twice: {found[obj.name].__module__} and {modname}")
                found[obj.name] = obj
    return found


def register_behaviour(cls: type[Behaviour]) -> type[Behaviour]:
    """Register a behaviour defined outside the ``agents`` package (a user's own, a test's).

    Its module must be importable by name (the processes executor imports it in each worker).
    Usable as a class decorator.
    """
    if not (isinstance(cls, type) and issubclass(cls, Behaviour) and cls.name):
        raise TypeError("register_behaviour takes a Behaviour subclass with a name")
    known = behaviours()
    if cls.name in known and known[cls.name] is not cls:
        raise TypeError(f"behaviour name {cls.name!r} is already taken by {known[cls.name].__module__}")
    known[cls.name] = cls
    return cls


def behaviour(name: str) -> type[Behaviour]:
    known = behaviours()
    if name not in known:
        broken = "; ".join(f"{m} ({e})" for m, e in IMPORT_ERRORS.items())
        raise KeyError(f"no behaviour {name!r}" + (f"; modules that failed to import: {broken}" if broken else ""))
    return known[name]


def behaviour_path(name: str) -> tuple[str, str]:
    """(module, class name) of a behaviour, so a worker process can import just that module."""
    cls = behaviour(name)
    return cls.__module__, cls.__qualname__


def spec_behaviour_path(spec: AgentSpec) -> tuple[str, str]:
    """(module, class name) of the behaviour an agent runs: its stack when ``spec.layers``."""
    if spec.layers:
        return Stack.__module__, Stack.__qualname__
    return behaviour_path(spec.behaviour)


def spec_behaviour_class(spec: AgentSpec) -> type[Behaviour]:
    return load_behaviour_class(*spec_behaviour_path(spec))


def layer_classes(entry: str | list[str]) -> list[type[Behaviour]]:
    """The behaviours a group's ``behaviour:`` runs as layers: the list's, a named composite's
    ``layer_classes``, or the one behaviour itself."""
    if isinstance(entry, list):
        return [behaviour(n) for n in entry]
    cls = behaviour(entry)
    if issubclass(cls, Composite) and cls.layer_classes:
        return list(cls.layer_classes)
    return [cls]


def layer_names(entry: str | list[str]) -> list[str]:
    """Names of the behaviours a group runs (see :func:`layer_classes`); metrics and figures of a
    behaviour apply to every group that runs it, alone or as a layer."""
    return [c.name for c in layer_classes(entry)]


def layer_refs(names: list[str]) -> list[LayerRef]:
    """The spec's LayerRefs of a list of behaviour names (a stack)."""
    return [LayerRef(name=n, module=m, qualname=q) for n in names for m, q in [behaviour_path(n)]]


def load_behaviour_class(module: str, qualname: str) -> type[Behaviour]:
    return load_layer_class(module, qualname)


@lru_cache(maxsize=1)
def metric_modules() -> list[str]:
    names = _walk("swarm.metrics")
    for n in names:
        importlib.import_module(n)
    return names


def scenario_files() -> dict[str, Path]:
    """Scenario name (file stem) -> path, for every .yaml shipped in the ``scenarios`` package."""
    root = importlib.resources.files("scenarios")
    return {Path(str(p)).stem: Path(str(p)) for p in root.iterdir() if str(p).endswith(".yaml")}


@lru_cache(maxsize=1)
def plugin_modules() -> list[str]:
    """Import every module of swarm.sensing and swarm.world, so sensor and body kinds defined
    in a new module register themselves."""
    names = []
    for package in ("swarm.sensing", "swarm.world"):
        for n in _walk(package):
            try:
                importlib.import_module(n)
                names.append(n)
            except Exception as e:  # noqa: BLE001 - reported by the discovery test
                IMPORT_ERRORS[n] = f"{type(e).__name__}: {e}"
    return names


def message_modules(specs: list[Any]) -> list[str]:
    """The modules of every behaviour (and layer) of a run: imported where any agent runs, so that
    every message type of the run is known to every agent's decoder (a flying camera's process
    receives the robots' broadcasts too)."""
    mods = []
    for spec in specs:
        mods.append(spec_behaviour_path(spec)[0])
        mods.extend(layer.module for layer in spec.layers)
    return list(dict.fromkeys(mods))
