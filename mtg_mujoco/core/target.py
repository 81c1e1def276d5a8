"""The target density mu = phi_hat / int phi_hat, floored to stay positive."""

from __future__ import annotations

import numpy as np

from .basis import Grid


def target_density(phi_hat: np.ndarray, grid: Grid, floor: float,
                   free: np.ndarray | None = None) -> np.ndarray:
    """eq. (target_distribution_def) on the grid, (..., G, G) -> (..., G, G), each integrating to 1.

    mu = max(phi_hat, floor * max phi_hat) / integral; uniform where max phi_hat <= 0. The paper is
    silent on positivity: `floor` (eps) keeps some exploration everywhere. `free` (G, G): the
    free space; mu is 0 elsewhere (None: all of A).
    """
    if free is not None:
        phi_hat = np.where(free, phi_hat, -np.inf)
    peak = phi_hat.max(axis=(-2, -1), keepdims=True)
    positive = peak > 0
    mu = np.where(positive, np.maximum(phi_hat, floor * peak), 1.0)
    if free is not None:
        mu = np.where(free, mu, 0.0)
    return mu / (mu.sum(axis=(-2, -1), keepdims=True) * grid.dA)


def uniform_density(grid: Grid, free: np.ndarray | None = None) -> np.ndarray:
    """mu = 1 / |free space| on it, 0 elsewhere -> (G, G)."""
    if free is None:
        return np.full((grid.G, grid.G), 1.0 / (grid.Lx * grid.Ly))
    return free / (free.sum() * grid.dA)
