"""What a robot's own sensors hand its behaviour: the reading records.

These records are the whole contract between the framework's sensing (swarm/sensing) and the
behaviours (agents/). They hold measurements only: pixels, bearings, descriptors, images, the
IMU's attitude. True landmark ids and true poses never appear here; the framework keeps them for
evaluation and hands them out only through ``Observation.oracle`` when a scenario sets
``oracle: true`` for a group (tests of a control law that separate estimation from control).
"""

from __future__ import annotations

from typing import Any

import numpy as np

from comms.messages import Record


class CameraReading(Record):
    """Pinhole camera: pixel coordinates ``uv`` (N, 2) and descriptors ``desc`` (N, D) float32.

    Points behind the camera or outside the image are culled; noise is Gaussian on pixels.
    Features come in raster order (image row, then column), never in landmark order: which
    feature is which landmark must be found by matching descriptors.
    ``K`` is the camera's intrinsic matrix (3, 3) and ``size`` its (width, height); a calibrated
    behaviour may use them, an uncalibrated one must not. ``stamp`` is the time (s) the frame was
    taken: a camera with a frame rate (``rate_hz``) below the control rate hands the same frame
    to the steps between its frames, so ``obs.t - stamp`` is how old it is.
    """

    uv: np.ndarray
    desc: np.ndarray
    K: np.ndarray
    size: tuple[int, int]
    image: np.ndarray | None = None
    stamp: float = 0.0


class BearingReading(Record):
    """1D (omnidirectional) camera: bearing angles (N,) in rad, counter-clockwise from the optical
    axis (the robot's heading), in (-pi, pi]; descriptors (N, D).

    ``image``: the rendered panorama (uint8 BGR (H, W, 3)) when the sensor has ``render: true``,
    else None. Cylindrical projection: column u = (pi - beta) W / (2 pi) - 0.5 (mod W) for a
    bearing beta, i.e. the column grows clockwise and the heading is the centre column
    (swarm.sensing.render, "omnidirectional camera"); row = elevation, growing downwards.
    """

    bearings: np.ndarray
    desc: np.ndarray
    image: np.ndarray | None = None
    stamp: float = 0.0  # the time (s) the frame was taken (see CameraReading.stamp)


class StereoReading(Record):
    """Stereo rig: one camera reading per eye and the rig's baseline (m)."""

    left: CameraReading
    right: CameraReading
    baseline: float


class CompassReading(Record):
    """Absolute heading (rad, counter-clockwise from east) with the sensor's noise."""

    heading: float


class OdometryReading(Record):
    """Body-frame velocities measured by the wheels: forward speed v (m/s), yaw rate w (rad/s)."""

    v: float
    w: float


class ImuReading(Record):
    """Inertial navigation data: attitude R (3, 3, body to world), angular velocity Omega (3,) and
    linear velocity V (3,), both in the body frame."""

    R: np.ndarray
    omega: np.ndarray
    velocity: np.ndarray


class RelativeRobotsReading(Record):
    """Relative robots (``relative_robots`` sensor): ``ids`` (agent ids of the robots seen), ``xy``
    (n, 2) their positions in the body frame (m; x forward, y left), ``noise`` the sensor's
    standard deviation (m)."""

    ids: list[str]
    xy: np.ndarray
    noise: float


class Observation(Record):
    """Everything an agent perceives at step k: readings by sensor name, plus the oracle if on.

    ``upstream``: in a composed behaviour (agents.compose), the ``Decision.products`` of the
    layers stepped before this one in the same step, by layer name; empty otherwise.
    """

    k: int
    t: float
    readings: dict[str, Any]
    oracle: dict[str, Any] | None = None
    upstream: dict[str, Any] = {}

    def __getitem__(self, name: str) -> Any:
        try:
            return self.readings[name]
        except KeyError:
            raise KeyError(f"this agent has no sensor {name!r}; it has {sorted(self.readings)}") from None

    def get(self, name: str, default: Any = None) -> Any:
        return self.readings.get(name, default)
