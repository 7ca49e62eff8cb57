"""Sensing where the agent runs (images rendered in the agents' processes from the scene shipped
once, the same bytes as in the coordinator) and a camera frame rate below the control rate."""

from __future__ import annotations

import hashlib

import numpy as np
import pytest

from swarm import config
from swarm_factories import run_raw

WALLS = [{"kind": "wall", "p0": list(a), "p1": list(b), "height": 2.5, "seed": i + 1}
         for i, (a, b) in enumerate([((-5, -5), (5, -5)), ((5, -5), (5, 5)), ((5, 5), (-5, 5)), ((-5, 5), (-5, -5))])]


def _raw(steps=6, rate=None, executor="inprocess", render_in="agents"):
    cam = {"kind": "pinhole", "fx": 120, "fy": 120, "u0": 160, "v0": 90, "width": 320, "height": 180, "render": True,
           "image_noise": 1.0, "mount": {"look": "forward", "position": [0, 0, 0.3]}}
    if rate is not None:
        cam["rate_hz"] = rate
    return {"name": "tiny_rendered", "seed": 4, "sim": {"dt": 0.1, "steps": steps, "executor": executor, "render_in": render_in},
            "world": {"bounds": [-5, 5, -5, 5], "planes": WALLS + [{"kind": "floor", "size": [10, 10], "seed": 9}]},
            "comms": {"range": 6.0},
            "agents": [{"group": "robot", "count": 3, "behaviour": "epipole_consensus", "body": {"kind": "unicycle"},
                        "sensors": {"camera": cam},
                        "params": {"features": "image", "max_features": 300, "K": 0.5, "min_inliers": 10, "min_inlier_ratio": 0.15,
                                   "ransac_threshold": 1.5},
                        "init": {"poses": [[-1.0, -0.5, 0.3], [0.0, 0.0, 0.0], [1.0, -0.4, -0.3]]}}],
            "metrics": ["heading_spread"]}


def _run(raw):
    return run_raw(raw)


def _digest(results) -> str:
    h = hashlib.sha256()
    for r in results:
        for x in (*r.world.states, *r.actions):
            h.update(np.ascontiguousarray(x, float).tobytes())
        for d in r.decisions:
            h.update(np.ascontiguousarray(np.asarray(d.info["links"], float)).tobytes())
    return h.hexdigest()


@pytest.mark.slow
def test_images_rendered_in_the_agents_processes_give_the_same_bits():
    _, inproc = _run(_raw())
    sim, procs = _run(_raw(executor="processes"))
    assert sim.deferred
    assert all(r.observations[0].readings["camera"].image is None for r in procs)  # not rendered in the coordinator
    assert max(d.info["links"] for r in procs for d in r.decisions) > 0  # the agents had images to match
    assert _digest(inproc) == _digest(procs)
    _, coord = _run(_raw(executor="processes", render_in="coordinator"))
    assert coord[0].observations[0].readings["camera"].image is not None and _digest(coord) == _digest(inproc)


@pytest.mark.parametrize("executor", ["inprocess", "processes"])
def test_a_camera_at_5_hz_under_a_10_hz_law_hands_each_frame_twice_with_its_age(executor):
    sim, res = _run(_raw(steps=6, rate=5.0, executor=executor))
    stamps = [r.observations[0].readings["camera"].stamp for r in res]
    assert stamps == pytest.approx([0.0, 0.0, 0.2, 0.2, 0.4, 0.4])
    for a, b in zip(res[0::2], res[1::2]):  # the same frame: the same features, the age t - stamp
        assert np.array_equal(a.observations[1].readings["camera"].uv, b.observations[1].readings["camera"].uv)
        assert b.observations[1].t - b.observations[1].readings["camera"].stamp == pytest.approx(0.1)
    # the law acts at every tick (10 Hz), also on the repeated frames
    assert all(d is not None and "w_i" in d.info for r in res for d in r.decisions)


@pytest.mark.slow
def test_the_frame_rate_gives_the_same_bits_on_every_executor():
    assert _digest(_run(_raw(steps=6, rate=5.0))[1]) == _digest(_run(_raw(steps=6, rate=5.0, executor="processes"))[1])


def test_the_frame_period_is_the_rate_rounded_to_ticks():
    from swarm.sensing.sensors import make_sensor

    for rate, period in ((10.0, 1), (5.0, 2), (3.0, 3), (100.0, 1), (0.5, 20)):
        assert make_sensor("camera", {"kind": "pinhole", "rate_hz": rate}).frame_period(0.1) == period
    with pytest.raises(config.ConfigError, match=r"rate_hz: expected a number > 0"):
        config.validate(_raw(rate=0))
