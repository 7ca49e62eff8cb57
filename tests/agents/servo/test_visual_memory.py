"""Long-term navigation from a visual memory (000, "Long term navigation"): the autonomous run
follows the taught key images in order and stops at the last one."""

from __future__ import annotations

from functools import lru_cache

import numpy as np
import pytest

from agents.events import LAST_KEY_STOP
from servo_fixtures import run

# the end of the scenario's route: the last two key images of the left turn, then the straight part
ROUTE = "[[-0.233, -1.243, 0.9], [0.064, -0.725, 1.2], [0.195, -0.141, 1.5], [0.237, 0.457, 1.5], [0.28, 1.056, 1.5]]"
LAST = (0.28, 1.056, 1.5)
SHORT = (f"agents[0].goal.path={ROUTE}", "agents[0].init.poses=[[-0.303, -1.251, 0.93]]",
         "world.landmarks[0].count=300", "sim.steps=450")


def key_switches(tr) -> list[int]:
    """The key images robot 0 switched to, in order (``info["key"]`` where it changes)."""
    key = tr.info_of(0, "key")
    return [int(k) for k in key[1:][np.diff(key) != 0]]


@lru_cache(maxsize=1)
def short_run():
    return run("visual_memory_nav", *SHORT)


@pytest.mark.slow
def test_follows_the_key_images_in_order_and_stops_at_the_last():
    tr = short_run()
    assert key_switches(tr) == [1, 2, 3, 4]
    assert any(LAST_KEY_STOP.matches(e) for e in tr.events_of("robot_0"))
    s = tr.states[-1][0]
    assert np.hypot(s[0] - LAST[0], s[1] - LAST[1]) < 0.02  # position error at the last key pose
    assert abs(np.degrees(s[2] - LAST[2])) < 3.0  # heading is not controlled: measured < 1 deg
    # the robot stays near the taught route (it starts 5 cm off it)
    assert tr.metric("servo_route_deviation").max() < 0.08
    # stopped: the last states do not move
    np.testing.assert_array_equal(tr.states[-1], tr.states[-5])


@pytest.mark.slow
def test_with_pixel_noise():
    """0.5 px noise: same key sequence, within 3 cm of the last key pose (measured ~1.3 cm on the full route)."""
    tr = run("visual_memory_nav", *SHORT, "agents[0].sensors.camera.noise_px=0.5")
    assert key_switches(tr) == [1, 2, 3, 4]
    s = tr.states[-1][0]
    assert np.hypot(s[0] - LAST[0], s[1] - LAST[1]) < 0.03
    assert tr.metric("servo_route_deviation").max() < 0.1


@pytest.mark.slow
def test_switches_when_the_image_error_starts_to_grow():
    """At each switch the (derotated) image error with the previous key image had passed its minimum."""
    tr = short_run()
    key = tr.info_of(0, "key")
    eps = tr.info_of(0, "eps")
    for k in (1, 2, 3):
        seg = eps[(key == k - 1) & np.isfinite(eps)]
        if k == 1:
            continue  # the start is next to key image 0
        i_min = int(np.argmin(seg))
        assert i_min < len(seg) - 1 and seg[-1] > seg[i_min]
