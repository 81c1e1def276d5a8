"""The lawnmower survey on a free space with walls: lanes in the cells of a boustrophedon
decomposition, joined into one tour by shortest free paths, and the tour split among the robots.

Lanes run along y, `spacing` apart in x. Each lane's line crosses the free space in one or more
runs (one per cell of the boustrophedon decomposition that the line passes through: where walls
split a column, the cells split too); each run, less a margin at both ends, is a lane. Lanes
are ordered greedily, each next the one whose nearer end is the closest along free paths, and
joined by those shortest paths (through the cells at least a robot radius from the walls), so
the tour never crosses a wall. The tour is cut into N pieces of equal length; each robot sweeps
its piece back and forth, as on the rectangle each sweeps its strip.
"""

from __future__ import annotations

import numpy as np
from scipy.sparse.csgraph import dijkstra

from .domain import Domain


def lanes(route: Domain, spacing: float, margin: float) -> list[np.ndarray]:
    """The lanes (2, 2) [[x, y_from], [x, y_to]] of the free space `route`, lanes `spacing`
    apart in x, runs shorter than 2 margins skipped."""
    g = route.grid
    n = max(1, int(np.ceil(g.Lx / spacing - 1e-9)))
    out = []
    for x in (np.arange(n) + 0.5) * g.Lx / n:
        ix = min(int(x / route.h[0]), g.G - 1)
        col = np.concatenate([[False], route.free[ix], [False]])
        starts = np.flatnonzero(~col[:-1] & col[1:])  # first free cell of each run
        ends = np.flatnonzero(col[:-1] & ~col[1:])  # one past its last
        for a, b in zip(starts, ends, strict=True):
            y0, y1 = a * route.h[1] + margin, b * route.h[1] - margin
            if y1 > y0:
                out.append(np.array([[x, y0], [x, y1]]))
    return out


def path(route: Domain, a: np.ndarray, b: np.ndarray) -> np.ndarray:
    """Cell centres (K, 2) along the shortest free path from the cell of point a to that of b
    (a's and b's own cells included; just [a, b] if no free path joins them)."""
    G = route.grid.G
    ca, cb = (route.nearest[:, c[0], c[1]] for c in route.cells(np.array([a, b])))
    src, dst = ca[0] * G + ca[1], cb[0] * G + cb[1]
    dist, pred = dijkstra(route.graph, indices=src, return_predecessors=True)
    if not np.isfinite(dist[dst]):
        return np.array([a, b])
    nodes = [dst]
    while nodes[-1] != src:
        nodes.append(pred[nodes[-1]])
    idx = np.array(nodes[::-1])
    return np.stack([route.grid.xs[idx // G], route.grid.ys[idx % G]], axis=1)


def tour(route: Domain, lanes_: list[np.ndarray]) -> np.ndarray:
    """All lanes as one polyline (P, 2): from the first lane on, each next lane the nearest by
    free path from the last one's end (entered at its nearer end), joined by that path."""
    G = route.grid.G
    left = list(range(1, len(lanes_)))
    points = [lanes_[0][0], lanes_[0][1]]
    while left:
        c = route.nearest[:, *route.cells(points[-1][None])[0]]
        dist = dijkstra(route.graph, indices=c[0] * G + c[1])
        ends = [(dist[_node(route, lanes_[k][e])], k, e) for k in left for e in (0, 1)]
        _, k, e = min(ends)
        lane = lanes_[k] if e == 0 else lanes_[k][::-1]
        points += list(path(route, points[-1], lane[0])[1:-1]) + [lane[0], lane[1]]
        left.remove(k)
    return np.array(points)


def _node(route: Domain, p: np.ndarray) -> int:
    c = route.nearest[:, *route.cells(p[None])[0]]
    return int(c[0] * route.grid.G + c[1])


def split(points: np.ndarray, n: int) -> list[np.ndarray]:
    """The polyline cut into n pieces of equal length (each a polyline of >= 2 points)."""
    seg = np.linalg.norm(np.diff(points, axis=0), axis=1)
    s = np.concatenate([[0.0], np.cumsum(seg)])
    cuts = np.linspace(0.0, s[-1], n + 1)
    out = []
    for a, b in zip(cuts[:-1], cuts[1:], strict=True):
        inside = (s > a) & (s < b)
        ends = [np.array([np.interp(v, s, points[:, 0]), np.interp(v, s, points[:, 1])])
                for v in (a, b)]
        out.append(np.array([ends[0], *points[inside], ends[1]]))
    return out
