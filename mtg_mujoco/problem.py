"""The coverage problem of a scenario, built once: domain grid, bases, true field, methods, starts.

Simulation, outputs, rendering, studies and benchmarks all take a `Problem`, so each of these
is constructed in exactly one place.
"""

from __future__ import annotations

from dataclasses import dataclass, field
from functools import cached_property

import numpy as np

from .core.basis import CosineBasis, Grid, RBFBasis
from .core.field import PhiField
from .core.methods import Context, Method
from .core.metrics import nrmse
from .registry import METHODS
from .scenario import Scenario, build_field
from .starts import initial_positions


@dataclass(frozen=True)
class Problem:
    """Everything about a scenario that does not change during a run."""

    scenario: Scenario
    grid: Grid = field(init=False)
    basis: CosineBasis = field(init=False)
    rbf: RBFBasis = field(init=False)
    truth: PhiField = field(init=False)

    def __post_init__(self):
        s = self.scenario
        grid = Grid(*s.domain.size, s.domain.grid)
        put = object.__setattr__  # frozen: set once here
        put(self, "grid", grid)
        put(self, "basis", CosineBasis(grid, s.ergodic.n_coeffs))
        put(self, "rbf", RBFBasis(grid, s.model.n_basis, s.model.width))
        put(self, "truth", build_field(s))

    def method(self, name: str, on: tuple[Grid, RBFBasis] | None = None) -> Method:
        """A new instance of the registered method `name` (its state is one run's), on the
        problem's grid (or on another grid with its RBFs, e.g. `texels`), built from plain
        parameters and its own section of the scenario."""
        s = self.scenario
        grid, rbf = on or (self.grid, self.rbf)
        ctx = Context(grid, rbf, s.team.n_robots, s.team.u_max, s.rates.control_dt,
                      1.0 / s.rates.sample_rate, s.target.floor, s.model.tau_forget, s.pooled)
        cls = METHODS.get(name)
        if getattr(cls, "Config", None) is None:
            return cls(ctx, None)
        return cls(ctx, getattr(s, getattr(cls, "section", None) or name))

    def phi(self, t: float) -> np.ndarray:
        """The true phi on the grid at time t -> (G, G)."""
        return self.phi0 if not self.truth.moving else self.truth.on_grid(self.grid, t)

    @cached_property
    def phi0(self) -> np.ndarray:
        return self.truth.on_grid(self.grid, 0.0)

    @cached_property
    def phi_max(self) -> float:
        """Peak of phi at t = 0: the scale of every heat-map."""
        return float(self.phi0.max())

    def oracle(self, phi: np.ndarray) -> float:
        """NRMSE of the best fit of phi in the RBF span: what no controller can beat."""
        return float(nrmse(self.rbf.evaluate(self.rbf.best_fit(phi)), phi))

    def texels(self, n: int) -> tuple[Grid, RBFBasis]:
        """An n x n grid over A with the model's RBFs on it (heat-maps of videos)."""
        s = self.scenario
        grid = Grid(*s.domain.size, n)
        return grid, RBFBasis(grid, s.model.n_basis, s.model.width)

    def initial_positions(self, seed: int | None = None) -> np.ndarray:
        return initial_positions(self.scenario, seed)
