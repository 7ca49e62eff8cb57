"""The frames of the servo laws and the conversions into them, each in one named function with a
test (tests/agents/servo).

Source: 000_591438af36df7527.txt, slides "Nonholonomic Epipolar Visual Servoing - FM based" to
"Visual control - TT based". The deck writes every ground law in the target's planar frame:
x lateral (to the right of the target heading), z forward (the TT slides call it y), phi
counter-clockwise seen from above, so the unicycle reads xdot = -v sin(phi), zdot = v cos(phi).
The framework's camera frame is OpenCV's (u right, v down), which is the deck's image frame after
subtracting the principal point.

* ``deck_pose``: framework pose (x, y, theta) -> deck (x_lateral_right, z_forward, phi).
* ``centred_pixels``: CameraReading pixels -> centred pixels (the deck's image coordinates; for
  the planar-motion homographies K = diag(ax, ay, 1) after centring, as
  agents/vision/homography.py ``planar_motion_homography`` derives).
* ``deck_bearings``: BearingReading angles (counter-clockwise from the heading) -> the deck's
  1D-camera bearing vectors r = (lateral right, forward).
"""

from __future__ import annotations

import numpy as np

from agents.vision.camera_geometry import planar_pose_in_target_frame
from agents.vision.trifocal1d import bearing_vectors_from_angles


def deck_pose(pose_xytheta: np.ndarray, target_xytheta: np.ndarray) -> tuple[float, float, float]:
    """Framework pose -> the deck's (x_lateral_right, z_forward, phi) in the target's frame."""
    return planar_pose_in_target_frame(pose_xytheta, target_xytheta)


def centred_pixels(uv: np.ndarray, K: np.ndarray) -> np.ndarray:
    """Pixels (N, 2) relative to the principal point (u right, v down): the deck's image frame.

    With zero skew the deck's K becomes diag(ax, ay, 1); a skewed K is rejected (the planar-motion
    forms assume square axes)."""
    K = np.asarray(K, dtype=float)
    if abs(K[0, 1]) > 1e-9:
        raise ValueError("camera skew must be 0 for the planar-motion servo laws (ground robots, FoV homography)")
    uv = np.asarray(uv, dtype=float).reshape(-1, 2)
    return uv - K[:2, 2]


def deck_bearings(bearings: np.ndarray) -> np.ndarray:
    """BearingReading angles (rad, counter-clockwise from the heading) -> unit (lateral right,
    forward) vectors, the 1D camera's coordinates in the deck's TT slides."""
    return bearing_vectors_from_angles(np.asarray(bearings, dtype=float))
