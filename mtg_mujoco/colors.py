"""Robot colours, shared by the MuJoCo scene, the videos and the figures."""

from __future__ import annotations

import numpy as np

# tab10 without red, which marks samples.
COLORS = np.array([
    [0.122, 0.467, 0.706], [1.000, 0.498, 0.055], [0.173, 0.627, 0.173], [0.580, 0.404, 0.741],
    [0.549, 0.337, 0.294], [0.890, 0.467, 0.761], [0.498, 0.498, 0.498], [0.737, 0.741, 0.133],
    [0.090, 0.745, 0.812],
])
SAMPLE = np.array([0.84, 0.15, 0.16])  # samples, in every figure and video


def robot_color(i: int) -> np.ndarray:
    """tab10 (without red) for the first nine robots; beyond, golden-angle hues that keep clear
    of red, at three saturation and value levels, so that large teams stay distinguishable."""
    if i < len(COLORS):
        return COLORS[i]
    import colorsys

    hue = 0.06 + 0.88 * ((i * 0.6180339887) % 1.0)  # red (hue ~ 0) is the samples'
    sat, val = ((0.85, 0.95), (0.55, 0.80), (0.95, 0.60))[i % 3]
    return np.array(colorsys.hsv_to_rgb(hue, sat, val))
