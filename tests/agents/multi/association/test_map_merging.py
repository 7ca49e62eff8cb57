"""Map merging: relative-position sensor, frame conversions, stereo local maps, and the scenario
against ground truth."""

from __future__ import annotations

import numpy as np
from hypothesis import given, settings, strategies as st

from agents.geometry import rot2, wrap
from agents.multi.map_merging import relative_heading, stereo_local_map, to_common
from swarm.config import load
from swarm.runtime.tick import Simulation, build_world
from swarm.sensing.sensors import make_sensor
from swarm_factories import run_scenario

PROP = settings(max_examples=40, deadline=None)
angle = st.floats(-np.pi, np.pi)
coord = st.floats(-5, 5)


@PROP
@given(coord, coord, angle, coord, coord, angle)
def test_relative_heading_from_mutual_measurements(xi, yi, ti, xj, yj, tj):
    pi, pj = np.array([xi, yi]), np.array([xj, yj])
    if np.linalg.norm(pi - pj) < 1e-3:
        return
    z_ij = rot2(ti).T @ (pj - pi)
    z_ji = rot2(tj).T @ (pi - pj)
    assert abs(wrap(relative_heading(z_ij, z_ji) - (tj - ti))) < 1e-9


@PROP
@given(coord, coord, angle, coord, coord, angle)
def test_to_common_moves_body_points_into_the_anchor_frame(xa, ya, ta, xi, yi, ti):
    rng = np.random.default_rng(0)
    world_pts = rng.uniform(-5, 5, (6, 3))
    body = world_pts.copy()
    body[:, :2] = (world_pts[:, :2] - [xi, yi]) @ rot2(ti)            # R_i^T (p - p_i)
    pose_in_anchor = np.r_[rot2(ta).T @ (np.array([xi, yi]) - [xa, ya]), ti - ta]
    expect = world_pts.copy()
    expect[:, :2] = (world_pts[:, :2] - [xa, ya]) @ rot2(ta)
    assert np.allclose(to_common(pose_in_anchor, body), expect)


def _world(n=4):
    sc = load("map_merging", [f"agents[0].count={n}", f"agents[0].init.poses={[[0, 0, 0.3], [1.5, 0.5, 2.0], [2.5, -1, -1], [0.5, 2, 3]][:n]}"])
    return sc, build_world(sc)


def test_relative_robots_sensor_gives_body_frame_positions():
    sc, world = _world()
    s = make_sensor("ranges", {"kind": "relative_robots", "noise": 0.0, "max_range": 2.0})
    T = world.poses()
    out = s.observe(T, world, np.arange(4), np.random.default_rng(0))
    P = world.positions()
    for i, (reading, truth) in enumerate(out):
        d = np.linalg.norm(P - P[i], axis=1)
        expect_ids = [world.ids[j] for j in range(4) if j != i and d[j] <= 2.0]
        assert reading.ids == expect_ids
        for j_id, xy in zip(reading.ids, reading.xy):
            j = world.ids.index(j_id)
            assert np.allclose(xy, (T[i, :3, :3].T @ (P[j] - P[i]))[:2])
    noisy = make_sensor("ranges", {"kind": "relative_robots", "noise": 0.1}).observe(T, world, np.arange(4), np.random.default_rng(1))
    err = np.concatenate([r.xy - t["xy"] for r, t in noisy])
    assert 0.03 < err.std() < 0.2


def test_stereo_local_map_matches_true_landmarks():
    sc = load("map_merging", ["agents[0].sensors.stereo.noise_px=0.0", "agents[0].sensors.stereo.desc_noise=0.0"])
    sim = Simulation(sc)
    sim.reset()
    obs, truths = sim.sensing.observe(sim.world, np.random.default_rng(0))
    from swarm.sensing.sensors import Mount

    T_body_mid = Mount(**sc.agents[0].sensors["stereo"]["mount"]).transform()
    T = sim.world.poses()
    total = 0
    for i in range(len(T)):
        pts, desc, idx = stereo_local_map(obs[i]["stereo"], T_body_mid, 0.6, 2.0)
        total += len(pts)
        ids = truths[i]["stereo"]["left"]["ids"][idx]
        true_body = (sim.world.landmarks.points[ids] - T[i, :3, 3]) @ T[i, :3, :3]
        assert len(pts) == 0 or np.max(np.linalg.norm(pts - true_body, axis=1)) < 1e-6
    assert total > 30
    sim.close()


def test_scenario_common_frame_and_merged_map_converge():
    sc = load("map_merging", ["sim.steps=40"])
    sim = Simulation(sc)
    sim.reset()
    hist = []
    for _ in range(sc.sim.steps):
        r = sim.step()
        m = dict(r.metrics, n=int(np.sum(~np.isnan(r.decisions[0].info["mm_map_label"]))))
        hist.append((r.decisions[0].info["mm_iter"], m))
    sim.close()
    by_iter = {}
    for it, m in hist:
        by_iter.setdefault(it, m)
    assert by_iter[20]["assoc_done"] == 1.0
    assert by_iter[20]["mm_pose_error"] < 0.1                   # relative noise 0.08 m
    assert by_iter[20]["mm_map_error"] < 0.3                    # median over merged landmarks
    assert by_iter[20]["n"] > 2 * by_iter[5]["n"]               # the map grows as robots join the frame
    assert by_iter[20]["mm_map_error_mean"] < by_iter[5]["mm_map_error_mean"]
    informed = [d.info["mm_informed"] for d in r.decisions]
    assert all(informed)


def test_map_merging_identical_on_both_executors():
    out = {}
    for ex in ("inprocess", "processes"):
        _, res = run_scenario("map_merging", ["sim.steps=14", f"sim.executor={ex}", "agents[0].count=4",
                                              "agents[0].init.poses=[[-4.5, -0.5, 0.3], [-2.5, 0.8, 2.0], [-0.8, -1.0, -1.2], [1.0, 0.6, 3.0]]"])
        out[ex] = [np.concatenate([np.ravel(d.info["mm_map"]), d.info["mm_pose"], np.ravel(d.info["labels"])]) for d in res[-1].decisions]
    assert all(np.array_equal(a, b, equal_nan=True) for a, b in zip(out["inprocess"], out["processes"]))


def _final(overrides) -> dict:
    return run_scenario("map_merging", overrides)[1][-1].metrics


def test_common_frame_and_merged_map_under_latency_and_loss():
    for o in ("comms.latency=1", "comms.loss=0.3"):
        m = _final([o])
        assert m["assoc_done"] == 1.0, o
        assert m["mm_unmerged"] == 0.0, o                      # every landmark the graph allowed is merged
        assert m["mm_pose_error"] < 0.1 and m["mm_map_error"] < 0.3, o


def test_map_error_counts_the_landmarks_left_unmerged():
    """Association that links nothing: each robot's landmarks sit alone in the merged map, each
    entry close to its landmark (the mean error of the entries looks fine), but none of the
    shared landmarks is merged: mm_unmerged is 1 and the median error infinite."""
    m = _final(["agents[0].params.association.max_dist=0.01"])
    assert m["assoc_done"] == 1.0 and m["mm_map_error_mean"] < 0.3
    assert m["mm_unmerged"] == 1.0 and m["mm_map_error"] == float("inf")
