"""The behaviour in the simulator: invariants at every step, convergence, noise, comparison with
heading_consensus, message loss on a switching graph, and the two executors."""

from __future__ import annotations

import numpy as np
import pytest
from epicons_helpers import SMALL, run, spread_deg

from agents.multi.epipole_geometry import wrap
from comms.graph import CommGraph
from swarm import config

METRICS = "metrics=[heading_spread, epipole_estimate_error, epipole_antisymmetry, epipole_sum_w, epipole_connectivity]"


def pairs(decision) -> dict[int, tuple[float, float, float, float]]:
    """neighbour index -> (d_ij, w_ij, e_ij, e_ji) from a Decision.info."""
    info = decision.info
    nb = np.asarray(info["pair_nbr"])
    return {int(nb[c]): (info["pair_d"][c], info["pair_w"][c], info["pair_e_ij"][c], info["pair_e_ji"][c])
            for c in np.flatnonzero(np.isfinite(nb))}


@pytest.fixture(scope="module")
def static_run():
    return run(SMALL + ["seed=0", METRICS], 70)


@pytest.mark.slow
def test_invariants_at_every_step_noise_free(static_run):
    results, _ = static_run
    used = 0
    for r in results[1:]:
        per = [pairs(d) for d in r.decisions]
        for i, p in enumerate(per):
            for j, (d, w, e_ij, e_ji) in p.items():
                used += 1
                back = per[j].get(i)
                assert back is not None, "links are symmetric without loss"
                assert w + back[1] == pytest.approx(0.0, abs=1e-6) or abs(abs(w) - np.pi) < 1e-6   # w_ij = -w_ji
                assert d + back[0] == pytest.approx(0.0, abs=1e-6)
                if np.sign(e_ij) == np.sign(e_ji):                                               # slides' property
                    assert abs(d) < np.pi / 2
        assert abs(sum(d.info["w_i"] for d in r.decisions)) < 1e-6                               # sum_i w_i = 0
        assert r.metrics["epipole_estimate_error"] < 1e-4                                        # w_ij = true theta_ij
        assert r.metrics["epipole_antisymmetry"] < 1e-4
    assert used > 100


def test_converges_below_one_degree_noise_free(static_run):
    results, _ = static_run
    assert spread_deg(results[0]) > 90                        # from widely spread random headings
    assert min(r.metrics["epipole_connectivity"] for r in results[1:]) > 0
    assert spread_deg(results[-1]) < 1.0


@pytest.mark.slow
def test_half_pixel_noise_stays_within_bound():
    """0.5 px noise: the spread settles below 3 deg (measured ~0.5-1 deg, see the report)."""
    results, _ = run(SMALL + ["seed=0", "agents[0].sensors.camera.noise_px=0.5", METRICS], 70)
    tail = [spread_deg(r) for r in results[-15:]]
    assert max(tail) < 3.0
    assert max(r.metrics["epipole_estimate_error"] for r in results[-15:]) < 5.0


RENDERED = [
    "agents[0].count=3", "seed=1", "world.landmarks=[]",
    "world.planes=[" + ",".join(
        f"{{kind: wall, p0: [{a}, {b}], p1: [{c}, {d}], height: 3, seed: {i + 1}, texels_per_metre: 30}}"
        for i, (a, b, c, d) in enumerate([(-6, -6, 6, -6), (6, -6, 6, 6), (6, 6, -6, 6), (-6, 6, -6, -6)]))
    + ", {kind: box, center: [2.5, 1.0, 0.5], size: [1, 1, 1], seed: 5},"
      " {kind: box, center: [-1.5, 3.0, 0.6], size: [1.2, 1.2, 1.2], seed: 6}]",
    "agents[0].sensors.camera={kind: pinhole, fx: 140, fy: 140, u0: 320, v0: 160, width: 640, height: 320,"
    " render: true, mount: {look: forward, position: [0, 0, 0.3]}}",
    "agents[0].params.features=image", "agents[0].params.max_features=500", "agents[0].params.K=0.5",
    "agents[0].params.min_inlier_ratio=0.15", "agents[0].params.ransac_threshold=1.5",
    "agents[0].init.random.low=[-1.5, -1.5, -0.6]", "agents[0].init.random.high=[1.5, 1.5, 0.6]",
]


@pytest.mark.slow
def test_rendered_images_with_opencv_features():
    """Features from rendered images (SIFT on CameraReading.image, matched by descriptor): the
    spread of three robots falls from ~64 deg below 5 deg."""
    results, _ = run(RENDERED + [METRICS], 30)
    assert spread_deg(results[0]) > 30
    assert min(r.metrics["epipole_connectivity"] for r in results[1:]) > 0
    assert max(spread_deg(r) for r in results[-5:]) < 5.0
    assert np.median([r.metrics["epipole_estimate_error"] for r in results[1:]]) < 8.0


@pytest.mark.slow
def test_calibrated_latest_pairing_matches_heading_consensus():
    """beta = alpha, robots' own current image with the neighbour's last one: the headings follow
    heading_consensus (compass headings exchanged) from the same initial poses, to 1e-6 rad."""
    init = ["agents[0].count=5", "agents[0].init.random.low=[-1.5, -1.5, -1.0]",
            "agents[0].init.random.high=[1.5, 1.5, 1.0]", "agents[0].init.random.min_separation=0.5", "seed=2"]
    ep, _ = run(SMALL[1:3] + init + ["agents[0].params.pairing=latest"], 40)
    hc, _ = run(init + ["comms.range=4.0", "agents[0].params.v=0.0"], 40, scenario="heading_consensus")
    for a, b in zip(ep, hc):
        assert all(d.info["links"] == d.info["neighbours"] for d in a.decisions)  # every comm link is a vision link
        assert np.allclose(wrap(a.world.states[0][:, 2] - b.world.states[0][:, 2]), 0.0, atol=1e-6)
    # the synchronous (invariant-preserving) pairing acts one step later: same trajectory within 5 deg (3.5 measured)
    sy, _ = run(SMALL[1:3] + init, 40)
    dev = max(np.max(np.abs(wrap(a.world.states[0][:, 2] - b.world.states[0][:, 2]))) for a, b in zip(sy, hc))
    assert 1e-6 < np.degrees(dev) < 5.0


@pytest.mark.slow
def test_switching_graph_with_message_loss():
    """20 % loss, robots driving at 0.3 m/s with a 2.5 m range: the comm graph switches, the
    union of usable links over time is connected and the headings reach 1 deg."""
    results, sim = run(SMALL + ["seed=0", "comms.loss=0.2", "comms.range=2.5", "agents[0].params.v=0.3",
                                "agents[0].params.K=0.5", METRICS], 150)
    edges = {(min(i, j), max(i, j)) for r in results for i, d in enumerate(r.decisions) for j in pairs(d)}
    assert CommGraph.from_edges(5, np.array(sorted(edges))).is_connected()
    assert sum(len(r.links.dropped) for r in results) > 50          # messages were lost
    switched = {tuple(map(tuple, r.graph.edges)) for r in results}
    assert len(switched) > 1                                          # the graph switched
    assert spread_deg(results[-1]) < 1.0


@pytest.mark.slow
def test_uncalibrated_beta_converges_from_a_half_circle():
    results, _ = run(SMALL + ["seed=0", "agents[0].params.beta=320", "agents[0].init.random.low=[-1.5, -1.5, -1.4]",
                              "agents[0].init.random.high=[1.5, 1.5, 1.4]", METRICS], 70)
    assert spread_deg(results[0]) > 60
    assert spread_deg(results[-1]) < 1.0
    assert max(r.metrics["epipole_antisymmetry"] for r in results[1:]) < 1e-4
    assert max(r.metrics["epipole_sum_w"] for r in results[1:]) < 1e-6


def test_same_bits_inprocess_and_processes():
    from swarm.runtime.factory import make_executor

    ov = SMALL + ["seed=0", "comms.loss=0.2", "agents[0].params.v=0.1", "agents[0].sensors.camera.noise_px=0.5"]
    a, _ = run(ov, 12)
    b, _ = run(ov, 12, executor=make_executor("processes"))
    for ra, rb in zip(a, b):
        assert np.array_equal(ra.world.states[0], rb.world.states[0])
        for da, db in zip(ra.decisions, rb.decisions):
            assert np.array_equal(da.info["pair_w"], db.info["pair_w"], equal_nan=True)


@pytest.mark.parametrize("override, field", [
    ("agents[0].params.ambiguity=both", "agents[0].params.ambiguity"),
    ("agents[0].params.beta=-1", "agents[0].params.beta"),
    ("agents[0].params.min_inliers=5", "agents[0].params.min_inliers"),
])
def test_bad_params_name_the_field(override, field):
    with pytest.raises(config.ConfigError, match=field.replace("[", r"\[").replace("]", r"\]")):
        config.load("epipole_consensus", [override])


def test_image_features_need_render():
    with pytest.raises(ValueError, match="render"):
        run(SMALL + ["agents[0].params.features=image"], 1)


@pytest.mark.slow
def test_two_step_latency_keeps_the_invariants():
    """Messages two steps late: each robot pairs them with its own image of the same step."""
    results, _ = run(SMALL + ["seed=0", "comms.latency=2", METRICS], 90)
    assert all(r.metrics["epipole_antisymmetry"] < 1e-4 and r.metrics["epipole_estimate_error"] < 1e-4 for r in results)
    assert all(r.metrics["epipole_sum_w"] < 1e-6 for r in results)
    assert spread_deg(results[-1]) < 1.0
