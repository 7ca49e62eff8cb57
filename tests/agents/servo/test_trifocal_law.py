"""1D trifocal tensor law: the bearing frame conversion, the derivative table and M against finite
differences, the identities used, phi1 from the start move, continuity near the goal, the tensor
and heading trackers along a synthetic approach with known poses, the phase table against the
law's switching rule, the panorama column -> bearing conversion, SIFT triplets of rendered
panoramas against the scene's geometry, and closed loops (bearings, noisy bearings, rendered
panoramas, a lost tensor)."""

from __future__ import annotations

import numpy as np
import pytest
from hypothesis import given, settings
from hypothesis import strategies as st

from agents.observations import BearingReading
from agents.servo.frames import deck_bearings, deck_pose
from agents.servo.modes import MODES
from agents.servo.trifocal_law import Tick, TrifocalServo, phi1_from_start, tt_matrix, tt_outputs
from agents.servo.trifocal_tracking import (HeadingTracker, TensorTracker, TripletSource, consistency, estimate_with_prior,
                                            normalise_tensor, orientation_error, orientation_tracked)
from agents.vision.trifocal1d import (bearing_vectors_from_angles, bearings_from_world, estimate_trifocal1d_linear,
                                      trifocal1d_from_world)
from servo_run import run_servo
from servo_synth import unicycle_move
from swarm.sensing.sensors import make_sensor
from swarm.world.landmarks import Landmarks

PROP = settings(max_examples=25, deadline=None)
pose_st = st.tuples(st.floats(-6, -2.5), st.floats(-2, 2), st.floats(-0.5, 0.5))


def _world(points: np.ndarray):
    class W:
        landmarks = Landmarks(points, np.eye(len(points), dtype=np.float32), np.arange(len(points)))
        t = 0.0
    return W()


@PROP
@given(pose_st)
def test_bearing_reading_converts_to_the_decks_bearings(pose):
    rng = np.random.default_rng(1)
    P = np.column_stack([rng.uniform(-6, 6, (20, 2)), np.zeros(20)])
    sensor = make_sensor("bearing", {"kind": "bearing"})
    x, y, th = pose
    T = np.eye(4)
    T[:3, :3] = [[np.cos(th), -np.sin(th), 0], [np.sin(th), np.cos(th), 0], [0, 0, 1]]
    T[:2, 3] = [x, y]
    reading, _ = sensor.observe(T[None], _world(P), np.array([0]), rng)[0]
    ids = np.argmax(reading.desc, axis=1)  # the descriptors are one-hot here (the order is not the id)
    np.testing.assert_allclose(deck_bearings(reading.bearings), bearings_from_world(pose, P[ids, :2]), atol=1e-12)


@PROP
@given(pose_st, pose_st, st.floats(-0.5, 0.5), st.floats(-0.5, 0.5))
def test_xi_dynamics_against_finite_differences(p1, p2, v, w):
    h = 1e-6
    T0 = trifocal1d_from_world(p1, p2, (0, 0, 0))
    T1 = trifocal1d_from_world(p1, unicycle_move(p2, v, w, h), (0, 0, 0))
    phi1 = deck_pose(p1, (0, 0, 0))[2]
    d = (np.array(tt_outputs(T1)) - tt_outputs(T0)) / h
    np.testing.assert_allclose(d, tt_matrix(T0, phi1, 1.0) @ [v, w], rtol=1e-4, atol=1e-5)
    # T122dot = -T112 w (orientation step)
    assert (T1[0, 1, 1] - T0[0, 1, 1]) / h == pytest.approx(-T0[0, 0, 1] * w, abs=1e-4)


@PROP
@given(pose_st, pose_st)
def test_identities_and_det_M(p1, p2):
    T = trifocal1d_from_world(p1, p2, (0, 0, 0))
    xi1, xi2 = tt_outputs(T)
    assert T[1, 1, 1] - T[1, 0, 0] == pytest.approx(xi1, abs=1e-9)
    assert T[0, 1, 1] - T[0, 0, 0] == pytest.approx(-xi2, abs=1e-9)
    phi1 = deck_pose(p1, (0, 0, 0))[2]
    det = np.linalg.det(tt_matrix(T, phi1, 2.0))
    assert det == pytest.approx((-np.cos(phi1) * xi1 + np.sin(phi1) * xi2) / 2.0, abs=1e-9)
    np.testing.assert_allclose(tt_outputs(trifocal1d_from_world(p1, (0, 0, 0), (0, 0, 0))), 0, atol=1e-12)


@PROP
@given(pose_st, st.floats(0.02, 0.5))
def test_phi1_from_a_straight_start_move_is_exact(p1, dist):
    p2 = unicycle_move(p1, 1.0, 0.0, dist)
    rng = np.random.default_rng(0)
    L = rng.uniform(-7, 7, (30, 2))
    r = [bearings_from_world(p, L) for p in (p1, p2, (0, 0, 0))]
    T = normalise_tensor(estimate_trifocal1d_linear(*r), "norm")
    assert phi1_from_start(T, 0.1) == pytest.approx(deck_pose(p1, (0, 0, 0))[2], abs=1e-6)


def test_normalisations_fix_scale_and_sign():
    T = trifocal1d_from_world((-4, 1.5, -0.2), (-3, 1, 0.1), (0, 0, 0))
    for s in (-3.0, 0.5):
        np.testing.assert_allclose(normalise_tensor(s * T, "T121"), T / T[0, 1, 0])
        np.testing.assert_allclose(normalise_tensor(s * T, "norm", T), T / np.linalg.norm(T))


@pytest.mark.parametrize("phi2", [-2.5, -1.0, 0.0, 0.4, 2.0])
def test_orientation_error_is_the_heading_at_the_position_goal(phi2):
    T = trifocal1d_from_world((-4, 1.5, -0.2), (0, 0, phi2), (0, 0, 0))
    assert orientation_error(T) == pytest.approx(phi2, abs=1e-9)


POSES = {"A": [-4.0, 1.5, -0.2], "C_large_lateral": [-3.0, 2.0, 0.0], "E_near_axis": [-4.0, 0.4, 0.2]}


@pytest.mark.slow
@pytest.mark.parametrize("key", sorted(POSES))
def test_converges_noise_free(key):
    r = run_servo("servo_trifocal", POSES[key], steps=420)
    assert r.pos_err < 0.02 and r.head_err < 1.0, (r.pos_err, r.head_err)
    assert r.modes == ["start", "decoupling", "bounded", "orientation"]
    dets = [abs(i["detM"]) for i in r.infos if i["mode"] == 1]
    assert min(dets) >= 0.002  # the decoupling controller is left before M becomes singular
    assert r.infos[-1]["phi1"] == pytest.approx(POSES[key][2], abs=1e-6)


def test_both_executors_give_identical_trajectories():
    a = run_servo("servo_trifocal", POSES["A"], steps=15, executor="inprocess")
    b = run_servo("servo_trifocal", POSES["A"], steps=15, executor="processes")
    np.testing.assert_array_equal(a.states, b.states)


@pytest.mark.slow
@pytest.mark.parametrize("key,seed", [("A", 0), ("C_large_lateral", 1), ("C_large_lateral", 5), ("E_near_axis", 0)])
def test_converges_with_half_pixel_bearing_noise_to_the_stated_bound(key, seed):
    # 0.5 px of a 1024 px panorama = 0.0031 rad. C seeds 1 and 5 are starts where the plain
    # estimate and the slide's orientation error fail near the goal (the tensor frozen by
    # rejections, then phi2 flipped by pi): estimate_with_prior and orientation_tracked hold them.
    r = run_servo("servo_trifocal", POSES[key], steps=420,
                  overrides=("agents[0].sensors.bearing.noise=0.0031", f"seed={seed}"))
    assert r.pos_err < 0.06 and r.head_err < 1.0, (r.pos_err, r.head_err)
    # without the hysteresis on |det M| (T_h_release = 1) C seeds 1 and 5 and E seed 0 chattered
    # decoupling -> bounded -> decoupling -> bounded near the threshold
    assert r.modes == ["start", "decoupling", "bounded", "orientation"]


# --- continuity near the goal --------------------------------------------------------------


def _wall_points(n: int, seed: int) -> np.ndarray:
    rng = np.random.default_rng(seed)
    s = rng.random(n) * 52.0
    x = np.where(s < 14, -7 + s, np.where(s < 26, 7, np.where(s < 40, 7 - (s - 26), -7)))
    y = np.where(s < 14, -6, np.where(s < 26, -6 + (s - 14), np.where(s < 40, 6, 6 - (s - 40))))
    return np.column_stack([x, y])


def _aligned_error(T: np.ndarray, T_true: np.ndarray) -> float:
    a, b = T / np.linalg.norm(T), T_true / np.linalg.norm(T_true)
    return float(min(np.linalg.norm(a - b), np.linalg.norm(a + b)))


def test_estimate_with_prior_is_the_plain_estimate_without_noise_and_keeps_continuity_at_the_goal():
    L = _wall_points(40, 0)
    p1, p2 = (-4.0, 1.5, -0.2), (-2.0, 1.0, -0.3)
    r = [bearings_from_world(p, L) for p in (p1, p2, (0, 0, 0))]
    T_true = trifocal1d_from_world(p1, p2, (0, 0, 0))
    T_plain = estimate_trifocal1d_linear(*r)
    np.testing.assert_allclose(estimate_with_prior(*r, T_true * 1.1 + 0.01, 3.0), T_plain)
    # at C2 = C3 (rotated by 0.1 rad) the plain estimate is one vector of a 2D null space; with
    # bearing noise it wanders in it, the prior (the true tensor of a step before) keeps it.
    p2 = (0.0, 0.0, 0.1)
    T_true = trifocal1d_from_world(p1, p2, (0, 0, 0))
    T_before = trifocal1d_from_world(p1, (-0.03, 0.01, 0.12), (0, 0, 0))
    errs_plain, errs_prior = [], []
    for seed in range(10):
        rng = np.random.default_rng(seed)
        rn = [bearing_vectors_from_angles(np.arctan2(-x[:, 0], x[:, 1]) + rng.normal(0, 0.0031, len(x)))
              for x in (bearings_from_world(p, L) for p in (p1, p2, (0, 0, 0)))]
        errs_plain.append(_aligned_error(estimate_trifocal1d_linear(*rn), T_true))
        errs_prior.append(_aligned_error(estimate_with_prior(*rn, T_before, 3.0), T_true))
    # measured: plain 0.38-1.37 (arbitrary), with the prior 0.004-0.14 (the prior itself is 0.02 off)
    assert np.mean(errs_prior) < 0.15 * np.mean(errs_plain), (np.mean(errs_prior), np.mean(errs_plain))
    assert np.max(errs_prior) < 0.2


@pytest.mark.parametrize("phi2", [-2.5, -0.3, 0.0, 0.4, 2.0])
@pytest.mark.parametrize("a", [(1.0, 0.2), (0.0, 1.0), (-0.5, -0.4)])
def test_orientation_tracked_ignores_the_undetermined_part_at_the_goal(phi2, a):
    # at C2 = C3 every a' (x) B(phi2) satisfies the triplets; with a'_1 = 0 the slide's ratio
    # T122 / T112 is 0/0, and a'_1 < 0 flips orientation_error by pi
    B = np.array([[np.sin(phi2), -np.cos(phi2)], [np.cos(phi2), np.sin(phi2)]])
    T = np.einsum("i,jk->ijk", np.asarray(a), B)
    for ref in (phi2 - 1.0, phi2 + 1.2):
        assert orientation_tracked(T, ref) == pytest.approx(np.arctan2(np.sin(phi2), np.cos(phi2)), abs=1e-9)
    T_slide = trifocal1d_from_world((-4, 1.5, -0.2), (0, 0, phi2), (0, 0, 0))
    assert orientation_tracked(-3.0 * T_slide, phi2 + 0.5) == pytest.approx(orientation_error(T_slide), abs=1e-9)


# --- the trackers alone, along a synthetic approach with known poses -----------------------

P1, GOAL = (-4.0, 1.5, -0.2), (0.0, 0.0, 0.0)
NEAR_GOAL = np.array([0.01, 0.005, 0.15])   # 1 cm from the goal, turned by 0.15 rad
APPROACH = [np.asarray(P1) + (NEAR_GOAL - P1) * min(s / 60, 1.0) for s in range(100)]   # 60 ticks, then 40 at the goal


def _reading(pose, L: np.ndarray, rng: np.random.Generator, noise: float = 0.0) -> BearingReading:
    """A bearing sensor's reading at a framework pose: the landmarks' angles counter-clockwise from
    the heading (plus noise), one-hot descriptors, in a shuffled order."""
    x, y, th = pose
    dx, dy = L[:, 0] - x, L[:, 1] - y
    beta = np.arctan2(-np.sin(th) * dx + np.cos(th) * dy, np.cos(th) * dx + np.sin(th) * dy) + rng.normal(0, noise, len(L))
    order = rng.permutation(len(L))
    return BearingReading(bearings=beta[order], desc=np.eye(len(L), dtype=np.float32)[order])


def _tracker(L, rng, noise, **kw):
    source = TripletSource(_reading(GOAL, L, rng, noise))
    source.set_initial(_reading(P1, L, rng, noise))
    return TensorTracker(source, **{"normalise": "norm", "prior": 20.0, "min_consistency": 0.9, **kw})


def _true_tensors():
    """The true tensors along APPROACH, normalised by the norm with the sign kept by continuity
    from T121 > 0 (what the tracker must return)."""
    out, ref = [], None
    for p in APPROACH:
        ref = normalise_tensor(trifocal1d_from_world(P1, p, GOAL), "norm", ref)
        out.append(ref)
    return out


def test_tensor_tracker_is_the_true_tensor_along_a_noise_free_approach():
    L = _wall_points(40, 0)
    rng = np.random.default_rng(0)
    tracker = _tracker(L, rng, 0.0)
    for s, (p, T_true) in enumerate(zip(APPROACH, _true_tensors())):
        if s < 5:
            continue    # C2 ~ C1: the law's start move
        T = tracker.update(_reading(p, L, rng))
        if s == 5:
            assert T[0, 1, 0] > 0   # the first tensor's sign: T121 = -y1 > 0 (behind the target)
        np.testing.assert_allclose(T, T_true, atol=1e-6)
    assert tracker.rejected == 0
    # exactly at C2 = C3 the triplets leave a 2D null space: no tensor (the law's lost phase)
    with pytest.raises(ValueError, match="degenerate"):
        tracker.update(_reading((0.0, 0.0, 0.15), L, rng))


@pytest.mark.parametrize("seed", [0, 1, 2, 3])
def test_tensor_and_heading_trackers_with_half_pixel_noise_at_the_goal(seed):
    """0.0031 rad of bearing noise. On the way the tracked tensor is the true one (sign included);
    at the goal, where the plain estimate wanders in the near-null space (its slide orientation
    error flipped by pi for most seeds), the tracked outputs xi and the tracked phi2 hold."""
    L = _wall_points(40, 0)
    rng = np.random.default_rng(seed)
    tracker, heading = _tracker(L, rng, 0.0031), HeadingTracker()
    for s, (p, T_true) in enumerate(zip(APPROACH, _true_tensors())):
        if s < 5:
            continue
        T = tracker.update(_reading(p, L, rng, 0.0031))
        if s <= 50:   # measured <= 0.17
            assert np.linalg.norm(T - T_true) < 0.3, s
        if s >= 60:   # measured xi <= 0.005, phi2 <= 0.004 rad
            np.testing.assert_allclose(tt_outputs(T), tt_outputs(T_true), atol=0.01)
            assert heading.update(T, 0.0) == pytest.approx(NEAR_GOAL[2], abs=0.01), s


def test_tensor_tracker_rejects_inconsistent_estimates_at_most_max_rejected_in_a_row():
    L = _wall_points(40, 0)
    rng = np.random.default_rng(3)
    tracker = _tracker(L, rng, 0.0, max_rejected=2, prior=0.0)   # the rejection alone
    p = (-2.0, 1.0, -0.3)
    T_good = tracker.update(_reading(p, L, rng))
    wrong = _reading(p, L, rng)
    wrong = BearingReading(bearings=wrong.bearings, desc=np.roll(wrong.desc, 5, axis=0))   # every match wrong
    assert consistency(normalise_tensor(estimate_trifocal1d_linear(*tracker.source(wrong)), "norm"), T_good) < 0.9
    assert tracker.update(wrong) is T_good and tracker.update(wrong) is T_good and tracker.rejected == 2
    T3 = tracker.update(wrong)          # the third in a row: the kept tensor is stale, the data win
    assert consistency(T3, T_good) < 0.9 and tracker.rejected == 2


def test_tensor_tracker_holds_its_tensor_on_a_tick_without_triplets():
    """A source without triplets this tick (a panorama every render_every ticks) holds the tensor;
    before the first tensor that is no tensor."""
    L = _wall_points(40, 0)
    rng = np.random.default_rng(4)
    real = TripletSource(_reading(GOAL, L, rng))
    real.set_initial(_reading(P1, L, rng))
    ticks = iter([None, real(_reading((-2.0, 1.0, -0.3), L, rng)), None])
    tracker = TensorTracker(lambda current: next(ticks), normalise="norm", prior=20.0, min_consistency=0.9)
    with pytest.raises(ValueError, match="no panorama yet"):
        tracker.update(None)
    T = tracker.update(None)
    np.testing.assert_allclose(tracker.update(None), T, atol=1e-15)


def test_heading_tracker_follows_phi2_through_pi_whatever_the_undetermined_part():
    """At the goal every a' (x) B(phi2) fits the triplets; a' drifts through a'_1 = 0 and changes
    sign, phi2 turns through pi by the commanded w dt: the tracker stays on phi2."""
    rng = np.random.default_rng(5)
    heading, phi2, w, dt = HeadingTracker(), 2.6, 0.4, 0.1
    for s in range(40):
        a = np.array([1.0, 0.3]) if s == 0 else rng.normal(size=2) * (0.0 if s == 7 else 1.0, 1.0)
        B = np.array([[np.sin(phi2), -np.cos(phi2)], [np.cos(phi2), np.sin(phi2)]])
        got = heading.update(np.einsum("i,jk->ijk", a, B), w * dt)
        assert np.angle(np.exp(1j * (got - phi2))) == pytest.approx(0.0, abs=1e-9), s
        phi2 += w * dt


# --- the phase table -------------------------------------------------------------------------


def _rule(prev: str, tensor: bool, tr: float, det: float, p) -> str:
    """The law's switching rule in words (module docstring): no tensor: start before the first,
    lost after; the position step until tau (decoupling while |det M| >= T_h, scaled by
    T_h_release coming from bounded), then orientation."""
    if not tensor:
        return "start" if prev == "start" else "lost"
    if tr >= p.tau:
        return "orientation"
    threshold = p.T_h * (p.T_h_release if prev == "bounded" else 1.0)
    return "decoupling" if abs(det) >= threshold else "bounded"


@pytest.mark.parametrize("variant", ["paper", "default"])
def test_phase_table_is_the_switching_rule(variant):
    """Every phase x tensor or none x tr before, at and after tau x |det M| on either side of T_h and
    of T_h_release T_h (and undefined)."""
    law = TrifocalServo()
    law.params = p = TrifocalServo.Params(variant=variant)
    dets = [s * f * p.T_h for f in (0.0, 0.5, 1.0, 1.5, 2.0, 2.5) for s in (1, -1)] + [float("nan")]
    for prev in TrifocalServo.PHASES:
        for tensor in (False, True):
            for tr in (0.0, 0.5 * p.tau, p.tau, 2 * p.tau):
                if (prev == "start" and tr > 0) or (prev == "orientation" and tr < p.tau):
                    continue   # not reachable: the first tensor has tr = 0; orientation starts at tau
                for det in dets:
                    k = Tick(t=tr, info={}, T=np.ones((2, 2, 2)) if tensor else None, tr=tr, det=det)
                    assert law.next_phase(prev, k) == _rule(prev, tensor, tr, det, p), (prev, tensor, tr, det)


def test_phase_table_is_the_docstring_table():
    import agents.servo.trifocal_law as mod

    for name, phase in TrifocalServo.PHASES.items():
        assert name in MODES and name in mod.__doc__
        for ex in phase.exits:
            assert ex.to in TrifocalServo.PHASES and f"{ex.when} -> {ex.to}" in mod.__doc__, (name, ex.when)


def test_a_lost_tensor_stops_the_robot():
    """From (3.5, 3.5, 45 deg), in front of the target, with landmarks seen within 8.5 m only, the
    triplets degenerate on the way: the robot stops where it is (v = w = 0, no tensor logged)."""
    r = run_servo("servo_trifocal", [3.5355, 3.5355, 0.7854], steps=120,
                  overrides=("agents[0].sensors.bearing.max_range=8.5",))
    assert r.modes[:2] == ["start", "decoupling"] and r.modes[-1] == "lost"
    lost = [i for i, info in enumerate(r.infos) if info["mode"] == MODES["lost"]]
    assert len(lost) > 20 and all(r.infos[i]["v"] == 0.0 == r.infos[i]["w"] for i in lost)
    assert all(np.isnan(r.infos[i]["T121"]) for i in lost)
    np.testing.assert_array_equal(r.states[lost[0]:], np.broadcast_to(r.states[lost[0]], r.states[lost[0]:].shape))


# --- rendered panoramas ------------------------------------------------------------------


def test_panorama_columns_give_the_bearing_sensors_angles():
    """The renderer's column of a landmark, converted by columns_to_bearings, is the bearing
    sensor's angle of it (both counter-clockwise from the heading), and deck_bearings of it the
    deck's bearing vector."""
    from agents.servo._omni_features import columns_to_bearings
    from swarm.sensing.render import panorama_project

    rng = np.random.default_rng(4)
    P = np.column_stack([rng.uniform(-6, 6, (25, 2)), rng.uniform(0, 2, 25)])
    sensor = make_sensor("bearing", {"kind": "bearing"})
    for pose in [(-4.0, 1.5, -0.2), (1.0, -2.0, 2.9), (0.5, 0.5, -1.7)]:
        x, y, th = pose
        T = np.eye(4)
        T[:3, :3] = [[np.cos(th), -np.sin(th), 0], [np.sin(th), np.cos(th), 0], [0, 0, 1]]
        T[:3, 3] = [x, y, 0.0]
        reading, _ = sensor.observe(T[None], _world(P), np.array([0]), rng)[0]
        ids = np.argmax(reading.desc, axis=1)
        Tc = T.copy()
        Tc[2, 3] = 0.5  # the panorama's mount height changes no azimuth
        uv, _ = panorama_project((1024, 192), Tc, P[ids])
        beta = columns_to_bearings(uv[:, 0], 1024)
        d = np.angle(np.exp(1j * (beta - reading.bearings)))
        np.testing.assert_allclose(d, 0.0, atol=1e-9)
        np.testing.assert_allclose(deck_bearings(beta), bearings_from_world(pose, P[ids, :2]), atol=1e-9)


def _scenario_scene():
    from swarm import config
    from swarm.sensing.scene import _static, parse_planes

    sc = config.load("servo_trifocal", [])
    return _static(parse_planes(list(sc.world.planes)))


def _T_pano(pose, h=0.5):
    x, y, th = pose
    T = np.eye(4)
    T[:3, :3] = [[np.cos(th), -np.sin(th), 0], [np.sin(th), np.cos(th), 0], [0, 0, 1]]
    T[:3, 3] = [x, y, h]
    return T


def test_three_view_sift_matches_are_true_correspondences_and_ransac_finds_the_tensor():
    """SIFT triplets of rendered panoramas (initial, current, target) checked against the scene:
    each target keypoint is back-projected with the rendered depth, projected into the other two
    views, and must land on its matched keypoints' columns; the RANSAC tensor is the true one."""
    from agents.servo._omni_features import OmniTriplets, columns_to_bearings, ransac_trifocal
    from swarm.sensing.render import panorama_project, render_panorama, render_panorama_depth

    scene = _scenario_scene()
    size = (1024, 192)
    poses = [(-4.0, 1.5, -0.2), (-2.5, 1.0, -0.35), (0.0, 0.0, 0.0)]
    imgs = [render_panorama(size, _T_pano(p), scene, noise_sigma=2.0, seed=i) for i, p in enumerate(poses)]
    ot = OmniTriplets(imgs[2])
    ot.set_initial(imgs[0])
    from agents.servo._omni_features import detect, three_view_matches

    f2 = detect(imgs[1])
    i1, i2, i3 = three_view_matches(ot.f1, f2, ot.f3, map31=ot.map31)
    assert len(i3) > 100
    depth = render_panorama_depth(size, _T_pano(poses[2]), scene)
    u3, v3 = ot.f3.points[i3].T
    t = depth[np.round(v3).astype(int), np.round(u3).astype(int)]
    b3 = columns_to_bearings(u3, size[0])
    f = size[0] / (2 * np.pi)
    X = np.column_stack([t * np.cos(b3), t * np.sin(b3), 0.5 + t * ((size[1] - 1) / 2 - v3) / f])  # target = world frame
    good = np.isfinite(t)
    X = np.where(good[:, None], X, 0.0)
    for pose, feats, idx in ((poses[0], ot.f1, i1), (poses[1], f2, i2)):
        uv, _ = panorama_project(size, _T_pano(pose), X)
        du = np.abs(np.angle(np.exp(1j * 2 * np.pi * (uv[:, 0] - feats.points[idx, 0]) / size[0]))) * f
        good &= du < 1.5
    assert good.mean() > 0.9, good.mean()
    r1, r2, r3 = ot.triplets(imgs[1])
    T, inl = ransac_trifocal(r1, r2, r3, np.random.default_rng(0), 2.0 * 2 * np.pi / size[0])
    assert inl.mean() > 0.85
    assert _aligned_error(T, trifocal1d_from_world(*poses)) < 0.02


def test_ransac_rejects_wrong_triplets():
    from agents.servo._omni_features import ransac_trifocal

    L = _wall_points(60, 2)
    poses = [(-4.0, 1.5, -0.2), (-2.0, 0.5, -0.4), (0.0, 0.0, 0.0)]
    r1, r2, r3 = (bearings_from_world(p, L) for p in poses)
    bad = np.arange(60) % 3 == 0
    r2 = r2.copy()
    r2[bad] = np.roll(r2[bad], 1, axis=0)  # a third of the current bearings matched to another point
    T, inl = ransac_trifocal(r1, r2, r3, np.random.default_rng(1), 0.005)
    assert np.array_equal(inl, ~bad)
    assert _aligned_error(T, trifocal1d_from_world(*poses)) < 1e-9
    with pytest.raises(ValueError, match=">= 7"):
        ransac_trifocal(r1[:6], r2[:6], r3[:6], np.random.default_rng(1), 0.005)


RENDERED = ("agents[0].sensors.bearing.render=true", "agents[0].params.features=image",
            "agents[0].sensors.bearing.width=512", "agents[0].sensors.bearing.height=96",
            "agents[0].sensors.bearing.render_every=2")


@pytest.mark.slow
def test_converges_from_rendered_panoramas_with_sift():
    # 512 x 96 px panoramas, 2 grey levels of image noise, a new image every 2nd tick (the
    # benchmark's 1024 x 192, every tick, is ~4x slower); measured 0.92 cm, 0.11 deg from A
    r = run_servo("servo_trifocal", POSES["A"], steps=400, overrides=RENDERED)
    assert r.pos_err < 0.04 and r.head_err < 1.0, (r.pos_err, r.head_err)
    assert r.modes[0] == "start" and r.modes[-1] == "orientation"
    inl = [i["inliers"] for i in r.infos if np.isfinite(i["inliers"])]
    assert min(inl) >= 30  # enough RANSAC inliers all along, at the goal too


def test_rendered_features_need_the_panorama():
    with pytest.raises(Exception, match="render: true"):
        run_servo("servo_trifocal", POSES["A"], steps=2, overrides=("agents[0].params.features=image",))
