"""Coverage methods: what the team steers toward, given what the model believes.

A method is built as `Method(target_cfg, grid)` and registered by name in
`mtg_mujoco.registry.METHODS`. Its `density(phi_hat)` maps the model on the grid
(M, G, G) to the target density mu (M, G, G) that the ergodic controller covers; every method
shares the sampling, the model, the controller and the metrics, so runs compare one to one.
"""

from __future__ import annotations

from typing import TYPE_CHECKING, Protocol

import numpy as np

from .basis import Grid
from .target import target_density, uniform_density

if TYPE_CHECKING:
    from ..scenario import Target


class Method(Protocol):
    adaptive: bool  # does the target follow the model?

    def density(self, phi_hat: np.ndarray) -> np.ndarray: ...


class Adaptive:
    """The paper's method: mu = phi_hat / int phi_hat, floored (eq. target_distribution_def)."""

    adaptive = True

    def __init__(self, cfg: Target, grid: Grid):
        self.floor, self.grid = cfg.floor, grid

    def density(self, phi_hat: np.ndarray) -> np.ndarray:
        return target_density(phi_hat, self.grid, self.floor)


class Uniform:
    """The baseline: mu = 1 / |A| whatever the model says (the model is still fitted)."""

    adaptive = False

    def __init__(self, cfg: Target, grid: Grid):
        self.mu = uniform_density(grid)

    def density(self, phi_hat: np.ndarray) -> np.ndarray:
        return np.broadcast_to(self.mu, phi_hat.shape)
