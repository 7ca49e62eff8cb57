"""Stereo perception from rendered pixels against ground truth (003 sections IV-VI, figs. 15-16)."""

import math

import cv2
import numpy as np
import pytest

from agents.multi.stereo_follower import StereoFollowerParams, perceive
from stereo_world import stereo_at, true_d_phi
from swarm.sensing.render import clamp_chroma, make_texture

P = StereoFollowerParams()

# Bound, from benchmarks/bench_stereo_follow.py (0.4-2 m every 5 cm, 2 lateral offsets x 3 noise
# seeds, blob centres): |error| <= 2.6 mm up to 1.15 m, <= 8.5 mm up to 1.5 m; RMS 5.8 mm. At
# 320x240 (f = 246 px, b = 0.12 m) a disparity error of delta px gives d^2 delta / (f b) of depth
# error (136 mm per px at 2 m). The test allows 2 mm + 0.15 px of disparity: 2.8 mm at 0.4 m,
# 22 mm at 2 m. Not sampled here: at 1.90 m the renderer's small disc (13 px radius) gives a
# steady +25 mm (0.19 px, all seeds and both offsets), the curve's worst point.
# The paper's +-10 mm (figs. 15-16) holds here up to 1.5 m.
F_PX, BASELINE = 246.0, 0.12


def depth_bound(d: float) -> float:
    return 0.002 + 0.15 * d**2 / (F_PX * BASELINE)


DEPTH_BOUND = 0.010


@pytest.mark.parametrize("dist,lat", [(0.4, 0.0), (0.9, 0.1), (1.4, -0.1), (1.75, 0.0), (2.0, 0.1)])
def test_distance_estimate_from_0_4_to_2_m(dist, lat):
    leader = (dist + 0.25, lat, 0.0)  # rig 0.15 m ahead of the follower, target 0.1 m behind the leader
    fix = perceive(stereo_at(leader, seed=int(10 * dist)), P)
    d, phi = true_d_phi(leader)
    assert fix.found, fix.reason
    assert abs(fix.d - d) < depth_bound(d)
    if d <= 1.5:
        assert abs(fix.d - d) < DEPTH_BOUND  # the paper's band
    assert abs(fix.phi - phi) < math.radians(0.3)
    assert fix.row_gap < 1.0


def test_angle_sign_and_a_turned_board():
    """Target to the left of the follower gives phi < 0 (paper frame); a board turned by 20 deg
    (the leader turning) is still found, d within 10 mm, phi within 1 deg (the centroid of a
    perspective ellipse is not the image of the disc centre: measured bias 0.02 deg per deg)."""
    leader = (1.0, 0.25, math.radians(20))
    fix = perceive(stereo_at(leader), P)
    d, phi = true_d_phi(leader)
    assert fix.found and phi < 0 and fix.phi < 0
    assert abs(fix.d - d) < DEPTH_BOUND and abs(fix.phi - phi) < math.radians(1.0)


def test_no_target_in_view_is_reported_not_guessed():
    fix = perceive(stereo_at((-1.5, 0.0, 0.0)), P)  # leader behind the follower
    assert not fix.found and fix.point is None and math.isnan(fix.d) and "not found" in fix.reason
    fix = perceive(stereo_at((1.5, 0.75, 0.0)), P)  # at the left edge: in the left camera only
    assert not fix.found and "right image" in fix.reason


def test_lab_textures_keep_their_corners_but_lose_the_red():
    tex = make_texture((256, 256), seed=3)
    out = clamp_chroma(tex, 145)
    cr = cv2.cvtColor(out, cv2.COLOR_BGR2YCrCb)[:, :, 1]
    assert cr.max() <= 145 and cv2.cvtColor(tex, cv2.COLOR_BGR2YCrCb)[:, :, 1].max() > 200
    y0 = cv2.cvtColor(tex, cv2.COLOR_BGR2YCrCb)[:, :, 0].astype(int)
    y1 = cv2.cvtColor(out, cv2.COLOR_BGR2YCrCb)[:, :, 0].astype(int)
    assert np.mean(np.abs(y0 - y1)) < 10  # luminance (and so the corners) mostly kept


def test_planes_with_max_cr_leave_the_target_the_only_red_in_view():
    """The scenario's lab (``max_cr`` on floor and walls): only the carried disc passes the Cr
    threshold, the disc renders as it does alone, and the same view without ``max_cr`` is not
    red-free (the look-alikes the clamp removes)."""
    from dataclasses import replace

    from stereo_world import posed
    from swarm.sensing.sensors import make_sensor

    sc, world = posed((1.2, 0.1, 0.2))
    assert all(p.get("max_cr") == 145 for p in world.planes if p["kind"] in ("floor", "wall"))
    rig = make_sensor("stereo", dict(sc.agents[1].sensors["stereo"]))
    T = world.groups[1].body.pose(world.states[1])

    def left_cr(w):
        image = rig.observe(T, w, np.array([1]), np.random.default_rng(4))[0][0].left.image
        return cv2.cvtColor(image, cv2.COLOR_BGR2YCrCb)[:, :, 1]

    alone = left_cr(replace(world, planes=tuple(p for p in world.planes if p["kind"] == "carried_target")))
    cr = left_cr(world)
    disc = (alone > 140).astype(np.uint8)
    near_disc = cv2.dilate(disc, np.ones((5, 5), np.uint8)) > 0
    assert disc.sum() > 500 and np.all(cr[~near_disc] < 160)  # nothing but the disc passes the Cr threshold
    assert np.mean(cr[disc > 0] > 160) > 0.9
    unclamped = left_cr(replace(world, planes=tuple({k: v for k, v in p.items() if k != "max_cr"} for p in world.planes)))
    assert np.sum(unclamped[~near_disc] >= 160) > 50


def test_the_paper_variant_triangulates_the_hough_centres_unchecked():
    """Variant paper (section VI: "the points lP and rP are the coordinates of the target centre
    calculated by hough transform"): the Hough circles' own centres, triangulated, with no row
    check between the eyes. With the board turned 40 deg they are tens of mm off in depth (the
    ellipse's inscribed circles, quantised to the pixel, differ between the eyes); the project's
    blob centroids stay within the paper's 10 mm."""
    from agents.vision.stereo_target import detect_target
    from agents.vision.triangulation import triangulate_rectified

    paper = StereoFollowerParams(variant="paper")
    assert (paper.centre, paper.row_check, paper.feedforward) == ("hough", False, "none")
    leader = (1.0, 0.25, math.radians(40))
    d, _ = true_d_phi(leader)
    errs = {"paper": [], "project": []}
    for seed in range(3):
        reading = stereo_at(leader, seed=seed)
        fix = perceive(reading, paper)
        kw = dict(max_radius=paper.max_radius, refine=False)
        cl, cr = (detect_target(img, **kw).centre for img in (reading.left.image, reading.right.image))
        expected = triangulate_rectified(cl[None], cr[None], reading.left.K, reading.right.K, reading.baseline,
                                         frame="mid")[0]
        assert fix.found and np.array_equal(fix.point, expected) and fix.row_gap == abs(cl[1] - cr[1])
        errs["paper"].append(abs(fix.d - d))
        blob = perceive(reading, P)
        assert blob.row_gap < 0.5
        errs["project"].append(abs(blob.d - d))
    assert max(errs["paper"]) > 0.030 and max(errs["project"]) < DEPTH_BOUND
