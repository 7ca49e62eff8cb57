import cv2
import numpy as np
import pytest

from agents.vision.camera_geometry import intrinsics, make_pose, project_points
from agents.vision.stereo_target import detect_target, locate_stereo_target
from swarm.sensing.render import make_texture, render, textured_plane
from vision_scenes import target_scene

K = intrinsics(300.0, 300.0, 159.5, 119.5)  # the paper's 320 x 240 Bumblebee images
SIZE = (320, 240)
B = 0.12


def rig(x, y, theta, height=0.5):
    """Left/right T_world_camera of a forward-looking rectified rig on a robot at (x, y, theta)."""
    R = np.column_stack([[np.sin(theta), -np.cos(theta), 0.0], [0.0, 0.0, -1.0], [np.cos(theta), np.sin(theta), 0.0]])
    left = make_pose(R, [x, y, height]) @ make_pose(np.eye(3), [-B / 2, 0, 0])
    right = make_pose(R, [x, y, height]) @ make_pose(np.eye(3), [B / 2, 0, 0])
    return left, right


@pytest.mark.parametrize("pose", [(0.0, 0.0, np.pi / 2), (0.5, -0.5, np.pi / 2 + 0.15), (-0.2, 0.6, np.pi / 2 - 0.2)])
def test_stereo_target_position_distance_and_deviation(pose):
    Tl, Tr = rig(*pose)
    scene = target_scene(0.15)
    left = render(K, SIZE, Tl, scene, noise_sigma=2.0, blur_sigma=0.7, seed=1)
    right = render(K, SIZE, Tr, scene, noise_sigma=2.0, blur_sigma=0.7, seed=2)
    centre = np.array([[0.3, 2.0, 0.5]])
    uv_l, _ = project_points(K, Tl, centre)
    det = detect_target(left)
    assert det.found and np.linalg.norm(det.centre - uv_l[0]) < 1.0
    res = locate_stereo_target(left, right, K, K, B)
    assert res.found, res.reason
    # truth in the mid frame (OpenCV axes)
    T_mid = Tl @ make_pose(np.eye(3), [B / 2, 0, 0])
    p_true = np.linalg.inv(T_mid) @ np.r_[centre[0], 1.0]
    d_true = np.hypot(p_true[0], p_true[2])
    assert abs(res.distance - d_true) < 0.05 * d_true
    assert abs(res.deviation - np.arctan2(p_true[0], p_true[2])) < np.radians(1.5)


def grey_scene():
    """Target in a scene whose textures carry no colour (the random colour textures contain red
    discs on contrasting backgrounds, which are legitimate look-alikes of the target)."""
    grey = cv2.cvtColor(cv2.cvtColor(make_texture((600, 300), 9), cv2.COLOR_BGR2GRAY), cv2.COLOR_GRAY2BGR)
    wall = textured_plane((0.0, -3.0, 1.5), (-1, 0, 0), (0, 0, -1), (6.0, 3.0), texture=grey)
    floor = textured_plane((0.0, 0.0, 0.0), (1, 0, 0), (0, -1, 0), (10.0, 10.0), texture=grey)
    return [floor, wall] + target_scene(0.15)[2:]


def test_target_not_found_is_reported_not_guessed():
    Tl, Tr = rig(0.0, 0.0, -np.pi / 2)  # looking away from the target, at a grey textured wall
    scene = grey_scene()
    assert detect_target(render(K, SIZE, rig(0.0, 0.0, np.pi / 2)[0], scene)).found
    img = render(K, SIZE, Tl, scene)
    det = detect_target(img)
    assert not det.found and det.centre is None and "target not found" in det.reason
    res = locate_stereo_target(img, render(K, SIZE, Tr, scene), K, K, B)
    assert not res.found and res.point is None and "not found" in res.reason
    with pytest.raises(ValueError, match="BGR uint8"):
        detect_target(np.zeros((10, 10), np.uint8))


def test_cr_plane_is_eq_10_of_003():
    """Cr = 0.5 (R' - Y) / (1 - k_r) with k_r = 0.299, k_b = 0.114, offset 128 on 8 bits."""
    rng = np.random.default_rng(0)
    bgr = rng.integers(0, 256, (1, 200, 3), dtype=np.uint8)
    cr = cv2.cvtColor(bgr, cv2.COLOR_BGR2YCrCb)[0, :, 1].astype(float)
    b, g, r = (bgr[0, :, i] / 255.0 for i in range(3))
    kr, kb = 0.299, 0.114
    y = kr * r + (1 - kr - kb) * g + kb * b
    expect = 255.0 * 0.5 * (r - y) / (1 - kr) + 128.0
    assert np.max(np.abs(cr - expect)) <= 1.0
