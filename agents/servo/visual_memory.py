"""Long-term navigation from a visual memory: follow the key images of a taught route with the
epipole-based RT+ control, switching to the next key image when the image error starts to grow.

Source: 000_591438af36df7527.txt, slides "Long term navigation" (after H.M. Becerra, C. Sagues,
Y. Mezouar, J.B. Hayet, visual navigation from a visual memory with direct feedback of the
epipoles). The teaching run's key images are the goal views of ``goal: {path: [...]}`` (one per key
pose, in order); correspondences are by descriptor only.

Frame conversion (``epipole_bearing``): from the matches between key image i and the current
image, the essential matrix (``geometry``, below) gives (R, t) = T_cur_key with cheirality; t is the
key camera's centre in the current OpenCV camera frame. The current epipole (its x coordinate,
pixels from the principal point, x right) is e_c = ax t_x / t_z and the bearing of the key
position, counter-clockwise (left) positive, is phi - psi = atan2(-t_x, t_z), so
e_c = -ax tan(phi - psi).
Derivation of the slide's interaction: a fixed point at distance d and bearing b from a unicycle
(v forward, w counter-clockwise) has b_dot = v sin(b) / d - w, hence

    e_c_dot = -ax sin(phi - psi) / (d cos^2(phi - psi)) v + ax / cos^2(phi - psi) w

exactly the slide's first line in our frame (checked by finite differences in the tests).

The law (slide "Long term navigation", per segment towards key image i, t from the switch):
    e_c^d(t) = e_c(0)/2 (1 + cos(pi t / tau)) for t <= tau, 0 after, tau = d_min / v
    zeta = e_c - e_c^d
    w_rt = sin(phi - psi) v / d + cos^2(phi - psi) / ax (e_c^d_dot - k_c zeta)     (RT control)
    v    = (v_max + v_min)/2 + (v_max - v_min)/2 tanh(1 - |e_ki| / sigma)
    w_bar = -k_m v e_ki / d_min,   w = k_t w_rt + w_bar                            (RT+ control)
with d the distance to the key position: d_min (the key images' spacing, known from the teaching
run) minus the distance the robot has commanded since the switch (the term sin(phi - psi) v / d
cancels the epipole's drift; a constant d = d_min under-cancels it near the key and the robot
over-turns); within ``d_floor`` of the key the epipole is not used (its interaction grows like
1/d: the controller leaves it before dividing by a near-zero distance) and w = w_bar until the
switch. e_ki = t_x / t_z of the next key seen from key i (the normalised epipole between key
images, so sigma and k_m are unitless; the slide's extraction prints v = v_max + v_min + ...,
whose first term must be halved to keep v in [v_min, v_max], and its w_bar sign is for an image x
axis pointing left: with ours, a route turning left gives e_ki < 0).

Switching and stop: epsilon = (1/r) sum_j ||p_j - p_ij|| over the r matches with key image i,
computed after removing the relative rotation R (the raw epsilon also grows when the robot merely
turns, which switched key images far too early in our runs). When epsilon (optionally its running
median over ``eps_window`` steps) exceeds its minimum on the segment by ``eps_rise`` px on
``rise_steps`` consecutive steps, the next key image becomes the target; at the last one the robot
stops (on the last segment it drives at v_min, so the stop lands within a few v_min dt of the key).

``geometry``: R and t come from the essential matrix, general (``essential``: F by RANSAC, then
the 8-point on the inliers) or planar (``planar``, default: the 4-parameter E of a level camera on
a unicycle, ``planar_key_pose``: its epipole stays within 1 deg at 0.5 px noise, where the general
one's is too noisy to steer with).

Omnidirectional camera (``camera`` naming a bearing sensor, scenario visual_memory_nav_omni, the
seed's setting): the key's direction t and the relative heading come from 1D trifocal pose fits
of (other key, current, key) with two other key images (agents/servo/_omni_memory.py); e_c is
then tan(phi - psi) (ax = 1) and epsilon the derotated mean bearing error in pixels of the
panorama. e_ki from the same fits between key images.

Variants (``VARIANTS``): ``paper`` the slides as printed: v = v_max + v_min + (v_max - v_min)/2
tanh(...) (it exceeds v_max: the body clips it), the raw epsilon (no derotation) and the general
essential matrix; ``default`` the halved first term, the derotated epsilon and the planar E.
"""

from __future__ import annotations

from typing import Annotated, Literal

import msgspec
import numpy as np

from agents import events as ev
from agents.base import AgentSpec, Behaviour, Decision
from agents.geometry import Pos
from agents.observations import Observation
from agents.spec import BearingSpec, CameraSpec, Needs
from agents.servo.law_setup import apply_variant, ground_needs
from agents.servo.matching import image_error, match_descriptors
from agents.servo._omni_memory import bearing_error, current_pose, key_direction, triplets as omni_triplets
from agents.vision.essential import essential_from_fundamental, recover_pose_from_essential
from agents.vision.fundamental import eight_point, estimate_fundamental_robust
from comms.messages import Message


# paper: the slides' law as printed (general E, v = v_max + v_min + ..., the raw image error);
# default: the project's (module docstring)
VARIANTS: dict[str, dict[str, object]] = {
    "paper": {"geometry": "essential", "speed": "printed", "derotate": False},
    "default": {"geometry": "planar", "speed": "halved", "derotate": True},
}


def key_pose(x_key: np.ndarray, x_cur: np.ndarray, K: np.ndarray, ransac_px: float = 1.0,
             rng: np.random.Generator | None = None) -> tuple[np.ndarray, np.ndarray] | None:
    """(R, unit t) of T_cur_key (t: the key camera's centre in the current camera frame) from >= 8
    pixel matches, or None when the two-view geometry is degenerate (tiny baseline, few inliers)."""
    if len(x_key) < 8:
        return None
    try:
        F, inl = estimate_fundamental_robust(x_key, x_cur, "ransac", ransac_px, rng=rng)  # (None: a fixed seed)
    except ValueError:
        return None
    if inl.sum() < 8:
        return None
    try:
        F = eight_point(x_key[inl], x_cur[inl])  # least squares on the RANSAC inliers
    except ValueError:
        return None
    Kinv = np.linalg.inv(K)
    m1 = (np.column_stack([x_key[inl], np.ones(inl.sum())]) @ Kinv.T)[:, :2]
    m2 = (np.column_stack([x_cur[inl], np.ones(inl.sum())]) @ Kinv.T)[:, :2]
    E = essential_from_fundamental(F, K, K)
    R, t, front = recover_pose_from_essential(E, m1, m2)
    if front.sum() < 0.6 * len(m1):
        return None
    return R, t


def planar_key_pose(x_key: np.ndarray, x_cur: np.ndarray, K: np.ndarray) -> tuple[np.ndarray, np.ndarray] | None:
    """(R, unit t) of T_cur_key for the planar motion of a level camera on a unicycle: R = R_y(yaw),
    t = (tx, 0, tz), so E = [t]_x R = [[0, a, 0], [b, 0, c], [0, d, 0]] with a = -tz, d = tx,
    b = tz cos + tx sin, c = tz sin - tx cos: m2^T E m1 = a x2 y1 + b y2 x1 + c y2 + d y1 = 0 is linear
    in (a, b, c, d), solved by least squares over all matches (4 unknowns instead of the 8-point's
    8: far less sensitive to pixel noise); cheirality as for the general E. None when degenerate."""
    if len(x_key) < 4:
        return None
    Kinv = np.linalg.inv(K)
    m1 = (np.column_stack([x_key, np.ones(len(x_key))]) @ Kinv.T)[:, :2]
    m2 = (np.column_stack([x_cur, np.ones(len(x_cur))]) @ Kinv.T)[:, :2]
    A = np.column_stack([m2[:, 0] * m1[:, 1], m2[:, 1] * m1[:, 0], m2[:, 1], m1[:, 1]])
    _, S, Vt = np.linalg.svd(A, full_matrices=False)
    if S[-2] < 1e-9 * S[0]:
        return None
    a_, b_, c_, d_ = Vt[-1]
    E = np.array([[0.0, a_, 0.0], [b_, 0.0, c_], [0.0, d_, 0.0]])
    R, t, front = recover_pose_from_essential(E, m1, m2)
    if front.sum() < 0.6 * len(m1):
        return None
    return R, t


def derotated_error(x_key: np.ndarray, x_cur: np.ndarray, K: np.ndarray, R: np.ndarray) -> float:
    """epsilon of the slide after removing the relative rotation R of T_cur_key from the current
    points (x -> K R^T K^-1 x): only the translation moves them then, so epsilon falls while the robot
    approaches the key position and rises once it has passed it, whatever the robot's turning."""
    h = np.column_stack([x_cur, np.ones(len(x_cur))]) @ (K @ R.T @ np.linalg.inv(K)).T
    return image_error(x_key, h[:, :2] / h[:, 2:3])


def epipole_bearing(t: np.ndarray, ax: float) -> tuple[float, float]:
    """The frame conversion: (e_c, phi - psi) of the slides from t (key centre in the current
    OpenCV camera frame): e_c = ax t_x / t_z (pixels, x right), phi - psi = atan2(-t_x, t_z)."""
    return float(ax * t[0] / t[2]), float(np.arctan2(-t[0], t[2]))


class VisualMemory(Behaviour):
    """Long-term navigation: follow a visual memory's key images with the epipole RT+ control (000)."""

    name = "visual_memory_nav"

    class Params(msgspec.Struct, forbid_unknown_fields=True):
        k_c: Pos = 1.0
        k_t: Annotated[float, msgspec.Meta(ge=0)] = 1.0
        k_m: Annotated[float, msgspec.Meta(ge=0)] = 2.0
        v_max: Pos = 0.3
        v_min: Pos = 0.05
        sigma: Pos = 0.3
        d_min: Pos = 0.6
        d_floor: Pos = 0.3
        w_max: Pos = 1.0
        eps_rise: Pos = 0.3
        rise_steps: Annotated[int, msgspec.Meta(ge=1)] = 2
        eps_window: Annotated[int, msgspec.Meta(ge=1)] = 1
        ransac_px: Pos = 1.0
        geometry: Literal["planar", "essential"] | None = None
        ratio: Annotated[float, msgspec.Meta(gt=0, le=1)] = 0.8
        camera: str = "camera"
        variant: Literal["paper", "default"] = "default"   # presets: VARIANTS; a field given here overrides
        speed: Literal["printed", "halved"] | None = None  # v = v_max + v_min + ... as printed, or its first term halved
        derotate: bool | None = None    # epsilon after removing the relative rotation (else the slide's raw epsilon)
        omni_starts: Annotated[int, msgspec.Meta(ge=1)] = 12   # bearing camera: random starts of the pose fit

        def __post_init__(self) -> None:
            apply_variant(self, VARIANTS)
            if self.v_min > self.v_max:
                raise ValueError(f"v_min: must not exceed v_max ({self.v_max}), got {self.v_min}")

    @classmethod
    def needs(cls, p: Params) -> Needs:
        return ground_needs(p.camera, (CameraSpec, BearingSpec), views=2, hint="a taught route: goal: {path: [[x, y, theta], ...]}, >= 2 key poses")

    def reset(self, spec: AgentSpec, rng: np.random.Generator) -> None:
        super().reset(spec, rng)
        p = self.params
        self.keys = [v[p.camera] for v in spec.goal_views]
        self.omni = isinstance(spec.sensors[p.camera], BearingSpec)
        self.pose_prev: dict | None = None
        self.key_matches: dict[tuple[int, int], tuple[np.ndarray, np.ndarray]] = {}
        if self.omni:
            if len(self.keys) < 3:
                raise ValueError(f"{spec.id}: goal.path: a bearing camera needs at least 3 key images (two other keys per pose fit)")
            self.width = int(spec.sensors[p.camera].width)
            self.ax = 1.0   # e_c = tan of the key's bearing (the law is scale-free in ax)
            self.e_ki = []
            for i in range(len(self.keys) - 1):
                C2 = self._omni_pose(self.keys[i + 1], i, None, exclude=(i + 1,))
                self.e_ki.append(0.0 if C2 is None or C2[1] < 1e-6 else float(C2[0] / C2[1]))
            self.e_ki.append(0.0)
            self._reset_segment()
            return
        self.K = np.asarray(self.keys[0].K, float)
        self.ax = float(self.K[0, 0])
        # e_ki: normalised epipole of key i+1 in key image i (route shape), 0 for the last key
        self.e_ki = []
        for a, b in zip(self.keys[:-1], self.keys[1:]):
            i1, i2 = match_descriptors(b.desc, a.desc, p.ratio)
            pose = planar_key_pose(np.asarray(b.uv)[i1], np.asarray(a.uv)[i2], self.K) if p.geometry == "planar" \
                else key_pose(np.asarray(b.uv)[i1], np.asarray(a.uv)[i2], self.K)
            self.e_ki.append(0.0 if pose is None or abs(pose[1][2]) < 1e-6 else float(pose[1][0] / pose[1][2]))
        self.e_ki.append(0.0)
        self._reset_segment()

    def _reset_segment(self) -> None:
        p = self.params
        self.key = 0
        self.seg_t = 0.0
        self.eps_min = np.inf
        self.e0: float | None = None
        self.tau = p.d_min / p.v_max
        self.travelled = 0.0
        self.eps_hist: list[float] = []
        self.done = False
        self.rising = 0

    def _median(self, eps: float) -> float:
        """Running median of epsilon over the segment's last ``eps_window`` values (NaN skipped):
        one bad rotation estimate must not look like the error starting to grow."""
        if eps == eps:
            self.eps_hist = (self.eps_hist + [eps])[-self.params.eps_window:]
        return float(np.median(self.eps_hist)) if self.eps_hist else float("nan")

    def _switch(self, t: float) -> list[str]:
        self.key += 1
        self.pose_prev = None
        self.seg_t, self.eps_min, self.e0, self.rising, self.travelled = 0.0, np.inf, None, 0, 0.0
        self.eps_hist = []
        return [ev.KEY_IMAGE.text(key=self.key, t=t)]

    def _others(self, i: int, exclude: tuple[int, ...] = ()) -> list[int]:
        """The two other key images of a bearing-camera pose fit for key i (its nearest neighbours)."""
        n = len(self.keys)
        return [j for j in (i - 1, i + 1, i - 2, i + 2, i - 3, i + 3) if 0 <= j < n and j not in exclude][:2]

    def _omni_pose(self, cur, i: int, previous: dict | None, info: dict | None = None,
                   exclude: tuple[int, ...] = ()) -> np.ndarray | None:
        """(x2, y2, phi2) of the view ``cur`` in key i's frame (``_omni_memory.current_pose``)."""
        p = self.params
        views, angles = [], None
        for j in self._others(i, exclude):
            if (i, j) not in self.key_matches:
                self.key_matches[(i, j)] = match_descriptors(self.keys[i].desc, self.keys[j].desc, p.ratio)
            r1, r2, r3, b_cur, b_key = omni_triplets(self.keys[j], cur, self.keys[i], p.ratio, key_other=self.key_matches[(i, j)])
            views.append((r1, r2, r3))
            angles = angles or (b_cur, b_key)
        pose = current_pose(views, previous, self.rng, starts=p.omni_starts)
        if info is not None:
            info["angles"] = angles
            info["pose"] = pose
        return None if pose is None else pose["C2"]

    def _measure_omni(self, cam) -> tuple[float, np.ndarray | None]:
        """(epsilon, unit t) against the current key image from the bearing camera: the 1D
        trifocal pose fit with two other key images (agents/servo/_omni_memory.py)."""
        extra: dict = {}
        C2 = self._omni_pose(cam, self.key, self.pose_prev, extra)
        self.pose_prev = extra["pose"]
        b_cur, b_key = extra["angles"] if extra["angles"] is not None else (np.zeros(0), np.zeros(0))
        if C2 is None:
            return float("nan"), None
        eps = bearing_error(b_cur, b_key, float(C2[2]) if self.params.derotate else 0.0, self.width)
        return eps, key_direction(C2)

    def _measure(self, cam) -> tuple[float, np.ndarray | None]:
        """(epsilon, unit t) against the current key image; t None when the geometry is degenerate."""
        if self.omni:
            return self._measure_omni(cam)
        key = self.keys[self.key]
        ik, ic = match_descriptors(key.desc, cam.desc, self.params.ratio)
        x_key, x_cur = np.asarray(key.uv)[ik], np.asarray(cam.uv)[ic]
        p = self.params
        if p.geometry == "planar":
            pose = planar_key_pose(x_key, x_cur, self.K)
        else:
            pose = key_pose(x_key, x_cur, self.K, p.ransac_px, self.rng)
        if not p.derotate:
            eps = image_error(x_key, x_cur)
        else:
            eps = derotated_error(x_key, x_cur, self.K, pose[0]) if pose is not None else float("nan")
        return eps, None if pose is None else pose[1]

    def step(self, obs: Observation, inbox: list[Message]) -> Decision:
        p = self.params
        cam = obs[p.camera]
        events: list[str] = []
        if self.done:
            return Decision(action=np.zeros(2), info={"key": self.key})
        last = self.key == len(self.keys) - 1
        eps, t = self._measure(cam)
        eps = self._median(eps)
        self.rising = self.rising + 1 if eps > self.eps_min + p.eps_rise else 0
        if self.rising >= p.rise_steps:
            if last:
                self.done = True
                return Decision(action=np.zeros(2), info={"key": self.key, "eps": eps},
                                events=[ev.LAST_KEY_STOP.text(t=obs.t)])
            events += self._switch(obs.t)
            last = self.key == len(self.keys) - 1
            eps, t = self._measure(cam)
            eps = self._median(eps)
        if eps == eps:  # not NaN
            self.eps_min = min(self.eps_min, eps)
        e_ki = self.e_ki[self.key]
        if last:
            v = p.v_min
        else:
            v0 = (p.v_max + p.v_min) / 2 if p.speed == "halved" else p.v_max + p.v_min   # the slide prints the sum
            v = v0 + (p.v_max - p.v_min) / 2 * np.tanh(1.0 - abs(e_ki) / p.sigma)
        info = {"key": self.key, "eps": eps, "v": v, "e_ki": e_ki}
        w_bar = -p.k_m * v * e_ki / p.d_min
        d_hat = max(p.d_min - self.travelled, p.d_floor)
        if t is None or t[2] <= 1e-3 or self.travelled >= p.d_min - p.d_floor:
            # degenerate geometry, or the key position closer than d_floor (the epipole's
            # interaction grows like 1/d): the route's nominal turn until the switch
            w = float(np.clip(w_bar, -p.w_max, p.w_max))
            info.update({"e_c": np.nan, "e_c_d": np.nan})
        else:
            e_c, b = epipole_bearing(t, self.ax)
            if self.e0 is None:
                self.e0, self.tau = e_c, p.d_min / v
            ts = self.seg_t
            if ts <= self.tau:
                e_d = self.e0 / 2 * (1 + np.cos(np.pi * ts / self.tau))
                e_d_dot = -self.e0 / 2 * np.pi / self.tau * np.sin(np.pi * ts / self.tau)
            else:
                e_d = e_d_dot = 0.0
            zeta = e_c - e_d
            w_rt = np.sin(b) * v / d_hat + np.cos(b) ** 2 / self.ax * (e_d_dot - p.k_c * zeta)
            w = float(np.clip(p.k_t * w_rt + w_bar, -p.w_max, p.w_max))
            info.update({"e_c": e_c, "e_c_d": e_d, "w_rt": w_rt, "w_bar": w_bar})
        self.seg_t += self.spec.dt
        self.travelled += v * self.spec.dt
        return Decision(action=np.array([v, w]), info=info, events=events)
