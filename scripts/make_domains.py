"""Draw the occupancy images of the packaged domain scenarios: office.png (four rooms, with a
door in each wall between them) and maze.png (corridors), 100 x 100 pixels over 20 x 20 m.

    python scripts/make_domains.py mtg_mujoco/scenarios

Each image is read as seen (top row = far edge y = Ly): black (0) is wall, white (255) free.
Walls are 0.4 m thick (2 pixels); doors and gaps 1.6 m wide (8 pixels).
"""

import sys
from pathlib import Path

import imageio.v3 as iio
import numpy as np

N = 100  # pixels per side; 0.2 m each over 20 m


def office() -> np.ndarray:
    """[ix, iy] True = wall: a cross of walls at x = y = 10 m with a door in each arm."""
    wall = np.zeros((N, N), bool)
    wall[49:51, :] = True  # x = 9.8 .. 10.2 m
    wall[:, 49:51] = True
    for a, b in ((20, 28), (72, 80)):  # doors at 4-5.6 m and 14.4-16 m
        wall[49:51, a:b] = False
        wall[a:b, 49:51] = False
    return wall


def maze() -> np.ndarray:
    """[ix, iy] True = wall: four corridors joined alternately at the east and west ends, and
    two dead ends off the middle ones."""
    wall = np.zeros((N, N), bool)
    for k, y in enumerate((24, 49, 74)):  # walls at y = 4.8, 9.8, 14.8 m
        wall[:, y:y + 2] = True
        gap = slice(N - 8, N) if k % 2 == 0 else slice(0, 8)
        wall[gap, y:y + 2] = False
    wall[39:41, 26:43] = True  # dead-end stubs in the second and third corridors
    wall[59:61, 57:74] = True
    return wall


def main(folder: str) -> None:
    out = Path(folder)
    for name, wall in (("office", office()), ("maze", maze())):
        img = np.where(wall, 0, 255).astype(np.uint8).T[::-1]  # [ix, iy] -> rows top down
        iio.imwrite(out / f"{name}.png", img)


if __name__ == "__main__":
    main(sys.argv[1])
