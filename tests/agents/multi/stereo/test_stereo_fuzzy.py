"""FLC1 / FLC2 of 003 eqs. (51)-(55): membership sets, weighted-average defuzzification, config."""

import math

import numpy as np
import pytest
from hypothesis import given
from hypothesis import strategies as st

from agents.multi.fuzzy_follow import FLC1_LABELS, FLC2_LABELS, FuzzyFollowParams, FuzzySets, defuzzify, flc, memberships
from agents.multi.stereo_follower import StereoFollowerParams, fuzzy_law
from stereo_world import PROPERTY
from swarm.config import ConfigError, load

P = FuzzyFollowParams()


def test_the_paper_s_labels_and_rule_counts():
    assert FLC1_LABELS == ("NS", "VNS", "ZE", "VPS", "PS", "PM", "PB", "VPB")  # Table 1, 8 sets
    assert FLC2_LABELS == ("NB", "NM", "NS", "ZE", "PS", "PM", "PB")  # Table 1, 7 sets
    assert len(P.flc1.centres) == len(P.flc1.outputs) == 8
    assert len(P.flc2.centres) == len(P.flc2.outputs) == 7


@PROPERTY
@given(e=st.floats(-3.0, 3.0), which=st.sampled_from(["flc1", "flc2"]))
def test_memberships_are_a_partition_with_at_most_two_rules_firing(e, which):
    c = getattr(P, which).centres
    mu = memberships(e, c)
    assert np.all(mu >= 0) and np.all(mu <= 1)
    assert math.isclose(mu.sum(), 1.0, abs_tol=1e-12)
    assert np.count_nonzero(mu) <= 2
    nz = np.flatnonzero(mu)
    assert len(nz) < 2 or nz[1] == nz[0] + 1  # adjacent sets only


@PROPERTY
@given(e=st.floats(-3.0, 3.0), which=st.sampled_from(["flc1", "flc2"]))
def test_weighted_average_is_the_interpolation_of_the_singletons(e, which):
    """Eq. (55) with triangular sets crossing at 0.5 equals piecewise-linear interpolation."""
    s = getattr(P, which)
    assert math.isclose(flc(e, s), float(np.interp(e, s.centres, s.outputs)), abs_tol=1e-12)


def test_set_peaks_give_their_own_rule_and_defuzzify_by_eq_55():
    for c, u in zip(P.flc1.centres, P.flc1.outputs):
        mu = memberships(c, P.flc1.centres)
        assert mu.max() == 1.0 and math.isclose(flc(c, P.flc1), u)
    mu = np.array([0.25, 0.75, 0.0])
    assert math.isclose(defuzzify(mu, [1.0, 3.0, 100.0]), 2.5)
    with pytest.raises(ValueError, match="no rule fires"):
        defuzzify(np.zeros(3), [1.0, 2.0, 3.0])


def test_fuzzy_law_signs_in_the_paper_frame():
    p = StereoFollowerParams(controller="fuzzy")
    v, w = fuzzy_law(0.9, 0.0, p)
    assert v > 0 and w == 0.0  # too far: drive forward
    v, w = fuzzy_law(0.3, 0.0, p)
    assert v < 0  # too close: back up
    assert fuzzy_law(0.5, 0.0, p) == (0.0, 0.0)  # at d_d, on the axis: rest
    _, w = fuzzy_law(0.5, math.radians(-10), p)
    assert w > 0  # target to the left (phi < 0): turn left (counter-clockwise)
    _, w = fuzzy_law(0.5, math.radians(10), p)
    assert w < 0


def test_sets_are_configurable_and_checked():
    custom = FuzzyFollowParams(flc1=FuzzySets(centres=[-0.3, -0.1, 0.0, 0.1, 0.2, 0.4, 0.8, 1.6],
                                              outputs=[-0.3, -0.1, 0.0, 0.2, 0.3, 0.4, 0.5, 0.6]))
    assert math.isclose(flc(0.05, custom.flc1), 0.1)
    with pytest.raises(ValueError, match="flc1.centres: must be strictly increasing"):
        FuzzyFollowParams(flc1=FuzzySets(centres=[0, -0.1, 0.0, 0.1, 0.2, 0.4, 0.8, 1.6], outputs=[0.0] * 8))
    with pytest.raises(ValueError, match="flc2.outputs: expected 7 numbers"):
        FuzzyFollowParams(flc2=FuzzySets(centres=[-3, -2, -1, 0, 1, 2, 3], outputs=[0.0] * 6))


def test_bad_sets_in_a_scenario_are_one_line_errors_naming_the_field():
    with pytest.raises(ConfigError) as e:
        load("stereo_follow_circle", ["agents[1].params.fuzzy.flc2.centres=[-3, -2, -1, 0.5, 1, 2, 3]"])
    msg = str(e.value)
    assert "\n" not in msg and "agents[1].params" in msg and "flc2.centres" in msg and "ZE" in msg
    with pytest.raises(ConfigError, match=r"agents\[1\]\.params\.controller"):
        load("stereo_follow_circle", ["agents[1].params.controller=pid"])
    with pytest.raises(ConfigError, match=r"agents\[1\]\.params\.fuzzy\.flc1\.centre: unknown key"):
        load("stereo_follow_circle", ["agents[1].params.fuzzy.flc1.centre=[1]"])
    sc = load("stereo_follow_circle", ["agents[1].params.controller=fuzzy"])
    assert sc.agents[1].params["controller"] == "fuzzy"
