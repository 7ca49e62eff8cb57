"""The scenario's ``view:`` block: how the live viewer and the replay show a run.

A schema only (validated with the rest of the scenario by swarm/config.py); the viewer in
swarm/viz reads it, and nothing here imports the viewer. Every field is optional::

    view: {speed: 1, paused: false, select: robot_3, hide: [trails, frustums]}

``hide`` names layers of :data:`LAYERS` that start hidden (the panel's "Layers" folder toggles
them).
"""

from __future__ import annotations

import difflib
from typing import Annotated, Sequence

import msgspec

from agents.geometry import NonNeg, Pos

# layer -> its checkbox in the panel; each is one top-level node of the scene (swarm/viz/scene.py)
LAYERS: dict[str, str] = {
    "world": "floor, walls",
    "features": "features",
    "goals": "goals",
    "robots": "robots",
    "names": "names, phases",
    "trails": "trails",
    "frustums": "frustums",
    "graph": "comm graph",
    "selected": "selected",
}


class ViewOptions(msgspec.Struct, forbid_unknown_fields=True):
    """The ``view:`` block.

    speed: real-time factor of the live run (1 = one simulated second per second; 0 = as fast as
    the simulation goes). trail: steps of trail kept per robot. fps: most frames per second sent
    to the browser (at most 30). paused: start paused. select: agent id shown in the panel.
    image_hz: most camera-image updates per second. robot_size: length of a ground robot (m;
    default: :func:`robot_size`). frustum_depth: depth of drawn frustums (m) unless they reach
    the floor. point_size: landmark size (m). trail_points: most points drawn per trail (evenly
    spaced over ``trail`` steps). budget: most fraction of one core the drawing may take; the
    frame rate drops below ``fps`` to stay inside it (the simulation is never slowed to draw).
    hide: layers that start hidden (names of :data:`LAYERS`).
    """

    speed: NonNeg = 1.0
    trail: Annotated[int, msgspec.Meta(ge=0, le=100000)] = 150
    fps: Annotated[float, msgspec.Meta(gt=0, le=30)] = 30.0
    paused: bool = False
    select: str | None = None
    image_hz: Annotated[float, msgspec.Meta(gt=0, le=30)] = 2.0
    robot_size: Pos | None = None
    frustum_depth: Pos = 0.4
    point_size: Pos = 0.05
    trail_points: Annotated[int, msgspec.Meta(ge=2, le=10000)] = 40
    budget: Annotated[float, msgspec.Meta(gt=0, le=1)] = 0.1
    hide: list[str] = []

    def __post_init__(self) -> None:
        for name in self.hide:
            if name not in LAYERS:
                close = difflib.get_close_matches(name, list(LAYERS), n=1)
                hint = f"; did you mean {close[0]!r}?" if close else ""
                raise ValueError(f"hide: no layer {name!r}{hint} (layers: {', '.join(LAYERS)})")


def robot_size(opts: ViewOptions, bounds: Sequence[float]) -> float:
    """The drawn length of a ground robot (m): ``opts.robot_size``, else 3.5% of the larger side
    of the world's ``bounds`` (x0, x1, y0, y1), between 0.2 and 1 m."""
    if opts.robot_size is not None:
        return float(opts.robot_size)
    extent = max(bounds[1] - bounds[0], bounds[3] - bounds[2])
    return min(max(0.035 * extent, 0.2), 1.0)
