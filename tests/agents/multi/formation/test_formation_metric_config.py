"""The formation metric against known cases, and clear one-line errors for bad input."""

from __future__ import annotations

import numpy as np
import pytest
from formation_case import PROPERTY, SHAPES, moved, raw
from hypothesis import given
from hypothesis import strategies as st

from swarm import config
from swarm.metrics.formation import formation_errors, rigid_align_2d


@PROPERTY
@given(st.sampled_from(sorted(SHAPES)), st.floats(-2, 2), st.floats(-2, 2), st.floats(-np.pi, np.pi))
def test_a_rigidly_moved_formation_has_zero_error_and_unit_scale(shape, dx, dy, dth):
    e = formation_errors(np.asarray(moved(SHAPES[shape], dx, dy, dth)), np.asarray(SHAPES[shape]))
    assert e["shape"] < 1e-9 and e["orientation"] < 1e-6 and abs(e["scale"] - 1) < 1e-9


def test_known_errors_of_a_scaled_a_turned_and_a_mirrored_formation():
    f = np.asarray(SHAPES["square"])
    big = f.copy()
    big[:, :2] *= 1.1
    e = formation_errors(big, f)
    assert np.isclose(e["shape"], 10.0) and np.isclose(e["scale"], 1.1)
    turned = f.copy()
    turned[2, 2] += 0.3
    assert np.isclose(formation_errors(turned, f)["orientation"], np.degrees(0.3))
    vee = np.asarray(SHAPES["vee"])
    mirrored = vee.copy()
    mirrored[:, 1] *= -1  # a reflection is not a rigid motion
    assert formation_errors(mirrored, vee)["shape"] > 10
    R, t, ang = rigid_align_2d(f[:, :2], f[:, :2] @ np.array([[0, -1], [1, 0]]).T)
    assert np.isclose(ang, np.pi / 2)


def test_a_bad_goal_formation_is_a_one_line_error_naming_the_field():
    r = raw(SHAPES["square"])
    r["agents"][0]["sensors"]["camera"]["goal_formation"][1] = [0.1, 0.2]
    with pytest.raises(config.ConfigError, match=r"^agents\[0\]\.sensors\.camera: goal_formation\[1\]: expected \[x, y, theta\]"):
        config.validate(r)


def test_a_misspelt_gain_is_an_error_naming_the_key():
    r = raw(SHAPES["square"], params={"k_vv": 1.0})
    with pytest.raises(config.ConfigError, match=r"agents\[0\]\.params\.k_vv: unknown key"):
        config.validate(r)


def test_a_camera_without_a_goal_image_says_what_it_needs():
    r = raw(SHAPES["square"])
    del r["agents"][0]["goal"]
    with pytest.raises(config.ConfigError, match=r"^agents\[0\] \(group camera, flying_camera_formation\): needs a goal view .*"
                                                 r"image of the desired configuration\)$"):
        config.validate(r)
