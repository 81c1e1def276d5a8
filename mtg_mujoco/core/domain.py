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
        self.h = grid.h  # cell size per axis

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
        return self.grid.cells(x)

    def is_free(self, x: np.ndarray) -> np.ndarray:
        """Is each position (N, 2) inside A and in a free cell? -> (N,) bools."""
        x = np.asarray(x, float)
        inside = np.all((x >= 0) & (x <= [self.grid.Lx, self.grid.Ly]), axis=1)
        c = self.cells(x)
        return inside & self.free[c[:, 0], c[:, 1]]

    def clearance(self, x: np.ndarray) -> np.ndarray:
        """Each position's (N, 2) distance [m] to the nearest wall: an occupied cell (as the
        boxes) or the edge of A; exact, where `distance` is a cell centre's."""
        x = np.asarray(x, float)
        edge = np.minimum(np.minimum(x[:, 0], self.grid.Lx - x[:, 0]),
                          np.minimum(x[:, 1], self.grid.Ly - x[:, 1]))
        b = np.asarray(self.boxes, float)
        if not len(b):
            return edge
        gap = np.linalg.norm(x[:, None] - nearest_on_boxes(x, b), axis=-1).min(axis=1)
        return np.minimum(edge, gap)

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

    def eroded(self, radius: float) -> Domain:
        """The cells where a disc of `radius` fits (its centre that far from every wall), or
        the free space itself if it fits nowhere."""
        room = self.free & (self.distance >= radius)
        return Domain(self.grid, room) if room.any() else self

    def unreached(self, radius: float, starts: np.ndarray) -> np.ndarray:
        """The free cells a disc of `radius` cannot get to from `starts` (N, 2), (G, G) bools.

        Its centre moves where the disc fits (cells at least `radius` from every wall, joined
        as 4-neighbours), so from a start it reaches the piece of that room it starts in
        (the nearest one's, for a start within a cell of a wall). A free cell belongs to the
        piece of room nearest it; it is unreached if that piece holds no start, or if no room
        is within a corner's distance, sqrt(2) (radius + a cell), of it (a passage narrower
        than the disc)."""
        room = self.free & (self.distance >= radius)
        if not room.any():
            return self.free.copy()
        labels = ndimage.label(room)[0]
        far, (ix, iy) = ndimage.distance_transform_edt(~room, sampling=self.h,
                                                       return_indices=True)
        piece = labels[ix, iy]  # each cell's nearest piece of room
        c = self.cells(np.asarray(starts, float).reshape(-1, 2))
        held = np.unique(piece[c[:, 0], c[:, 1]])
        corner = np.sqrt(2.0) * (radius + float(self.h.max()))
        return self.free & (~np.isin(piece, held) | (far > corner))

    @cached_property
    def boxes(self) -> np.ndarray:
        """The walls as boxes [x0, x1, y0, y1] in m (occupied cells merged into rectangles),
        (R, 4)."""
        hx, hy = self.h
        r = np.array(rectangles(~self.free), float).reshape(-1, 4)
        return np.stack([r[:, 0] * hx, (r[:, 1] + 1) * hx, r[:, 2] * hy, (r[:, 3] + 1) * hy],
                        axis=1)

    @cached_property
    def interpolant(self) -> Interpolant:
        """Interpolation of grid functions on this free space that respects its walls."""
        return Interpolant(self)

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


OFFSETS = np.array([[0, 0], [1, 0], [0, 1], [1, 1]])  # a bilinear stencil's corners
MIDDLE = np.array([[1, 2], [0, 3], [0, 3], [1, 2]])  # the two corners between k and 3 - k
XN, YN = np.array([1, 0, 3, 2]), np.array([2, 3, 0, 1])  # each corner's x and y neighbour


class Interpolant:
    """Grid functions (n, G, G) on the free space, and their gradients, at any position.

    Between cell centres a function is interpolated bilinearly; a corner of the stencil that is
    a wall (or a diagonal behind a wall's corner) mirrors its free neighbour across the wall's
    face (along x if that is free, else along y, else the robot's own cell), so no difference
    crosses a face. Mirroring alone would leave the half cell between a face and the next
    centre flat across the face, and a robot that entered it would slide along the wall for
    good, never drawn back off it (on the empty square a run in four did). There the
    function is the quadratic across the face with zero slope at the face and the interior's
    one-sided slope s at the centre: slope r s and value f - s h (1 - r^2) / 4 at r, the
    distance from the face in half cells (Neumann at the face; r < 0 beyond it is the even
    extension). The stencil of the last positions is kept: callers read values and gradients
    at the same ones.
    """

    def __init__(self, domain: Domain):
        self.domain, self.G = domain, domain.grid.G
        self._free = np.pad(domain.free, 1, constant_values=False)
        self._near = np.pad(np.moveaxis(domain.nearest, 0, -1), ((1, 1), (1, 1), (0, 0)),
                            mode="edge") + 1  # padded indices
        self._last: tuple | None = None  # (key, stencil)

    def table(self, f: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
        """What `values` and `gradients` read for functions f (n, G, G): their values and their
        cells' centred gradients, padded by a wall cell all round, (G+2, G+2, n[, 2])."""
        return np.pad(np.moveaxis(f, 0, -1), ((1, 1), (1, 1), (0, 0))), self._centred(f)

    def _centred(self, f: np.ndarray) -> np.ndarray:
        """Each cell's gradient by centred differences, a wall neighbour mirroring the cell."""
        free = self.domain.free
        F = np.pad(f, ((0, 0), (1, 1), (1, 1)), mode="edge")
        out = []
        for axis, h in ((1, self.domain.h[0]), (2, self.domain.h[1])):
            hi = np.roll(F, -1, axis)[:, 1:-1, 1:-1]
            lo = np.roll(F, 1, axis)[:, 1:-1, 1:-1]
            ok_hi = np.roll(self._free, -1, axis - 1)[1:-1, 1:-1]
            ok_lo = np.roll(self._free, 1, axis - 1)[1:-1, 1:-1]
            own = F[:, 1:-1, 1:-1]
            g = (np.where(ok_hi, hi, own) - np.where(ok_lo, lo, own)) / (2 * h)
            out.append(np.where(free, g, 0.0))
        g = np.stack(out, axis=-1)  # (n, G, G, 2)
        return np.pad(np.moveaxis(g, 0, 2), ((1, 1), (1, 1), (0, 0), (0, 0)))

    def stencil(self, x: np.ndarray) -> tuple[np.ndarray, ...]:
        """For positions x (N, 2): the padded cell each stencil corner reads (N, 4, 2), corners
        ordered (i, j), (i+1, j), (i, j+1), (i+1, j+1); the fractions within it (N, 2); the
        robot's padded cell (N, 2); per axis, r in half cells from the face of a wall beside
        that cell on the robot's side, NaN where there is none (N, 2); which side (-1 low, +1
        high; N, 2). Read-only."""
        x = np.asarray(x, float)
        key = (x.shape, x.tobytes())
        if self._last is None or self._last[0] != key:
            self._last = (key, self._stencil(x))
        return self._last[1]

    def _stencil(self, x: np.ndarray):
        G = self.G
        u = np.clip(x / self.domain.h + 0.5, 0.0, G + 1 - 1e-9)  # centre i at padded i + 1
        i0 = np.floor(u).astype(int)
        corners = i0[:, None, :] + OFFSETS  # (N, 4, 2)
        wall = ~self._free[corners[..., 0], corners[..., 1]]  # (N, 4)
        cell = np.minimum(np.floor(u + 0.5).astype(int), G)  # x's own cell, padded
        home = self._near[cell[:, 0], cell[:, 1]]  # ... or the nearest free one
        rows = np.arange(len(u))
        at = (home - i0) @ np.array([1, 2])  # home's place in the stencil (if it is in it)
        inside = np.all((home >= i0) & (home <= i0 + 1), axis=1)
        # the corner diagonal to home is behind a wall's corner if both others are walls
        m1, m2 = MIDDLE[np.where(inside, at, 0)].T
        blocked = inside & wall[rows, m1] & wall[rows, m2]
        wall[rows[blocked], 3 - at[blocked]] = True
        wx, wy = wall[:, XN], wall[:, YN]  # (N, 4): is each corner's neighbour a wall?
        src = np.where((wall & ~wx)[..., None], corners[:, XN],
                       np.where((wall & wx & ~wy)[..., None], corners[:, YN],
                                np.where((wall & wx & wy)[..., None], home[:, None], corners)))
        off = x / self.domain.h + 0.5 - home  # from home's centre, in cells
        side = np.where(off < 0, -1, 1)
        beside = home[:, None] + side[..., None] * np.eye(2, dtype=int)  # (N, axis, 2)
        walled = ~self._free[beside[..., 0], beside[..., 1]]
        r = np.where(walled, np.clip(1.0 - 2.0 * np.abs(off), -1.0, 1.0), np.nan)
        return src, u - i0, home, r, side

    def values(self, table: tuple[np.ndarray, np.ndarray], x: np.ndarray) -> np.ndarray:
        """The functions of `table` at positions x (N, 2) -> (N, n)."""
        src, fr, home, r, side = self.stencil(x)
        v = table[0][src[..., 0], src[..., 1]]  # (N, 4, n)
        fx, fy = fr.T
        w = np.stack([(1 - fx) * (1 - fy), fx * (1 - fy), (1 - fx) * fy, fx * fy], axis=1)
        out = np.einsum("nc,nck->nk", w, v)
        rows, axes = np.nonzero(np.isfinite(r))
        if len(rows):  # the quadratic across a face
            s = 2.0 * table[1][home[rows, 0], home[rows, 1], :, axes]  # (P, n) one-sided
            h = self.domain.h[axes]
            drop = (side[rows, axes] * h * (1.0 - r[rows, axes] ** 2) / 4.0)[:, None] * s
            np.add.at(out, rows, drop)
        return out

    def gradients(self, table: tuple[np.ndarray, np.ndarray], x: np.ndarray) -> np.ndarray:
        """Their gradients at positions x (N, 2) -> (N, n, 2)."""
        src, fr, home, r, _ = self.stencil(x)
        v = table[0][src[..., 0], src[..., 1]]
        fx, fy = fr[:, :1], fr[:, 1:]
        h = self.domain.h
        gx = ((1 - fy) * (v[:, 1] - v[:, 0]) + fy * (v[:, 3] - v[:, 2])) / h[0]
        gy = ((1 - fx) * (v[:, 2] - v[:, 0]) + fx * (v[:, 3] - v[:, 1])) / h[1]
        g = np.stack([gx, gy], axis=-1)
        rows, axes = np.nonzero(np.isfinite(r))
        if len(rows):  # next to a face: the quadratic's slope, r times the interior's
            s = 2.0 * table[1][home[rows, 0], home[rows, 1], :, axes]
            g[rows, :, axes] += r[rows, axes][:, None] * s  # the mirrored part is flat
        return g


def nearest_on_boxes(x: np.ndarray, boxes: np.ndarray) -> np.ndarray:
    """The point of each box (R, 4) [x0, x1, y0, y1] nearest each position x (N, 2) -> (N, R, 2)
    (the position itself if it is inside)."""
    b = np.asarray(boxes, float)
    return np.stack([np.clip(x[:, None, 0], b[:, 0], b[:, 1]),
                     np.clip(x[:, None, 1], b[:, 2], b[:, 3])], axis=-1)
