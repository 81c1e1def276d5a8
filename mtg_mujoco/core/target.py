"""The target density mu = phi_hat / int phi_hat, floored to stay positive."""

from __future__ import annotations

import numpy as np

from .basis import Grid


def target_density(phi_hat: np.ndarray, grid: Grid, floor: float) -> np.ndarray:
    """eq. (target_distribution_def) on the grid, (..., G, G) -> (..., G, G), each integrating to 1.

    mu = max(phi_hat, floor * max phi_hat) / integral; uniform where max phi_hat <= 0. The paper is
    silent on positivity: `floor` (eps) keeps some exploration everywhere.
    """
    peak = phi_hat.max(axis=(-2, -1), keepdims=True)
    positive = peak > 0
    mu = np.where(positive, np.maximum(phi_hat, floor * peak), 1.0)
    return mu / (mu.sum(axis=(-2, -1), keepdims=True) * grid.dA)


def uniform_density(grid: Grid) -> np.ndarray:
    """mu = 1 / |A| on the grid -> (G, G)."""
    return np.full((grid.G, grid.G), 1.0 / (grid.Lx * grid.Ly))
