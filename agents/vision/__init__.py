"""Two- and three-view geometry and image features for the robots' vision.

Modules (one topic each):

- ``camera_geometry``: K, skew, poses (T_a_b), projection, Hartley normalisation, deck-frame poses.
- ``features``: Harris, LSD lines, SIFT/ORB(/AKAZE), the one descriptor matcher (mutual nearest
  neighbour, ratio test, distance gate) and its distances; SURF gives a clear error.
- ``fundamental``: own normalised 8-point, robust F (RANSAC/MAGSAC), epipoles.
- ``essential``: E from pose/F, calibrated 8-point, decomposition and cheirality.
- ``homography``: H from pose, DLT (8-unknown and SVD), robust H, planar-motion form of 000,
  decomposition with n^T m > 0 and depths (004), parallel-floor similarity (000).
- ``planar_motion``: F and H of cameras in planar motion (ground robots, 000), seeded RANSAC,
  Sampson refit of F, closed-form epipoles.
- ``trifocal1d``: 1D TT (2x2x2) closed form (000), linear and calibrated estimation.
- ``trifocal2d``: 2D TT (3x3x3) from cameras, linear estimation.
- ``triangulation``: linear and rectified triangulation, distance and deviation (003).
- ``stereo_target``: the Cr-plane / Hough-circle target detector of 003.
- ``kalman``: Kalman filter, scalar closed forms and two-sensor fusion (004).

Conventions: x2^T F x1 = 0, x2 ~ H x1, (R, t) = T_c2_c1 (X2 = R X1 + t); points (N, 2)/(N, 3).
"""

from agents.vision.camera_geometry import (
    intrinsics,
    look_at,
    planar_pose_in_target_frame,
    project_points,
    projection_matrix,
    relative_pose,
    skew,
)
from agents.vision.essential import decompose_essential, essential_from_pose, recover_pose_from_essential
from agents.vision.features import (
    FeatureUnavailableError,
    descriptor_distances,
    detect_and_describe,
    detect_line_segments,
    harris_corners,
    match_descriptors,
    match_descriptors_many,
    match_features,
    matched_points,
)
from agents.vision.fundamental import eight_point, eight_point_many, epipoles, estimate_fundamental_robust, fundamental_from_pose
from agents.vision.homography import (
    decompose_homography,
    estimate_homography_robust,
    homography_dlt,
    homography_from_pose,
    planar_motion_from_homography,
    planar_motion_homography,
    similarity_homography,
    similarity_parameters,
)
from agents.vision.kalman import KalmanFilter, two_sensor_fuse
from agents.vision.stereo_target import detect_target, locate_stereo_target
from agents.vision.triangulation import distance_and_deviation, triangulate_linear, triangulate_rectified
from agents.vision.trifocal1d import (
    bearings_from_world,
    estimate_trifocal1d_calibrated,
    estimate_trifocal1d_linear,
    trifocal1d_from_poses,
    trifocal1d_from_world,
)
from agents.vision.trifocal2d import estimate_trifocal2d_linear, trifocal2d_from_cameras

__all__ = [
    "bearings_from_world",
    "decompose_essential",
    "decompose_homography",
    "descriptor_distances",
    "detect_and_describe",
    "detect_line_segments",
    "detect_target",
    "distance_and_deviation",
    "eight_point",
    "eight_point_many",
    "epipoles",
    "essential_from_pose",
    "estimate_fundamental_robust",
    "estimate_homography_robust",
    "estimate_trifocal1d_calibrated",
    "estimate_trifocal1d_linear",
    "estimate_trifocal2d_linear",
    "FeatureUnavailableError",
    "fundamental_from_pose",
    "harris_corners",
    "homography_dlt",
    "homography_from_pose",
    "intrinsics",
    "KalmanFilter",
    "locate_stereo_target",
    "look_at",
    "match_descriptors",
    "match_descriptors_many",
    "match_features",
    "matched_points",
    "planar_motion_from_homography",
    "planar_motion_homography",
    "planar_pose_in_target_frame",
    "project_points",
    "projection_matrix",
    "recover_pose_from_essential",
    "relative_pose",
    "similarity_homography",
    "similarity_parameters",
    "skew",
    "triangulate_linear",
    "triangulate_rectified",
    "trifocal1d_from_poses",
    "trifocal1d_from_world",
    "trifocal2d_from_cameras",
    "two_sensor_fuse",
]
