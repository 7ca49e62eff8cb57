"""The 3D scene of a run in viser, shared by the live viewer (live.py) and the replay (replay.py).

Two halves:

- pure geometry on numpy arrays (tested on their own): body meshes, camera frustums from the
  intrinsics and the mount (cut at the floor for a camera that looks down), fading trails,
  communication edges split by link state, the feature image of a camera, text of an agent's
  info and messages;
- :class:`SceneView`, which owns the viser handles and draws one :class:`Frame` inside one
  ``server.atomic()`` block. It is called from one thread only (the viewer's render thread or
  the replay loop); GUI callbacks never touch it.

Scene tree (every top-level name is a layer the GUI toggles)::

    /world/floor  /world/planes/<i>       floor grid, walls, boxes, textured planes
    /landmarks                            points, coloured by association label when known
    /goals/<group>/{poses,bodies,path}    goal poses of the scenario
    /robots/bodies/<group>                one instanced mesh per group (ground robot, quadrotor,
                                          flying camera, free camera)
    /robots/frames/<group>                body frames (x red, y green, z blue)
    /robots/targets/<group>               carried stereo targets (world.planes carried_target)
    /trails/<group>                       fading trails
    /cameras/<group>/<sensor>             frustums (pinhole and stereo sensors)
    /comms/{delivered,dropped,idle}       graph edges by link state at this step
    /selected/{marker,label}              the agent shown in the panel

Frames: world x east, y north, z up (viser's up is set to +z); camera frames are OpenCV's
(x right, y down, z forward), as in swarm/sensing/pinhole.py.
"""

from __future__ import annotations

from dataclasses import dataclass, field
from typing import Annotated, Any, Sequence

import msgspec
import numpy as np

from swarm.world.state import World

NonNeg = Annotated[float, msgspec.Meta(ge=0)]
Positive = Annotated[float, msgspec.Meta(gt=0)]

PALETTE: tuple[tuple[int, int, int], ...] = (
    (31, 119, 180), (255, 127, 14), (44, 160, 44), (214, 39, 40), (148, 103, 189),
    (140, 86, 75), (227, 119, 194), (188, 189, 34), (23, 190, 207), (127, 127, 127),
)
EDGE_COLOURS = {"delivered": (30, 170, 60), "dropped": (230, 30, 30), "idle": (160, 160, 160)}
LANDMARK_COLOUR = (70, 70, 70)
BACKGROUND = (255, 255, 255)
LAYERS = ("world", "landmarks", "goals", "robots", "trails", "cameras", "comms", "selected")


class ViewOptions(msgspec.Struct, forbid_unknown_fields=True):
    """The scenario's ``view:`` block (all optional).

    speed: real-time factor of the live run (1 = one simulated second per second; 0 = as fast as
    the simulation goes). trail: steps of trail kept per robot. fps: most frames per second sent
    to the browser (at most 30). paused: start paused. select: agent id shown in the panel.
    image_hz: most camera-image updates per second. robot_size: length of a ground robot (m;
    default 3.5% of the scene's extent, between 0.2 and 1).
    frustum_depth: depth of drawn frustums (m) unless they reach the floor. point_size: landmark
    size (m). trail_points: most points drawn per trail (evenly spaced over ``trail`` steps).
    budget: most fraction of one core the drawing may take; the frame rate drops below ``fps``
    to stay inside it (the simulation is never slowed to draw).
    """

    speed: NonNeg = 1.0
    trail: Annotated[int, msgspec.Meta(ge=0, le=100000)] = 150
    fps: Annotated[float, msgspec.Meta(gt=0, le=30)] = 30.0
    paused: bool = False
    select: str | None = None
    image_hz: Annotated[float, msgspec.Meta(gt=0, le=30)] = 2.0
    robot_size: Positive | None = None
    frustum_depth: Positive = 0.4
    point_size: Positive = 0.05
    trail_points: Annotated[int, msgspec.Meta(ge=2, le=10000)] = 40
    budget: Annotated[float, msgspec.Meta(gt=0, le=1)] = 0.1


def view_options(raw: dict[str, Any], bounds: Sequence[float] = (-5.0, 5.0, -5.0, 5.0)) -> ViewOptions:
    """Validate the scenario's ``view`` block; a bad key is a ConfigError naming ``view.<key>``."""
    from swarm.config import convert

    o = convert(dict(raw or {}), ViewOptions, ["view"])
    if o.robot_size is None:
        extent = max(bounds[1] - bounds[0], bounds[3] - bounds[2])
        o.robot_size = float(np.clip(0.035 * extent, 0.2, 1.0))
    return o


def group_colour(gi: int) -> tuple[int, int, int]:
    return PALETTE[gi % len(PALETTE)]


# ----------------------------------------------------------------------------------------------
# meshes (vertices (V, 3), faces (F, 3)), in the body frame: x forward, y left, z up


def prism(polygon: np.ndarray, z0: float, z1: float) -> tuple[np.ndarray, np.ndarray]:
    """A vertical prism over a convex polygon (P, 2) (counter-clockwise), from z0 to z1."""
    p = np.asarray(polygon, dtype=float)
    n = len(p)
    v = np.concatenate([np.column_stack([p, np.full(n, z0)]), np.column_stack([p, np.full(n, z1)])])
    faces = []
    for i in range(1, n - 1):
        faces.append((0, i + 1, i))            # bottom, facing down
        faces.append((n, n + i, n + i + 1))    # top, facing up
    for i in range(n):
        j = (i + 1) % n
        faces.append((i, j, n + j))
        faces.append((i, n + j, n + i))
    return v, np.asarray(faces, dtype=np.int64)


def box_mesh(center: Sequence[float], size: Sequence[float]) -> tuple[np.ndarray, np.ndarray]:
    c, s = np.asarray(center, float), np.asarray(size, float) / 2
    poly = np.array([[-s[0], -s[1]], [s[0], -s[1]], [s[0], s[1]], [-s[0], s[1]]]) + c[:2]
    return prism(poly, c[2] - s[2], c[2] + s[2])


def merge(*meshes: tuple[np.ndarray, np.ndarray]) -> tuple[np.ndarray, np.ndarray]:
    vs, fs, off = [], [], 0
    for v, f in meshes:
        vs.append(v)
        fs.append(f + off)
        off += len(v)
    return np.concatenate(vs), np.concatenate(fs)


def disc(n: int, radius: float) -> np.ndarray:
    a = np.linspace(0, 2 * np.pi, n, endpoint=False)
    return radius * np.column_stack([np.cos(a), np.sin(a)])


def body_mesh(kind: str, planar: bool, size: float) -> tuple[np.ndarray, np.ndarray]:
    """A small mesh for a body kind: an arrowhead for ground robots (nose along +x), an X with
    four rotors for a quadrotor, a flat box for the flying camera, a small box otherwise."""
    if planar:
        s = size
        arrow = np.array([[0.6 * s, 0.0], [-0.4 * s, 0.35 * s], [-0.25 * s, 0.0], [-0.4 * s, -0.35 * s]])
        # the arrow is not convex: two convex halves
        left, right = arrow[[0, 1, 2]], arrow[[0, 2, 3]]
        return merge(prism(left, 0.0, 0.25 * s), prism(right, 0.0, 0.25 * s))
    if kind == "quadrotor":
        a = 1.5 * size
        arms = [box_mesh((0, 0, 0), (2 * a * 0.72, 0.06 * a, 0.05 * a))]
        arms = [(v @ np.array([[np.cos(t), np.sin(t), 0], [-np.sin(t), np.cos(t), 0], [0, 0, 1]]), f)
                for t in (np.pi / 4, -np.pi / 4) for v, f in arms]
        rotors = [prism(disc(12, 0.25 * a) + 0.72 * a * np.array([np.cos(t), np.sin(t)]), 0.02 * a, 0.05 * a)
                  for t in np.pi / 4 + np.arange(4) * np.pi / 2]
        nose = box_mesh((0.3 * a, 0, 0), (0.25 * a, 0.12 * a, 0.08 * a))
        return merge(*arms, *rotors, nose)
    if kind == "flying_camera":
        return merge(box_mesh((0, 0, 0), (size, size, 0.25 * size)), box_mesh((0.45 * size, 0, 0), (0.2 * size, 0.2 * size, 0.2 * size)))
    return box_mesh((0, 0, 0), (0.5 * size, 0.5 * size, 0.5 * size))


def target_mesh(radius: float, height: float, offset: float) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
    """A carried stereo target in its carrier's body frame (world.planes ``carried_target``): a
    disc of ``radius`` facing backwards (-x) at (offset, 0, height), on a white board 3 radii wide.
    Returns vertices, faces and the per-face flag "disc" (True) / "board" (False)."""
    board_w = 3 * radius
    x = offset
    board = np.array([[x + 0.002, -board_w / 2, height - board_w / 2], [x + 0.002, board_w / 2, height - board_w / 2],
                      [x + 0.002, board_w / 2, height + board_w / 2], [x + 0.002, -board_w / 2, height + board_w / 2]])
    bf = np.array([[0, 1, 2], [0, 2, 3]])
    d = disc(24, radius)
    dv = np.column_stack([np.full(24, x - 0.002), d[:, 0], height + d[:, 1]])
    dv = np.concatenate([[[x - 0.002, 0.0, height]], dv])
    df = np.array([[0, 1 + i, 1 + (i + 1) % 24] for i in range(24)])
    return np.concatenate([board, dv]), np.concatenate([bf, df + 4]), np.r_[np.zeros(2, bool), np.ones(24, bool)]


# ----------------------------------------------------------------------------------------------
# geometry of one frame


def wxyz(R: np.ndarray) -> np.ndarray:
    """Quaternions (n, 4) scalar-first of rotation matrices (n, 3, 3)."""
    import viser.transforms as vtf

    return np.asarray(vtf.SO3.from_matrix(np.asarray(R, dtype=float)).wxyz)


def frustum_corners(K: np.ndarray, size: tuple[int, int]) -> np.ndarray:
    """Rays (4, 3) through the image corners, in the camera frame (OpenCV), with z = 1."""
    w, h = size
    uv1 = np.array([[0.0, 0.0, 1.0], [w, 0.0, 1.0], [w, h, 1.0], [0.0, h, 1.0]])
    return uv1 @ np.linalg.inv(K).T


def frustum_segments(T_world_camera: np.ndarray, K: np.ndarray, size: tuple[int, int], depth: float,
                     floor_z: float = 0.0, max_reach: float = 100.0) -> np.ndarray:
    """Line segments (n * 8, 2, 3) of n camera frustums: apex to the four image corners, and the
    corners' rectangle. The rays stop at depth ``depth`` (camera z), or on the floor z = floor_z
    when all four corner rays of that camera reach it within ``max_reach`` metres (a camera that
    looks down then shows its footprint on the floor)."""
    T = np.asarray(T_world_camera, dtype=float).reshape(-1, 4, 4)
    rays = frustum_corners(K, size)                        # (4, 3) camera frame, z = 1
    R, c = T[:, :3, :3], T[:, :3, 3]
    dirs = np.einsum("nij,kj->nki", R, rays)               # (n, 4, 3) world
    s = np.full(dirs.shape[:2], depth)                     # scale along each ray (z = s)
    dz = dirs[..., 2]
    with np.errstate(divide="ignore", invalid="ignore"):
        s_floor = (floor_z - c[:, None, 2]) / dz
    reach = s_floor * np.linalg.norm(dirs, axis=-1)
    hits = np.all((dz < -1e-9) & (s_floor > 0) & (reach <= max_reach), axis=1)
    s[hits] = s_floor[hits]
    corners = c[:, None, :] + s[..., None] * dirs          # (n, 4, 3)
    apex = np.repeat(c[:, None, :], 4, axis=1)
    spokes = np.stack([apex, corners], axis=2)             # (n, 4, 2, 3)
    rim = np.stack([corners, np.roll(corners, -1, axis=1)], axis=2)
    return np.concatenate([spokes, rim], axis=1).reshape(-1, 2, 3)


class Trails:
    """Ring buffer of the last ``length`` positions of N agents."""

    def __init__(self, n: int, length: int) -> None:
        self.length = max(int(length), 0)
        self.buf = np.zeros((max(self.length, 1), n, 3))
        self.count = 0
        self.head = 0

    def clear(self) -> None:
        self.count = 0
        self.head = 0

    def push(self, positions: np.ndarray) -> None:
        if self.length == 0:
            return
        self.buf[self.head] = positions
        self.head = (self.head + 1) % self.length
        self.count = min(self.count + 1, self.length)

    def ordered(self) -> np.ndarray:
        """(count, N, 3), oldest first."""
        if self.count == 0:
            return self.buf[:0]
        idx = (self.head - self.count + np.arange(self.count)) % self.length
        return self.buf[idx]

    def fill(self, history: np.ndarray) -> None:
        """Replace the contents by ``history`` (m, N, 3), oldest first (the replay)."""
        self.clear()
        for p in history[-self.length:] if self.length else ():
            self.push(p)


def trail_segments(history: np.ndarray, colours: np.ndarray, background: Sequence[int] = BACKGROUND) -> tuple[np.ndarray, np.ndarray]:
    """Segments (S, 2, 3) and per-vertex colours (S, 2, 3) uint8 of fading trails.

    ``history`` (m, N, 3) oldest first, ``colours`` (N, 3). The newest segment has the agent's
    colour; older ones blend linearly into ``background``.
    """
    m, n = history.shape[:2]
    if m < 2:
        return np.zeros((0, 2, 3)), np.zeros((0, 2, 3), np.uint8)
    seg = np.stack([history[:-1], history[1:]], axis=2)    # (m-1, N, 2, 3)
    age = np.arange(m, dtype=float) / (m - 1)              # 0 oldest .. 1 newest
    fade = np.stack([age[:-1], age[1:]], axis=1)           # (m-1, 2)
    col = np.asarray(colours, float)[None, :, None, :]
    bg = np.asarray(background, float)
    c = bg + (col - bg) * fade[:, None, :, None]
    return seg.reshape(-1, 2, 3), np.clip(np.rint(c), 0, 255).astype(np.uint8).reshape(-1, 2, 3)


def edge_states(edges: np.ndarray, delivered: Any, dropped: Any) -> dict[str, np.ndarray]:
    """Undirected agent pairs (E, 2), i < j, by link state at one step.

    ``dropped``: a message was lost on the pair (either way); ``delivered``: messages went and
    none was lost; ``idle``: an edge of the graph that carried nothing. Dropped pairs that are not
    edges of the graph (a unicast to a robot out of range) are drawn as dropped too.
    """
    def keys(x: Any) -> np.ndarray:
        a = np.asarray(x, dtype=np.int64).reshape(-1, 2)
        a = a[a[:, 0] != a[:, 1]]
        return np.unique(np.minimum(a[:, 0], a[:, 1]) * (1 << 31) + np.maximum(a[:, 0], a[:, 1]))

    e, drop, dlv = keys(edges), keys(dropped), keys(delivered)
    out = {
        "dropped": drop,
        "delivered": np.setdiff1d(np.intersect1d(dlv, e, assume_unique=True), drop, assume_unique=True),
        "idle": np.setdiff1d(e, np.union1d(drop, dlv), assume_unique=True),
    }
    return {k: np.stack([v >> 31, v & ((1 << 31) - 1)], axis=1) for k, v in out.items()}


def thin(history: np.ndarray, points: int) -> np.ndarray:
    """At most ``points`` rows of ``history`` (oldest first), evenly spaced, always the newest."""
    m = len(history)
    if m <= points or points < 2:
        return history
    step = int(np.ceil((m - 1) / (points - 1)))
    return history[::-1][::step][::-1]


def pair_segments(positions: np.ndarray, pairs: np.ndarray, lift: float = 0.0) -> np.ndarray:
    p = np.asarray(positions, float) + np.array([0.0, 0.0, lift])
    pairs = np.asarray(pairs, dtype=np.int64).reshape(-1, 2)
    return np.stack([p[pairs[:, 0]], p[pairs[:, 1]]], axis=1)


# ----------------------------------------------------------------------------------------------
# cameras of a scenario


@dataclass
class CameraRig:
    """One camera-like sensor of one group: ``T_body_camera`` per eye (1 or 2), K, size."""

    group: int
    sensor: str
    kind: str
    params: Any
    T_body_camera: list[np.ndarray]
    K: np.ndarray
    size: tuple[int, int]
    model: Any = None


def camera_rigs(sensors: list[dict[str, Any]]) -> list[CameraRig]:
    """Every sensor with a pinhole model (fx, fy, width, height and a mount): pinhole, stereo and
    their subclasses. ``sensors[g]`` maps name -> Sensor instance (``sim.sensing.sensors``)."""
    out = []
    for gi, sens in enumerate(sensors):
        for name, s in sens.items():
            p = getattr(s, "p", None)
            if p is None or not all(hasattr(p, a) for a in ("fx", "fy", "width", "height", "mount")):
                continue
            if hasattr(s, "T_body_left"):
                Ts = [s.T_body_left, s.T_body_right]
            elif hasattr(s, "T_body_camera"):
                Ts = [s.T_body_camera]
            else:
                Ts = [p.mount.transform()]
            K = p.K() if hasattr(p, "K") else np.array([[p.fx, 0, p.width / 2], [0, p.fy, p.height / 2], [0, 0, 1.0]])
            out.append(CameraRig(gi, name, getattr(p, "kind", name), p, [np.asarray(T, float) for T in Ts], K,
                                 (int(p.width), int(p.height)), s))
    return out


def feature_image(uv: np.ndarray, size: tuple[int, int], colours: np.ndarray | None = None,
                  max_width: int = 400, background: int = 245) -> np.ndarray:
    """An RGB uint8 image of a camera's feature points ``uv`` (N, 2) (pixels of an image of
    ``size`` = (width, height)), scaled to at most ``max_width`` wide, with the image border."""
    import cv2

    w, h = size
    s = min(1.0, max_width / float(w))
    W, H = max(int(round(w * s)), 1), max(int(round(h * s)), 1)
    img = np.full((H, W, 3), background, np.uint8)
    cv2.rectangle(img, (0, 0), (W - 1, H - 1), (120, 120, 120), 1)
    cv2.drawMarker(img, (W // 2, H // 2), (200, 200, 200), cv2.MARKER_CROSS, 10, 1)
    pts = np.asarray(uv, float).reshape(-1, 2)
    cols = np.full((len(pts), 3), (20, 60, 200)) if colours is None else np.asarray(colours).reshape(-1, 3)
    for (u, v), c in zip(pts, cols):
        if np.isfinite(u) and np.isfinite(v):
            cv2.circle(img, (int(round(u * s)), int(round(v * s))), 3, tuple(int(x) for x in c), -1, cv2.LINE_AA)
    return img


# ----------------------------------------------------------------------------------------------
# text of the agent panel


def _fmt_value(v: Any) -> str:
    if isinstance(v, (bool, np.bool_)):
        return str(bool(v))
    if isinstance(v, (int, np.integer)):
        return str(int(v))
    if isinstance(v, (float, np.floating)):
        return f"{float(v):.4g}"
    if isinstance(v, np.ndarray) or isinstance(v, (list, tuple)):
        a = np.asarray(v)
        if a.dtype.kind in "biuf":
            if a.size <= 9:
                if a.ndim == 2:
                    return "<br>".join("[" + ", ".join(f"{x:.3g}" for x in row) + "]" for row in a)
                return "[" + ", ".join(f"{x:.3g}" for x in a.reshape(-1)) + "]"
            finite = a[np.isfinite(a)] if a.dtype.kind == "f" else a
            return f"array{a.shape}" + (f" {np.min(finite):.3g}..{np.max(finite):.3g}" if finite.size else " all NaN")
        return f"{a.dtype} {a.shape}"
    if isinstance(v, (bytes, bytearray)):
        return f"{len(v)} bytes"
    if isinstance(v, dict):
        return "{" + ", ".join(f"{k}: {_fmt_value(x)}" for k, x in list(v.items())[:6]) + (", ..." if len(v) > 6 else "") + "}"
    text = str(v)
    return text if len(text) <= 60 else text[:57] + "..."


def info_markdown(info: dict[str, Any] | None) -> str:
    """A markdown table of an agent's ``Decision.info`` (numbers, small vectors and matrices)."""
    if not info:
        return "*no info*"
    rows = ["| quantity | value |", "|---|---|"]
    for k in sorted(info):
        rows.append(f"| `{k}` | {_fmt_value(info[k])} |")
    return "\n".join(rows)


def messages_markdown(outbox: Sequence[Any] | None, limit: int = 8) -> str:
    """The last messages an agent sent: type, recipient and fields (arrays by shape)."""
    if outbox is None:
        return "*messages are not in the run log*"
    if not outbox:
        return "*no messages this step*"
    lines = []
    for m in list(outbox)[:limit]:
        fields = [f for f in getattr(m, "__struct_fields__", ()) if f not in ("to", "sender", "seq")]
        body = ", ".join(f"{f}={_fmt_value(getattr(m, f))}" for f in fields[:6])
        to = getattr(m, "to", None)
        lines.append(f"- **{type(m).__name__}** → {to or 'neighbours'}: {body}")
    if len(outbox) > limit:
        lines.append(f"- ... {len(outbox) - limit} more")
    return "\n".join(lines)


# ----------------------------------------------------------------------------------------------
# association labels on landmarks


def label_colours(labels: np.ndarray) -> np.ndarray:
    """Colours (M, 3) uint8 for global labels (-1 or NaN: the default landmark colour)."""
    lab = np.asarray(labels, float)
    out = np.tile(np.array(LANDMARK_COLOUR, np.uint8), (len(lab), 1))
    ok = np.isfinite(lab) & (lab >= 0)
    if ok.any():
        import colorsys

        h = (lab[ok].astype(np.int64) * 0.61803398875) % 1.0
        out[ok] = np.array([[int(255 * c) for c in colorsys.hsv_to_rgb(x, 0.8, 0.9)] for x in h], np.uint8)
    return out


def landmark_labels(n_landmarks: int, feature_ids: dict[int, np.ndarray], labels: dict[int, np.ndarray]) -> np.ndarray:
    """Global label of each landmark (M,), -1 where no agent labelled it: agent i's feature j is
    landmark ``feature_ids[i][j]`` and carries ``labels[i][j]``; the most common label wins."""
    votes: dict[int, dict[int, int]] = {}
    for i, lab in labels.items():
        ids = feature_ids.get(i)
        if ids is None:
            continue
        lab = np.asarray(lab, float)
        m = min(len(ids), len(lab))
        for lm, l in zip(ids[:m], lab[:m]):
            if np.isfinite(l) and l >= 0:
                d = votes.setdefault(int(lm), {})
                d[int(l)] = d.get(int(l), 0) + 1
    out = np.full(n_landmarks, -1, dtype=np.int64)
    for lm, d in votes.items():
        if 0 <= lm < n_landmarks:
            out[lm] = max(d.items(), key=lambda kv: (kv[1], -kv[0]))[0]
    return out


# ----------------------------------------------------------------------------------------------
# one frame and the scene


@dataclass
class Frame:
    """What one drawn frame shows: the world after tick ``k``, the graph and links of tick k,
    the agents' info and outboxes (None in a replay), trails, labels, the status line and the
    selected agent's readings when the tick hands them out (``StepResult.observations``)."""

    k: int
    world: World
    edges: np.ndarray
    delivered: Any = ()
    dropped: Any = ()
    info: list[dict[str, Any] | None] | None = None
    outbox: list[list[Any] | None] | None = None
    trails: np.ndarray | None = None
    labels: np.ndarray | None = None
    status: str = ""
    readings: dict[int, Any] = field(default_factory=dict)


class SceneView:
    """The viser scene of a scenario; :meth:`draw` updates it for one :class:`Frame`."""

    def __init__(self, server: Any, scenario: Any, world: World, sensors: list[dict[str, Any]], opts: ViewOptions) -> None:
        self.server = server
        self.sc = scenario
        self.opts = opts
        self.groups = world.groups
        self.ids = world.ids
        self.n = world.n_agents
        self.rigs = camera_rigs(sensors)
        self.colours = np.concatenate([np.tile(np.array(group_colour(gi), np.uint8), (g.count, 1))
                                       for gi, g in enumerate(self.groups)])
        self.n_landmarks = len(world.landmarks)
        self.visible = {name: True for name in LAYERS}
        self._last_labels: np.ndarray | None = None
        self._trail_shape: dict[int, tuple] = {}
        self._label_text = ""
        self._build(world)

    # -- static scene ----------------------------------------------------------------------
    def _build(self, world: World) -> None:
        s, sc, o = self.server.scene, self.sc, self.opts
        s.set_up_direction("+z")
        # no environment map: its loader keeps the canvas at 5% opacity until it decodes, which a
        # software-rendering browser may never finish; plain lights read better for flat colours
        s.configure_environment_map(None)
        s.configure_default_lights(True, cast_shadow=False)
        s.add_light_ambient("/lights/ambient", intensity=0.6)
        self.layer = {name: s.add_frame(f"/{name}", show_axes=False) for name in LAYERS}
        x0, x1, y0, y1 = sc.world.bounds
        w, h = x1 - x0, y1 - y0
        cell = 10 ** np.floor(np.log10(max(w, h) / 10)) if max(w, h) > 0 else 1.0
        s.add_grid("/world/floor", width=w, height=h, position=((x0 + x1) / 2, (y0 + y1) / 2, -0.002),
                   cell_size=cell / 2, section_size=cell, cell_color=(215, 215, 215), section_color=(170, 170, 170),
                   plane_opacity=0.0, shadow_opacity=0.0)
        self._planes(world)
        pts = world.landmarks.points
        if len(pts):
            self.landmarks = s.add_point_cloud("/landmarks/points", np.asarray(pts, np.float32), LANDMARK_COLOUR,
                                               point_size=o.point_size, point_shape="circle", precision="float32")
        else:
            self.landmarks = None
        self._goals()
        poses = world.poses()
        q, p = wxyz(poses[:, :3, :3]), poses[:, :3, 3]
        self.bodies, self.frames, self.targets, self.trails, self.frustums = {}, {}, {}, {}, {}
        carried = [pl for pl in world.planes if pl.get("kind") == "carried_target"]
        for gi, g in enumerate(self.groups):
            sl = g.slice
            v, f = body_mesh(g.body.kind, g.body.planar, o.robot_size)
            self.bodies[gi] = s.add_batched_meshes_simple(
                f"/robots/bodies/{g.name}", v, f, q[sl], p[sl], batched_colors=self.colours[sl],
                side="double", flat_shading=True, lod="off", cast_shadow=False, receive_shadow=False)
            self.frames[gi] = s.add_batched_axes(f"/robots/frames/{g.name}", q[sl], p[sl],
                                                 axes_length=0.6 * o.robot_size, axes_radius=0.04 * o.robot_size)
            self.trails[gi] = self._segments(f"/trails/{g.name}", np.zeros((0, 2, 3)), self.colours[g.offset])
            for ti, pl in enumerate(c for c in carried if c.get("group") == g.name):
                tv, tf, is_disc = target_mesh(float(pl.get("radius", 0.1)), float(pl.get("height", 0.4)), float(pl.get("offset", -0.1)))
                bgr = pl.get("colour", (0, 0, 230))
                rgb = (int(bgr[2]), int(bgr[1]), int(bgr[0]))
                self.targets[(gi, ti, 0)] = s.add_batched_meshes_simple(
                    f"/robots/targets/{g.name}_{ti}/disc", tv, tf[is_disc], q[sl], p[sl], batched_colors=rgb,
                    side="double", flat_shading=True, lod="off", cast_shadow=False, receive_shadow=False)
                self.targets[(gi, ti, 1)] = s.add_batched_meshes_simple(
                    f"/robots/targets/{g.name}_{ti}/board", tv, tf[~is_disc], q[sl], p[sl], batched_colors=(250, 250, 250),
                    side="double", flat_shading=True, lod="off", cast_shadow=False, receive_shadow=False)
        for ri, rig in enumerate(self.rigs):
            g = self.groups[rig.group]
            self.frustums[ri] = self._segments(f"/cameras/{g.name}/{rig.sensor}", np.zeros((0, 2, 3)),
                                               tuple(int(0.6 * c) for c in group_colour(rig.group)), thickness=1.5)
        self.comms = {state: self._segments(f"/comms/{state}", np.zeros((0, 2, 3)), col, thickness=2.0)
                      for state, col in EDGE_COLOURS.items()}
        self.marker = s.add_icosphere("/selected/marker", radius=0.25 * o.robot_size, color=(255, 200, 0),
                                      position=(0, 0, 0), cast_shadow=False, receive_shadow=False)
        self.label = s.add_label("/selected/label", "", position=(0, 0, 0), anchor="bottom-center")
        # a view from the south-west, above the scene
        c = np.array([(x0 + x1) / 2, (y0 + y1) / 2, 0.0])
        r = 0.55 * max(w, h, 2.0)
        zmax = float(np.max(p[:, 2])) if len(p) else 0.0
        self.home = (c + np.array([-0.35 * r, -0.8 * r, 0.7 * r + zmax]), c + np.array([0, 0, 0.3 * zmax]))
        self.server.initial_camera.up = (0.0, 0.0, 1.0)
        self.server.initial_camera.position = self.home[0]
        self.server.initial_camera.look_at = self.home[1]

    def _segments(self, name: str, seg: np.ndarray, colour: Any, thickness: float = 2.5):
        """Line segments of ``thickness`` screen pixels (readable at every zoom)."""
        kw = dict(thickness=thickness, thickness_units="screen")
        if len(seg) == 0:
            return self.server.scene.add_line_segments(name, np.zeros((1, 2, 3), np.float32), colour, visible=False, **kw)
        return self.server.scene.add_line_segments(name, seg.astype(np.float32), colour, **kw)

    def _set_segments(self, handle: Any, seg: np.ndarray, colours: Any = None) -> None:
        if len(seg) == 0:
            if handle.visible:
                handle.visible = False
            return
        if colours is not None:
            handle.colors = colours
        handle.points = seg.astype(np.float32)
        if not handle.visible:
            handle.visible = True

    def _planes(self, world: World) -> None:
        s = self.server.scene
        for i, pl in enumerate(world.planes):
            kind = pl.get("kind")
            if kind == "wall":
                (ax, ay), (bx, by) = pl["p0"], pl["p1"]
                z0, z1 = pl.get("z0", 0.0), pl.get("z0", 0.0) + pl.get("height", 2.5)
                v = np.array([[ax, ay, z0], [bx, by, z0], [bx, by, z1], [ax, ay, z1]])
                s.add_mesh_simple(f"/world/planes/{i}_wall", v, np.array([[0, 1, 2], [0, 2, 3]]), color=(205, 200, 190),
                                  opacity=0.18, side="double", cast_shadow=False, receive_shadow=False)
            elif kind == "box":
                v, f = box_mesh(pl["center"], pl.get("size", (1, 1, 1)))
                s.add_mesh_simple(f"/world/planes/{i}_box", v, f, color=(190, 170, 140), side="double", flat_shading=True)
            elif kind == "plane":
                c, u, w = (np.asarray(pl.get(k, d), float) for k, d in (("center", (0, 0, 0)), ("axis_u", (1, 0, 0)), ("axis_v", (0, 1, 0))))
                su, sv = pl.get("size", (1.0, 1.0))
                u, w = u / np.linalg.norm(u) * su / 2, w / np.linalg.norm(w) * sv / 2
                v = np.array([c - u - w, c + u - w, c + u + w, c - u + w])
                s.add_mesh_simple(f"/world/planes/{i}_plane", v, np.array([[0, 1, 2], [0, 2, 3]]), color=(180, 200, 220),
                                  opacity=0.6, side="double", cast_shadow=False, receive_shadow=False)

    def _goals(self) -> None:
        from swarm.runtime.tick import goal_matrix

        s = self.server.scene
        for gi, (g, grp) in enumerate(zip(self.sc.agents, self.groups)):
            if g.goal is None:
                continue
            poses = g.goal.group_poses()
            if not poses:
                continue
            T = np.stack([goal_matrix(grp.body, p) for p in poses])
            q, p = wxyz(T[:, :3, :3]), T[:, :3, 3]
            s.add_batched_axes(f"/goals/{g.group}/poses", q, p, axes_length=0.8 * self.opts.robot_size, axes_radius=0.02 * self.opts.robot_size)
            if len(T) <= 6:  # a long path of goal images is drawn as its poses and the line only
                v, f = body_mesh(grp.body.kind, grp.body.planar, self.opts.robot_size)
                s.add_batched_meshes_simple(f"/goals/{g.group}/bodies", v, f, q, p, batched_colors=group_colour(gi), opacity=0.3,
                                            side="double", lod="off", cast_shadow=False, receive_shadow=False)
            if g.goal.path and len(p) > 1:
                s.add_line_segments(f"/goals/{g.group}/path", np.stack([p[:-1], p[1:]], 1).astype(np.float32),
                                    group_colour(gi), thickness=1.5, thickness_units="screen")
            if g.goal.reference is not None:  # the pose of the reference image (the UAV's F*)
                Tr = goal_matrix(grp.body, g.goal.reference)[None]
                s.add_batched_axes(f"/goals/{g.group}/reference", wxyz(Tr[:, :3, :3]), Tr[:, :3, 3],
                                   axes_length=1.2 * self.opts.robot_size, axes_radius=0.03 * self.opts.robot_size)

    # -- per frame -------------------------------------------------------------------------
    def set_layer(self, name: str, on: bool) -> None:
        if name in self.layer and self.visible.get(name) != on:
            self.visible[name] = on
            self.layer[name].visible = on

    def home_camera(self) -> None:
        for c in self.server.get_clients().values():
            c.camera.position, c.camera.look_at = self.home

    def draw(self, fr: Frame, selected: int | None = None) -> None:
        """Update every moving node for ``fr``, in one atomic update."""
        world = fr.world
        poses = world.poses()
        pos = poses[:, :3, 3]
        q = wxyz(poses[:, :3, :3])
        lift = 0.3 * self.opts.robot_size
        with self.server.atomic():
            for gi, g in enumerate(self.groups):
                sl = g.slice
                self.bodies[gi].batched_positions = pos[sl]
                self.bodies[gi].batched_wxyzs = q[sl]
                if self.visible["robots"]:
                    self.frames[gi].batched_positions = pos[sl]
                    self.frames[gi].batched_wxyzs = q[sl]
                for key, h in self.targets.items():
                    if key[0] == gi:
                        h.batched_positions = pos[sl]
                        h.batched_wxyzs = q[sl]
                if self.visible["trails"] and fr.trails is not None:
                    hist = thin(fr.trails[:, sl], self.opts.trail_points)
                    seg, col = trail_segments(hist + np.array([0.0, 0.0, 0.01]), self.colours[sl])
                    same = self._trail_shape.get(gi) == seg.shape
                    self._set_segments(self.trails[gi], seg, None if same else col)
                    self._trail_shape[gi] = seg.shape
            if self.visible["cameras"]:
                for ri, rig in enumerate(self.rigs):
                    g = self.groups[rig.group]
                    Tb = poses[g.slice]
                    T = np.concatenate([Tb @ Tc for Tc in rig.T_body_camera])
                    self._set_segments(self.frustums[ri], frustum_segments(T, rig.K, rig.size, self.opts.frustum_depth))
            if self.visible["comms"]:
                states = edge_states(fr.edges, fr.delivered, fr.dropped)
                for state, pairs in states.items():
                    self._set_segments(self.comms[state], pair_segments(pos, pairs, lift))
            if self.landmarks is not None and fr.labels is not None:
                if self._last_labels is None or not np.array_equal(fr.labels, self._last_labels):
                    self.landmarks.colors = label_colours(fr.labels)
                    self._last_labels = np.array(fr.labels)
            if selected is not None and 0 <= selected < self.n:
                top = pos[selected] + np.array([0.0, 0.0, 0.6 * self.opts.robot_size])
                self.marker.position = top
                self.label.position = top + np.array([0.0, 0.0, 0.1 * self.opts.robot_size])
                if self._label_text != self.ids[selected]:
                    self.label.text = self._label_text = self.ids[selected]
