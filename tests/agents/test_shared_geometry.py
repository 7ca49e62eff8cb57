"""agents.geometry, the geometry agents and swarm share: angle wrap, rotations, skew, pixel
normalisation, action clipping and the constrained number types, against their definitions; and
no second copy of them left in the tree."""

from __future__ import annotations

import ast
import math
from pathlib import Path

import msgspec
import numpy as np
import pytest
from hypothesis import given, settings, strategies as st

from agents import geometry as G

ROOT = Path(__file__).resolve().parents[2]
PROP = settings(max_examples=200, deadline=None)
angles = st.floats(-1e4, 1e4, allow_nan=False)
vec3 = st.lists(st.floats(-1e3, 1e3, allow_nan=False), min_size=3, max_size=3).map(np.array)


@PROP
@given(angles)
def test_wrap_lands_in_the_half_open_interval_a_whole_number_of_turns_away(a):
    w = G.wrap(a)
    assert isinstance(w, float)
    assert -math.pi < w <= math.pi
    turns = (a - w) / (2 * math.pi)
    assert abs(turns - round(turns)) < 1e-9 * max(1.0, abs(a))


@PROP
@given(st.lists(angles, min_size=1, max_size=20))
def test_wrap_of_a_scalar_has_the_bits_of_the_same_value_in_an_array(values):
    arr = G.wrap(np.array(values))
    assert arr.shape == (len(values),)
    assert [G.wrap(v) for v in values] == arr.tolist()
    assert [G.wrap(np.float64(v)) for v in values] == arr.tolist()


def test_wrap_at_the_ends_and_of_a_zero_d_array():
    assert G.wrap(math.pi) == math.pi and G.wrap(-math.pi) == math.pi
    assert G.wrap(3 * math.pi) == math.pi and G.wrap(0.0) == 0.0
    assert isinstance(G.wrap(np.array(4.0)), float)
    assert G.wrap(np.array([[4.0]])).shape == (1, 1)


@PROP
@given(angles)
def test_wrap_agrees_with_atan2_away_from_the_cut(a):
    w, ref = G.wrap(a), G.wrap_atan2(a)
    assert ref == math.atan2(math.sin(a), math.cos(a))
    if abs(abs(ref) - math.pi) > 1e-6:
        assert abs(w - ref) < 1e-10 * max(1.0, abs(a))


@PROP
@given(vec3, vec3)
def test_skew_is_the_cross_product_and_antisymmetric(a, b):
    assert np.allclose(G.skew(a) @ b, np.cross(a, b), rtol=1e-9, atol=1e-6)
    assert np.array_equal(G.skew(a), -G.skew(a).T)


def test_skew_is_batched_and_checks_its_shape():
    w = np.arange(12.0).reshape(2, 2, 3)
    S = G.skew(w)
    assert S.shape == (2, 2, 3, 3) and np.array_equal(S[1, 0], G.skew(w[1, 0]))
    with pytest.raises(ValueError, match=r"\(\.\.\., 3\)"):
        G.skew(np.zeros((3, 1)))


@PROP
@given(angles)
def test_rotations_turn_counter_clockwise(t):
    R2, R3 = G.rot2(t), G.rot_z(t)
    assert np.allclose(R2 @ [1.0, 0.0], [math.cos(t), math.sin(t)])
    assert np.array_equal(R3[:2, :2], R2) and R3[2, 2] == 1.0 and not R3[2, :2].any() and not R3[:2, 2].any()
    assert np.allclose(R3 @ R3.T, np.eye(3)) and np.isclose(np.linalg.det(R3), 1.0)


def test_rot_z_is_batched():
    yaw = np.array([[0.0, 0.5], [1.0, -2.0]])
    R = G.rot_z(yaw)
    assert R.shape == (2, 2, 3, 3) and np.array_equal(R[1, 1], G.rot_z(-2.0))


@PROP
@given(st.floats(100, 900), st.floats(100, 900), st.floats(-2, 2), st.floats(0, 640), st.floats(0, 480),
       st.lists(st.tuples(st.floats(-100, 800), st.floats(-100, 600)), min_size=1, max_size=10))
def test_normalized_pixels_map_back_through_K(ax, ay, s, u0, v0, uv):
    K = np.array([[ax, s, u0], [0, ay, v0], [0, 0, 1.0]])
    uv = np.array(uv)
    m = G.normalize_pixels(K, uv)
    back = np.column_stack([m, np.ones(len(m))]) @ K.T
    assert np.allclose(back[:, :2], uv, atol=1e-9)


def test_clip_action_bounds_each_component():
    assert G.clip_action(2.0, -3.0, 0.5, 1.0).tolist() == [0.5, -1.0]
    assert G.clip_action(0.1, 0.2, 0.5, 1.0).tolist() == [0.1, 0.2]


def test_the_number_types_refuse_what_they_say():
    class P(msgspec.Struct):
        pos: G.Pos = 1.0
        nonneg: G.NonNeg = 0.0
        count: G.PosInt = 1
        p: G.Prob = 0.5

    assert msgspec.convert({"pos": 2.0, "nonneg": 0.0, "count": 3, "p": 1.0}, P).count == 3
    for bad in ({"pos": 0.0}, {"nonneg": -1e-9}, {"count": 0}, {"p": 1.5}):
        with pytest.raises(msgspec.ValidationError):
            msgspec.convert(bad, P)


def test_the_geometry_module_imports_numpy_and_msgspec_only():
    tree = ast.parse((ROOT / "agents" / "geometry.py").read_text())
    mods = {a.name.split(".")[0] for n in ast.walk(tree) if isinstance(n, ast.Import) for a in n.names}
    mods |= {n.module.split(".")[0] for n in ast.walk(tree) if isinstance(n, ast.ImportFrom) and n.module}
    assert mods <= {"__future__", "math", "typing", "msgspec", "numpy"}, mods


# Copies still defined in files other sessions were editing at the same time (to be switched to
# agents.geometry after their merge). Only these may define them; a new copy anywhere fails.
STILL_TO_SWITCH = {
    # not a copy: the checked entry of agents.vision (shape and finiteness), then agents.geometry's
    "agents/vision/camera_geometry.py": {"normalize_pixels"},
}
SHARED = {"wrap", "wrap_atan2", "wrap_angle", "skew", "rot", "rot2", "rot_z", "clip_action", "normalize_pixels", "Pos", "Positive",
          "NonNeg", "PosInt", "Prob"}


def _definitions(path: Path) -> set[str]:
    """Module-level functions and assignments of a shared helper's name (re-exports by import are fine)."""
    names = set()
    for node in ast.parse(path.read_text()).body:
        if isinstance(node, ast.FunctionDef) and node.name in SHARED:
            names.add(node.name)
        elif isinstance(node, ast.Assign):
            names |= {t.id for t in node.targets if isinstance(t, ast.Name) and t.id in SHARED}
    return names


def test_no_copy_of_the_shared_geometry_outside_agents_geometry():
    found = {}
    for top in ("agents", "comms", "swarm"):
        for f in sorted((ROOT / top).rglob("*.py")):
            rel = f.relative_to(ROOT).as_posix()
            extra = _definitions(f) - STILL_TO_SWITCH.get(rel, set())
            if rel != "agents/geometry.py" and extra:
                found[rel] = sorted(extra)
    assert not found
