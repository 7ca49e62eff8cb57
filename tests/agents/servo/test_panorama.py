"""Omnidirectional renderer (swarm.sensing.render.render_panorama) against geometry: a world point's
rendered location is its computed azimuth/elevation (cylindrical projection), the depth buffer is
the horizontal range, and the bearing sensor's ``render: true`` carries the panorama."""

from __future__ import annotations

import numpy as np
import pytest

from agents.servo._omni_features import bearings_to_columns, columns_to_bearings
from swarm.sensing import render as R
from swarm.sensing.sensors import make_sensor

RED = (0, 0, 230)
SIZE = (720, 180)


def _T(x: float, y: float, z: float, yaw: float) -> np.ndarray:
    T = np.eye(4)
    c, s = np.cos(yaw), np.sin(yaw)
    T[:3, :3] = [[c, -s, 0], [s, c, 0], [0, 0, 1]]
    T[:3, 3] = [x, y, z]
    return T


def _facing_disc(centre: np.ndarray, camera: np.ndarray, radius: float) -> R.TexturedPlane:
    """A flat red disc (alpha-masked) centred on ``centre``, its plane facing the camera centre."""
    tex, alpha = R._disc_texture(64, RED, None)
    n = camera - centre
    n /= np.linalg.norm(n)
    u = np.cross([0.0, 0.0, 1.0], n)
    u /= np.linalg.norm(u)
    v = np.cross(n, u)
    return R.textured_plane(centre, u, -v, (2 * radius, 2 * radius), texture=tex, alpha=alpha)


@pytest.mark.parametrize("yaw", [0.0, 0.7, -2.0])
def test_a_disc_is_rendered_at_its_azimuth_and_elevation(yaw):
    T = _T(1.0, -0.5, 0.6, yaw)
    rng = np.random.default_rng(3)
    for _ in range(6):
        # azimuths away from the seam (straight behind), elevations up to ~35 deg
        beta = rng.uniform(-2.8, 2.8)
        dist = rng.uniform(2.0, 6.0)
        z = rng.uniform(-0.6, 0.6) * dist
        d = np.array([np.cos(beta + yaw), np.sin(beta + yaw)])
        P = np.array([T[0, 3] + dist * d[0], T[1, 3] + dist * d[1], T[2, 3] + z])
        img = R.render_panorama(SIZE, T, [_facing_disc(P, T[:3, 3], 0.05 * dist)], background=(0, 0, 0))
        vv, uu = np.nonzero(np.all(img == RED, axis=2))
        assert len(uu) > 10
        uv, rng_h = R.panorama_project(SIZE, T, P[None])
        assert abs(uu.mean() - uv[0, 0]) < 1.0 and abs(vv.mean() - uv[0, 1]) < 1.0, (uu.mean(), vv.mean(), uv)
        assert rng_h[0] == pytest.approx(dist)
        # the column is the azimuth, counter-clockwise from the camera's x axis (the heading)
        assert columns_to_bearings(uv[0, 0], SIZE[0]) == pytest.approx(beta, abs=1e-9)
        # the row is the elevation: tan(el) = (v0 - v) / f, f = width / (2 pi)
        f = SIZE[0] / (2 * np.pi)
        assert np.arctan(((SIZE[1] - 1) / 2 - uv[0, 1]) / f) == pytest.approx(np.arctan2(z, dist), abs=1e-9)


def test_the_column_grows_clockwise_with_the_heading_at_the_centre():
    w = 1024
    assert bearings_to_columns(0.0, w) == pytest.approx(w / 2 - 0.5)       # heading: centre column
    assert bearings_to_columns(np.pi / 2, w) == pytest.approx(w / 4 - 0.5)  # left: left of centre
    assert bearings_to_columns(-np.pi / 2, w) == pytest.approx(3 * w / 4 - 0.5)
    u = np.arange(w, dtype=float)
    np.testing.assert_allclose(columns_to_bearings(u, w), R.panorama_azimuths(w), atol=1e-12)
    np.testing.assert_allclose(bearings_to_columns(columns_to_bearings(u - 0.49, w), w), u - 0.49, atol=1e-9)
    b = columns_to_bearings(u, w)
    assert np.all((b > -np.pi) & (b <= np.pi))


def test_depth_is_the_horizontal_range_and_nearer_planes_hide_farther_ones():
    T = _T(0.0, 0.0, 0.5, 0.0)
    far = R.wall_plane((4, -3), (4, 3), 2.0, seed=1)          # x = 4, seen straight ahead
    near = R.wall_plane((2, -0.5), (2, 0.5), 2.0, seed=2)     # x = 2, in front of the middle part
    z = R.render_panorama_depth(SIZE, T, [far, near])
    c = SIZE[0] // 2
    assert z[SIZE[1] // 2, c] == pytest.approx(2.0 / np.cos(R.panorama_azimuths(SIZE[0])[c]), rel=1e-9)
    col = int(round(bearings_to_columns(np.arctan2(2.0, 4.0), SIZE[0])))  # 26.6 deg left: the far wall
    assert z[SIZE[1] // 2, col] == pytest.approx(4.0 / np.cos(R.panorama_azimuths(SIZE[0])[col]), rel=1e-9)
    assert np.isinf(z[SIZE[1] // 2, 0])                        # nothing behind


def test_rendering_is_deterministic_and_noise_is_seeded():
    T = _T(-1.0, 0.5, 0.5, 0.3)
    scene = [R.wall_plane((-5, -4), (5, -4), 2.5, seed=1, texels_per_metre=40),
             R.wall_plane((5, -4), (5, 4), 2.5, seed=2, texels_per_metre=40)]
    a = R.render_panorama(SIZE, T, scene, noise_sigma=2.0, seed=5)
    b = R.render_panorama(SIZE, T, scene, noise_sigma=2.0, seed=5)
    c = R.render_panorama(SIZE, T, scene, noise_sigma=2.0, seed=6)
    assert a.dtype == np.uint8 and a.shape == (SIZE[1], SIZE[0], 3)
    assert np.array_equal(a, b) and not np.array_equal(a, c)


def test_bearing_sensor_render_true_carries_the_panorama():
    from swarm.world.landmarks import Landmarks

    P = np.array([[3.0, 1.0, 0.5], [-2.0, 2.0, 1.0]])

    class W:
        landmarks = Landmarks(P, np.eye(2, dtype=np.float32), np.arange(2))
        planes = ({"kind": "wall", "p0": [4, -3], "p1": [4, 3], "height": 2.0, "seed": 1},)
        k = 0
        t = 0.0
        groups: tuple = ()
        states: tuple = ()

    s = make_sensor("bearing", {"render": True, "width": 256, "height": 64})
    T = _T(0.0, 0.0, 0.0, 0.2)
    reading, truth = s.observe(T[None], W(), np.array([0]), np.random.default_rng(0))[0]
    assert reading.image.shape == (64, 256, 3) and reading.image.dtype == np.uint8
    # the wall x = 4, y in [-3, 3] spans azimuths atan2(+-3, 4) - 0.2 from the heading
    cols = np.flatnonzero(np.any(reading.image != np.array([200, 170, 140], np.uint8), axis=(0, 2)))
    edges = bearings_to_columns(np.arctan2([3.0, -3.0], 4.0) - 0.2, 256)
    assert abs(cols.min() - edges[0]) < 1.0 and abs(cols.max() - edges[1]) < 1.0, (cols.min(), cols.max(), edges)
    plain = make_sensor("bearing", {})
    r2, _ = plain.observe(T[None], W(), np.array([0]), np.random.default_rng(0))[0]
    assert r2.image is None
    with pytest.raises(Exception, match="width"):
        make_sensor("bearing", {"render": True, "width": 10})
    with pytest.raises(Exception, match="unknown|mount"):
        make_sensor("bearing", {"mount": {"look": "forward"}})


def test_a_floor_around_the_camera_is_seen_in_every_column_at_its_range():
    T = _T(0.3, -0.2, 0.5, 1.0)
    z = R.render_panorama_depth(SIZE, T, [R.floor_plane((20, 20), seed=1)])
    f = SIZE[0] / (2 * np.pi)
    v0 = (SIZE[1] - 1) / 2
    for v in (100, 130, 179):
        np.testing.assert_allclose(z[v], 0.5 * f / (v - v0), rtol=1e-9)  # tan(el) = -0.5 / range
    assert np.all(np.isinf(z[: int(v0)]))                                  # above the horizon: nothing


def test_a_rendering_bearing_sensor_without_planes_is_a_config_error():
    from swarm import config
    from swarm.config import ConfigError

    with pytest.raises(ConfigError, match=r"agents\[0\]\.sensors\.bearing\.render: true needs textured planes"):
        config.load("servo_trifocal", ["world.planes=[]", "agents[0].sensors.bearing.render=true"])
