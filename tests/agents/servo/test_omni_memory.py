"""The omnidirectional visual memory's pose from bearings (agents/servo/_omni_memory.py) against
synthetic scenes with known poses."""

from __future__ import annotations

import numpy as np
import pytest

from agents.servo._omni_memory import bearing_error, current_pose, key_direction, solutions


def bearings(C: np.ndarray, X: np.ndarray) -> np.ndarray:
    """Deck bearing vectors (right, forward) of points X seen from C = (x, y, phi)."""
    c, s = np.cos(C[2]), np.sin(C[2])
    r = (X - C[:2]) @ np.array([[c, -s], [s, c]])
    return r / np.linalg.norm(r, axis=1, keepdims=True)


def scene(seed: int):
    rng = np.random.default_rng(seed)
    X = rng.uniform(-6, 6, (80, 2))
    C1, C1b = np.array([0.0, -0.6, 0.1]), np.array([0.1, 0.6, -0.2])
    C2 = np.array([*rng.uniform(-1.5, 1.5, 2), rng.uniform(-np.pi, np.pi)])
    return X, C1, C1b, C2, rng


@pytest.mark.parametrize("seed", range(6))
def test_current_pose_is_the_view_both_fits_share(seed):
    X, C1, C1b, C2, rng = scene(seed)
    r3 = bearings(np.zeros(3), X)
    r2 = bearings(C2, X) + rng.normal(0, 0.003, (len(X), 2))
    q = current_pose([(bearings(C1, X), r2, r3), (bearings(C1b, X), r2, r3)], None, rng)
    assert q is not None
    d = q["C2"][:2] / np.linalg.norm(q["C2"][:2])
    assert np.allclose(d, C2[:2] / np.linalg.norm(C2[:2]), atol=0.05)
    assert abs(np.angle(np.exp(1j * (q["C2"][2] - C2[2])))) < 0.03
    # the key's direction from the current camera (x right, z forward) points at the origin
    t = key_direction(q["C2"])
    c, s = np.cos(C2[2]), np.sin(C2[2])
    true = -C2[:2] @ np.array([[c, -s], [s, c]])
    assert np.allclose(t[[0, 2]], true / np.linalg.norm(true), atol=0.06)


def test_one_fit_alone_can_have_two_exact_solutions():
    """Why two other keys: the calibrated 1D trifocal problem of one set has a second exact
    solution in some scenes (then a single fit cannot say which is the robot)."""
    found = 0
    for seed in range(6):
        X, C1, _, C2, rng = scene(seed)
        sols = solutions(bearings(C1, X), bearings(C2, X), bearings(np.zeros(3), X), rng, starts=16, fit_tol=1e-6)
        found += len(sols) >= 2
    assert found >= 1


def test_bearing_error_vanishes_after_derotation():
    b_key = np.linspace(-3, 3, 20)
    assert bearing_error(b_key - 0.3, b_key, 0.3, 1024) == pytest.approx(0.0, abs=1e-12)
    assert bearing_error(b_key - 0.3, b_key, 0.0, 1024) == pytest.approx(0.3 * 1024 / (2 * np.pi))
