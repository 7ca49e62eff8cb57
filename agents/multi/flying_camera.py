"""Flying-camera homography formation control: a camera above the floor drives ground robots
into the formation shown by an image of the desired configuration.

Source: 000_591438af36df7527.txt, slides "Multi robot control with flying camera (H)" (lines
~1065-1200): constrained homography of a camera parallel to the floor, H_rigid / H_nonrigid,
desired homography H^d = H_nonrigid diag(1/s, 1/s, 1), p^d = (H^d)^-1 p', and the switched
image-based law (steps 1-2 together, then step 3).

What the camera knows: its intrinsics K, the image of the desired configuration (its goal view,
``spec.goal_views[0][sensor]``) and what it sees now. Not its height, not its own motion, not the
robots' poses. The law does not move the camera (its action is zero): a moving camera is a
composition with a layer that owns the action, e.g. ``behaviour: [flying_camera_formation,
scripted_flight]`` (agents/multi/scripted_flight.py). Robots are told apart by their markers (``formation_markers`` sensor): by the decoded
descriptor code (``detect: points``) or by the marker colour in the rendered image
(``detect: image``); robot number j is agent ``<robot_group>_j``.

Frames (:func:`image_to_slide`, the one conversion): pixels -> normalised coordinates
m = K^-1 (u, v, 1) -> the deck's planar frame p = (m_x, -m_y). With the camera looking down
(mount ``down``: camera z = -world z) the image (x right, y down) is a mirror image of the floor
seen from above; flipping y makes p a proper (orientation-preserving) image of the floor, rotated
by the unknown camera yaw and scaled by 1/height, so a robot turning counter-clockwise (w > 0)
turns counter-clockwise in p. Angles follow the deck: measured from +y, counter-clockwise,
direction (-sin a, cos a); psi_m = atan2(-(p_x - p^d_x), p_y - p^d_y).

The method, per control period:

1. H from the 2-point method by least squares over every robot seen in both images
   (agents.vision.homography.similarity_homography): p' = H p, p current, p' desired image,
   H = [[s c, s s, h13], [-s s, s c, h23], [0, 0, 1]]. Rigid (robots in formation, same height)
   iff |s - 1| and the fit residual are below tolerance; otherwise non-rigid.
2. H^d = H diag(1/s, 1/s, 1) (rigid: rotation and translation of H, scale 1) and each robot's
   desired point in the current image p^d_i = (H^d)^-1 p'_i, with the scale removed about the
   robots' centroid (``scale_origin``, see :func:`estimate_formation`). H^d is distance
   preserving, so the errors do not depend on where the camera is or how it is turned.
3. Per robot, rho_m = |p - p^d|, alpha_m = phi_m - psi_m (phi_m from the robot's nose marker),
   and the switched law with hysteresis on rho_m (step 3 below ``eps_rho``, back above ``exit_factor`` times it):

   steps 1-2:  v = -cos(alpha_m) g (k_v rho_m + rhodot_d),   w = psidot_c - k_w (alpha_m - pi)
   step 3:     v = 0,   w = -k_w ((phi_m - psi_Fm) - (phi_m^0 - psi_Fm^0))

   psi_Fm = atan2(-(p^i_x - p^j_x), p^i_y - p^j_y) with j the next robot seen (tag order), ^0 in
   the desired image.

Sign derivation (the extracted slide reads v = rhodot_d - k_v rho_m). With the deck's polar
model rhodot = v cos(alpha) (+ the target's own motion rhodot_d), alphadot = w - (v/rho)
sin(alpha) -- checked here: p - p^d = rho (-sin psi, cos psi), pdot = v (-sin phi, cos phi) give
rhodot = v cos(phi - psi), rho psidot = v sin(phi - psi) -- alpha = pi means heading at the
target and rhodot = -v + rhodot_d, so rho decays as rhodot = -k_v rho only with
v = k_v rho + rhodot_d: the slide's sign on k_v is a garble (its literal law gives
rhodot = +k_v rho at alpha = pi). The factor -cos(alpha_m) (= 1 at alpha = pi) runs steps 1 and 2
together, as the deck says they are "in practice": a robot still turning does not drive away.
g (``height_gain``, m) turns image units into metres; it is the unknown height's stand-in and only
scales the gain. rhodot_d and psidot_c are the deck's feedforward of the moving desired point
x^d(t) (rhodot_d = d rho / d x^d . xdot^d), here finite differences of p^d between periods
(``feedforward: true``); off by default (H^d already absorbs the camera's motion).
"""

from __future__ import annotations

from dataclasses import dataclass
from typing import Annotated, Literal

import msgspec
import numpy as np

from agents import events as ev
from agents.base import AgentSpec, Behaviour, Decision
from agents.geometry import Pos, normalize_pixels, wrap
from agents.markers import MARKER_PALETTE, tag_code
from agents.multi.formation_robot import FlycamCommand
from agents.observations import CameraReading, Observation
from agents.spec import GoalNeed, MarkerCameraSpec, Needs, SensorNeed
from agents.vision.homography import similarity_homography, similarity_parameters, transfer
from comms.messages import Message


def image_to_slide(uv: np.ndarray, K: np.ndarray) -> np.ndarray:
    """Pixels (N, 2) of a down-looking camera -> the deck's planar image frame (N, 2):
    p = (m_x, -m_y), m = K^-1 (u, v, 1) (see the module docstring)."""
    m = normalize_pixels(K, uv)
    return np.column_stack([m[:, 0], -m[:, 1]])


def deck_angle(d: np.ndarray) -> np.ndarray:
    """Angle of direction(s) d (..., 2) in the deck's convention: atan2(-d_x, d_y)."""
    d = np.asarray(d, dtype=float)
    return np.arctan2(-d[..., 0], d[..., 1])


def decode_markers(uv: np.ndarray, desc: np.ndarray, max_tags: int) -> dict[int, dict[int, np.ndarray]]:
    """Tagged markers -> {robot j: {0: body pixel, 1: nose pixel}} by the nearest code (+code body,
    -code nose); of two detections with the same tag and role the stronger one is kept."""
    out: dict[int, dict[int, np.ndarray]] = {}
    if len(uv) == 0:
        return out
    desc = np.asarray(desc, dtype=float)
    book = np.stack([tag_code(j, desc.shape[1]) for j in range(max_tags)])
    score = desc @ book.T
    best: dict[tuple[int, int], float] = {}
    for i in range(len(uv)):
        j = int(np.argmax(np.abs(score[i])))
        sc = float(score[i, j])
        if abs(sc) < 0.5:
            continue
        role = 0 if sc > 0 else 1
        if abs(sc) > best.get((j, role), -1.0):
            best[(j, role)] = abs(sc)
            out.setdefault(j, {})[role] = np.asarray(uv[i], dtype=float)
    return out


def detect_markers_image(image: np.ndarray, n_tags: int, tol: int = 60, min_area: int = 4) -> dict[int, dict[int, np.ndarray]]:
    """Coloured markers in a BGR image -> {robot j: {0: body centroid, 1: nose centroid}}: pixels
    within ``tol`` of MARKER_PALETTE[j] in every channel, the largest blob is the body disc, the
    second largest the nose dot."""
    import cv2

    out: dict[int, dict[int, np.ndarray]] = {}
    img = image.astype(np.int16)
    for j in range(min(n_tags, len(MARKER_PALETTE))):
        col = np.asarray(MARKER_PALETTE[j], dtype=np.int16)
        mask = (np.abs(img - col).max(axis=2) <= tol).astype(np.uint8)
        n, _lab, stats, cent = cv2.connectedComponentsWithStats(mask, connectivity=8)
        blobs = sorted(((stats[b, cv2.CC_STAT_AREA], b) for b in range(1, n) if stats[b, cv2.CC_STAT_AREA] >= min_area), reverse=True)
        if len(blobs) >= 2:
            out[j] = {0: cent[blobs[0][1]].astype(float), 1: cent[blobs[1][1]].astype(float)}
    return out


@dataclass(frozen=True)
class FormationEstimate:
    """Step 1-2 of the method: H (p' = H p), its similarity parameters, H^d and p^d."""

    H: np.ndarray
    s: float
    angle: float
    residual: float
    rigid: bool
    Hd: np.ndarray
    pd: np.ndarray


def estimate_formation(p: np.ndarray, p_goal: np.ndarray, tol_s: float = 0.01, tol_res: float = 0.01,
                       origin: Literal["centroid", "principal_point"] = "centroid") -> FormationEstimate:
    """Constrained homography from current points p (N, 2) to desired-image points p_goal (N, 2),
    rigid test, desired homography H^d = H diag(1/s, 1/s, 1) and p^d = (H^d)^-1 p' (000, slides
    "H_rigid", "H_nonrigid" and the desired-homography slide).

    ``H`` is reported in the camera's normalised coordinates (origin at the principal point).
    H^d depends on the image origin about which diag(1/s, 1/s, 1) removes the scale: with the
    principal point, p^d = s H^-1 p' (the fitted formation scaled by s about the image centre,
    which pushes robots out of view when s > 1); with ``origin: centroid`` (default) the same
    construction in coordinates centred on the robots' current centroid c gives
    p^d = c + s (H^-1 p' - c): the formation keeps its current centroid, and p - p^d is invariant
    to any horizontal motion and yaw of the camera. ``residual`` is the rms transfer error of H
    over the rms spread of p_goal about its centroid.
    """
    H = similarity_homography(p, p_goal)
    s, ang, _, _ = similarity_parameters(H)
    spread = float(np.sqrt(np.mean(np.sum((p_goal - p_goal.mean(0)) ** 2, axis=1))))
    res = float(np.sqrt(np.mean(np.sum((transfer(H, p) - p_goal) ** 2, axis=1)))) / max(spread, 1e-12)
    o = p.mean(axis=0) if origin == "centroid" else np.zeros(2)
    T = np.array([[1.0, 0.0, o[0]], [0.0, 1.0, o[1]], [0.0, 0.0, 1.0]])  # centred -> camera coordinates
    H_o = H @ T  # the same homography in coordinates centred on o
    Hd_o = H_o @ np.diag([1.0 / s, 1.0 / s, 1.0])
    Hd = Hd_o @ np.linalg.inv(T)
    pd = transfer(np.linalg.inv(Hd), p_goal)
    return FormationEstimate(H=H, s=s, angle=ang, residual=res, rigid=bool(abs(s - 1.0) < tol_s and res < tol_res), Hd=Hd, pd=pd)


def law_steps12(rho: float, alpha: float, k_v: float, k_w: float, g: float = 1.0,
                rhodot_d: float = 0.0, psidot_c: float = 0.0) -> tuple[float, float]:
    """Steps 1-2 together (000, "Switched control", slide "Steps 1 and 2"), signs derived in the
    module docstring: v = -cos(alpha) g (k_v rho + rhodot_d), w = psidot_c - k_w (alpha - pi)."""
    return float(-np.cos(alpha) * g * (k_v * rho + rhodot_d)), float(psidot_c - k_w * wrap(alpha - np.pi))


def law_step3(phi: float, psi_f: float, phi0: float, psi_f0: float, k_w: float) -> tuple[float, float]:
    """Step 3 (000, "Switched control"): v = 0, w = -k_w ((phi_m - psi_Fm) - (phi_m^0 - psi_Fm^0)),
    the difference wrapped to (-pi, pi]."""
    return 0.0, float(-k_w * wrap((phi - psi_f) - (phi0 - psi_f0)))


class FlyingCameraFormation(Behaviour):
    """Flying camera: constrained homography + switched law, sends each robot its (v, w)."""

    name = "flying_camera_formation"

    class Params(msgspec.Struct, forbid_unknown_fields=True):
        sensor: str = "camera"
        robot_group: str = "robot"
        detect: Literal["points", "image"] = "points"
        max_tags: Annotated[int, msgspec.Meta(ge=2, le=256)] = 32
        k_v: Pos = 0.8
        k_w: Pos = 2.0
        height_gain: Pos = 3.0
        v_max: Pos = 0.4
        w_max: Pos = 2.0
        eps_rho: Pos = 0.0015
        exit_factor: Annotated[float, msgspec.Meta(ge=1)] = 3.0
        feedforward: bool = False
        scale_origin: Literal["centroid", "principal_point"] = "centroid"
        rigid_tol_s: Pos = 0.01
        rigid_tol_res: Pos = 0.01

    @classmethod
    def needs(cls, p: Params) -> Needs:
        return Needs(sensors={p.sensor: SensorNeed(MarkerCameraSpec, param="sensor", look="down", render=p.detect == "image")},
                     body=("flying_camera",),
                     goal=GoalNeed(views=1, hint="goal: {pose: [x, y, z, yaw]}: its view is the image of the desired configuration"))

    def reset(self, spec: AgentSpec, rng: np.random.Generator) -> None:
        super().reset(spec, rng)
        p = self.params
        goal = self._markers(spec.goal_views[0][p.sensor])
        if len(goal) < 2:
            raise ValueError(f"{spec.id}: the desired image shows {len(goal)} complete robot markers; need >= 2")
        self.goal = goal
        self.tags = sorted(goal)
        self.stage = {j: 12 for j in self.tags}
        self.pd_prev: dict[int, np.ndarray] = {}
        self.blind = False

    # -- perception ------------------------------------------------------------------------
    def _markers(self, r: CameraReading) -> dict[int, tuple[np.ndarray, np.ndarray]]:
        """{robot j: (body point, nose point)} in the deck's frame, only robots with both markers."""
        if self.params.detect == "image":
            if r.image is None:
                raise ValueError(f"{self.spec.id}: detect: image needs the sensor's `render: true`")
            found = detect_markers_image(r.image, self.params.max_tags)
        else:
            found = decode_markers(r.uv, r.desc, self.params.max_tags)
        out = {}
        for j, m in found.items():
            if 0 in m and 1 in m:
                c, n = image_to_slide(np.stack([m[0], m[1]]), r.K)
                out[j] = (c, n)
        return out

    # -- the law ---------------------------------------------------------------------------
    def step(self, obs: Observation, inbox: list[Message]) -> Decision:
        p = self.params
        n = len(self.tags)
        info: dict = {"s": np.nan, "residual": np.nan, "rigid": 0.0, "seen": 0.0, "H": np.full(9, np.nan),
                      "rho": np.full(n, np.nan), "v_cmd": np.full(n, np.nan), "w_cmd": np.full(n, np.nan),
                      "stage": np.zeros(n)}
        action = np.zeros(4)  # the law commands the robots, not the camera
        cur = self._markers(obs[p.sensor])
        seen = [j for j in self.tags if j in cur]
        info["seen"] = float(len(seen))
        if len(seen) < 2:
            events = [] if self.blind else [ev.CAMERA_BLIND.text(seen=len(seen), k=obs.k)]
            self.blind = True
            return Decision(action=action, info=info, events=events)
        self.blind = False
        P = np.stack([cur[j][0] for j in seen])
        Pg = np.stack([self.goal[j][0] for j in seen])
        est = estimate_formation(P, Pg, p.rigid_tol_s, p.rigid_tol_res, p.scale_origin)
        info.update(s=est.s, residual=est.residual, rigid=float(est.rigid), H=est.H.reshape(9))
        outbox: list[Message] = []
        col = {j: self.tags.index(j) for j in seen}
        for i, j in enumerate(seen):
            c, nose = cur[j]
            pd = est.pd[i]
            rho = float(np.linalg.norm(c - pd))
            phi = float(deck_angle(nose - c))
            if self.stage[j] == 12 and rho < p.eps_rho:
                self.stage[j] = 3
            elif self.stage[j] == 3 and rho > p.exit_factor * p.eps_rho:
                self.stage[j] = 12
            if self.stage[j] == 12:
                psi = float(deck_angle(c - pd))
                rhodot_d = psidot_c = 0.0
                if p.feedforward and j in self.pd_prev:
                    prev = self.pd_prev[j]
                    rhodot_d = (rho - float(np.linalg.norm(c - prev))) / self.spec.dt
                    psidot_c = float(wrap(psi - deck_angle(c - prev))) / self.spec.dt
                v, w = law_steps12(rho, float(wrap(phi - psi)), p.k_v, p.k_w, p.height_gain, rhodot_d, psidot_c)
            else:
                k = seen[(i + 1) % len(seen)]
                psi_f = float(deck_angle(c - cur[k][0]))
                psi_f0 = float(deck_angle(self.goal[j][0] - self.goal[k][0]))
                phi0 = float(deck_angle(self.goal[j][1] - self.goal[j][0]))
                v, w = law_step3(phi, psi_f, phi0, psi_f0, p.k_w)
            v = float(np.clip(v, -p.v_max, p.v_max))
            w = float(np.clip(w, -p.w_max, p.w_max))
            self.pd_prev[j] = pd
            outbox.append(FlycamCommand(to=f"{p.robot_group}_{j}", v=v, w=w, stage=self.stage[j]))
            info["rho"][col[j]], info["v_cmd"][col[j]], info["w_cmd"][col[j]] = rho, v, w
            info["stage"][col[j]] = float(self.stage[j])
        return Decision(action=action, outbox=outbox, info=info)
