"""Stereo follower of 003_15bc755234cb4f6e.txt: keep a distance d_d behind a leader seen only
through a stereo rig, with the Lyapunov controller (eqs. 46-47) or the fuzzy one (eqs. 51-55).

Perception, all from pixels, per control period (the paper's 0.3 s):
  left and right BGR images -> agents.vision.stereo_target.detect_target on each (YCbCr, Cr plane,
  binarisation, opening then closing, Canny, Hough circles; sections IV-V) -> the centre refined
  to the centroid of the mask's connected blob that holds the Hough centre (:func:`blob_centre`;
  the paper variant keeps the Hough centre) -> rectified triangulation of the two centres in the
  frame midway between the cameras (eqs. 25-26, agents.vision.triangulation
  .triangulate_rectified) -> distance d (eq. 27) and deviation phi (eq. 28). With ``row_check``
  a pair whose centres are not on the same image row (|v_l - v_r| > ``max_row_gap``: a
  rectified rig puts a point on one row in both images) is rejected as a mismatch.

  Why the blob centroid: seen obliquely (the leader turning) the disc images as an ellipse; the
  Hough transform then returns a smaller inscribed circle off the ellipse's centre, and
  detect_target's own refinement (centroid of the mask within 1.15 r of that circle) stays
  biased towards it, by a different amount in each eye (the two centres land on different rows,
  which the row check reads as a mismatch). The whole blob's centroid is the ellipse's centre
  (the image of the disc's centre up to a second-order perspective term, the same in both eyes).

Frames. The framework: world x east, y north, z up, theta CCW; camera OpenCV (x right, y down,
z forward); body x forward, y left. The paper (eq. 1, xdot = v cos(phi)) writes the relative
state (d, phi) with phi > 0 when the target is to the *right* of the heading: its kinematics
eq. (40), d_dot = -v cos(phi), phi_dot = w + (v/d) sin(phi), holds for a static target only if
phi = -beta, beta the CCW bearing atan2(y_b, x_b) of the target in the body frame (derivation:
for a static point at body-frame (d cos b, d sin b) and a body moving with (v, w), the relative
velocity is (-v + w y_b, -w x_b), so d_dot = -v cos b and b_dot = -w + (v/d) sin b; with
phi = -b both lines of eq. (40) follow). In the rig's OpenCV mid frame x = -y_b, z = x_b, so
phi = atan2(X, Z): :func:`paper_frame` is the one conversion, tested against a synthetic rig.
Both frames take w > 0 counter-clockwise (turning left moves a world-fixed target to the right:
phi grows), and v > 0 forward.

Units: the paper is in mm and deg (ARIA); parameters here are SI. Table 3's gains become
k_ev = 360 mm/s = 0.36 m/s, lambda_ev = 0.005 /mm = 5 /m, d_d = 500 mm = 0.5 m; the angular
pair is read in ARIA's degrees, w[deg/s] = 10 tanh(0.1 e[deg]), hence k_ew = 10 deg/s =
0.1745 rad/s and lambda_ew = 0.1 /deg = 5.73 /rad (the small-signal gain k_ew lambda_ew = 1 /s
is the same in either unit; only the saturation differs).

Variants (``variant``):

* ``paper``: the laws exactly as printed (eqs. 46-47, 53-55: the leader treated as static) on the
  Hough centres of section V ("the points lP and rP are the coordinates of the target centre
  calculated by hough transform", section VI), no row check.
* ``project`` (the default): the same laws plus the leader's motion as feed-forward (``lead``
  below), estimated by a Kalman filter on the triangulated target position alone
  (agents.multi.leader_tracker; without it both laws trail d_d by about 110 mm behind a leader
  at 200 mm/s), on the blob centroids above, with the row check.

``feedforward`` (kalman | none), ``centre`` (blob | hough) and ``row_check`` override the
variant's choice one at a time. Gains, control period and the fuzzy sets are the same in both
(the sets are the project's design: the paper's Fig. 28 is missing; agents.multi.fuzzy_follow).
benchmarks/bench_stereo_follow.py measures each change.

Target lost: the follower stops (zero wheel speeds) and writes "target lost: <reason>" in the
run's events; when a later pair is found it writes "target regained: d=..., phi=..." and tracks
again.
"""

from __future__ import annotations

import math
from dataclasses import dataclass
from typing import Annotated, Literal

import cv2
import msgspec
import numpy as np

from agents import events as ev
from agents.base import AgentSpec, Behaviour, Decision
from agents.geometry import Pos, Prob
from agents.multi.fuzzy_follow import FuzzyFollowParams, flc
from agents.multi.leader_tracker import LeaderTracker, planar, rectified_covariance
from agents.observations import Observation, StereoReading
from agents.spec import Needs, SensorNeed, StereoSpec
from agents.vision.stereo_target import TargetDetection, detect_target
from agents.vision.triangulation import distance_and_deviation, triangulate_rectified
from comms.messages import Message

__all__ = [
    "FollowControl", "StereoFix", "StereoFollower", "StereoFollowerParams", "fuzzy_law", "lyapunov_law", "paper_frame",
    "blob_centre", "perceive", "relative_kinematics", "wheel_speeds",
]

DEG = math.pi / 180.0


class StereoFollowerParams(msgspec.Struct, forbid_unknown_fields=True):
    """Controller, Table 3 gains (SI), variant and its choices (resolved at construction), leader
    tracker and detector settings."""

    controller: Literal["lyapunov", "fuzzy"] = "lyapunov"
    d_d: Pos = 0.5  # 500 mm
    k_ev: Pos = 0.36  # 360 mm/s
    lambda_ev: Pos = 5.0  # 0.005 /mm
    k_ew: Pos = 10.0 * DEG  # 10 deg/s
    lambda_ew: Pos = 0.1 / DEG  # 0.1 /deg
    fuzzy: FuzzyFollowParams = msgspec.field(default_factory=FuzzyFollowParams)
    sensor: str = "stereo"
    cr_threshold: Annotated[int, msgspec.Meta(ge=0, le=255)] = 160
    kernel_size: Annotated[int, msgspec.Meta(ge=1)] = 5
    min_radius: Annotated[int, msgspec.Meta(ge=1)] = 4
    max_radius: Annotated[int, msgspec.Meta(ge=0)] = 90
    min_fill: Prob = 0.6
    max_leak: Prob = 0.25
    max_row_gap: Pos = 3.0
    cos_min: Annotated[float, msgspec.Meta(gt=0, le=1)] = 0.2
    variant: Literal["project", "paper"] = "project"
    feedforward: Literal["kalman", "none"] | None = None  # None: kalman (project), none (paper)
    centre: Literal["blob", "hough"] | None = None  # None: blob (project), hough (paper)
    row_check: bool | None = None  # reject pairs more than max_row_gap apart; None: on (project), off (paper)
    # leader tracker (agents.multi.leader_tracker): the blob centres' column std (tests/agents/multi/stereo:
    # disparity errors up to 0.12 px); the leader's acceleration spectral density (on the circle
    # v_T w_T = 0.028 m/s^2, which the tracker's model absorbs; this lets it follow the sine's
    # reversal); the leader's speed std at the first fix (it drives at 0.2 m/s)
    sigma_px: Pos = 0.2  # px
    accel_std: Pos = 0.05  # m/s^2 per sqrt(Hz)
    speed_std0: Pos = 0.3  # m/s

    def __post_init__(self) -> None:
        paper = self.variant == "paper"
        if self.feedforward is None:
            self.feedforward = "none" if paper else "kalman"
        if self.centre is None:
            self.centre = "hough" if paper else "blob"
        if self.row_check is None:
            self.row_check = not paper


# ------------------------------------------------------------------------------------------
# frames and models


def paper_frame(point_mid: np.ndarray) -> tuple[float, float]:
    """(d, phi) of 003 eqs. (27)-(28) from the target centre in the rig's mid frame (OpenCV axes:
    x right, y down, z forward). d = sqrt(X^2 + Z^2) (m); phi = atan2(X, Z) (rad), > 0 when the
    target is to the right, i.e. phi = -beta with beta the framework's CCW bearing."""
    p = np.asarray(point_mid, dtype=float).reshape(1, 3)
    d, phi = distance_and_deviation(p)
    return float(d[0]), float(phi[0])


def relative_kinematics(d: float, phi: float, v: float, w: float) -> tuple[float, float]:
    """003 eq. (40) for a static target: d_dot = -v cos(phi), phi_dot = w + (v / d) sin(phi)."""
    return -v * math.cos(phi), w + v / d * math.sin(phi)


def wheel_speeds(v: float, w: float, wheel_radius: float, axle_length: float) -> tuple[float, float]:
    """Inverse of 003 eq. (5): (omega_l, omega_r) in rad/s for a wanted (v, w)."""
    return (v - w * axle_length / 2.0) / wheel_radius, (v + w * axle_length / 2.0) / wheel_radius


# ------------------------------------------------------------------------------------------
# control laws


def lyapunov_law(d: float, phi: float, p: StereoFollowerParams, lead: tuple[float, float] = (0.0, 0.0)) -> tuple[float, float]:
    """003 eqs. (46)-(47), paper frame. e_v = d_d - d, e_w = phi_d - phi = -phi (eq. 29),
    f_ev = k_ev tanh(lambda_ev e_v), f_ew = k_ew tanh(lambda_ew e_w) (eq. 47, both in the class
    Gamma), v = -f_ev / cos(phi), w = f_ew - (v / d) sin(phi) (eq. 46). With eq. (40) this gives
    e_v_dot = -f_ev(e_v), e_w_dot = -f_ew(e_w), so V = (e_v^2 + e_w^2) / 2 decreases (eqs. 48-50)
    for a static target. |cos(phi)| is floored at ``cos_min`` (the law is singular at 90 deg,
    far outside the rig's field of view).

    ``lead`` = (L_d, L_phi), the leader's own contribution to (d_dot, phi_dot) (zero in the paper,
    which treats the target as static in eqs. 41-44; agents.multi.leader_tracker): with it,
    v = (L_d - f_ev) / cos(phi) and w = f_ew - (v / d) sin(phi) - L_phi give the same error
    dynamics behind a moving leader."""
    e_v, e_w = p.d_d - d, -phi
    f_ev = p.k_ev * math.tanh(p.lambda_ev * e_v)
    f_ew = p.k_ew * math.tanh(p.lambda_ew * e_w)
    c = math.cos(phi)
    c = math.copysign(max(abs(c), p.cos_min), c)
    v = (lead[0] - f_ev) / c
    w = f_ew - v / d * math.sin(phi) - lead[1]
    return v, w


def fuzzy_law(d: float, phi: float, p: StereoFollowerParams, lead: tuple[float, float] = (0.0, 0.0)) -> tuple[float, float]:
    """003 eqs. (51)-(55): v = FLC1(d - d_d), w = FLC2(phi_d - phi) (agents/multi/fuzzy_follow);
    ``lead`` (not in the paper) adds L_d / cos(phi) to v and -L_phi to w: at e = 0 and phi = 0 the
    follower then moves as the leader's terms of eq. (40) ask, so the rest point is d_d on the axis."""
    c = math.cos(phi)
    c = math.copysign(max(abs(c), p.cos_min), c)
    return flc(d - p.d_d, p.fuzzy.flc1) + lead[0] / c, flc(-phi, p.fuzzy.flc2) - lead[1]


LAWS = {"lyapunov": lyapunov_law, "fuzzy": fuzzy_law}


# ------------------------------------------------------------------------------------------
# perception


@dataclass(frozen=True)
class StereoFix:
    """One stereo measurement: found, target centre in the mid frame, d, phi, and why not; ``cov``
    the covariance (2, 2) of the centre's planar (forward, left) coordinates
    (agents.multi.leader_tracker.rectified_covariance)."""

    found: bool
    point: np.ndarray | None
    d: float
    phi: float
    reason: str
    row_gap: float = math.nan
    cov: np.ndarray | None = None


def blob_centre(det: TargetDetection) -> np.ndarray:
    """Centroid (u, v) of the cleaned mask's connected blob holding the detected centre; the
    detected centre itself if it falls on background."""
    assert det.centre is not None
    _, labels, _, centroids = cv2.connectedComponentsWithStats((det.mask > 0).astype(np.uint8), connectivity=8)
    h, w = labels.shape
    u = int(np.clip(round(float(det.centre[0])), 0, w - 1))
    v = int(np.clip(round(float(det.centre[1])), 0, h - 1))
    lab = int(labels[v, u])
    return np.asarray(centroids[lab], dtype=float) if lab > 0 else np.asarray(det.centre, dtype=float)


def perceive(reading: StereoReading, p: StereoFollowerParams) -> StereoFix:
    """Detector on both images, their centres (blob centroids, or with ``centre: hough`` the Hough
    circles' centres as printed), the row check if on, triangulation (eqs. 25-26), then
    :func:`paper_frame`; the fix carries the covariance the leader tracker needs."""
    left, right = reading.left, reading.right
    if left.image is None or right.image is None:
        raise ValueError("the stereo sensor gives no images: set `render: true` on it")
    hough = p.centre == "hough"
    kw = dict(cr_threshold=p.cr_threshold, kernel_size=p.kernel_size, min_radius=p.min_radius,
              max_radius=p.max_radius, min_fill=p.min_fill, max_leak=p.max_leak, refine=not hough)
    dets = [detect_target(left.image, **kw), detect_target(right.image, **kw)]
    for eye, det in zip(("left", "right"), dets):
        if not det.found:
            return StereoFix(False, None, math.nan, math.nan, f"{eye} image: {det.reason}")
    if hough:
        cl, cr = (np.asarray(det.centre, dtype=float) for det in dets)
    else:
        cl, cr = blob_centre(dets[0]), blob_centre(dets[1])
    gap = float(abs(cl[1] - cr[1]))
    if p.row_check and gap > p.max_row_gap:
        return StereoFix(False, None, math.nan, math.nan,
                         f"stereo mismatch: the centres are {gap:.1f} px apart in rows (max {p.max_row_gap})", gap)
    try:
        pt = triangulate_rectified(cl[None], cr[None], left.K, right.K, reading.baseline, frame="mid")[0]
    except ValueError as exc:
        return StereoFix(False, None, math.nan, math.nan, f"target not found: {exc}", gap)
    d, phi = paper_frame(pt)
    cov = rectified_covariance(pt, float(left.K[0, 0]), reading.baseline, p.sigma_px)
    return StereoFix(True, pt, d, phi, "", gap, cov)


# ------------------------------------------------------------------------------------------
# one control period


class FollowControl:
    """The command from one fix: the controller's law and, with ``feedforward: kalman``, the
    leader's terms from agents.multi.leader_tracker (predict with the command held since the last
    fix, correct with this one, then L_d, L_phi). No fix: stop, and forget the leader. Used by
    the behaviour and by the truth-closed loops of the tests and the benchmark."""

    def __init__(self, p: StereoFollowerParams, dt: float) -> None:
        self.p = p
        self.law = LAWS[p.controller]
        self.tracker = LeaderTracker(dt, p.accel_std, p.speed_std0) if p.feedforward == "kalman" else None
        self.last: tuple[float, float] | None = None

    def command(self, fix: StereoFix) -> tuple[float, float, tuple[float, float]]:
        """(v, w, (L_d, L_phi)) in the paper frame."""
        if not fix.found:
            self.last = None
            if self.tracker is not None:
                self.tracker.reset()
            return 0.0, 0.0, (0.0, 0.0)
        lead = (0.0, 0.0)
        if self.tracker is not None:
            assert fix.point is not None and fix.cov is not None
            if self.last is not None:
                self.tracker.predict(*self.last)
            self.tracker.correct(planar(fix.point), fix.cov)
            lead = self.tracker.lead()
        v, w = self.law(fix.d, fix.phi, self.p, lead)
        self.last = (v, w)
        return v, w, lead


# ------------------------------------------------------------------------------------------
# the behaviour


class StereoFollower(Behaviour):
    """Follow a leader's target at distance d_d from stereo images (Lyapunov or fuzzy law)."""

    name = "stereo_follower"
    Params = StereoFollowerParams

    @classmethod
    def needs(cls, p: StereoFollowerParams) -> Needs:
        return Needs(sensors={p.sensor: SensorNeed(StereoSpec, param="sensor", render=True)}, body=("diffdrive", "unicycle"))

    def reset(self, spec: AgentSpec, rng: np.random.Generator) -> None:
        super().reset(spec, rng)
        body = spec.body
        self.kind = body.kind
        if self.kind == "diffdrive":
            self.r, self.l = float(body.constant("wheel_radius")), float(body.constant("axle_length"))
        self.control = FollowControl(self.params, spec.dt)
        self.seen: bool | None = None  # None until the first measurement

    def _action(self, v: float, w: float) -> np.ndarray:
        if self.kind == "diffdrive":
            return np.array(wheel_speeds(v, w, self.r, self.l))
        return np.array([v, w])

    perception_names = ("found", "d", "phi")

    @classmethod
    def perceive(cls, params: StereoFollowerParams, obs: Observation) -> list[float]:
        """The stereo fix from the images, for the PettingZoo observation: found, d (m), phi (rad)."""
        fix = perceive(obs[params.sensor], params)
        return [float(fix.found), fix.d if fix.found else 0.0, fix.phi if fix.found else 0.0]

    def step(self, obs: Observation, inbox: list[Message]) -> Decision:
        fix = perceive(obs[self.params.sensor], self.params)
        events: list[str] = []
        v, w, lead = self.control.command(fix)
        if fix.found:
            if self.seen is False:
                events.append(ev.TARGET_REGAINED.text(d=fix.d, phi=math.degrees(fix.phi)))
            elif self.seen is None:
                events.append(ev.TARGET_ACQUIRED.text(d=fix.d, phi=math.degrees(fix.phi)))
        elif self.seen is not False:
            events.append(ev.LEADER_LOST.text(reason=fix.reason))
        self.seen = fix.found
        pt = fix.point if fix.point is not None else np.full(3, math.nan)
        info = {
            "found": float(fix.found), "d": fix.d, "phi_deg": math.degrees(fix.phi),
            "e_d": fix.d - self.params.d_d, "X": float(pt[0]), "Z": float(pt[2]),
            "v": v, "w": w, "row_gap": fix.row_gap, "lead_d": lead[0], "lead_phi": lead[1],
        }
        return Decision(action=self._action(v, w), outbox=[], info=info, events=events)
