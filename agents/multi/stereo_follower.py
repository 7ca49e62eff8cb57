"""Stereo follower of 003_15bc755234cb4f6e.txt: keep a distance d_d behind a leader seen only
through a stereo rig, with the Lyapunov controller (eqs. 46-47) or the fuzzy one (eqs. 51-55).

Perception, all from pixels, per control period (the paper's 0.3 s):
  left and right BGR images -> agents.vision.stereo_target.detect_target on each (YCbCr, Cr plane,
  binarisation, opening then closing, Canny, Hough circles; sections IV-V) -> the centre refined
  to the centroid of the mask's connected blob that holds the Hough centre (:func:`blob_centre`)
  -> rectified triangulation of the two centres in the frame midway between the cameras (eqs.
  25-26, agents.vision.triangulation.triangulate_rectified) -> distance d (eq. 27) and deviation
  phi (eq. 28). A pair whose centres are not on the same image row (|v_l - v_r| >
  ``max_row_gap``: a rectified rig puts a point on one row in both images) is rejected as a
  mismatch.

  Why the blob centroid: seen obliquely (the leader turning) the disc images as an ellipse; the
  Hough transform then returns a smaller inscribed circle off the ellipse's centre, and
  detect_target's own refinement (centroid of the mask within 1.15 r of that circle) stays
  biased towards it: rows 4 px apart between the eyes were measured on the circular run. The
  whole blob's centroid is the ellipse's centre (the image of the disc's centre up to a
  second-order perspective term, the same in both eyes).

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

Feed-forward (``feedforward: true``, off by default; not in the paper): eqs. (41)-(44) treat the
leader as static, so behind a leader driving at v_T both laws settle with a lag (for eq. 46,
atanh(v_T / k_ev) / lambda_ev = 125 mm at 200 mm/s). :class:`LeaderMotion` estimates the
leader's terms of the relative kinematics from successive fixes and the laws cancel them.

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

from agents.base import AgentSpec, Behaviour, Decision
from agents.multi.fuzzy_follow import FuzzyFollowParams, flc
from agents.observations import Observation, StereoReading
from agents.spec import Needs, SensorNeed, StereoSpec
from agents.vision.stereo_target import TargetDetection, detect_target
from agents.vision.triangulation import distance_and_deviation, triangulate_rectified
from comms.messages import Message

__all__ = [
    "LeaderMotion", "StereoFix", "StereoFollower", "StereoFollowerParams", "fuzzy_law", "lyapunov_law", "paper_frame",
    "blob_centre", "perceive", "relative_kinematics", "wheel_speeds",
]

Positive = Annotated[float, msgspec.Meta(gt=0)]
DEG = math.pi / 180.0


class StereoFollowerParams(msgspec.Struct, forbid_unknown_fields=True):
    """Controller, Table 3 gains (SI) and detector settings."""

    controller: Literal["lyapunov", "fuzzy"] = "lyapunov"
    d_d: Positive = 0.5  # 500 mm
    k_ev: Positive = 0.36  # 360 mm/s
    lambda_ev: Positive = 5.0  # 0.005 /mm
    k_ew: Positive = 10.0 * DEG  # 10 deg/s
    lambda_ew: Positive = 0.1 / DEG  # 0.1 /deg
    fuzzy: FuzzyFollowParams = msgspec.field(default_factory=FuzzyFollowParams)
    sensor: str = "stereo"
    cr_threshold: Annotated[int, msgspec.Meta(ge=0, le=255)] = 160
    kernel_size: Annotated[int, msgspec.Meta(ge=1)] = 5
    min_radius: Annotated[int, msgspec.Meta(ge=1)] = 4
    max_radius: Annotated[int, msgspec.Meta(ge=0)] = 90
    min_fill: Annotated[float, msgspec.Meta(ge=0, le=1)] = 0.6
    max_leak: Annotated[float, msgspec.Meta(ge=0, le=1)] = 0.25
    max_row_gap: Positive = 3.0
    cos_min: Annotated[float, msgspec.Meta(gt=0, le=1)] = 0.2
    feedforward: bool = False  # not in the paper: cancel the leader's estimated motion (see LeaderMotion)
    ff_gain: Annotated[float, msgspec.Meta(gt=0, le=1)] = 0.3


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
    which treats the target as static in eqs. 41-44): with it, v = (L_d - f_ev) / cos(phi) and
    w = f_ew - (v / d) sin(phi) - L_phi give the same error dynamics behind a moving leader."""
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
    ``lead`` (not in the paper) adds L_d / cos(phi) to v and -L_phi to w."""
    c = math.cos(phi)
    c = math.copysign(max(abs(c), p.cos_min), c)
    return flc(d - p.d_d, p.fuzzy.flc1) + lead[0] / c, flc(-phi, p.fuzzy.flc2) - lead[1]


class LeaderMotion:
    """Estimate of the leader's contribution (L_d, L_phi) to (d_dot, phi_dot), from successive
    stereo fixes and the follower's own last command (an extension, not in 003).

    With a moving leader, eq. (40) gains the leader's terms: d_dot = -v cos(phi) + L_d and
    phi_dot = w + (v / d) sin(phi) + L_phi. Over one control period with (v, w) held,
    L_d ~ (d_k - d_{k-1}) / dt + v cos(phi_{k-1}) and L_phi ~ (phi_k - phi_{k-1}) / dt - w -
    (v / d_{k-1}) sin(phi_{k-1}); each is smoothed by an exponential filter of weight ``gain``.
    Reset when the target is lost (no fix to difference)."""

    def __init__(self, gain: float) -> None:
        self.gain = gain
        self.prev: tuple[float, float, float, float] | None = None
        self.lead = (0.0, 0.0)

    def update(self, d: float, phi: float, dt: float) -> tuple[float, float]:
        if self.prev is not None:
            d0, phi0, v0, w0 = self.prev
            ld = (d - d0) / dt + v0 * math.cos(phi0)
            lp = (phi - phi0) / dt - w0 - v0 / d0 * math.sin(phi0)
            g = self.gain
            self.lead = ((1 - g) * self.lead[0] + g * ld, (1 - g) * self.lead[1] + g * lp)
        return self.lead

    def commanded(self, d: float, phi: float, v: float, w: float) -> None:
        self.prev = (d, phi, v, w)

    def reset(self) -> None:
        self.prev, self.lead = None, (0.0, 0.0)


LAWS = {"lyapunov": lyapunov_law, "fuzzy": fuzzy_law}


# ------------------------------------------------------------------------------------------
# perception


@dataclass(frozen=True)
class StereoFix:
    """One stereo measurement: found, target centre in the mid frame, d, phi, and why not."""

    found: bool
    point: np.ndarray | None
    d: float
    phi: float
    reason: str
    row_gap: float = math.nan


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
    """Detector on both images, blob centres, row check, triangulation (eqs. 25-26), then
    :func:`paper_frame`."""
    left, right = reading.left, reading.right
    if left.image is None or right.image is None:
        raise ValueError("the stereo sensor gives no images: set `render: true` on it")
    kw = dict(cr_threshold=p.cr_threshold, kernel_size=p.kernel_size, min_radius=p.min_radius,
              max_radius=p.max_radius, min_fill=p.min_fill, max_leak=p.max_leak)
    dets = [detect_target(left.image, **kw), detect_target(right.image, **kw)]
    for eye, det in zip(("left", "right"), dets):
        if not det.found:
            return StereoFix(False, None, math.nan, math.nan, f"{eye} image: {det.reason}")
    cl, cr = blob_centre(dets[0]), blob_centre(dets[1])
    gap = float(abs(cl[1] - cr[1]))
    if gap > p.max_row_gap:
        return StereoFix(False, None, math.nan, math.nan,
                         f"stereo mismatch: the centres are {gap:.1f} px apart in rows (max {p.max_row_gap})", gap)
    try:
        pt = triangulate_rectified(cl[None], cr[None], left.K, right.K, reading.baseline, frame="mid")[0]
    except ValueError as exc:
        return StereoFix(False, None, math.nan, math.nan, f"target not found: {exc}", gap)
    d, phi = paper_frame(pt)
    return StereoFix(True, pt, d, phi, "", gap)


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
        self.law = LAWS[self.params.controller]
        self.seen: bool | None = None  # None until the first measurement
        self.motion = LeaderMotion(self.params.ff_gain)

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
        lead = (0.0, 0.0)
        if fix.found:
            if self.params.feedforward:
                lead = self.motion.update(fix.d, fix.phi, self.spec.dt)
            v, w = self.law(fix.d, fix.phi, self.params, lead)
            self.motion.commanded(fix.d, fix.phi, v, w)
            if self.seen is False:
                events.append(f"target regained: d={fix.d:.3f} m, phi={math.degrees(fix.phi):.1f} deg")
            elif self.seen is None:
                events.append(f"target acquired: d={fix.d:.3f} m, phi={math.degrees(fix.phi):.1f} deg")
        else:
            v, w = 0.0, 0.0
            self.motion.reset()
            if self.seen is not False:
                events.append(f"target lost: {fix.reason}; stopping")
        self.seen = fix.found
        pt = fix.point if fix.point is not None else np.full(3, math.nan)
        info = {
            "found": float(fix.found), "d": fix.d, "phi_deg": math.degrees(fix.phi),
            "e_d": fix.d - self.params.d_d, "X": float(pt[0]), "Z": float(pt[2]),
            "v": v, "w": w, "row_gap": fix.row_gap, "lead_d": lead[0], "lead_phi": lead[1],
        }
        return Decision(action=self._action(v, w), outbox=[], info=info, events=events)
