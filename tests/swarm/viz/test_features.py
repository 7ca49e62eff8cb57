"""The features layer and the panel's camera image: landmarks take the majority of the global
labels given to them, each label its own colour; the feature image draws each point where it is."""

from __future__ import annotations

import numpy as np

from swarm.viz.cameras import feature_image
from swarm.viz.colours import LANDMARK_COLOUR, label_colours
from swarm.viz.features import landmark_labels


def test_landmark_labels_take_the_majority_and_colour_by_label():
    ids = {0: np.array([3, 1, 2]), 1: np.array([1, 3]), 2: np.array([3])}
    labels = {0: np.array([7, 5, -1.0]), 1: np.array([5, 7, np.nan]), 2: np.array([9.0])}
    lab = landmark_labels(5, ids, labels)
    np.testing.assert_array_equal(lab, [-1, 5, -1, 7, -1])
    col = label_colours(lab)
    assert (col[0] == LANDMARK_COLOUR).all() and (col[2] == LANDMARK_COLOUR).all()
    assert not (col[1] == col[3]).all() and not (col[1] == LANDMARK_COLOUR).all()


def test_feature_image_draws_each_point_where_it_is():
    img = feature_image(np.array([[100.0, 50.0], [600.0, 400.0]]), (640, 480), max_width=320)
    assert img.shape == (240, 320, 3)
    assert (img[25, 50] != 245).any() and (img[200, 300] != 245).any()
    assert (img[120, 80] == 245).all()
