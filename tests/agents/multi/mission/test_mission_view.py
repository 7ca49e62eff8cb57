"""What the live view draws of the mission: a robot's keypoints coloured by global label."""

from __future__ import annotations

import numpy as np

from swarm.viz.cameras import labelled_keypoints
from swarm.viz.colours import label_colours


def test_keypoints_are_drawn_in_the_colour_of_their_global_label():
    img = np.zeros((40, 60, 3), np.uint8)
    uv = np.array([[10.0, 10.0], [40.0, 25.0], [np.nan, 3.0]])
    labels = np.array([7.0, -1.0, 3.0])
    out = labelled_keypoints(img, {"data_association.uv": uv, "data_association.labels": labels, "phase": 1})
    assert img.sum() == 0                                           # the reading's image is not drawn on
    assert tuple(out[10, 13]) == tuple(int(c) for c in label_colours(np.array([7.0]))[0])   # ring of radius 3
    assert tuple(out[25, 43]) == (160, 160, 160)                    # not final yet: grey
    assert labelled_keypoints(img, {"w_i": 0.1}) is img             # nothing logged: unchanged


def test_a_behaviour_that_runs_the_association_alone_is_drawn_too():
    img = np.zeros((20, 20, 3), np.uint8)
    out = labelled_keypoints(img, {"uv": np.array([[10.0, 10.0]]), "labels": np.array([2.0])})
    assert (out[10, 13] == label_colours(np.array([2.0]))[0]).all()
