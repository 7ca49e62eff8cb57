"""Render what a pinhole camera sees of textured planes and simple solids, as a real uint8 image.

Each plane is a textured parallelogram in the world. Its texture is warped into the image with the
plane-induced homography G = K [R r_u, R r_v, R c + t] (texture pixel -> image pixel; [R | t] is
world -> camera, i.e. inv(T_world_camera)), and a per-pixel depth z = (n . p0) / (n . K^-1 [u v 1])
(n the plane normal and p0 a plane point in camera coordinates) gives a z-buffer and discards what
lies behind the camera. Textures are prefiltered: each pixel samples the mip level (box-filtered
pyramid) of its footprint, so distant or oblique planes do not alias. Optional Gaussian blur and
pixel noise; deterministic for a seed. Each plane is processed only in the image window of its
outline (clipped at the near plane, widened by a texel of its coarsest level), which gives the
bytes of processing the whole frame (tests/agents/vision/test_vision_render.py) at about 1.3-1.5x the
time of bare cv2.warpPerspective calls of the same planes (``swarm bench render``).

``render_panorama`` is the omnidirectional camera (a cylindrical projection, column = azimuth):
see the section "omnidirectional (panoramic) camera" below for its frame and sign conventions.

Conventions: world x east, y north, z up; T_world_camera 4x4 (camera frame expressed in the
world, camera frame OpenCV: x right, y down, z forward); images BGR uint8 (H, W, 3); image size
given as (width, height). A texture pixel (col i, row j) covers
corner + (i + 0.5)/W edge_u + (j + 0.5)/H edge_v at its centre.

Example
-------
>>> K = np.array([[500.0, 0, 320], [0, 500.0, 240], [0, 0, 1]])
>>> T = np.eye(4); T[:3, :3] = [[1, 0, 0], [0, 0, 1], [0, -1, 0]]; T[:3, 3] = [0, -4, 1]  # looks north
>>> img = render(K, (640, 480), T, [floor_plane(seed=1), wall_plane((-3, 2), (3, 2), 2.5, seed=2)])
"""

from __future__ import annotations

import weakref
from dataclasses import dataclass
from typing import Iterable, Sequence

import cv2
import numpy as np

__all__ = [
    "TexturedPlane",
    "make_texture",
    "clamp_chroma",
    "textured_plane",
    "floor_plane",
    "wall_plane",
    "box_solid",
    "circle_target",
    "disc_marker",
    "render",
    "render_depth",
    "panorama_azimuths",
    "panorama_project",
    "render_panorama",
    "render_panorama_depth",
]


@dataclass(frozen=True, eq=False)
class TexturedPlane:
    """A textured parallelogram corner + a edge_u + b edge_v, a, b in [0, 1] (world, metres).

    texture: uint8 (H, W, 3) BGR; alpha: optional uint8 (H, W), > 127 is opaque (discs, markers).
    """

    corner: np.ndarray
    edge_u: np.ndarray
    edge_v: np.ndarray
    texture: np.ndarray
    alpha: np.ndarray | None = None

    def __post_init__(self) -> None:
        for name in ("corner", "edge_u", "edge_v"):
            v = np.asarray(getattr(self, name), dtype=float).reshape(-1)
            if v.shape != (3,) or not np.all(np.isfinite(v)):
                raise ValueError(f"{name} must be a finite 3-vector")
            object.__setattr__(self, name, v)
        tex = np.asarray(self.texture)
        if tex.dtype != np.uint8 or tex.ndim != 3 or tex.shape[2] != 3:
            raise ValueError(f"texture must be uint8 (H, W, 3), got {tex.dtype} {tex.shape}")
        if self.alpha is not None:
            a = np.asarray(self.alpha)
            if a.dtype != np.uint8 or a.shape != tex.shape[:2]:
                raise ValueError("alpha must be uint8 with the texture's (H, W)")
        if np.linalg.norm(np.cross(self.edge_u, self.edge_v)) < 1e-12:
            raise ValueError("edge_u and edge_v are parallel: the plane is degenerate")

    def world_point(self, a: np.ndarray, b: np.ndarray) -> np.ndarray:
        """World points (N, 3) at plane coordinates a, b in [0, 1]."""
        a = np.asarray(a, dtype=float).reshape(-1, 1)
        b = np.asarray(b, dtype=float).reshape(-1, 1)
        return self.corner + a * self.edge_u + b * self.edge_v


def make_texture(size: tuple[int, int] = (512, 512), seed: int = 0, density: float = 1.0) -> np.ndarray:
    """Procedural BGR texture (width, height) rich in corners at every scale: a checker of random
    colours (16 px cells) under random rectangles, triangles and circles (4-40 px), about
    ``density`` shapes per 600 texels. Deterministic for ``seed``."""
    w, h = int(size[0]), int(size[1])
    if w < 8 or h < 8:
        raise ValueError(f"texture size too small: {size}")
    rng = np.random.default_rng(seed)
    cell = 16
    gy, gx = np.mgrid[0:h, 0:w]
    greys = rng.integers(30, 226, size=(h // cell + 1, w // cell + 1, 3), dtype=np.uint8)
    tex = greys[gy // cell, gx // cell].copy()
    n_shapes = max(10, int(density * w * h / 600))
    kinds = rng.integers(0, 3, n_shapes)
    colours = rng.integers(0, 256, (n_shapes, 3))
    centres = np.column_stack([rng.integers(0, w, n_shapes), rng.integers(0, h, n_shapes)])
    radii = rng.integers(4, 41, n_shapes)
    offsets = rng.integers(-40, 41, (n_shapes, 3, 2))
    for kind, colour, (cx, cy), r, off in zip(kinds, colours, centres, radii, offsets):
        col = tuple(int(c) for c in colour)
        cx, cy, r = int(cx), int(cy), int(r)
        if kind == 0:
            dx, dy = int(abs(off[0, 0]) * r // 40 + 1), int(abs(off[0, 1]) * r // 40 + 1)
            cv2.rectangle(tex, (cx - dx, cy - dy), (cx + dx, cy + dy), col, -1)
        elif kind == 1:
            pts = np.array([[cx, cy]]) + off * r // 40
            cv2.fillConvexPoly(tex, pts.astype(np.int32), col)
        else:
            cv2.circle(tex, (cx, cy), max(2, r // 2), col, -1)
    return tex


def clamp_chroma(texture: np.ndarray, max_cr: int) -> np.ndarray:
    """BGR uint8 texture with its YCbCr Cr channel (003 eq. 10, OpenCV offset 128) clipped to
    ``max_cr``; the luminance and Cb are kept, so the texture stays as rich in corners."""
    ycc = cv2.cvtColor(texture, cv2.COLOR_BGR2YCrCb)
    ycc[:, :, 1] = np.minimum(ycc[:, :, 1], max_cr)
    out = cv2.cvtColor(ycc, cv2.COLOR_YCrCb2BGR)
    # the round trip can leave a few levels above the clamp where the RGB gamut clips
    ycc2 = cv2.cvtColor(out, cv2.COLOR_BGR2YCrCb)
    over = ycc2[:, :, 1] > max_cr
    if np.any(over):
        grey = cv2.cvtColor(cv2.cvtColor(out, cv2.COLOR_BGR2GRAY), cv2.COLOR_GRAY2BGR)
        out[over] = grey[over]
    return out


def textured_plane(
    center: Sequence[float],
    axis_u: Sequence[float],
    axis_v: Sequence[float],
    size: tuple[float, float],
    texture: np.ndarray | None = None,
    seed: int = 0,
    texels_per_metre: float = 100.0,
    alpha: np.ndarray | None = None,
) -> TexturedPlane:
    """Rectangle of ``size`` (metres along axis_u, axis_v) centred on ``center``; a procedural
    texture of ``texels_per_metre`` (capped at 2048 px a side) unless one is given."""
    c = np.asarray(center, dtype=float)
    u = np.asarray(axis_u, dtype=float)
    v = np.asarray(axis_v, dtype=float)
    u, v = u / np.linalg.norm(u), v / np.linalg.norm(v)
    su, sv = float(size[0]), float(size[1])
    if texture is None:
        tw = int(np.clip(su * texels_per_metre, 16, 2048))
        th = int(np.clip(sv * texels_per_metre, 16, 2048))
        texture = make_texture((tw, th), seed)
    return TexturedPlane(c - 0.5 * su * u - 0.5 * sv * v, su * u, sv * v, texture, alpha)


def floor_plane(
    size: tuple[float, float] = (20.0, 20.0),
    center: tuple[float, float] = (0.0, 0.0),
    seed: int = 0,
    texels_per_metre: float = 60.0,
) -> TexturedPlane:
    """Textured floor z = 0 (normal +z, up)."""
    return textured_plane((center[0], center[1], 0.0), (1, 0, 0), (0, -1, 0), size, seed=seed,
                          texels_per_metre=texels_per_metre)


def wall_plane(
    p0: tuple[float, float], p1: tuple[float, float], height: float, z0: float = 0.0, seed: int = 0,
    texels_per_metre: float = 100.0,
) -> TexturedPlane:
    """Vertical textured wall from floor point p0 to p1 (x, y), from z0 up to z0 + height."""
    a = np.array([p0[0], p0[1], 0.0])
    b = np.array([p1[0], p1[1], 0.0])
    length = float(np.linalg.norm(b - a))
    if length < 1e-9:
        raise ValueError("wall endpoints coincide")
    center = 0.5 * (a + b) + np.array([0.0, 0.0, z0 + 0.5 * height])
    return textured_plane(center, b - a, (0, 0, -1), (length, height), seed=seed, texels_per_metre=texels_per_metre)


def box_solid(
    center: Sequence[float], size: Sequence[float], seed: int = 0, texels_per_metre: float = 100.0
) -> list[TexturedPlane]:
    """Axis-aligned box as six textured faces (each face its own seed derived from ``seed``)."""
    c = np.asarray(center, dtype=float)
    sx, sy, sz = (float(s) for s in size)
    ex, ey, ez = np.eye(3)
    faces = [
        (c + ex * sx / 2, ey, -ez, (sy, sz)),
        (c - ex * sx / 2, -ey, -ez, (sy, sz)),
        (c + ey * sy / 2, -ex, -ez, (sx, sz)),
        (c - ey * sy / 2, ex, -ez, (sx, sz)),
        (c + ez * sz / 2, ex, -ey, (sx, sy)),
        (c - ez * sz / 2, ex, ey, (sx, sy)),
    ]
    return [
        textured_plane(fc, u, v, s, seed=seed * 7 + i + 1, texels_per_metre=texels_per_metre)
        for i, (fc, u, v, s) in enumerate(faces)
    ]


def _disc_texture(n: int, colour: Sequence[int], background: Sequence[int] | None) -> tuple[np.ndarray, np.ndarray]:
    tex = np.zeros((n, n, 3), np.uint8)
    tex[:] = background if background is not None else colour
    alpha = np.zeros((n, n), np.uint8)
    centre = (n - 1) / 2.0
    yy, xx = np.mgrid[0:n, 0:n]
    inside = (xx - centre) ** 2 + (yy - centre) ** 2 <= (n / 2.0) ** 2
    tex[inside] = colour
    alpha[inside] = 255
    if background is not None:
        alpha[:] = 255
    return tex, alpha


def circle_target(
    center: Sequence[float],
    facing: Sequence[float],
    radius: float,
    colour: Sequence[int] = (0, 0, 230),
    background: Sequence[int] = (255, 255, 255),
    margin: float = 1.5,
    resolution: int = 256,
) -> TexturedPlane:
    """Coloured disc (default red, BGR) on a square board of side 2 margin radius, vertical,
    facing the horizontal direction ``facing`` (world, from the board towards the viewer).
    The stereo target of 003 section IV-V."""
    f = np.asarray(facing, dtype=float)
    f = np.array([f[0], f[1], 0.0])
    if np.linalg.norm(f) < 1e-12:
        raise ValueError("facing must have a horizontal component")
    f /= np.linalg.norm(f)
    u = np.cross(np.array([0.0, 0.0, 1.0]), f)  # to the viewer's right
    side = 2.0 * margin * radius
    n = int(resolution)
    tex, alpha = _disc_texture(int(round(n / margin)), colour, None)
    board = np.zeros((n, n, 3), np.uint8)
    board[:] = background
    off = (n - tex.shape[0]) // 2
    sl = (slice(off, off + tex.shape[0]), slice(off, off + tex.shape[1]))
    board[sl][alpha > 0] = tex[alpha > 0]
    return textured_plane(center, -u, (0, 0, -1), (side, side), texture=board)


def disc_marker(
    center_xy: Sequence[float], radius: float, colour: Sequence[int], height: float = 0.01, resolution: int = 64
) -> TexturedPlane:
    """Flat-coloured horizontal disc at ``height`` above the floor (a robot seen from above).

    Keep ``height`` > 0 over a floor plane: coplanar surfaces z-fight (the first drawn wins)."""
    tex, alpha = _disc_texture(int(resolution), colour, None)
    return textured_plane((center_xy[0], center_xy[1], height), (1, 0, 0), (0, -1, 0), (2 * radius, 2 * radius),
                          texture=tex, alpha=alpha)


def _check_inputs(K: np.ndarray, image_size: tuple[int, int], T_world_camera: np.ndarray) -> tuple[np.ndarray, int, int, np.ndarray]:
    K = np.asarray(K, dtype=float)
    if K.shape != (3, 3):
        raise ValueError(f"K must be 3x3, got {K.shape}")
    T = np.asarray(T_world_camera, dtype=float)
    if T.shape != (4, 4) or not np.all(np.isfinite(T)):
        raise ValueError("T_world_camera must be a finite 4x4 matrix")
    w, h = int(image_size[0]), int(image_size[1])
    if w <= 0 or h <= 0:
        raise ValueError(f"image_size must be positive (width, height), got {image_size}")
    return K, w, h, T


def _flatten(scene: Iterable[object]) -> list[TexturedPlane]:
    out: list[TexturedPlane] = []
    for item in scene:
        if isinstance(item, TexturedPlane):
            out.append(item)
        elif isinstance(item, (list, tuple)):
            out.extend(_flatten(item))
        else:
            raise ValueError(f"scene items must be TexturedPlane (or lists of them), got {type(item).__name__}")
    return out


_PYRAMIDS: "weakref.WeakKeyDictionary[TexturedPlane, list[tuple[np.ndarray, np.ndarray]]]" = weakref.WeakKeyDictionary()


def _pyramid(plane: TexturedPlane) -> list[tuple[np.ndarray, np.ndarray]]:
    """(texture, alpha) mip levels of a plane, level 0 the texture itself, down to ~8 texels."""
    hit = _PYRAMIDS.get(plane)
    if hit is None:
        tex = plane.texture
        a = plane.alpha if plane.alpha is not None else np.full(tex.shape[:2], 255, np.uint8)
        hit = [(tex, a)]
        while min(hit[-1][0].shape[:2]) >= 16 and len(hit) < 8:
            t, al = hit[-1]
            # box filter (the classic mipmap): each level spans the whole plane, its texel i
            # centred at (i + 0.5) / width like level 0's; alpha becomes coverage (> 127: half)
            size = ((t.shape[1] + 1) // 2, (t.shape[0] + 1) // 2)
            hit.append((cv2.resize(t, size, interpolation=cv2.INTER_AREA), cv2.resize(al, size, interpolation=cv2.INTER_AREA)))
        _PYRAMIDS[plane] = hit
    return hit


_RAYS: dict[tuple[bytes, int, int], tuple[np.ndarray, np.ndarray, np.ndarray]] = {}


def _rays(K: np.ndarray, w: int, h: int) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
    """(uu, vv, rays) of a camera: pixel coordinates (h, w) and K^-1 [u v 1] (h, w, 3), computed
    once per (K, size) (a few cameras at a time: the last 8 are kept)."""
    key = (K.tobytes(), w, h)
    hit = _RAYS.get(key)
    if hit is None:
        uu, vv = np.meshgrid(np.arange(w, dtype=np.float64), np.arange(h, dtype=np.float64))
        rays = np.stack([uu, vv, np.ones_like(uu)], axis=-1) @ np.linalg.inv(K).T  # (h, w, 3), z = 1
        for a in (uu, vv, rays):
            a.setflags(write=False)
        if len(_RAYS) >= 8:
            _RAYS.pop(next(iter(_RAYS)))
        hit = _RAYS[key] = (uu, vv, rays)
    return hit


def _plane_window(K: np.ndarray, eu: np.ndarray, ev: np.ndarray, p0: np.ndarray, pad: tuple[float, float],
                  near: float, w: int, h: int) -> tuple[tuple[slice, slice], bool] | None:
    """The image window (rows, cols) that can show the parallelogram p0 + a eu + b ev (camera
    frame), a, b in [-pad, 1 + pad]: the bounding box of its part in front of z = near,
    projected, plus 2 pixels, and whether all of it is beyond z = near; None when no part of it
    is in front or in the image. ``pad`` (in units of the edges) covers the texels that
    interpolation reaches beyond the edges."""
    pu, pv = pad
    corners = [p0 + a * eu + b * ev for a, b in ((-pu, -pv), (1 + pu, -pv), (1 + pu, 1 + pv), (-pu, 1 + pv))]
    poly = []
    for k, c in enumerate(corners):  # clip against z >= near (Sutherland-Hodgman, one plane)
        d = corners[k - 1]
        if c[2] >= near:
            if d[2] < near:
                poly.append(d + (c - d) * (near - d[2]) / (c[2] - d[2]))
            poly.append(c)
        elif d[2] >= near:
            poly.append(d + (c - d) * (near - d[2]) / (c[2] - d[2]))
    if not poly:
        return None
    q = np.asarray(poly) @ K.T
    uv = q[:, :2] / q[:, 2:3]
    c0, r0 = np.floor(uv.min(axis=0)) - 2
    c1, r1 = np.ceil(uv.max(axis=0)) + 3
    c0, r0, c1, r1 = max(int(c0), 0), max(int(r0), 0), min(int(c1), w), min(int(r1), h)
    if c0 >= c1 or r0 >= r1:
        return None
    return (slice(r0, r1), slice(c0, c1)), all(c[2] > near for c in corners)


def _rasterise(
    K: np.ndarray, image_size: tuple[int, int], T_world_camera: np.ndarray, scene: Iterable[TexturedPlane],
    background: Sequence[int], near: float,
) -> tuple[np.ndarray, np.ndarray]:
    K, w, h, T = _check_inputs(K, image_size, T_world_camera)
    R_cw = T[:3, :3].T
    t_cw = -R_cw @ T[:3, 3]
    uu, vv, rays = _rays(K, w, h)
    img = np.empty((h, w, 3), np.uint8)
    img.reshape(h, w * 3)[:] = np.tile(np.asarray(background, dtype=np.uint8), w)  # row by row: a plain copy
    zbuf = np.full((h, w), np.inf)
    for plane in _flatten(scene):
        eu = R_cw @ plane.edge_u
        ev = R_cw @ plane.edge_v
        p0 = R_cw @ plane.corner + t_cw
        nrm = np.array([eu[1] * ev[2] - eu[2] * ev[1], eu[2] * ev[0] - eu[0] * ev[2], eu[0] * ev[1] - eu[1] * ev[0]])
        num = float(nrm @ p0)
        if abs(num) < 1e-12:
            continue  # camera centre on the plane: seen edge-on
        levels = _pyramid(plane)
        top = levels[-1][0].shape  # a texel of the coarsest level: how far interpolation reaches past the edges
        found = _plane_window(K, eu, ev, p0, (1.0 / top[1], 1.0 / top[0]), near, w, h)
        if found is None:
            continue
        win, in_front = found
        with np.errstate(divide="ignore", invalid="ignore"):
            depth_w = num / (rays[win] @ nrm)
        front_w = depth_w < zbuf[win]
        if not in_front:  # (when the whole parallelogram is beyond z = near, so is every pixel it covers)
            front_w &= depth_w > near
        inner = _bounding_box(front_w)
        if inner is None:
            continue
        box = (slice(win[0].start + inner[0].start, win[0].start + inner[0].stop),
               slice(win[1].start + inner[1].start, win[1].start + inner[1].stop))
        depth = depth_w[inner]
        front_b = front_w[inner]
        found = _mip_levels(_plane_homography(K, eu, ev, p0, plane.texture.shape), uu[box], vv[box], len(levels))
        if found is None:
            continue
        lev, present = found
        for L in present:
            tex, a = levels[L]
            mask = front_b if isinstance(lev, int) else front_b & (lev == L)
            inside = _bounding_box(mask)
            if inside is None:
                continue
            rs, cs = inside  # within the plane's box; in the image:
            r0, c0 = box[0].start + rs.start, box[1].start + cs.start
            sub = (slice(r0, box[0].start + rs.stop), slice(c0, box[1].start + cs.stop))
            # warp into the sub-window only: G followed by the shift of its top-left corner
            G = np.array([[1.0, 0.0, -c0], [0.0, 1.0, -r0], [0.0, 0.0, 1.0]]) @ _plane_homography(K, eu, ev, p0, tex.shape)
            size = (cs.stop - cs.start, rs.stop - rs.start)
            warped = cv2.warpPerspective(tex, G, size, flags=cv2.INTER_LINEAR, borderMode=cv2.BORDER_CONSTANT)
            # level 0 is the binary alpha as given; coarser levels are coverage, interpolated
            interp = cv2.INTER_NEAREST if L == 0 else cv2.INTER_LINEAR
            cover = cv2.warpPerspective(a, G, size, flags=interp, borderMode=cv2.BORDER_CONSTANT) > 127
            sel = (cover & mask[rs, cs]).view(np.uint8)
            cv2.copyTo(warped, sel, img[sub])  # in place, where sel
            cv2.copyTo(np.ascontiguousarray(depth[rs, cs]), sel, zbuf[sub])
    return img, zbuf


def _bounding_box(mask: np.ndarray) -> tuple[slice, slice] | None:
    """The smallest (rows, cols) window holding every True pixel of ``mask``, None if none is."""
    rows, cols = np.flatnonzero(mask.any(axis=1)), np.flatnonzero(mask.any(axis=0))
    if len(rows) == 0:
        return None
    return slice(rows[0], rows[-1] + 1), slice(cols[0], cols[-1] + 1)


def _plane_homography(K: np.ndarray, eu: np.ndarray, ev: np.ndarray, p0: np.ndarray, tex_shape: tuple[int, ...]) -> np.ndarray:
    """G: texel (col, row) of a (th, tw) texture spread over the plane -> image pixel (camera frame
    edges eu, ev and corner p0; texel centres at (i + 0.5) / tw along eu)."""
    th, tw = tex_shape[:2]
    return K @ np.column_stack([eu / tw, ev / th, p0 + 0.5 * eu / tw + 0.5 * ev / th])


def _mip_levels(G: np.ndarray, uu: np.ndarray, vv: np.ndarray, n_levels: int) -> tuple[np.ndarray | int, range] | None:
    """Mip level of each pixel of the window (uu, vv) of the pixel grid: round(log2 of its
    footprint in level-0 texels), the footprint being sqrt |det J| of the image -> texture map
    Ginv, |det J| = |det Ginv| / |w|^3 with w the third coordinate of Ginv [u v 1] (the Jacobian
    of a homography). Level 0 wherever a pixel covers less than about 1.4 texels: near textures
    are drawn as sampled, far ones from their prefiltered (box-filtered) levels, so that they do
    not alias. Returns (the levels, an int when the whole window has one, and the range of levels
    that occur), or None if the plane is seen edge-on."""
    det = np.linalg.det(G)
    if abs(det) < 1e-18:
        return None
    Gi = np.linalg.inv(G)
    # level L where 4^(L - 1/2) <= |det J| < 4^(L + 1/2), i.e. x = |w|^3 within the mirrored
    # bounds: L = #{k: x <= bound_k}. |w| is |affine| in (u, v), so over the window it ranges
    # between its corners' values (or 0 where it changes sign): only the bounds in that range are
    # compared pixel by pixel, the others count for every pixel or none (1e-9 relative margin
    # for rounding).
    bounds = np.abs(1.0 / det) / 4.0 ** (np.arange(n_levels - 1) + 0.5)
    u, v = np.array([uu[0, 0], uu[0, -1], uu[0, 0], uu[0, -1]]), np.array([vv[0, 0], vv[0, 0], vv[-1, 0], vv[-1, 0]])
    t = Gi[2, 0] * u + Gi[2, 1] * v + Gi[2, 2]
    lo = 0.0 if t.min() <= 0 <= t.max() else float(np.abs(t).min()) ** 3
    hi = float(np.abs(t).max()) ** 3
    everywhere = int(np.sum(bounds > hi * (1 + 1e-9)))
    varying = bounds[(bounds <= hi * (1 + 1e-9)) & (bounds >= lo * (1 - 1e-9))]
    if len(varying) == 0:
        return everywhere, range(everywhere, everywhere + 1)
    # (Gi20 u varies along rows of the window and Gi21 v along its columns)
    wz = (Gi[2, 0] * uu[:1]) + (Gi[2, 1] * vv[:, :1])
    wz += Gi[2, 2]
    np.abs(wz, out=wz)
    x = wz * wz
    x *= wz
    lev = np.full(x.shape, everywhere, np.uint8)
    for b in varying:
        lev += x <= b
    return lev, range(everywhere, everywhere + len(varying) + 1)


def _pixel_noise(img: np.ndarray, sigma: float, seed: int) -> np.ndarray:
    """Gaussian pixel noise of ``sigma`` grey levels drawn from ``seed`` (none when 0), rounded
    and clipped to uint8."""
    if sigma <= 0:
        return img
    rng = np.random.default_rng(seed)
    return np.clip(img.astype(np.float64) + rng.normal(0.0, sigma, img.shape), 0, 255).round().astype(np.uint8)


def render(
    K: np.ndarray,
    image_size: tuple[int, int],
    T_world_camera: np.ndarray,
    scene: Iterable[TexturedPlane],
    *,
    background: Sequence[int] = (200, 170, 140),
    noise_sigma: float = 0.0,
    blur_sigma: float = 0.0,
    seed: int = 0,
    near: float = 0.05,
) -> np.ndarray:
    """BGR uint8 image (height, width, 3) of ``scene`` (TexturedPlanes; nested lists such as
    ``box_solid`` results are flattened) seen by the camera K at T_world_camera; ``image_size`` = (width,
    height). Gaussian blur of ``blur_sigma`` px, then Gaussian pixel noise of ``noise_sigma``
    grey levels drawn from ``seed``. The same inputs give the same bytes."""
    if noise_sigma < 0 or blur_sigma < 0:
        raise ValueError("noise_sigma and blur_sigma must be >= 0")
    img, _ = _rasterise(K, image_size, T_world_camera, scene, background, near)
    if blur_sigma > 0:
        img = cv2.GaussianBlur(img, (0, 0), blur_sigma)
    return _pixel_noise(img, noise_sigma, seed)


def render_depth(
    K: np.ndarray, image_size: tuple[int, int], T_world_camera: np.ndarray, scene: Iterable[TexturedPlane],
    near: float = 0.05,
) -> np.ndarray:
    """Depth map z_camera (height, width) in metres (inf where nothing is seen)."""
    _, z = _rasterise(K, image_size, T_world_camera, scene, (0, 0, 0), near)
    return z


# ---------------------------------------------------------------------------------------------
# omnidirectional (panoramic) camera: a cylindrical projection
#
# Source: 000_591438af36df7527.txt, "Visual control - TT based" (the 1D trifocal tensor is computed
# from synthetic omnidirectional images of 1024x768 px; only the bearing, the column, is used).
#
# Camera frame of a panorama (NOT OpenCV's): x = azimuth 0 (the robot's heading), y = azimuth
# +90 deg (the robot's left), z up, the cylinder's axis. Projection onto a cylinder of radius
# f = width / (2 pi) px (square pixels at the horizon); pixel centres at integer (u, v):
#
#     azimuth beta = atan2(y_c, x_c)   (counter-clockwise from the heading, BearingReading's sign)
#     u = (pi - beta) width / (2 pi) - 0.5   mod width   (column grows clockwise, i.e. to the
#                                            right as seen from inside; the heading is at
#                                            u = width/2 - 0.5, straight behind at the side edges)
#     v = v0 - f z_c / hypot(x_c, y_c),  v0 = (height - 1) / 2   (row grows downwards)
#
# so a vertical line of the world is a column, the horizon the middle row, and the elevation of
# row v is atan((v0 - v) / f). Rays are (cos beta, sin beta, (v0 - v) / f); the ray parameter is
# the horizontal range, which is the z-buffer. Textures are sampled from a mip pyramid at the
# level of each pixel's footprint (range / f metres), so that distant walls do not alias.


def panorama_azimuths(width: int) -> np.ndarray:
    """Azimuth (rad, counter-clockwise from the camera's x axis, in (-pi, pi]) of each column's centre."""
    u = np.arange(int(width), dtype=float)
    b = np.pi - 2.0 * np.pi * (u + 0.5) / int(width)
    return np.where(b <= -np.pi, b + 2.0 * np.pi, b)


def panorama_project(image_size: tuple[int, int], T_world_camera: np.ndarray,
                     points: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
    """Pixels (N, 2) (u, v) of world points (N, 3) in the panorama at T_world_camera (panorama
    frame: x heading, y left, z up; see above) and their horizontal range (N,) in metres; u in
    [-0.5, width - 0.5)."""
    w, h = int(image_size[0]), int(image_size[1])
    T = np.asarray(T_world_camera, dtype=float)
    if T.shape != (4, 4):
        raise ValueError(f"T_world_camera must be 4x4, got {T.shape}")
    P = np.asarray(points, dtype=float).reshape(-1, 3)
    pc = (P - T[:3, 3]) @ T[:3, :3]
    rng_h = np.hypot(pc[:, 0], pc[:, 1])
    beta = np.arctan2(pc[:, 1], pc[:, 0])
    f = w / (2.0 * np.pi)
    u = np.mod((np.pi - beta) * f, w) - 0.5
    with np.errstate(divide="ignore", invalid="ignore"):
        v = (h - 1) / 2.0 - f * pc[:, 2] / rng_h
    return np.column_stack([u, v]), rng_h


def _column_window(plane: TexturedPlane, c_w: np.ndarray, R_cw: np.ndarray, w: int) -> np.ndarray:
    """Columns (indices, possibly wrapping) where ``plane`` can appear: the azimuth span of its
    corners when the camera's vertical axis misses the plane's outline seen from above (then the
    outline subtends less than 180 deg), else every column."""
    corners = np.array([plane.corner, plane.corner + plane.edge_u, plane.corner + plane.edge_u + plane.edge_v,
                        plane.corner + plane.edge_v])
    q = (corners - c_w) @ R_cw.T                     # camera frame
    ang = np.arctan2(q[:, 1], q[:, 0])
    rel = np.mod(ang - ang[0] + np.pi, 2 * np.pi) - np.pi
    cross = q[:, 0] * np.roll(q[:, 1], -1) - q[:, 1] * np.roll(q[:, 0], -1)
    inside = np.all(cross > 1e-12) or np.all(cross < -1e-12)
    if inside or rel.max() - rel.min() >= np.pi - 1e-3 or np.min(np.hypot(q[:, 0], q[:, 1])) < 1e-9:
        return np.arange(w)
    f = w / (2.0 * np.pi)
    lo, hi = ang[0] + rel.min(), ang[0] + rel.max()   # azimuth interval [lo, hi]
    u_hi = (np.pi - lo) * f - 0.5                     # column grows as the azimuth decreases
    u_lo = (np.pi - hi) * f - 0.5
    return np.mod(np.arange(int(np.floor(u_lo)) - 1, int(np.ceil(u_hi)) + 2), w)


def _rasterise_panorama(image_size: tuple[int, int], T_world_camera: np.ndarray, scene: Iterable[TexturedPlane],
                        background: Sequence[int], near: float) -> tuple[np.ndarray, np.ndarray]:
    w, h = int(image_size[0]), int(image_size[1])
    if w < 8 or h < 2:
        raise ValueError(f"image_size must be at least (8, 2) (width, height), got {image_size}")
    T = np.asarray(T_world_camera, dtype=float)
    if T.shape != (4, 4) or not np.all(np.isfinite(T)):
        raise ValueError("T_world_camera must be a finite 4x4 matrix")
    R_cw, c_w = T[:3, :3].T, T[:3, 3]
    f = w / (2.0 * np.pi)
    beta_all = panorama_azimuths(w)
    dz = ((h - 1) / 2.0 - np.arange(h, dtype=float))[:, None] / f  # (h, 1)
    slant = np.sqrt(1.0 + dz**2)                                   # 3D range / horizontal range
    img = np.empty((h, w, 3), np.uint8)
    img[:] = np.asarray(background, dtype=np.uint8)
    zbuf = np.full((h, w), np.inf)
    for plane in _flatten(scene):
        eu, ev = R_cw @ plane.edge_u, R_cw @ plane.edge_v
        c0 = R_cw @ (plane.corner - c_w)
        n = np.cross(eu, ev)
        num = float(n @ c0)
        if abs(num) < 1e-12:
            continue  # the camera centre lies on the plane: seen edge-on
        cols = _column_window(plane, c_w, R_cw, w)
        dx, dy = np.cos(beta_all[cols])[None, :], np.sin(beta_all[cols])[None, :]   # (1, m)
        zb = zbuf[:, cols]
        # every dot product with a ray separates into a column part plus a row part
        with np.errstate(divide="ignore", invalid="ignore"):
            t = num / ((n[0] * dx + n[1] * dy) + n[2] * dz)        # horizontal range along the ray
        ok = (t > near) & (t < zb)
        if not ok.any():
            continue
        G = np.linalg.inv(np.array([[eu @ eu, eu @ ev], [eu @ ev, ev @ ev]]))
        du, dv = (eu[0] * dx + eu[1] * dy) + eu[2] * dz, (ev[0] * dx + ev[1] * dy) + ev[2] * dz
        qu, qv = t * du - eu @ c0, t * dv - ev @ c0                  # (p - corner) . e
        a = G[0, 0] * qu + G[0, 1] * qv
        b = G[1, 0] * qu + G[1, 1] * qv
        ok &= (a >= 0) & (a <= 1) & (b >= 0) & (b <= 1)
        if not ok.any():
            continue
        levels = _pyramid(plane)
        th0, tw0 = plane.texture.shape[:2]
        density = np.sqrt(tw0 * th0 / (np.linalg.norm(plane.edge_u) * np.linalg.norm(plane.edge_v)))  # texels/m
        footprint = np.where(ok, t * slant / f * density, 1.0)      # texels per pixel
        lev = np.clip(np.floor(np.log2(np.maximum(footprint, 1e-9)) + 0.5), 0, len(levels) - 1).astype(int)
        a32 = np.where(ok, a, -1.0).astype(np.float32)
        b32 = np.where(ok, b, -1.0).astype(np.float32)
        for L in np.unique(lev[ok]):
            tex, al = levels[L]
            th, tw = tex.shape[:2]
            mx, my = a32 * tw - 0.5, b32 * th - 0.5
            col = cv2.remap(tex, mx, my, cv2.INTER_LINEAR, borderMode=cv2.BORDER_REPLICATE)
            cov = cv2.remap(al, mx, my, cv2.INTER_NEAREST, borderMode=cv2.BORDER_REPLICATE) > 127
            r, c = np.nonzero(ok & (lev == L) & cov)
            img[r, cols[c]] = col[r, c]
            zbuf[r, cols[c]] = t[r, c]
    return img, zbuf


def render_panorama(
    image_size: tuple[int, int],
    T_world_camera: np.ndarray,
    scene: Iterable[TexturedPlane],
    *,
    background: Sequence[int] = (200, 170, 140),
    noise_sigma: float = 0.0,
    blur_sigma: float = 0.0,
    seed: int = 0,
    near: float = 0.05,
) -> np.ndarray:
    """BGR uint8 panorama (height, width, 3) of ``scene`` seen from T_world_camera (panorama frame
    x heading, y left, z up), cylindrical projection (see above: column = azimuth, clockwise;
    row = elevation via tan); ``image_size`` = (width, height). Gaussian blur of ``blur_sigma``
    px (wrapping around in azimuth), then Gaussian pixel noise of ``noise_sigma`` grey levels
    drawn from ``seed``. The same inputs give the same bytes."""
    if noise_sigma < 0 or blur_sigma < 0:
        raise ValueError("noise_sigma and blur_sigma must be >= 0")
    img, _ = _rasterise_panorama(image_size, T_world_camera, scene, background, near)
    if blur_sigma > 0:
        pad = int(np.ceil(4 * blur_sigma))
        wrapped = cv2.copyMakeBorder(img, 0, 0, pad, pad, cv2.BORDER_WRAP)
        img = np.ascontiguousarray(cv2.GaussianBlur(wrapped, (0, 0), blur_sigma)[:, pad:-pad])
    return _pixel_noise(img, noise_sigma, seed)


def render_panorama_depth(image_size: tuple[int, int], T_world_camera: np.ndarray, scene: Iterable[TexturedPlane],
                          near: float = 0.05) -> np.ndarray:
    """Horizontal range (height, width) in metres of what each panorama pixel sees (inf: nothing)."""
    _, z = _rasterise_panorama(image_size, T_world_camera, scene, (0, 0, 0), near)
    return z
