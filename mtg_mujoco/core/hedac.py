"""HEDAC: coverage by a heat-equation potential (Ivic, Crnkovic and Mezic 2017; with obstacles,
Ivic et al. 2019). Its potential respects walls by construction.

The coverage still owed is a heat source s = max(mu - c, 0)^2, with c(x, t) = (1 / (N t)) sum_i
int_0^t K(x - x_i) dtau the team's time-averaged coverage through a kernel K of width sigma (a
density, as mu): a Gaussian on an empty rectangle, and where there are walls the free space's
own heat kernel, so that no coverage is counted behind a wall. The potential u is the
stationary temperature of a plate that conducts and cools: -ell^2 Lap u + u = s on the free
space, Neumann (insulated) at walls, with ell = sqrt(alpha / beta) how far an uncovered
region's heat reaches. Each robot climbs it: u_i = u_max grad u(x_i) / |grad u(x_i)|. On the
grid -Lap is the free cells' graph Laplacian (no edge into a wall: no heat flows through one),
factorised once; u is solved again at every sample instant, and read between cell centres by
the domain's wall-respecting interpolant.
Robots that climb one potential climb it together (on the packaged domains two of four were
within 1 m of each other at 93-96% of the ticks), so by default (`hedac.apart`) each robot has
its own: its source leaves out a bump of height max mu around each other robot.
"""

from __future__ import annotations

from dataclasses import dataclass
from typing import Literal

import numpy as np
from scipy.sparse import identity
from scipy.sparse.linalg import splu

from ..config import between, option
from .domain import Domain
from .ergodic import SMC
from .laplacian import laplacian
from .methods import Base, Context
from .target import target_density, uniform_density


class Hedac(Base):
    """u_i = u_max grad u / |grad u| up the potential of the coverage still owed (see above);
    the target is the `adaptive` one (the model's, floored) or uniform (`hedac.target`)."""

    section = "hedac"

    @dataclass(frozen=True)
    class Config:
        length: float = option(2.0, between(0.05, 1e3, "a number of metres"), "ell = sqrt("
                               "alpha / beta): how far the heat of uncovered ground reaches [m]")
        sigma: float = option(1.0, between(0.01, 1e3, "a number of metres"),
                              "width of the coverage kernel K [m]")
        target: Literal["model", "uniform"] = option(
            "model", None, "what is owed: the model's target (as adaptive) | uniform")
        apart: bool = option(True, None, "a potential per robot, whose source leaves out a "
                             "bump of max mu around each other robot (false: one for the "
                             "team, which the robots climb together)")

    def __init__(self, ctx: Context, cfg: Config):
        grid = ctx.grid
        free = np.ones((grid.G, grid.G), bool) if ctx.free is None else ctx.free
        self.grid, self.free, self.floor = grid, ctx.free, ctx.floor
        self.adaptive = cfg.target == "model"
        self.mu = None if self.adaptive else uniform_density(grid, ctx.free)
        self.u_max, self.dt, self.N = ctx.u_max, ctx.dt, ctx.n_robots
        self.every = max(1, round(ctx.dts / ctx.dt))  # ticks between solves: one per sample
        self.domain = Domain(grid, free)
        L, self.cells = laplacian(self.domain)
        eye = identity(L.shape[0])
        self.lu = splu((eye + cfg.length**2 * L).tocsc())
        self.sigma, self.apart = cfg.sigma, cfg.apart
        self.walls = not free.all()
        # sum_i int K(x - x_i) dtau on the grid: the Gaussian's, kept on an empty rectangle only
        self.coverage = None if self.walls else np.zeros((grid.G, grid.G))
        if self.walls:  # K spreads through the free space only (see covered)
            self.spread = splu((eye + 0.25 * cfg.sigma**2 * L).tocsc())
            self.index = np.full((grid.G, grid.G), -1)
            self.index[self.cells[:, 0], self.cells[:, 1]] = np.arange(len(self.cells))
            self.time = np.zeros(len(self.cells))  # robot-seconds spent in each free cell
        self.t, self.ticks = 0.0, 0
        self.table = None
        self.u = np.zeros((1, grid.G, grid.G))  # the potentials, one per robot if apart

    def density(self, phi_hat: np.ndarray) -> np.ndarray:
        if self.mu is not None:
            return np.broadcast_to(self.mu, phi_hat.shape)
        return target_density(phi_hat, self.grid, self.floor, self.free)

    def _kernel(self, x: np.ndarray) -> np.ndarray:
        """sum_i K(c - x_i) on the grid (G, G), K a unit-mass Gaussian (separable)."""
        g = self.grid
        kx = np.exp(-0.5 * ((g.xs[None] - x[:, :1]) / self.sigma) ** 2)
        ky = np.exp(-0.5 * ((g.ys[None] - x[:, 1:]) / self.sigma) ** 2)
        return kx.T @ ky / (2 * np.pi * self.sigma**2)

    def potential(self, source: np.ndarray) -> np.ndarray:
        """u solving -ell^2 Lap u + u = source on the free cells (0 on walls), (G, G), or one
        u per source of a stack (K, G, G), from the one factorisation."""
        u = np.zeros_like(source)
        c = self.cells
        rhs = source[..., c[:, 0], c[:, 1]]  # (cells,) or (K, cells)
        u[..., c[:, 0], c[:, 1]] = self.lu.solve(rhs.T).T if rhs.ndim > 1 else \
            self.lu.solve(rhs)
        return u

    def covered(self) -> np.ndarray | float:
        """c on the grid (G, G): the team's time-averaged coverage density. Where there are
        walls, K is the free space's own: the robots' time in each free cell, spread by two
        implicit steps of the heat equation for sigma^2 / 2 (a Gaussian of width sigma on open
        ground, in variance and mass; none of it crosses a wall), where a Euclidean K would
        count the cells behind a thin wall as seen."""
        if self.t == 0:
            return 0.0
        if not self.walls:
            return self.coverage / (self.N * self.t)
        c = np.zeros((self.grid.G, self.grid.G))
        cell = self.grid.Lx / self.grid.G * (self.grid.Ly / self.grid.G)
        c[self.cells[:, 0], self.cells[:, 1]] = self.spread.solve(self.spread.solve(self.time))
        return c / (self.N * self.t * cell)

    def source(self, mu: np.ndarray) -> np.ndarray:
        """s = max(mu - c, 0)^2 on the grid: the coverage still owed, squared."""
        return np.maximum(mu - self.covered(), 0.0) ** 2 * self.domain.free

    def sources(self, mu: np.ndarray, x: np.ndarray) -> np.ndarray:
        """Each robot's source (N, G, G): what is owed, less a bump of height max mu (width
        sigma) around each other robot, squared, so that robots part instead of climbing one
        potential together."""
        owed = mu - self.covered()
        bumps = self._bumps(x) * float(mu.max())  # (N, G, G), one per robot
        others = bumps.sum(axis=0) - bumps
        return np.maximum(owed - others, 0.0) ** 2 * self.domain.free

    def _bumps(self, x: np.ndarray) -> np.ndarray:
        """exp(-|c - x_i|^2 / (2 sigma^2)) on the grid, per robot (N, G, G)."""
        g = self.grid
        kx = np.exp(-0.5 * ((g.xs[None] - x[:, :1]) / self.sigma) ** 2)
        ky = np.exp(-0.5 * ((g.ys[None] - x[:, 1:]) / self.sigma) ** 2)
        return kx[:, :, None] * ky[:, None, :]

    def command(self, x: np.ndarray, mu: np.ndarray, mu_k: np.ndarray, smc: SMC,
                owner: np.ndarray) -> np.ndarray:
        if self.ticks % self.every == 0:
            if self.apart:
                self.u = self.potential(self.sources(mu.mean(axis=0), x))
            else:
                self.u = self.potential(self.source(mu.mean(axis=0)))[None]
            self.table = self.domain.interpolant.table(self.u)
        g = self.domain.interpolant.gradients(self.table, x)  # (N, functions, 2)
        g = g[np.arange(len(x)), np.arange(len(x))] if self.apart else g[:, 0]  # each its own
        # this tick's coverage, as SMC's C_k: the positions the tick starts from
        if self.walls:  # in the nearest free cell (a MuJoCo disc may lean into a wall's cell)
            ix, iy = self.domain.nearest[:, *self.domain.cells(x).T]
            np.add.at(self.time, self.index[ix, iy], self.dt)
        else:
            self.coverage += self.dt * self._kernel(x)
        self.t += self.dt
        self.ticks += 1
        norm = np.sqrt((g * g).sum(axis=1, keepdims=True))
        return self.u_max * g / np.where(norm > 0, norm, np.inf)
