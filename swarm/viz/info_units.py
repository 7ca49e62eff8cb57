"""Units of the quantities behaviours log in ``Decision.info``, for the axes of ``swarm plot``.

One table per behaviour (its ``name``), key -> unit; ``-`` is a number without unit (a count, a
flag, an index, a ratio, a homography entry of a normalised image). A composite's layer keys are
``<layer>.<key>`` and take the layer's table; ``phase`` and ``unrouted`` are the composite's own.
A key missing here is plotted with the unit ``?`` and the figure test (tests/swarm/viz) fails: a new
behaviour adds its table here with its figures.

Pixel quantities are image coordinates from the principal point unless the law says otherwise;
``1/px`` is a homography entry of the bottom row (h31) of a pixel homography; ``d`` is a length in
units of the plane's distance (the FoV law's plan, up to scale).
"""

from __future__ import annotations

from typing import Iterable

_SERVO_GROUND = {"v": "m/s", "w": "rad/s", "mode": "-", "inliers": "-"}
_HOMOGRAPHY = {"h11": "-", "h13": "px", "h31": "1/px", "h33": "-", "h13_d": "px", "h33_d": "-", "gt": "px"}

INFO_UNITS: dict[str, dict[str, str]] = {
    "heading_consensus": {"w": "rad/s", "neighbours": "-"},
    "epipole_consensus": {"w_i": "rad/s", "links": "-", "neighbours": "-", "pair_nbr": "-", "pair_d": "rad",
                          "pair_w": "rad", "pair_e_ij": "px", "pair_e_ji": "px", "pair_s": "-", "pair_inliers": "-",
                          "pair_k": "-", "pair_k_own": "-"},
    "flying_camera_formation": {"s": "-", "residual": "-", "rigid": "-", "seen": "-", "H": "-", "rho": "-",
                                "v_cmd": "m/s", "w_cmd": "rad/s", "stage": "-"},
    "formation_robot": {"v": "m/s", "w": "rad/s", "waiting": "-", "cmd_stage": "-"},
    "scripted_flight": {},
    "data_association": {k: "-" for k in ("done", "final", "inconsistent", "kept", "links", "peers", "phase", "round", "waiting",
                                          "labels")} | {"uv": "px"},
    "map_merging": {"done": "-", "peers": "-", "round": "-", "mm_informed": "-", "mm_iter": "-", "labels": "-", "mm_map_label": "-",
                    "mm_left_idx": "-", "mm_map": "m", "mm_pose": "m, m, rad"},
    "ibvs": {"V": "-", "cond_L": "-", "e_px": "px", "matches": "-", "twist": "m/s, rad/s", "uv": "px"},
    "pbvs": {"V": "m^2 + rad^2", "e_rot_deg": "deg", "e_t": "m", "matches": "-", "e_p": "m, rad", "twist": "m/s, rad/s",
             "uv": "px"},
    "servo_epipolar": _SERVO_GROUND | {k: "px" for k in ("e12", "e12_d", "e13", "e21", "e23", "e23_d", "e32", "e32_d")}
    | {"phase": "-", "sin_phi_psi": "-"},
    "servo_epipole_homography": _SERVO_GROUND | _HOMOGRAPHY | {k: "px" for k in ("e23", "e23_d", "e32", "e32_d")}
    | {"delta": "-"},
    "servo_homography": _SERVO_GROUND | _HOMOGRAPHY,
    "servo_fov_3step": {"h11": "-", "h13": "px", "h31": "1/px", "h33": "-", "e_a": "-", "f": "-", "step": "-", "uv": "px"},
    "servo_fov_5step": {"h11": "-", "h13": "px", "h31": "1/px", "h33": "-", "h13_goal": "px", "h33_goal": "-", "phi": "rad",
                        "step": "-", "x_d": "d", "z_d": "d", "uv": "px"},
    "servo_trifocal": _SERVO_GROUND | {f"T{i}{j}{k}": "-" for i in (1, 2) for j in (1, 2) for k in (1, 2)}
    | {"xi1": "-", "xi2": "-", "xi1_d": "-", "xi2_d": "-", "detM": "-", "phi1": "rad", "phi2": "rad", "triplets": "-",
       "rejected": "-"},
    "stereo_follower": {"X": "m", "Z": "m", "d": "m", "e_d": "m", "found": "-", "lead_d": "m/s", "lead_phi": "rad/s",
                        "phi_deg": "deg", "row_gap": "px", "v": "m/s", "w": "rad/s"},
    "stereo_leader": {"v": "m/s", "w": "rad/s"},
    "uav_adaptive": {"b_hat": "m", "rho_hat": "1/m", "delta1": "-", "thrust": "N", "eps": "-", "eps_d": "-",
                     "uv": "px", "uv_desired": "px"},
    "visual_memory_nav": {"e_c": "px", "e_c_d": "px", "e_ki": "-", "eps": "px", "key": "-", "v": "m/s",
                          "w_bar": "rad/s", "w_rt": "rad/s"},
}
COMPOSITE = {"phase": "-", "unrouted": "-"}


def info_unit(key: str, behaviours: Iterable[str]) -> str:
    """The unit of info ``key`` (without ``info_``) logged by a run whose groups run
    ``behaviours`` (their names, layers included): the unit the behaviours that log it agree on,
    ``a | b`` where they differ, ``?`` where none declares it."""
    behaviours = list(behaviours)
    layer, _, short = key.rpartition(".")
    if not layer:  # the run log writes a layer's "<layer>.<key>" as "<layer>_<key>"
        layer = next((b for b in behaviours if key.startswith(b + "_") and key[len(b) + 1:] in INFO_UNITS.get(b, {})), "")
        short = key[len(layer) + 1:] if layer else key
    names = [layer] if layer else behaviours
    units = list(dict.fromkeys(INFO_UNITS[n][short] for n in names if short in INFO_UNITS.get(n, {})))
    if not units and not layer and key in COMPOSITE:
        units = [COMPOSITE[key]]
    return " | ".join(units) if units else "?"
