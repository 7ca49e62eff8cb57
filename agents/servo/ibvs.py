"""Image-based visual servoing (IBVS) of a camera with full velocity control.

Source: 004_d58e16c6768b035c.txt, "IBVS" (the extraction prints "TBVS"): e_i_dot = L_i xi,
xi = [v^T, omega^T]^T, xi = -k_i L_i^-1 e_i, closed loop e_i_dot = -k_i e_i, "locally asymptotically
stable; the inverse may meet singular points". With N > 3 points L_i is 2N x 6 and the inverse is
the Moore-Penrose pseudo-inverse: xi = -lambda L^+ e.

Interaction matrix of a point (004 "IBVS" with the point feature of the standard derivation; we
write it out because the extracted notes omit it): for normalised coordinates (x, y) = (X/Z, Y/Z)
in the OpenCV camera frame (x right, y down, z forward), a camera twist (v, omega) in that frame
moves a static point as P_dot = -v - omega x P, hence

    x_dot = [-1/Z, 0, x/Z, x y, -(1 + x^2), y] xi
    y_dot = [0, -1/Z, y/Z, 1 + y^2, -x y, -x] xi

(checked against finite differences in tests/servo_b). e = s - s* (current - desired, positive
gain). Lyapunov: V = 1/2 ||e||^2, V_dot = -lambda e^T L L^+ e = -lambda ||P e||^2 <= 0 (P the
orthogonal projector on the range of L): V never increases; it reaches 0 unless e is caught in the
null space of L^T (the local minima of IBVS).

Depths Z (``depth``): ``desired`` uses L(s*, Z*) (constant), ``current`` L(s, Z) with Z from the
pose estimated on the planar target (see pbvs.py), ``mean`` the average 1/2 (L(s,Z) + L(s*,Z*)).
Z* = d*/(n*^T m*) from the goal image and the plane (n*, d*) known in the goal camera frame.
"""

from __future__ import annotations

from typing import Literal

import numpy as np

from agents import events as ev
from agents.base import AgentSpec, Behaviour, Decision
from agents.observations import Observation
from agents.spec import Needs
from agents.geometry import normalize_pixels
from agents.servo.matching import match_descriptors
from agents.servo.six_dof import PlanarTargetParams, camera_twist_to_body, planar_pose, scale_twist
from agents.servo.pbvs import GoalTarget, target_needs
from comms.messages import Message


def interaction_matrix(xy: np.ndarray, Z: np.ndarray) -> np.ndarray:
    """Stacked point interaction matrix L (2N, 6) for normalised points xy (N, 2), depths Z (N,)."""
    xy = np.asarray(xy, float)
    Z = np.asarray(Z, float).reshape(-1)
    if xy.ndim != 2 or xy.shape[1] != 2 or len(Z) != len(xy):
        raise ValueError(f"interaction_matrix: xy must be (N, 2) and Z (N,), got {xy.shape} and {Z.shape}")
    if np.any(Z <= 0):
        raise ValueError("interaction_matrix: depths must be > 0")
    x, y = xy[:, 0], xy[:, 1]
    iz = 1.0 / Z
    o = np.zeros_like(x)
    Lx = np.stack([-iz, o, x * iz, x * y, -(1 + x**2), y], -1)
    Ly = np.stack([o, -iz, y * iz, 1 + y**2, -x * y, -x], -1)
    return np.stack([Lx, Ly], 1).reshape(-1, 6)


class IBVS(Behaviour):
    """IBVS: v = -lambda L^+ (s - s*) on matched image points of a planar target (004)."""

    name = "ibvs"

    class Params(PlanarTargetParams):
        depth: Literal["desired", "current", "mean"] = "current"

    @classmethod
    def needs(cls, p: Params) -> Needs:
        return target_needs(p.camera)

    def reset(self, spec: AgentSpec, rng: np.random.Generator) -> None:
        super().reset(spec, rng)
        p = self.params
        self.goal = GoalTarget(spec, p.camera, p.goal_normal, p.goal_depth)
        self.Z_goal = self.goal.X[:, 2]
        self.T_body_camera = np.asarray(spec.sensors[p.camera].T_body_camera, float)

    def step(self, obs: Observation, inbox: list[Message]) -> Decision:
        p = self.params
        cam = obs[p.camera]
        ig, ic = match_descriptors(self.goal.desc, cam.desc, p.ratio)
        if len(ig) < 4:
            return Decision(action=np.zeros(6), info={"matches": len(ig)}, events=[ev.TARGET_LOST.text(who=self.name)])
        s = normalize_pixels(cam.K, np.asarray(cam.uv)[ic])
        s_star = self.goal.m[ig]
        e = (s - s_star).reshape(-1)
        if p.depth == "desired":
            L = interaction_matrix(s_star, self.Z_goal[ig])
        else:
            T_cg = planar_pose(self.goal.X[ig], s)
            Z = (self.goal.X[ig] @ T_cg[:3, :3].T + T_cg[:3, 3])[:, 2]
            L = interaction_matrix(s, np.maximum(Z, 1e-3))
            if p.depth == "mean":
                L = 0.5 * (L + interaction_matrix(s_star, self.Z_goal[ig]))
        twist_c = -p.lam * np.linalg.pinv(L) @ e
        twist_c = scale_twist(twist_c, p.v_max, p.w_max)
        u = camera_twist_to_body(twist_c, self.T_body_camera)
        uv_goal_order = np.full((len(self.goal.uv), 2), np.nan)
        uv_goal_order[ig] = np.asarray(cam.uv)[ic]
        info = {"V": float(0.5 * e @ e), "e_px": float(np.mean(np.linalg.norm((s - s_star) * cam.K[0, 0], axis=1))),
                "matches": len(ig), "twist": twist_c, "uv": uv_goal_order,
                "cond_L": float(np.linalg.cond(L))}
        return Decision(action=u, info=info)
