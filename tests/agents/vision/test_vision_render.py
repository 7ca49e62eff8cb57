import numpy as np
import pytest

from agents.vision.camera_geometry import invert_pose, look_at, project_points, relative_pose
from agents.vision.features import detect_and_describe, match_features, matched_points
from agents.vision.homography import estimate_homography_robust, homography_from_pose, transfer
from swarm.sensing.render import (
    TexturedPlane,
    box_solid,
    disc_marker,
    floor_plane,
    make_texture,
    render,
    render_depth,
    wall_plane,
)
from vision_scenes import K_IMG, SIZE, pair, scene, target_scene


def test_render_is_deterministic_uint8_and_seeded():
    T1, _, im1, _ = pair()
    assert im1.dtype == np.uint8 and im1.shape == (480, 640, 3)
    again = render(K_IMG, SIZE, T1, scene())
    assert np.array_equal(again, im1)
    n1 = render(K_IMG, SIZE, T1, scene(), noise_sigma=3.0, blur_sigma=0.8, seed=5)
    n2 = render(K_IMG, SIZE, T1, scene(), noise_sigma=3.0, blur_sigma=0.8, seed=5)
    n3 = render(K_IMG, SIZE, T1, scene(), noise_sigma=3.0, blur_sigma=0.8, seed=6)
    assert np.array_equal(n1, n2) and not np.array_equal(n1, n3)
    assert np.array_equal(make_texture((64, 64), 3), make_texture((64, 64), 3))
    assert not np.array_equal(make_texture((64, 64), 3), make_texture((64, 64), 4))


def test_rendered_pixels_follow_the_plane_homography():
    """SIFT matches on a rendered wall obey the plane-induced homography from the true poses."""
    T1, T2, im1, im2 = pair("wall")
    wall = wall_plane((-5, 4), (5, 4), 3.0, seed=2)
    n_w = np.array([0.0, 1.0, 0.0])  # wall y = 4: normal from the cameras towards the wall
    Tc1 = invert_pose(T1)
    n1 = Tc1[:3, :3] @ n_w
    d1 = float(n1 @ (Tc1[:3, :3] @ wall.corner + Tc1[:3, 3]))
    H_true = homography_from_pose(K_IMG, K_IMG, relative_pose(T1, T2), n1, d1)
    f1, f2 = detect_and_describe(im1, "sift"), detect_and_describe(im2, "sift")
    assert len(f1) > 300 and len(f2) > 300
    x1, x2 = matched_points(f1, f2, match_features(f1, f2, "ratio", 0.7))
    err = np.linalg.norm(transfer(H_true, x1) - x2, axis=1)
    assert np.mean(err < 1.0) > 0.8
    assert np.median(err) < 0.5
    H, inl = estimate_homography_robust(x1, x2, threshold=1.5)
    probe = np.array([[100.0, 100.0], [500.0, 120.0], [320.0, 400.0]])
    assert np.max(np.linalg.norm(transfer(H, probe) - transfer(H_true, probe), axis=1)) < 1.0


def test_depth_and_occlusion():
    K = K_IMG
    T = look_at(np.array([0.0, 0.0, 3.0]), np.array([0.0, 0.0, 0.0]), up=np.array([0.0, 1.0, 0.0]))
    floor = floor_plane(seed=0)
    disc = disc_marker((0.5, 0.0), 0.2, (0, 255, 0), height=0.05)
    img = render(K, SIZE, T, [floor, disc])
    z = render_depth(K, SIZE, T, [floor, disc])
    uv, depth = project_points(K, T, np.array([[0.5, 0.0, 0.05], [-1.0, -0.5, 0.0]]))
    u, v = np.round(uv).astype(int).T
    assert tuple(img[v[0], u[0]]) == (0, 255, 0)  # the disc is drawn over the floor
    assert np.isclose(z[v[0], u[0]], depth[0], rtol=1e-6)
    assert np.isclose(z[v[1], u[1]], depth[1], rtol=1e-6)
    # the disc covers about pi r^2 in pixels (f = 500 px at 2.95 m)
    green = np.all(img == (0, 255, 0), axis=2).sum()
    r_px = 0.2 * 500 / 2.95
    assert abs(green - np.pi * r_px**2) / (np.pi * r_px**2) < 0.1


def test_plane_behind_camera_is_not_drawn():
    T = look_at(np.array([0.0, 0.0, 1.0]), np.array([0.0, 5.0, 1.0]))
    behind = wall_plane((-3, -2), (3, -2), 3.0, seed=1)
    img = render(K_IMG, SIZE, T, [behind], background=(7, 7, 7))
    assert np.all(img == 7)
    with pytest.raises(ValueError, match="parallel"):
        TexturedPlane(np.zeros(3), np.ones(3), np.ones(3), np.zeros((4, 4, 3), np.uint8))
    with pytest.raises(ValueError, match="TexturedPlane"):
        render(K_IMG, SIZE, T, [np.zeros(3)])
    # nested lists (box_solid) are flattened
    box = box_solid((0.0, 3.0, 1.0), (1.0, 1.0, 1.0), seed=2)
    assert np.array_equal(render(K_IMG, SIZE, T, [box]), render(K_IMG, SIZE, T, box))
    with pytest.raises(ValueError, match="4x4"):
        render(K_IMG, SIZE, np.eye(3), [behind])


def test_disc_markers_seen_from_above_give_one_detection_per_robot_and_the_similarity():
    """Flying camera parallel to the floor (000): rendered robot discs, one blob each, and the
    constrained homography between two such views from the blob centres."""
    import cv2

    from agents.vision.homography import similarity_homography, similarity_parameters

    K = K_IMG
    robots = np.array([[0.5, 0.3], [-0.8, 0.6], [0.2, -0.9], [-0.4, -0.2]])
    colours = [(0, 255, 0), (255, 0, 0), (0, 0, 255), (0, 255, 255)]
    grey = np.full((64, 64, 3), 90, np.uint8)
    scene = [TexturedPlane(np.array([-5.0, 5.0, 0.0]), np.array([10.0, 0, 0]), np.array([0, -10.0, 0]), grey)]
    scene += [disc_marker(p, 0.12, c, height=0.01) for p, c in zip(robots, colours)]

    def cam(x, y, h, psi):
        return look_at(np.array([x, y, h]), np.array([x, y, 0.0]), up=np.array([np.cos(psi), np.sin(psi), 0.0]))

    Ta, Tb = cam(0.0, 0.0, 4.0, 0.3), cam(0.3, -0.2, 3.2, 1.1)
    centres = []
    for T in (Ta, Tb):
        img = render(K, SIZE, T, scene)
        found = []
        for c in colours:
            mask = np.all(img == c, axis=2).astype(np.uint8)
            n, _, stats, cents = cv2.connectedComponentsWithStats(mask)
            assert n == 2  # background + exactly one detection per robot
            found.append(cents[1])
        found = np.array(found)
        truth, _ = project_points(K, T, np.c_[robots, np.full(4, 0.01)])
        assert np.max(np.linalg.norm(found - truth, axis=1)) < 0.3
        centres.append(found)
    H = similarity_homography(centres[0], centres[1])
    pa, _ = project_points(K, Ta, np.array([[1.0, 1.0, 0.01]]))
    pb, _ = project_points(K, Tb, np.array([[1.0, 1.0, 0.01]]))
    assert np.linalg.norm((H @ np.r_[pa[0], 1.0])[:2] - pb[0]) < 1.0
    s, phi, _, _ = similarity_parameters(H)
    assert np.isclose(s, 4.0 / 3.2, rtol=0.01)  # scale = height ratio
    assert np.isclose(abs(phi), 0.8, atol=0.01)  # relative yaw of the two cameras


def _checker_wall(distance: float, texels: int = 1024, width: float = 4.0) -> TexturedPlane:
    """A wall facing the camera at ``distance`` m, textured with a one-texel black/white checker."""
    i, j = np.meshgrid(np.arange(texels), np.arange(texels))
    tex = np.repeat((((i + j) % 2) * 255).astype(np.uint8)[:, :, None], 3, axis=2)
    return TexturedPlane(np.array([-width / 2, -width / 2, distance]), np.array([width, 0, 0]), np.array([0, width, 0]), tex)


def test_distant_textures_are_prefiltered_not_aliased():
    """A one-texel checker is a flat mid-grey once a pixel covers several texels (seen through the
    mip levels), and stays a full-contrast checker where a pixel covers less than one."""
    K = np.array([[500.0, 0, 320], [0, 500.0, 240], [0, 0, 1]])
    T = np.eye(4)  # camera frame = world frame: the wall z = distance is straight ahead
    far = render(K, (640, 480), T, [_checker_wall(20.0)])[200:280, 280:360].astype(float)  # 6.4 texels/px
    assert abs(far.mean() - 127.5) < 6 and far.std() < 12  # an aliased sampling gives 0/255 moirés
    near = render(K, (640, 480), T, [_checker_wall(1.0, texels=256)])[200:280, 280:360].astype(float)  # 0.13 texels/px
    # the texture itself, bilinear: 127.5 (1 + t(x) t(y)) with t a triangle wave, std 127.5 / 3
    assert abs(near.std() - 42.5) < 3 and near.min() <= 15 and near.max() >= 240


def _whole_frame(monkeypatch):
    """The renderer processing every plane over the whole frame (no per-plane window, the near
    test everywhere): the reference that the windows must reproduce byte for byte."""
    from swarm.sensing import render as R

    monkeypatch.setattr(R, "_plane_window", lambda K, eu, ev, p0, pad, near, w, h: ((slice(0, h), slice(0, w)), False))


@pytest.mark.slow
def test_plane_windows_give_the_bytes_of_the_whole_frame(monkeypatch):
    """Random views of the vision scenes, some with planes behind or around the camera, inside the
    box, at a wall: the windowed renderer gives the bytes (image and depth) of the whole-frame one."""
    rng = np.random.default_rng(4)
    views = [look_at(rng.uniform([-4, -6, 0.2], [4, 2, 4]), rng.uniform([-3, 0, 0], [3, 6, 2])) for _ in range(10)]
    views += [look_at(np.array([1.0, 1.5, 0.4]), np.array([1.0, 4.0, 0.4])),   # inside the box
              look_at(np.array([0.0, 3.9, 1.0]), np.array([0.0, 5.0, 1.0])),   # 10 cm from the wall
              look_at(np.array([0.0, -2.0, 0.3]), np.array([0.0, 5.0, 0.05]))]  # grazing the floor
    scenes = [scene(), target_scene(), [floor_plane(seed=3), disc_marker((0.5, 0.5), 0.3, (0, 0, 230))]]
    windowed = [(render(K_IMG, SIZE, T, sc, noise_sigma=1.0, seed=2), render_depth(K_IMG, SIZE, T, sc))
                for T in views for sc in scenes]
    with monkeypatch.context() as m:
        _whole_frame(m)
        whole = [(render(K_IMG, SIZE, T, sc, noise_sigma=1.0, seed=2), render_depth(K_IMG, SIZE, T, sc))
                 for T in views for sc in scenes]
    for (a, za), (b, zb) in zip(windowed, whole):
        np.testing.assert_array_equal(a, b)
        np.testing.assert_array_equal(za, zb)


def test_mip_levels_are_those_of_every_pixel_compared_with_every_bound():
    from swarm.sensing.render import _mip_levels

    rng = np.random.default_rng(0)
    uu, vv = np.meshgrid(np.arange(640.0), np.arange(480.0))
    for _ in range(200):
        G = rng.normal(size=(3, 3)) * [[300, 300, 2e4], [300, 300, 2e4], [1e-3, 1e-3, 1]]
        r0, c0 = rng.integers(0, 400), rng.integers(0, 600)
        win = (slice(r0, r0 + rng.integers(1, 80)), slice(c0, c0 + rng.integers(1, 40)))
        found = _mip_levels(G, uu[win], vv[win], 8)
        if found is None:
            continue
        lev, present = found
        Gi = np.linalg.inv(G)
        wz = np.abs(Gi[2, 0] * uu[win] + Gi[2, 1] * vv[win] + Gi[2, 2])
        bounds = np.abs(1.0 / np.linalg.det(G)) / 4.0 ** (np.arange(7) + 0.5)
        want = np.searchsorted(-bounds, -(wz * wz * wz), side="right")  # the former per-pixel rule
        np.testing.assert_array_equal(np.broadcast_to(lev, want.shape), want)
        assert set(np.unique(want)) <= set(present)
