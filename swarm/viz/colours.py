"""Colours of the 3D view and the figures (RGB 0..255; :func:`distinct` also as 0..1 floats).

Groups take :data:`PALETTE` in order (matplotlib's tab10); a figure's series take
:func:`distinct`, which never repeats a colour within one figure; association labels take a hue
each (:func:`label_colours`).
"""

from __future__ import annotations

import colorsys

import numpy as np

PALETTE: tuple[tuple[int, int, int], ...] = (  # matplotlib's tab10
    (31, 119, 180), (255, 127, 14), (44, 160, 44), (214, 39, 40), (148, 103, 189),
    (140, 86, 75), (227, 119, 194), (188, 189, 34), (23, 190, 207), (127, 127, 127),
)
# tab20's lighter halves, after tab10: 20 colours that differ to the eye
LIGHT: tuple[tuple[int, int, int], ...] = (
    (174, 199, 232), (255, 187, 120), (152, 223, 138), (255, 152, 150), (197, 176, 213),
    (196, 156, 148), (247, 182, 210), (219, 219, 141), (158, 218, 229), (199, 199, 199),
)
EDGE_COLOURS = {"delivered": (30, 170, 60), "dropped": (230, 30, 30), "idle": (160, 160, 160)}
LANDMARK_COLOUR = (70, 70, 70)
BACKGROUND = (255, 255, 255)


def group_colour(gi: int) -> tuple[int, int, int]:
    """The colour of agent group ``gi`` in the 3D view."""
    return PALETTE[gi % len(PALETTE)]


def distinct(n: int) -> list[tuple[float, float, float]]:
    """``n`` different colours (RGB in 0..1) for the series of one figure: tab10, then tab20's
    light shades, then (beyond 20) hues spread by the golden ratio at two brightnesses."""
    base = list(PALETTE) + list(LIGHT)
    if n <= len(base):
        return [tuple(c / 255 for c in rgb) for rgb in base[:n]]
    out, seen = [], set()
    i = 0
    while len(out) < n:
        h = (i * 0.61803398875) % 1.0
        rgb = tuple(round(c, 4) for c in colorsys.hsv_to_rgb(h, 0.75, 0.9 if i % 2 == 0 else 0.6))
        if rgb not in seen:
            seen.add(rgb)
            out.append(rgb)
        i += 1
    return out


def label_colours(labels: np.ndarray) -> np.ndarray:
    """Colours (M, 3) uint8 for global association labels (-1 or NaN: the landmark colour)."""
    lab = np.asarray(labels, float)
    out = np.tile(np.array(LANDMARK_COLOUR, np.uint8), (len(lab), 1))
    ok = np.isfinite(lab) & (lab >= 0)
    if ok.any():
        h = (lab[ok].astype(np.int64) * 0.61803398875) % 1.0
        out[ok] = np.array([[int(255 * c) for c in colorsys.hsv_to_rgb(x, 0.8, 0.9)] for x in h], np.uint8)
    return out
