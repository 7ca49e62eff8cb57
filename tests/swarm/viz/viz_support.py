"""Fixtures of the viewer tests: a small scenario, free ports, a simulation running in a thread."""

from __future__ import annotations

import copy
import socket
import threading
import time
from typing import Any, Callable

import pytest


def viz_raw(n: int = 5, steps: int = 40) -> dict:
    """A small scenario with landmarks, a forward camera, a goal and a range-limited graph."""
    return {
        "name": "tiny_view",
        "seed": 7,
        "sim": {"dt": 0.1, "steps": steps},
        "world": {"bounds": [-4, 4, -4, 4], "landmarks": [{"kind": "box", "count": 40, "low": [-4, -4, 0], "high": [4, 4, 1.5]}]},
        "comms": {"range": 2.5, "loss": 0.3},
        "agents": [{
            "group": "robot", "count": n, "behaviour": "heading_consensus",
            "body": {"kind": "unicycle"},
            "sensors": {"compass": {"noise": 0.0},
                        "camera": {"kind": "pinhole", "fx": 300, "fy": 300, "u0": 160, "v0": 120, "width": 320, "height": 240,
                                   "mount": {"look": "forward", "position": [0, 0, 0.3]}}},
            "params": {"K": 0.4, "v": 0.3},
            "init": {"random": {"low": [-1.5, -1.5, -3.1], "high": [1.5, 1.5, 3.1]}},
            "goal": {"pose": [0, 0, 0]},
        }],
        "metrics": ["heading_spread"],
        "record": {"every": 1, "flush_every": 10},
    }


@pytest.fixture
def raw() -> dict:
    return copy.deepcopy(viz_raw())


def free_port() -> int:
    with socket.socket() as s:
        s.bind(("127.0.0.1", 0))
        return s.getsockname()[1]


def wait_for(cond: Callable[[], Any], timeout: float = 10.0, every: float = 0.02) -> Any:
    end = time.time() + timeout
    while time.time() < end:
        v = cond()
        if v:
            return v
        time.sleep(every)
    raise AssertionError("condition not met in time")


class _Stopper:
    """Observer that interrupts the run (as Ctrl-C would) once ``stop`` is set."""

    def __init__(self) -> None:
        self.stop = threading.Event()

    def start(self, sim: Any) -> None:
        pass

    def record(self, step: Any) -> None:
        if self.stop.is_set():
            raise KeyboardInterrupt

    def close(self, status: str) -> None:
        pass


class Background:
    """``sim.run()`` in a daemon thread; ``stop`` interrupts it; ``join`` re-raises its error."""

    def __init__(self, sim: Any) -> None:
        self.sim = sim
        self.error: BaseException | None = None
        self.stopper = _Stopper()
        sim.observers.insert(0, self.stopper)
        self.thread = threading.Thread(target=self._run, daemon=True)
        self.thread.start()

    def stop(self, viewer: Any = None) -> None:
        self.stopper.stop.set()
        if viewer is not None:
            viewer.submit("play")  # release a paused tick so the stopper sees the next one
        self.thread.join(10)
        assert not self.thread.is_alive(), "the simulation did not stop"

    def _run(self) -> None:
        try:
            self.sim.run()
        except KeyboardInterrupt:
            pass
        except BaseException as e:  # noqa: BLE001
            self.error = e

    def join(self, timeout: float = 30) -> None:
        self.thread.join(timeout)
        assert not self.thread.is_alive(), "the simulation did not finish"
        if self.error is not None:
            raise self.error
