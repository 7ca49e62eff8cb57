"""The cameras of a scenario in the view: which sensors have a pinhole model (drawn as
frustums), and the image of an agent's camera shown in the panel."""

from __future__ import annotations

from dataclasses import dataclass
from typing import Any

import numpy as np

from swarm.viz.colours import label_colours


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



def camera_image(rigs: list[CameraRig], frame: Any, i: int) -> np.ndarray | None:
    """The RGB image of agent i's first camera (the left eye of a stereo rig) in ``frame`` (a
    :class:`swarm.viz.scene.Frame`).

    With the agent's reading in the frame (``StepResult.observations``, when the tick provides
    it) that reading is shown; otherwise the sensor model itself observes the frame's world from
    the agent's pose with a generator of its own (the simulation's noise streams are untouched):
    its rendered image when it renders, else its feature points drawn, landmarks coloured by
    association label when known.
    """
    g = frame.world.group_of(i)
    gi = frame.world.groups.index(g)
    mine = [r for r in rigs if r.group == gi]
    if not mine:
        return None
    rig = mine[0]
    reading = (frame.readings.get(i) or {}).get(rig.sensor)
    truth: dict = {}
    if reading is None and rig.model is not None:
        j = i - g.offset
        state = frame.world.states[gi][j:j + 1]
        T = g.body.pose(state)
        reading, truth = rig.model.observe(T, frame.world, np.array([i]), np.random.default_rng(0), states=state, body=g.body)[0]
    cam = getattr(reading, "left", reading)
    truth = truth.get("left", truth) if isinstance(truth, dict) else {}
    if cam is None:
        return None
    if getattr(cam, "image", None) is not None:
        img = np.ascontiguousarray(np.asarray(cam.image)[..., ::-1])
        return labelled_keypoints(img, frame.info[i] if frame.info is not None and i < len(frame.info) else None)
    colours = None
    ids = truth.get("ids") if isinstance(truth, dict) else None
    if ids is not None and frame.labels is not None and getattr(rig.params, "sees", "landmarks") == "landmarks" and len(ids) == len(cam.uv):
        colours = label_colours(frame.labels[np.asarray(ids, dtype=np.int64)])
    return feature_image(cam.uv, rig.size, colours)


def labelled_keypoints(img: np.ndarray, info: dict | None) -> np.ndarray:
    """The rendered image with the agent's association keypoints (info ``uv``, alone or as the
    ``data_association.`` layer) drawn as rings coloured by global label; a keypoint whose label
    is not final yet is drawn grey. Unchanged when the agent logs no keypoints."""
    import cv2

    if not info:
        return img
    uv = info.get("data_association.uv", info.get("uv"))
    lab = info.get("data_association.labels", info.get("labels"))
    if uv is None or lab is None:
        return img
    uv, lab = np.asarray(uv, float).reshape(-1, 2), np.asarray(lab, float).ravel()
    n = min(len(uv), len(lab))
    cols = label_colours(lab[:n])
    out = img.copy()
    for (u, v), c, l in zip(uv[:n], cols, lab[:n]):
        if np.isfinite(u) and np.isfinite(v):
            colour = tuple(int(x) for x in c) if np.isfinite(l) and l >= 0 else (160, 160, 160)
            cv2.circle(out, (int(round(u)), int(round(v))), 3, colour, 1, cv2.LINE_8)
    return out
