"""The coverage problem of a scenario, built once: domain grid, bases, true field, methods, starts.

Simulation, outputs, rendering, studies and benchmarks all take a `Problem`, so each of these
is constructed in exactly one place.
"""

from __future__ import annotations

from dataclasses import dataclass, field
from functools import cached_property

import numpy as np

from .core.basis import CosineBasis, Grid, RBFBasis
from .core.domain import Domain
from .core.field import PhiField
from .core.laplacian import LaplacianBasis
from .core.methods import Context, Method
from .core.metrics import nrmse
from .domains import team_region
from .registry import METHODS
from .scenario import Scenario, build_field
from .starts import initial_positions


@dataclass(frozen=True)
class Problem:
    """Everything about a scenario that does not change during a run."""

    scenario: Scenario
    grid: Grid = field(init=False)
    domain: Domain = field(init=False)  # the free space the team covers
    left_out: float = field(init=False)  # free area [m^2] in pieces the team cannot reach
    basis: CosineBasis | LaplacianBasis = field(init=False)
    rbf: RBFBasis = field(init=False)
    truth: PhiField = field(init=False)

    def __post_init__(self):
        s = self.scenario
        grid = Grid(*s.domain.size, s.domain.grid)
        put = object.__setattr__  # frozen: set once here
        put(self, "grid", grid)
        region, left_out = team_region(s)
        put(self, "domain", region)
        put(self, "left_out", left_out)
        K = s.ergodic.n_coeffs
        put(self, "basis", CosineBasis(grid, K) if s.basis_kind == "cosine" else
            LaplacianBasis(region, K * K))
        put(self, "rbf", RBFBasis(grid, s.model.n_basis, s.model.width))
        put(self, "truth", build_field(s))

    @property
    def free(self) -> np.ndarray | None:
        """The free space the team covers on the grid (G, G), or None for all of A."""
        return None if self.domain.empty else self.domain.free

    def free_on(self, grid: Grid) -> np.ndarray | None:
        """`free` on another grid over A (nearest cell), or None for all of A."""
        if self.domain.empty:
            return None
        G = self.grid.G
        ix = np.minimum((grid.xs / self.grid.Lx * G).astype(int), G - 1)
        iy = np.minimum((grid.ys / self.grid.Ly * G).astype(int), G - 1)
        return self.domain.free[np.ix_(ix, iy)]

    def method(self, name: str, on: tuple[Grid, RBFBasis] | None = None,
               seed: int | None = None) -> Method:
        """A new instance of the registered method `name` (its state is one run's), on the
        problem's grid (or on another grid with its RBFs, e.g. `texels`), built from plain
        parameters and its own section of the scenario; `seed`: the run's (the scenario's if
        None)."""
        s = self.scenario
        grid, rbf = on or (self.grid, self.rbf)
        ctx = Context(grid, rbf, s.team.n_robots, s.team.u_max, s.rates.control_dt,
                      1.0 / s.rates.sample_rate, s.target.floor, s.model.tau_forget, s.pooled,
                      self.free_on(grid), s.dynamics.radius,
                      s.seed if seed is None else seed)
        cls = METHODS.get(name)
        if getattr(cls, "Config", None) is None:
            return cls(ctx, None)
        return cls(ctx, getattr(s, getattr(cls, "section", None) or name))

    def phi(self, t: float) -> np.ndarray:
        """The true phi on the grid at time t -> (G, G); 0 outside the free space (no robot
        measures there, and no metric counts it)."""
        if not self.truth.moving:
            return self.phi0
        return self._masked(self.truth.on_grid(self.grid, t))

    def _masked(self, phi: np.ndarray) -> np.ndarray:
        return phi if self.domain.empty else np.where(self.domain.free, phi, 0.0)

    @cached_property
    def phi0(self) -> np.ndarray:
        return self._masked(self.truth.on_grid(self.grid, 0.0))

    @cached_property
    def phi_max(self) -> float:
        """Peak of phi at t = 0: the scale of every heat-map."""
        return float(self.phi0.max())

    def oracle(self, phi: np.ndarray) -> float:
        """NRMSE of the best fit of phi (0 on walls) in the RBF span, over the free space: what
        no controller can beat."""
        return float(nrmse(self.rbf.evaluate(self.rbf.best_fit(phi)), phi, self.free))

    def texels(self, n: int) -> tuple[Grid, RBFBasis]:
        """An n x n grid over A with the model's RBFs on it (heat-maps of videos)."""
        s = self.scenario
        grid = Grid(*s.domain.size, n)
        return grid, RBFBasis(grid, s.model.n_basis, s.model.width)

    def initial_positions(self, seed: int | None = None) -> np.ndarray:
        return initial_positions(self.scenario, seed)
