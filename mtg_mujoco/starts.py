"""Where the robots start: explicit positions, or seeded uniform ones in A away from SMC's
invariant sets and from each other (the Problem draws them once at validation too, so that
starts that cannot be placed are refused before anything runs)."""

from __future__ import annotations

import numpy as np

from .core.domain import Domain
from .schema import Team

ROOM = 1.25  # seeded starts keep this many robot radii from any wall


def spacing(radius: float, distance: float | None) -> float:
    """How far apart seeded starts are: 2.5 robot radii, or where a safety filter's barriers
    hold (`distance`: its closest allowed distance, None without a filter)."""
    out = 2.5 * radius
    if distance is not None:
        out = max(out, 1.05 * distance)
    return out


def initial_positions(team: Team, size: tuple[float, float], region: Domain | None,
                      radius: float, apart: float, seed: int) -> np.ndarray:
    """The team's starts (N, 2): `team.initial_positions`, or seeded uniform ones in A.

    The symmetry lines (mid-lines and diagonals) are invariant sets of SMC on a square
    (Lee & Martinez 2025); starts keep `team.clearance * L` from them and `apart` from each
    other. On a domain with walls (`region`: the free space the team covers) they are drawn in
    it, ROOM radii from any wall. Raises RuntimeError if they cannot be placed.
    """
    if team.initial_positions is not None:
        return np.array(team.initial_positions, dtype=float)
    Lx, Ly = size
    room = ROOM * radius  # a disc clear of the walls, with a margin
    rng = np.random.default_rng([seed, 0])
    gap = team.clearance * min(Lx, Ly)
    x = np.empty((team.n_robots, 2))
    for i in range(team.n_robots):
        for _ in range(10_000):
            p = rng.uniform([0.0, 0.0], [Lx, Ly])
            u, v = p[0] / Lx, p[1] / Ly  # unit-square coordinates
            lines = np.array([u - 0.5, v - 0.5, (u - v) / np.sqrt(2), (u + v - 1) / np.sqrt(2)])
            if region is not None:
                c = region.cells(p[None])[0]
                if region.distance[c[0], c[1]] < room:
                    continue
            if np.all(np.abs(lines) * min(Lx, Ly) >= gap) and (
                    i == 0 or np.min(np.linalg.norm(x[:i] - p, axis=1)) >= apart):
                x[i] = p
                break
        else:
            raise RuntimeError("could not place the robots; lower team.clearance")
    return x
