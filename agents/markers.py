"""The code book of the robots' printed markers, shared by the marker camera (swarm/sensing,
``formation_markers``) and the behaviours that decode it (agents/multi/flying_camera.py).

Robot number j (agent ``<group>_<j>``) carries a body disc whose descriptor is ``tag_code(j)``
and a nose dot whose descriptor is ``-tag_code(j)``; in rendered images both are painted in
``MARKER_PALETTE[j]``: identity by colour, role by size.
"""

from __future__ import annotations

import numpy as np

# BGR colours of the rendered markers, robot j -> MARKER_PALETTE[j]; far from the renderer's
# background (200, 170, 140) and from each other in hue.
MARKER_PALETTE: tuple[tuple[int, int, int], ...] = (
    (0, 0, 255), (0, 255, 0), (255, 0, 0), (0, 255, 255), (255, 0, 255), (255, 255, 0),
    (0, 128, 255), (128, 0, 255), (0, 255, 128), (255, 0, 128), (128, 255, 0), (40, 40, 40),
)


def tag_code(j: int, dim: int) -> np.ndarray:
    """Unit descriptor (dim,) printed on robot number j's body marker (its nose marker shows -code)."""
    v = np.random.default_rng(np.random.SeedSequence([0xF1CA, int(j)])).standard_normal(dim)
    return v / np.linalg.norm(v)
