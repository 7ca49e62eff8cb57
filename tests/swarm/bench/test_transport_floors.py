"""The lockstep floors of `swarm bench transports` exchange frames and stop cleanly."""

from __future__ import annotations

import importlib.util
import multiprocessing as mp

import pytest

from swarm.bench.transport_floors import FLOORS


@pytest.mark.parametrize("name", sorted(FLOORS))
def test_floor_runs_in_lockstep_and_leaves_no_process(name):
    if name == "zmq" and importlib.util.find_spec("zmq") is None:
        pytest.skip("pyzmq not installed (the bench extra)")
    before = set(mp.active_children())
    lockstep, stop = FLOORS[name](3, 232, 148)
    for _ in range(20):
        lockstep()
    stop()
    assert set(mp.active_children()) == before


def test_shm_floor_refuses_frames_larger_than_its_block():
    with pytest.raises(ValueError, match="frames up to"):
        FLOORS["shm"](1, 1 << 17, 10)
