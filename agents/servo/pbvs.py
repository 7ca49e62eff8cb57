"""Position-based visual servoing (PBVS) of a camera with full velocity control.

Source: 004_d58e16c6768b035c.txt, "PBVS": e_p = [x^T, (u theta)^T]^T, e_p_dot = L_p xi with
xi = [v^T, omega^T]^T, the law xi = -k_p L_p^-1 e_p, closed loop e_p_dot = -k_p e_p, and the
Lyapunov function V_p = 1/2 ||e_p||^2 with V_p_dot = -k_p ||e_p||^2 (globally asymptotically stable;
"PBVS's drawback: the features may leave the field of view").

Frame and sign convention. The camera frame is OpenCV's (x right, y down, z forward), the same as
004's. The pose is estimated from the goal image and the current image: the goal features lifted
to the target plane (n*, d*) known in the goal camera frame (004 section 2.3, n*^T m* = d*) give 3D
points; the planar pose (homography-based IPPE + LM) gives T_cur_goal, whose inverse
T_goal_cur = (R, t) is the current camera in the goal frame. We take

    e_p = (t, theta u),  theta u = log(R)        (error = current - desired, desired = (0, 0))
    t_dot = R v,         (theta u)_dot = J_r(theta u)^-1 omega

so L_p = blockdiag(R, J_r^-1) and, since J_r^-1 (theta u) = theta u,
L_p^-1 e_p = (R^T t, theta u): the law is v = -lambda R^T t, omega = -lambda theta u (positive gain,
error = current - desired). The twist is expressed in the camera frame and converted to the body
by ``camera_twist_to_body`` (the identity for ``mount: {look: body}``), scaled as a whole to the
speed limits (which keeps the direction, hence V decreasing).
"""

from __future__ import annotations


import numpy as np

from agents import events as ev
from agents.base import AgentSpec, Behaviour, Decision
from agents.observations import Observation
from agents.geometry import normalize_pixels
from agents.servo.matching import match_descriptors
from agents.servo.six_dof import PlanarTargetParams, camera_twist_to_body, lift_to_plane, planar_pose, rotation_log, scale_twist
from agents.spec import CameraSpec, GoalNeed, Needs, SensorNeed
from comms.messages import Message


def target_needs(camera: str) -> Needs:
    """What IBVS and PBVS need: the camera named by ``params.camera`` on a free-flying camera body
    (their action is the body twist) and the goal image of the target."""
    return Needs(sensors={camera: SensorNeed(CameraSpec, param="camera")}, body=("free_camera",),
                 goal=GoalNeed(views=1, hint="goal: {pose: [x, y, z, roll, pitch, yaw]}"))


class GoalTarget:
    """The goal image's features and their 3D points on the target plane (goal camera frame)."""

    def __init__(self, spec: AgentSpec, camera: str, n: tuple[float, float, float], d: float) -> None:
        g = spec.goal_views[-1][camera]
        if len(g.uv) < 4:
            raise ValueError(f"{spec.id}: the goal image shows {len(g.uv)} features, at least 4 needed")
        self.K = np.asarray(g.K, float)
        self.desc = np.asarray(g.desc)
        self.uv = np.asarray(g.uv, float)
        self.m = normalize_pixels(self.K, self.uv)
        nn = np.asarray(n, float)
        self.n = nn / np.linalg.norm(nn)
        self.d = float(d)
        self.X = lift_to_plane(self.m, self.n, self.d)


class PBVS(Behaviour):
    """PBVS: v = -lambda L_p^-1 e_p from the pose estimated on a planar target (004)."""

    name = "pbvs"

    class Params(PlanarTargetParams):
        """lambda, the goal plane, limits, matcher and camera: PlanarTargetParams."""

    @classmethod
    def needs(cls, p: Params) -> Needs:
        return target_needs(p.camera)

    def reset(self, spec: AgentSpec, rng: np.random.Generator) -> None:
        super().reset(spec, rng)
        p = self.params
        self.goal = GoalTarget(spec, p.camera, p.goal_normal, p.goal_depth)
        self.T_body_camera = np.asarray(spec.sensors[p.camera].T_body_camera, float)
        self.last = np.zeros(6)

    def step(self, obs: Observation, inbox: list[Message]) -> Decision:
        p = self.params
        cam = obs[p.camera]
        ig, ic = match_descriptors(self.goal.desc, cam.desc, p.ratio)
        if len(ig) < 4:
            return Decision(action=np.zeros(6), info={"matches": len(ig)}, events=[ev.TARGET_LOST.text(who=self.name)])
        T_cg = planar_pose(self.goal.X[ig], normalize_pixels(cam.K, np.asarray(cam.uv)[ic]))
        R = T_cg[:3, :3].T
        t = -R @ T_cg[:3, 3]
        thu = rotation_log(R)
        e = np.concatenate([t, thu])
        twist_c = np.concatenate([-p.lam * R.T @ t, -p.lam * thu])
        twist_c = scale_twist(twist_c, p.v_max, p.w_max)
        u = camera_twist_to_body(twist_c, self.T_body_camera)
        uv = np.full((len(self.goal.uv), 2), np.nan)
        uv[ig] = np.asarray(cam.uv)[ic]
        info = {"uv": uv, "e_t": float(np.linalg.norm(t)), "e_rot_deg": float(np.degrees(np.linalg.norm(thu))),
                "V": float(0.5 * e @ e), "matches": len(ig), "e_p": e, "twist": twist_c}
        return Decision(action=u, info=info)
