"""Fast variants of the two closed-loop SIFT tests (those run 400 steps and are in the slow
tier): the first steps of each law on SIFT features of rendered images (2 grey levels of noise)
measure what the same law measures on the true projections of the same scene."""

from __future__ import annotations

import numpy as np

from servo_run import run_servo
from test_homography_law import POSES

RENDERED = ("agents[0].sensors.camera.render=true", "agents[0].params.features=image",
            "agents[0].sensors.camera.image_noise=2.0", "seed=0")


def _pairs(name: str, pose, keys: tuple[str, ...], steps: int = 6):
    sift = run_servo(name, pose, steps=steps, overrides=RENDERED)
    true = run_servo(name, pose, steps=steps)
    assert [i["mode"] for i in sift.infos] == [i["mode"] for i in true.infos]   # the same phases
    a = np.array([[i[k] for k in keys] for i in sift.infos])
    b = np.array([[i[k] for k in keys] for i in true.infos])
    seen = np.isfinite(b).all(axis=1)
    assert seen.sum() >= 3 and np.isfinite(a[seen]).all()
    return a[seen], b[seen]


def test_the_homography_from_sift_is_the_homography_of_the_true_points():
    """From pose A (after the target search): h11 and h33 within 0.005, h13 within 1.5 (it is
    ~-20 here; measured: 0.0002, 0.0008, 0.9)."""
    a, b = _pairs("servo_homography", POSES["A"], ("h11", "h13", "h33"))
    d = np.abs(a - b).max(axis=0)
    assert d[0] < 0.005 and d[1] < 1.5 and d[2] < 0.005, d


def test_the_epipoles_from_sift_are_those_of_the_true_points():
    """From the closed-loop test's start: e23 and e32 within 10 px of the true-point epipoles
    (measured up to 7.2 px on a 640 px image)."""
    a, b = _pairs("servo_epipolar", [-5.0, -1.0, 0.3], ("e23", "e32"))
    assert np.abs(a - b).max() < 10.0, np.abs(a - b).max(axis=0)
