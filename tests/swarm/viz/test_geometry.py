"""The viewer's geometry against ground truth: frustums through the image corners, trails,
edge states, quaternions and body meshes (swarm/viz/geometry.py, meshes.py)."""

from __future__ import annotations

import numpy as np
from hypothesis import given, settings
from hypothesis import strategies as st

from swarm.sensing.pinhole import intrinsics, mount_transform, project
from swarm.viz import geometry as S
from swarm.viz.colours import BACKGROUND
from swarm.viz.meshes import body_mesh
from swarm.world.so3 import make_T, rpy_to_R

K = intrinsics(400.0, 380.0, 330.0, 230.0)
SIZE = (640, 480)
angles = st.floats(-3.0, 3.0)


def rim(seg: np.ndarray, n: int) -> np.ndarray:
    """The far corners (n, 4, 3) from frustum_segments' layout (4 spokes then 4 rim edges)."""
    return seg.reshape(n, 8, 2, 3)[:, :4, 1]


@settings(max_examples=30, deadline=None)
@given(angles, angles, angles, st.floats(-3, 3), st.floats(-3, 3), st.floats(0.2, 3.0))
def test_frustum_corners_project_to_the_image_corners(r, p, y, x, yy, depth):
    T = make_T(rpy_to_R(np.array([[r, p, y]])), np.array([[x, yy, 5.0]]))  # 5 m up: floor cut possible
    seg = S.frustum_segments(T, K, SIZE, depth)
    assert seg.shape == (8, 2, 3)
    corners = rim(seg, 1)[0]
    uv, z = project(T, K, corners)
    np.testing.assert_allclose(uv[0], [[0, 0], [640, 0], [640, 480], [0, 480]], atol=1e-6)
    on_floor = np.allclose(corners[:, 2], 0.0, atol=1e-9)
    assert on_floor or np.allclose(z[0], depth)
    # spokes start at the camera centre; rim edges close the rectangle
    np.testing.assert_allclose(seg[:4, 0], np.repeat(T[0, :3, 3][None], 4, 0))
    np.testing.assert_allclose(seg[4:, 0], corners)
    np.testing.assert_allclose(seg[4:, 1], np.roll(corners, -1, 0))


def test_a_down_looking_camera_draws_its_footprint_on_the_floor():
    T_body_cam = mount_transform("down")
    T = make_T(np.eye(3)[None], np.array([[1.0, 2.0, 3.0]])) @ T_body_cam
    corners = rim(S.frustum_segments(T, K, SIZE, 0.4), 1)[0]
    np.testing.assert_allclose(corners[:, 2], 0.0, atol=1e-12)
    # footprint extent from the intrinsics: half-width = h * u0 / fx etc. (down mount: image x = -body y)
    xs, ys = corners[:, 0] - 1.0, corners[:, 1] - 2.0
    np.testing.assert_allclose(sorted({round(v, 9) for v in ys}), sorted({round(-3.0 * (0 - 330) / 400, 9), round(-3.0 * (640 - 330) / 400, 9)}))
    np.testing.assert_allclose(sorted({round(v, 9) for v in xs}), sorted({round(-3.0 * (0 - 230) / 380, 9), round(-3.0 * (480 - 230) / 380, 9)}))
    # a forward camera on a ground robot keeps the fixed depth (its top rays never reach the floor)
    Tf = make_T(np.eye(3)[None], np.array([[0.0, 0.0, 0.3]])) @ mount_transform("forward")
    _, z = project(Tf, K, rim(S.frustum_segments(Tf, K, SIZE, 0.4), 1)[0])
    np.testing.assert_allclose(z[0], 0.4)


@settings(max_examples=30, deadline=None)
@given(st.integers(2, 30), st.integers(1, 5), st.integers(0, 10**6))
def test_trails_keep_the_last_positions_in_order_and_fade(length, n, seed):
    rng = np.random.default_rng(seed)
    steps = rng.integers(1, 3 * length)
    tr = S.Trails(n, length)
    hist = rng.normal(size=(steps, n, 3))
    for p in hist:
        tr.push(p)
    np.testing.assert_array_equal(tr.ordered(), hist[-length:])
    colours = rng.integers(0, 256, (n, 3))
    seg, col = S.trail_segments(tr.ordered(), colours)
    m = len(tr.ordered())
    assert seg.shape == (max(m - 1, 0) * n, 2, 3)
    if m >= 2:
        s4 = seg.reshape(m - 1, n, 2, 3)
        np.testing.assert_array_equal(s4[:, :, 0], hist[-m:][:-1])
        np.testing.assert_array_equal(s4[:, :, 1], hist[-m:][1:])
        c4 = col.reshape(m - 1, n, 2, 3)
        np.testing.assert_array_equal(c4[-1, :, 1], colours)        # newest: the agent's colour
        np.testing.assert_array_equal(c4[0, :, 0], np.tile(BACKGROUND, (n, 1)))  # oldest: faded out


@settings(max_examples=50, deadline=None)
@given(st.integers(2, 9), st.integers(0, 10**6))
def test_edge_states_partition_the_graph(n, seed):
    rng = np.random.default_rng(seed)
    pairs = [(i, j) for i in range(n) for j in range(i + 1, n)]
    edges = np.array([p for p in pairs if rng.random() < 0.5], dtype=np.int64).reshape(-1, 2)
    directed = [(i, j) for i, j in edges] + [(j, i) for i, j in edges]
    delivered = [d for d in directed if rng.random() < 0.5]
    dropped = [d for d in directed if d not in delivered and rng.random() < 0.3]
    out = S.edge_states(edges, delivered, dropped)
    sets = {k: {tuple(r) for r in v} for k, v in out.items()}
    e = {tuple(r) for r in edges}
    assert sets["dropped"] | sets["delivered"] | sets["idle"] == e
    assert not (sets["dropped"] & sets["delivered"]) and not (sets["idle"] & (sets["dropped"] | sets["delivered"]))
    for i, j in e:
        lost = (i, j) in dropped or (j, i) in dropped
        went = (i, j) in delivered or (j, i) in delivered
        want = "dropped" if lost else "delivered" if went else "idle"
        assert (i, j) in sets[want]
    # a dropped unicast to a robot out of range is drawn too
    assert {(0, n - 1)} <= {tuple(r) for r in S.edge_states(np.zeros((0, 2)), [], [(n - 1, 0)])["dropped"]}


@settings(max_examples=30, deadline=None)
@given(angles, angles, angles)
def test_quaternions_rebuild_the_rotation(r, p, y):
    import viser.transforms as vtf

    R = rpy_to_R(np.array([[r, p, y], [y, r, p]]))
    q = S.wxyz(R)
    np.testing.assert_allclose(np.linalg.norm(q, axis=1), 1.0, atol=1e-12)
    np.testing.assert_allclose(vtf.SO3(q).as_matrix(), R, atol=1e-9)


def test_body_meshes_are_closed_index_sets_with_the_nose_forward():
    for kind, planar in (("unicycle", True), ("quadrotor", False), ("flying_camera", False), ("free_camera", False)):
        v, f = body_mesh(kind, planar, 0.4)
        assert f.min() >= 0 and f.max() < len(v) and v.shape[1] == 3
    v, _ = body_mesh("unicycle", True, 0.4)
    assert np.argmax(v[:, 0]) in np.flatnonzero(np.isclose(v[:, 1], 0))  # the tip is on the x axis
    assert v[:, 0].max() > -v[:, 0].min()
