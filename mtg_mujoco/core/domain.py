"""The free space: which cells of the grid a robot may be in, how far each is from a wall, and
how far apart two cells are along paths that stay free (geodesics).

Pure numpy and scipy on the cell-centred grid; building it from a polygon or an image is
mtg_mujoco/domains.py's. Masks are (G, G) arrays indexed [ix, iy], True = free.
"""

from __future__ import annotations

from functools import cached_property

import numpy as np
from scipy import ndimage
from scipy.sparse import coo_matrix, csr_matrix
from scipy.sparse.csgraph import dijkstra

from .basis import Grid


class Domain:
    """The free cells of `grid`; everything else (and all outside A) is wall."""

    def __init__(self, grid: Grid, free: np.ndarray):
        free = np.asarray(free, dtype=bool)
        if free.shape != (grid.G, grid.G):
            raise ValueError(f"free: expected a ({grid.G}, {grid.G}) mask, got {free.shape}")
        self.grid, self.free = grid, free
        self.h = np.array([grid.Lx / grid.G, grid.Ly / grid.G])  # cell size per axis

    @property
    def empty(self) -> bool:
        """Is it today's empty rectangle (every cell free)?"""
        return bool(self.free.all())

    @property
    def area(self) -> float:
        return float(self.free.sum() * self.grid.dA)

    @cached_property
    def pieces(self) -> np.ndarray:
        """Labels of the connected pieces of free space (4-neighbours), 0 on walls, (G, G)."""
        return ndimage.label(self.free)[0]

    def cells(self, x: np.ndarray) -> np.ndarray:
        """The (ix, iy) cell of each position x (N, 2) -> (N, 2) ints, clamped to the grid."""
        return np.clip((np.asarray(x) / self.h).astype(int), 0, self.grid.G - 1)

    def is_free(self, x: np.ndarray) -> np.ndarray:
        """Is each position (N, 2) inside A and in a free cell? -> (N,) bools."""
        x = np.asarray(x, float)
        inside = np.all((x >= 0) & (x <= [self.grid.Lx, self.grid.Ly]), axis=1)
        c = self.cells(x)
        return inside & self.free[c[:, 0], c[:, 1]]

    @cached_property
    def distance(self) -> np.ndarray:
        """Each cell centre's distance [m] to the nearest wall face (occupied cell or the edge of
        A), (G, G); 0 on walls."""
        padded = np.pad(self.free, 1, constant_values=False)
        d = ndimage.distance_transform_edt(padded, sampling=self.h)[1:-1, 1:-1]
        # to a wall cell's centre, less half a cell: the face, exact for axis-aligned walls
        return np.where(self.free, np.maximum(d - 0.5 * self.h.min(), 0.0), 0.0)

    @cached_property
    def nearest(self) -> np.ndarray:
        """For each cell, the (ix, iy) of the nearest free cell (itself if free), (2, G, G)."""
        return ndimage.distance_transform_edt(~self.free, sampling=self.h,
                                              return_distances=False, return_indices=True)

    @cached_property
    def graph(self) -> csr_matrix:
        """Free cells as a graph with edge lengths [m]: 4-neighbours, and diagonals whose two
        orthogonal cells are free too (no cutting of a wall's corner); indexed ix * G + iy."""
        G, f = self.grid.G, self.free
        idx = np.arange(G * G).reshape(G, G)
        rows, cols, lengths = [], [], []
        steps = ((1, 0, self.h[0]), (0, 1, self.h[1]), (1, 1, np.hypot(*self.h)),
                 (1, -1, np.hypot(*self.h)))
        for dx, dy, length in steps:
            a = (slice(0, G - dx), slice(max(0, -dy), G - max(0, dy)))
            b = (slice(dx, G), slice(max(0, dy), G - max(0, -dy)))
            ok = f[a] & f[b]
            if dx and dy:  # both orthogonal cells free
                ok &= f[a[0], b[1]] & f[b[0], a[1]]
            rows.append(idx[a][ok])
            cols.append(idx[b][ok])
            lengths.append(np.full(int(ok.sum()), length))
        r, c, w = (np.concatenate(v) for v in (rows, cols, lengths))
        m = coo_matrix((w, (r, c)), shape=(G * G, G * G))
        return (m + m.T).tocsr()

    def geodesic(self, sources: np.ndarray) -> np.ndarray:
        """Shortest free-path distances [m] from each source cell (S, 2) to every cell,
        (S, G, G); inf where a cell is a wall or in another piece."""
        G = self.grid.G
        src = np.asarray(sources, int).reshape(-1, 2)
        d = dijkstra(self.graph, indices=src[:, 0] * G + src[:, 1])
        d = d.reshape(len(src), G, G)
        d[:, ~self.free] = np.inf
        return d


def rectangles(occupied: np.ndarray) -> list[tuple[int, int, int, int]]:
    """Occupied cells (G, G) [ix, iy] merged into rectangles (ix0, ix1, iy0, iy1), inclusive:
    runs along y in each column, each grown along x while the next column has the same run."""
    occ = np.array(occupied, dtype=bool)
    used = np.zeros_like(occ)
    out = []
    G = occ.shape[0]
    for ix in range(G):
        col = occ[ix] & ~used[ix]
        iy = 0
        while iy < occ.shape[1]:
            if not col[iy]:
                iy += 1
                continue
            iy1 = iy
            while iy1 + 1 < occ.shape[1] and col[iy1 + 1]:
                iy1 += 1
            ix1 = ix
            while ix1 + 1 < G and occ[ix1 + 1, iy:iy1 + 1].all() and \
                    not used[ix1 + 1, iy:iy1 + 1].any():
                ix1 += 1
            used[ix:ix1 + 1, iy:iy1 + 1] = True
            out.append((ix, ix1, iy, iy1))
            iy = iy1 + 1
    return out


def slide(domain: Domain, x: np.ndarray, step: np.ndarray) -> np.ndarray:
    """x + step for each robot (N, 2), where a move into a wall keeps its part along the wall:
    the whole step if it lands free, else the larger of its axis parts that does, else none.
    (Walls are cells, so a wall's face is along an axis.)"""
    new = x + step
    bad = ~domain.is_free(new)
    if not bad.any():
        return new
    xb, sb = x[bad], step[bad]
    along_x = xb + sb * [1.0, 0.0]
    along_y = xb + sb * [0.0, 1.0]
    ok_x, ok_y = domain.is_free(along_x), domain.is_free(along_y)
    prefer_x = np.abs(sb[:, 0]) >= np.abs(sb[:, 1])
    take_x = ok_x & (prefer_x | ~ok_y)
    take_y = ok_y & ~take_x
    out = np.where(take_x[:, None], along_x, np.where(take_y[:, None], along_y, xb))
    new[bad] = out
    return new
