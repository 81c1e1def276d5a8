"""Draw the example image field of scenarios/map.yaml: a plume spreading from a source near the
left edge along a bending river, with a second, fainter seep to the north-east.

    python scripts/make_map.py mtg_mujoco/scenarios/map.png

The image is read as seen (top row = far edge y = Ly, light = high), 80 x 80 pixels, 8 bits.
"""

import sys

import imageio.v3 as iio
import numpy as np

n = 80
y, x = np.mgrid[0:n, 0:n] / (n - 1)  # image rows run top to bottom
y = 1.0 - y  # y up, as the field reads it
river = 0.35 + 0.15 * np.sin(2.5 * x + 0.5)  # the river's centre line y(x)
along = np.exp(-2.0 * x)  # the plume thins downstream
plume = along * np.exp(-0.5 * ((y - river) / (0.05 + 0.08 * x)) ** 2)
seep = 0.45 * np.exp(-0.5 * (((x - 0.75) / 0.07) ** 2 + ((y - 0.8) / 0.1) ** 2))
phi = plume + seep
iio.imwrite(sys.argv[1], np.round(255 * phi / phi.max()).astype(np.uint8))
