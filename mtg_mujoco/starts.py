"""Where the robots start: explicit positions, or seeded uniform ones in A away from SMC's
invariant sets and from each other (decided at validation too, so that starts that cannot be
placed are refused before anything runs)."""

from __future__ import annotations

from typing import TYPE_CHECKING

import numpy as np

if TYPE_CHECKING:
    from .scenario import Scenario


def start_spacing(s: Scenario) -> float:
    """How far apart seeded starts are: 2.5 robot radii, or where the barriers hold."""
    spacing = 2.5 * s.dynamics.radius
    if s.filtered:
        spacing = max(spacing, 1.05 * s.safe_distance)
    return spacing


def initial_positions(s: Scenario, seed: int | None = None) -> np.ndarray:
    """Seeded uniform starts in A, away from SMC's invariant sets and from each other.

    The symmetry lines (mid-lines and diagonals) are invariant sets of SMC on a square
    (Lee & Martinez 2025); starts keep `team.clearance * L` from them. On a domain with walls
    they are drawn in the piece of free space the team covers, 1.25 radii from any wall.
    `seed`: the scenario's if None.
    """
    if s.team.initial_positions is not None:
        return np.array(s.team.initial_positions, dtype=float)
    from .domains import team_region

    Lx, Ly = s.domain.size
    region = team_region(s)[0] if s.walls else None
    room = 1.25 * s.dynamics.radius  # a disc clear of the walls, with a margin
    rng = np.random.default_rng([s.seed if seed is None else seed, 0])
    gap = s.team.clearance * min(Lx, Ly)
    spacing = start_spacing(s)
    x = np.empty((s.team.n_robots, 2))
    for i in range(s.team.n_robots):
        for _ in range(10_000):
            p = rng.uniform([0.0, 0.0], [Lx, Ly])
            u, v = p[0] / Lx, p[1] / Ly  # unit-square coordinates
            lines = np.array([u - 0.5, v - 0.5, (u - v) / np.sqrt(2), (u + v - 1) / np.sqrt(2)])
            if region is not None:
                c = region.cells(p[None])[0]
                if region.distance[c[0], c[1]] < room:
                    continue
            if np.all(np.abs(lines) * min(Lx, Ly) >= gap) and (
                    i == 0 or np.min(np.linalg.norm(x[:i] - p, axis=1)) >= spacing):
                x[i] = p
                break
        else:
            raise RuntimeError("could not place the robots; lower team.clearance")
    return x
