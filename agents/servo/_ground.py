"""Helpers shared by the ground-robot laws epipolar, homography_law, epipole_homography and
trifocal_law (000_591438af36df7527.txt, slides "Nonholonomic Epipolar Visual Servoing - FM based"
to "Visual control - TT based").

Frames. The deck writes every law in the target's planar frame: x lateral (to the right of the
target heading), z forward (the TT slides call it y), phi counter-clockwise seen from above, so
the unicycle reads xdot = -v sin(phi), zdot = v cos(phi). The framework's camera frame is
OpenCV's (u right, v down), which is the deck's image frame after subtracting the principal
point. The conversions, each in one named function with a test (tests/servo):

* ``deck_pose``: framework pose (x, y, theta) -> deck (x_lateral_right, z_forward, phi).
* ``centred_pixels``: CameraReading pixels -> centred pixels (the deck's image coordinates).
* ``deck_bearings``: BearingReading angles (counter-clockwise from the heading) -> the deck's
  1D-camera bearing vectors r = (lateral right, forward).

Correspondences are found by descriptor only (``match_descriptors``: mutual nearest neighbours
with Lowe's ratio test on CameraReading.desc / BearingReading.desc), or, for rendered images,
by SIFT keypoints matched with agents.vision.features (``ImageMatcher``). Never by true ids.

The planar-motion F and H (with their seeded RANSAC) are agents.vision.planar_motion.
"""

from __future__ import annotations

import numpy as np

from agents.servo.modes import MODES
from agents.spec import CameraSpec, GoalNeed, Needs, SensorNeed
from agents.vision.camera_geometry import planar_pose_in_target_frame
from agents.vision.trifocal1d import bearing_vectors_from_angles


def apply_variant(params, variants: dict[str, dict[str, object]]) -> None:
    """Fill every field of ``params`` left None from its variant's preset (``variants[params.variant]``,
    a law's VARIANTS: ``paper`` the seed's law as printed, ``default`` the project's); a field given
    in the scenario overrides its variant's value (as agents/servo/uav_adaptive.py's ``resolve``)."""
    for k, v in variants[params.variant].items():
        if getattr(params, k) is None:
            setattr(params, k, v)


def ground_needs(sensor: str, types: type | tuple[type, ...] = CameraSpec, param: str = "camera",
                 render: bool = False, views: int = 1, hint: str = "goal: {pose: [x, y, theta]}") -> Needs:
    """What a ground-robot servo law needs: the sensor named by ``params.<param>`` (rendering
    when it works from images), a unicycle body (its action is (v, w)) and ``views`` goal views."""
    return Needs(sensors={sensor: SensorNeed(types, param=param, render=render)}, body=("unicycle",),
                 goal=GoalNeed(views=views, path=views > 1, hint=hint))


# ---------------------------------------------------------------------------------------------
# frame conversions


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


# ---------------------------------------------------------------------------------------------
# correspondences


def match_descriptors(d1: np.ndarray, d2: np.ndarray, ratio: float = 0.8) -> tuple[np.ndarray, np.ndarray]:
    """Index pairs (i1, i2): mutual nearest neighbours (L2) that pass Lowe's ratio test
    (agents.vision.features.match_descriptors, the project's one matcher)."""
    from agents.vision.features import match_descriptors as match

    m = match(d1, d2, metric="gram", mutual=True, ratio=ratio, ratio_floor=1e-12)
    return m.idx1, m.idx2


class ImageMatcher:
    """SIFT keypoints of rendered images (agents.vision.features), matched to a reference image
    with Lowe's ratio test; the reference's features are computed once."""

    def __init__(self, reference: np.ndarray, method: str = "sift", ratio: float = 0.75) -> None:
        from agents.vision.features import detect_and_describe

        self.method, self.ratio = method, ratio
        self.ref = detect_and_describe(reference, method)

    def match(self, image: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
        """(points in the reference, points in ``image``), pixels (N, 2) each."""
        from agents.vision.features import detect_and_describe, match_features, matched_points

        cur = detect_and_describe(image, self.method)
        m = match_features(self.ref, cur, "ratio", self.ratio)
        return matched_points(self.ref, cur, m)


def correspond(ref, cur, ratio: float = 0.8, matcher: ImageMatcher | None = None) -> tuple[np.ndarray, np.ndarray]:
    """Pixel matches (x_ref, x_cur) between two CameraReadings: by SIFT on their rendered images
    when ``matcher`` (built on ``ref.image``) is given, else by descriptor on ``desc``."""
    if matcher is not None:
        if cur.image is None:
            raise ValueError("features: image needs the camera's `render: true`")
        return matcher.match(cur.image)
    i, j = match_descriptors(ref.desc, cur.desc, ratio)
    return np.asarray(ref.uv, float)[i], np.asarray(cur.uv, float)[j]


# ---------------------------------------------------------------------------------------------
# trajectories and switching functions


def cosine_decay(x0: float, t: float, tau: float) -> tuple[float, float]:
    """x0/2 (1 + cos(pi t / tau)) for t <= tau, 0 after (the deck's desired epipole and tensor
    trajectories), and its time derivative."""
    if t >= tau:
        return 0.0, 0.0
    w = np.pi / tau
    return 0.5 * x0 * (1.0 + np.cos(w * t)), -0.5 * x0 * w * np.sin(w * t)


def sat(s: float, eps: float) -> float:
    """sign(s) with a boundary layer of half-width eps (eps = 0: the pure sign)."""
    if eps <= 0:
        return float(np.sign(s))
    return float(np.clip(s / eps, -1.0, 1.0))


def clip_action(v: float, w: float, v_max: float, w_max: float) -> np.ndarray:
    return np.array([float(np.clip(v, -v_max, v_max)), float(np.clip(w, -w_max, w_max))])


class TargetSearch:
    """The start of a pinhole law whose first image does not show its target well: rotate in place
    until it does, then hand over to the law (which takes that image as its first).

    The test, from the robot's own image only: at least ``min_matches`` features matched with the
    goal image (descriptor matching, as the laws) and their centroid within ``start`` (fraction of
    the half-width) of the image centre in the first image, so a start that shows its target
    starts at once; once rotating, within ``centre`` (the robot then hands over with the target
    centred). While features are matched the robot turns towards their
    centroid, w = -gain atan(u_c / ax) bounded by ``w`` (turning left moves the scene right in the
    image), otherwise at ``w`` towards ``direction`` (a law that lost its target turns back towards
    the side where it was last seen). After ``max_turn`` rad of rotation without
    success it stops and says so once ("cannot start"): the target is not to be seen from here.
    """

    def __init__(self, w: float, min_matches: int, centre: float, start: float | None = None, gain: float = 2.0,
                 max_turn: float = 2.0 * np.pi + 0.5, direction: float = 1.0) -> None:
        self.w, self.min_matches, self.centre, self.gain, self.max_turn = w, min_matches, centre, gain, max_turn
        self.direction = 1.0 if direction >= 0 else -1.0   # the turn while nothing is matched (+1: left)
        self.start = centre if start is None else start
        self.turned = 0.0
        self.done = False
        self.failed = False

    def in_view(self, x_cur: np.ndarray, half_width: float) -> bool:
        """The hand-over test on the current image's matched points (centred pixels)."""
        frac = self.start if self.turned == 0.0 else self.centre
        return len(x_cur) >= self.min_matches and abs(float(np.mean(x_cur[:, 0]))) <= frac * half_width

    def step(self, x_cur: np.ndarray, half_width: float, ax: float, dt: float, t: float,
             who: str) -> tuple[float, list[str]]:
        """(w, events) of one search step; sets ``done`` when the target is in view."""
        if self.failed:
            return 0.0, []
        if self.in_view(x_cur, half_width):
            self.done = True
            return 0.0, ([f"{who}: search: target in view at t={t:.2f} ({len(x_cur)} matches)"] if self.turned > 0 else [])
        if self.turned >= self.max_turn:
            self.failed = True
            return 0.0, [f"{who}: cannot start: the goal image's features are not seen from here "
                         f"(at most {len(x_cur)} matches, a full turn)"]
        if len(x_cur):
            w = float(np.clip(-self.gain * np.arctan(float(np.mean(x_cur[:, 0])) / ax), -self.w, self.w))
        else:
            w = self.direction * self.w
        first = self.turned == 0.0
        self.turned += abs(w) * dt
        return w, ([f"{who}: search: rotating to find the target at t={t:.2f}"] if first else [])


def search_decision(search: TargetSearch, goal, cam, ratio: float, matcher, t: float, dt: float, who: str,
                    modes: "ModeLog", info: dict, v_max: float, w_max: float):
    """One step of ``search`` before a pinhole law starts: the Decision (v = 0, w of the search,
    mode ``search``) while the target is not in view, None once it is (the law then starts from
    this image). Imported lazily by the laws (agents.base.Decision)."""
    from agents.base import Decision

    _, xc = correspond(goal, cam, ratio, matcher)
    w, events = search.step(centred_pixels(xc, cam.K), 0.5 * cam.size[0], float(cam.K[0, 0]), dt, t, who)
    if search.done:
        return None
    events = modes.set("search", t) + events
    info.update(mode=float(modes.code), v=0.0, w=w)
    return Decision(action=clip_action(0.0, w, v_max, w_max), info=info, events=events)


def epipolar_region(e32: float, half_width: float, frac: float, ax: float) -> str | None:
    """Why an epipolar (FM) start cannot be served by a pinhole camera, or None.

    Step 1 of the FM laws drives e_23 (the target's centre in the current image) along with
    e_32 = -ax tan(psi) (the robot's centre in the target image, psi its bearing off the target's
    axis); from a start with the target centred, e_23^d(0) = -e_32(0) (``initial_e23_desired``), so
    the path needs the target |psi| off the optical axis: beyond the image's half-width it loses
    every match (measured with a 65 deg camera 45 deg off the axis: lost from 1 and 3 m; from 5 m
    the wide target kept enough features in view and the law converged, so the law says so once
    and carries on)."""
    if abs(e32) <= frac * half_width:
        return None
    return (f"outside the epipolar region: {np.degrees(np.arctan(abs(e32) / ax)):.0f} deg off the target's axis "
            f"(|e_32| = {abs(e32):.0f} px > {frac * half_width:.0f} px), the target's centre leaves the image on the way")


class ModeLog:
    """Remembers a law's current mode and turns each change into an event string."""

    def __init__(self, mode: str = "start") -> None:
        self.mode = mode

    def set(self, mode: str, t: float) -> list[str]:
        if mode == self.mode:
            return []
        old, self.mode = self.mode, mode
        return [f"servo switch {old} -> {mode} at t={t:.3f}"]

    @property
    def code(self) -> int:
        return MODES[self.mode]

