"""Global behaviour of the ground laws on a small fixed subset of the grid of starts (issue 20).

The full study is benchmarks/bench_servo_grid.py (benchmarks/out/servo_grid_tables.md); here a few
starts of its grid per law, each set one batch (one simulation, a robot per start), asserting the
success counts measured there. Success: within 2 cm and 1 deg of the goal (noise-free), the FoV
laws keeping every target point in the image once started, visual memory within 0.3 m of the route.
"""

from __future__ import annotations

from dataclasses import replace

import numpy as np
import pytest

from agents import events as ev
from servo_grid import LOST, SEARCH, laws, run_batch, start_region

LAWS = laws()


def grid(law: str, *idx: int) -> list[tuple[float, float, float]]:
    return [LAWS[law].starts[i] for i in idx]


def test_grid_covers_the_issue_ranges():
    """>= 24 starts per law, 1-7 m from the goal (visual memory: about its first key), headings
    over the whole circle (every 360/n degrees once)."""
    for name, law in LAWS.items():
        assert len(law.starts) >= (6 if name == "visual_memory_omni" else 24), name
        if name.startswith("visual_memory"):
            continue
        r = [np.hypot(s[0] - law.goal[0], s[1] - law.goal[1]) for s in law.starts]
        assert min(r) == pytest.approx(1.0, abs=1e-3) and max(r) <= 7.0 + 1e-3, name
        h = np.sort(np.mod([s[2] for s in law.starts], 2 * np.pi))
        assert np.allclose(np.diff(h), 2 * np.pi / len(h), atol=1e-3), name


def test_start_region_names_distance_bearing_heading():
    law = LAWS["homography"]
    assert start_region(law, (-3.0, 0.0, np.pi / 2)) == "r=3.0 m, bearing +0, heading +90 deg"


@pytest.mark.slow  # closed loops from several starts
def test_homography_reaches_the_goal_from_starts_that_do_not_see_the_target():
    """3 m behind the goal at -27 ... 27 deg, headings 150, 135, -150, 105 deg (the target behind
    or beside the camera): the search turns to it, the law converges (4 of 4; before the search
    the law stopped at once: no matches)."""
    out = run_batch(LAWS["homography"], grid("homography", 7, 8, 9, 10), 0.0, 0)
    assert all(o.ok for o in out), [(o.start, o.pos_err, o.head_err, o.said) for o in out]
    assert all(o.searched for o in out)


def test_homography_paper_variant_does_not_search():
    """The paper variant starts from the first image as it comes: from a start facing away from
    the target it has no matches and stops, where the default converges."""
    law = replace(LAWS["homography"], overrides=("agents[0].params.variant=paper",))
    out = run_batch(law, grid("homography", 8), 0.0, 0, steps=60)
    assert not out[0].ok and any(k.matches(out[0].said) for k in LOST)


@pytest.mark.slow  # closed loops from several starts
def test_epipolar_from_close_starts():
    """1 m behind the goal, -27 ... 27 deg, headings -30, -165, 15, -135 deg: FM 4 of 4 (two of
    them face away from the target: the search turns first)."""
    out = run_batch(LAWS["epipolar"], grid("epipolar", 1, 2, 3, 4), 0.0, 0)
    assert sum(o.ok for o in out) == 4, [(o.start, o.pos_err, o.head_err, o.said) for o in out]


@pytest.mark.slow
def test_epipole_homography_from_close_starts():
    """The same starts for E+H: 4 of 4."""
    out = run_batch(LAWS["epipole_homography"], grid("epipole_homography", 1, 2, 3, 4), 0.0, 0)
    assert sum(o.ok for o in out) == 4, [(o.start, o.pos_err, o.head_err, o.said) for o in out]


def test_epipolar_says_when_the_start_is_outside_its_region():
    """45 deg off the target's axis, 1 m: the law says so once at the start (one line)."""
    out = run_batch(LAWS["epipolar"], grid("epipolar", 0), 0.0, 0, steps=30)
    said = [f for e in out[0].events if (f := ev.OUTSIDE_EPIPOLAR_REGION.fields(e))]
    assert len(said) == 1 and said[0]["deg"] == 45


def test_fov_three_step_hands_over_outside_the_straight_line_region():
    """The issue's start (-1.5, -0.8, 0.5 rad): the straight line would lose 11 of 40 target
    points; the 3-step law hands over to the 5-step (T-curves), which keeps all 40 in view."""
    out = run_batch(LAWS["fov_3step"], [(-1.5, -0.8, 0.5)], 0.0, 0)[0]
    assert [f["to"] for e in out.events if (f := ev.HANDS_OVER.fields(e))] == ["servo_fov_5step"]
    assert out.fov_lost == 0


@pytest.mark.slow  # closed loops from several starts
def test_fov_five_step_from_the_grid():
    """3 m behind the goal, -27 ... 27 deg: 4 of 4 (the 5-step hands the starts near the axis to
    the 3-step, approaches along the line of sight where its spirals do not meet)."""
    out = run_batch(LAWS["fov_5step"], grid("fov_5step", 7, 8, 9, 10), 0.0, 0)
    assert all(o.ok for o in out), [(o.start, o.pos_err, o.head_err, o.fov_lost, o.said) for o in out]


def test_search_marks_its_steps():
    """The grid's FoV count starts when the law does: the search's decisions carry mode 11."""
    from agents.servo.modes import MODES

    assert MODES["search"] == SEARCH


@pytest.mark.slow
def test_visual_memory_omni_follows_the_route():
    """The omnidirectional visual memory from the shipped start: the whole route, within 2 cm of
    the last key pose and 0.3 m of the route (measured 1.9 cm, 6 cm)."""
    law = LAWS["visual_memory_omni"]
    out = run_batch(law, [(-3.05, -1.95, 0.05)], 0.0, 0)[0]
    assert out.ok, (out.pos_err, out.route_dev, out.events[-3:])
    assert [f["key"] for e in out.events if (f := ev.KEY_IMAGE.fields(e))] == list(range(1, 11))
