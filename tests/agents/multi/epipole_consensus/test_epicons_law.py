"""The closed-loop law on exact two-view geometry (no sensing limits): consensus from random
headings, the slides' antipodal lock, and the invariants of the controller."""

from __future__ import annotations

import numpy as np
import pytest
from epicons_helpers import K_CAM, PROPERTY, SIZE, camera_pose
from hypothesis import assume, example, given, settings
from hypothesis import strategies as st

from agents.multi.epipole_geometry import assumed_intrinsics, relative_heading, slides_to_framework_rate, wrap
from agents.vision.fundamental import fundamental_from_pose
from swarm.metrics.core import circular_spread
from swarm.sensing.pinhole import project


def ideal_pair(pi: np.ndarray, pj: np.ndarray, rng: np.random.Generator):
    """F_ij and 16 correspondences of points in front of both cameras (no image bounds), or None
    when the two half-spaces in front of the cameras barely meet (nearly back to back)."""
    Ti, Tj = camera_pose(pi), camera_pose(pj)
    fwd = Ti[:3, 2] + Tj[:3, 2]
    mid = 0.5 * (Ti[:3, 3] + Tj[:3, 3])
    if np.linalg.norm(fwd) < 1e-9:
        return None                                  # exactly antiparallel: nothing in front of both
    u = fwd / np.linalg.norm(fwd)
    side = np.array([-u[1], u[0], 0.0])
    dist = 10 ** rng.uniform(0, 6, 800)              # 1 m to 1000 km along the bisector
    P = mid + dist[:, None] * (u + 0.3 * rng.uniform(-1, 1, (800, 1)) * side) + rng.uniform(-2, 3, (800, 1)) * [0, 0, 1]
    ui, zi = project(Ti[None], K_CAM, P)
    uj, zj = project(Tj[None], K_CAM, P)
    ok = np.flatnonzero((zi[0] > 0.1) & (zj[0] > 0.1))[:16]
    if len(ok) < 16:
        return None
    F = fundamental_from_pose(K_CAM, K_CAM, np.linalg.inv(Tj) @ Ti)
    return F, ui[0, ok], uj[0, ok]


def closed_loop(poses: np.ndarray, steps: int, K: float, dt: float, beta: float | None, mode: str = "oriented"):
    """Headings (framework) over time under w_i = K sum_j w_ij on the complete graph; also the
    largest |w_ij + w_ji| and |sum_i w_i| seen."""
    rng = np.random.default_rng(0)
    p = poses.copy()
    n = len(p)
    Kb = K_CAM if beta is None else assumed_intrinsics(beta, SIZE)
    hist, anti, total = [p[:, 2].copy()], 0.0, 0.0
    for _ in range(steps):
        W = np.zeros((n, n))
        for i in range(n):
            for j in range(n):
                if i < j:
                    pair = ideal_pair(p[i], p[j], rng)
                    if pair is None:
                        continue
                    F, xi, xj = pair
                    est = relative_heading(F, xi, xj, Kb, Kb)
                    W[i, j] = est.w_oriented if mode == "oriented" else est.w_slides
                    back = relative_heading(F.T, xj, xi, Kb, Kb)
                    W[j, i] = back.w_oriented if mode == "oriented" else back.w_slides
        anti = max(anti, float(np.max(np.abs(wrap(W + W.T)))))
        w = K * W.sum(axis=1)
        total = max(total, abs(float(w.sum())))
        p[:, 2] = wrap(p[:, 2] + dt * np.array([slides_to_framework_rate(x) for x in w]))
        hist.append(p[:, 2].copy())
    return np.array(hist), anti, total


positions = np.array([[0.0, 0.0], [2.0, 0.3], [0.7, 1.9], [-1.2, 1.0]])


@pytest.mark.slow
@settings(PROPERTY, max_examples=10)
@given(st.lists(st.floats(-np.pi, np.pi), min_size=4, max_size=4))
@example([0.0, 0.0, np.radians(-143.23944878), np.radians(57.29577951)])
def test_calibrated_consensus_from_random_headings(headings):
    """beta = alpha: initial headings on the whole circle reach consensus, unless a pair starts
    within 10 deg of antipodal (there the discontinuity of wrap at pi can hold a pair antipodal
    while the others balance it, e.g. 0, 0, 179, -57 deg on this graph)."""
    th = np.asarray(headings)
    assume(np.min(np.abs(np.abs(wrap(th[:, None] - th[None, :])) - np.pi)) > np.radians(10))
    # 150 steps: starts near antipodal are slow at first (0, 0, -143, 57 deg needs ~120 steps)
    hist, anti, total = closed_loop(np.column_stack([positions, th]), 150, K=0.8, dt=0.1, beta=None)
    assert anti < 1e-6 and total < 1e-6                      # w_ij = -w_ji, sum_i w_i = 0
    assert np.degrees(circular_spread(hist[-1])) < 1.0, (np.degrees(hist[0]), np.degrees(hist[-1]))


@pytest.mark.slow
@settings(PROPERTY, max_examples=10)
@given(st.lists(st.floats(-1.45, 1.45), min_size=4, max_size=4), st.floats(-np.pi, np.pi), st.sampled_from([120.0, 300.0, 400.0]))
def test_uncalibrated_consensus_within_a_half_circle(offsets, centre, beta):
    """beta != alpha: the oriented estimate keeps the sign of theta_ij on the whole circle, so
    the extreme headings move inwards and headings starting in a half-circle reach consensus."""
    th = wrap(centre + np.asarray(offsets))
    hist, anti, total = closed_loop(np.column_stack([positions, th]), 80, K=0.8, dt=0.1, beta=beta)
    assert anti < 1e-6 and total < 1e-6
    assert np.degrees(circular_spread(hist[-1])) < 1.0, (beta, np.degrees(hist[0]), np.degrees(hist[-1]))


@pytest.mark.slow
def test_uncalibrated_law_can_stall_outside_a_half_circle():
    """Why the half-circle: with beta = 1.5 alpha and headings spread over 188 deg the distorted
    magnitudes balance at a non-consensus equilibrium (beta = alpha from the same start converges)."""
    poses = np.column_stack([positions, [0.0, 0.0, 3.0, -1.0]])
    bad, _, _ = closed_loop(poses, 80, K=0.8, dt=0.1, beta=300.0)
    good, _, _ = closed_loop(poses, 80, K=0.8, dt=0.1, beta=None)
    assert np.degrees(circular_spread(bad[-1])) > 150 and np.allclose(bad[-1], bad[-20], atol=1e-4)
    assert np.degrees(circular_spread(good[-1])) < 1.0


def test_calibrated_law_is_the_standard_consensus():
    """beta = alpha: w_i = K sum_j wrap(theta_j - theta_i) in the framework's sign, exactly."""
    poses = np.column_stack([positions, [0.2, 2.0, -1.2, 1.0]])
    hist, _, _ = closed_loop(poses, 30, K=0.4, dt=0.1, beta=None)
    th = poses[:, 2].copy()
    for k in range(30):
        th = wrap(th + 0.1 * 0.4 * np.array([sum(wrap(th[j] - th[i]) for j in range(4) if j != i) for i in range(4)]))
        assert np.allclose(wrap(hist[k + 1] - th), 0.0, atol=1e-8)


def test_slides_geodesic_locks_antiparallel_and_oriented_does_not():
    """theta_ij = pi gives e_ij = e_ji (the slides' warning): with the slides' geodesic two robots
    starting 150 deg apart end antiparallel; the oriented epipoles bring them together."""
    poses = np.array([[0.0, 0.0, 0.0], [2.0, 0.5, np.radians(150)]])
    slides, _, _ = closed_loop(poses, 120, K=0.5, dt=0.1, beta=None, mode="slides")
    oriented, _, _ = closed_loop(poses, 120, K=0.5, dt=0.1, beta=None, mode="oriented")
    assert abs(np.degrees(circular_spread(slides[-1])) - 180.0) < 0.5
    assert np.degrees(circular_spread(oriented[-1])) < 0.5
    # within pi/2 both agree
    near = np.array([[0.0, 0.0, 0.0], [2.0, 0.5, np.radians(70)]])
    a, _, _ = closed_loop(near, 40, K=0.5, dt=0.1, beta=None, mode="slides")
    b, _, _ = closed_loop(near, 40, K=0.5, dt=0.1, beta=None, mode="oriented")
    assert np.allclose(a, b, atol=1e-9)
