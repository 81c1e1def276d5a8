"""Coverage methods: how the team moves, given what the model believes.

A method is built once per run as `Method(ctx, cfg)` from plain parameters: `ctx` (a `Context`:
the grid, the RBFs, the team) and `cfg`, its own settings, an instance of its `Config` (a frozen
dataclass of `mtg_mujoco.config.option`s, whose keys the scenario takes under the method's
`section`), or None for a method without settings. It is registered by name in
`mtg_mujoco.registry.METHODS`. Every method shares the sampling, the model, the coverage record
C_k and the metrics, so runs compare one to one; a method says only

- `density(phi_hat)`: the density mu (M, G, G) it covers, from the model on the grid
  (M, G, G): the ergodic controller's target, and what videos show as the target floor;
- `measure(sample)`: a `core.sensor.Sample`, where the team just sampled (`x`), what it
  measured (`phi`), the RBF features there (`K`) and each sample's innovation (`r`: phi_i less
  the model's prediction there), for methods that keep their own information;
- `command(x, mu, mu_k, smc, owner)`: the velocities u (N, 2), |u_i| <= u_max.

`adaptive` says whether `density` follows the model (it is then re-evaluated at every sample).
"""

from __future__ import annotations

import math
from dataclasses import dataclass
from typing import Literal, Protocol

import numpy as np
from scipy.optimize import linear_sum_assignment

from ..config import TAU_FORGET, between, option, optional
from .basis import Grid, RBFBasis
from .domain import Domain
from .ergodic import SMC
from .model import fold, forgetting, owners, refutation
from .sensor import Sample
from .target import target_density, uniform_density


@dataclass(frozen=True)
class Context:
    """What every method may know of the problem and the team, as plain parameters."""

    grid: Grid  # where densities live
    rbf: RBFBasis  # the model's features on that grid
    n_robots: int
    u_max: float  # m/s
    dt: float  # control period [s]
    dts: float  # sample period [s]
    floor: float  # eps: targets are floored at eps max(phi_hat) (target.floor)
    tau_forget: float  # the model's forgetting time [s]
    pooled: bool  # one model for the team (else one per robot)
    free: np.ndarray | None = None  # (G, G) the free space the team covers (None: all of A)
    radius: float = 0.0  # of the disc about the point the method reads: the robots' radius
    #                      and, for a unicycle, its lead [m]
    seed: int = 0  # the run's seed, for a method that draws random numbers


def relative_uncertainty(K: np.ndarray, info: np.ndarray, delta: float) -> np.ndarray:
    """u(x) = K(x)^T (info / delta + I)^-1 K(x) / |K(x)|^2 at points with features K (P, m),
    for information info (M, m, m) -> (M, P): 1 where nothing informed x's features, falling
    toward 0 with the sampling time near x (delta halves it). `Gaps` computes the same on its
    grid in a separable form."""
    P = np.linalg.inv(info / delta + np.eye(info.shape[-1]))
    return np.einsum("pa,mab,pb->mp", K, P, K) / (K**2).sum(axis=1)


class Method(Protocol):
    adaptive: bool  # does the target follow the model?
    # Config: type | None, the class of its settings; section: str, their key in a scenario

    def density(self, phi_hat: np.ndarray) -> np.ndarray: ...
    def measure(self, sample: Sample) -> None: ...
    def command(self, x: np.ndarray, mu: np.ndarray, mu_k: np.ndarray, smc: SMC,
                owner: np.ndarray) -> np.ndarray: ...


class Base:
    """What most methods share: no settings and no information of their own to keep."""

    adaptive = True
    Config = None

    def measure(self, sample: Sample) -> None:
        pass


class Ergodic(Base):
    """A target density covered by the SMC feedback law u_i = -u_max B_i / |B_i|."""

    def command(self, x: np.ndarray, mu: np.ndarray, mu_k: np.ndarray, smc: SMC,
                owner: np.ndarray) -> np.ndarray:
        return smc.command(x, mu_k, owner)


class Adaptive(Ergodic):
    """The paper's method: mu = phi_hat / int phi_hat, floored (eq. target_distribution_def)."""

    def __init__(self, ctx: Context, cfg: None = None):
        self.floor, self.grid, self.free = ctx.floor, ctx.grid, ctx.free

    def density(self, phi_hat: np.ndarray) -> np.ndarray:
        return target_density(phi_hat, self.grid, self.floor, self.free)


class Uniform(Ergodic):
    """The baseline: mu = 1 / |A| whatever the model says (the model is still fitted)."""

    adaptive = False

    def __init__(self, ctx: Context, cfg: None = None):
        self.mu = uniform_density(ctx.grid, ctx.free)

    def density(self, phi_hat: np.ndarray) -> np.ndarray:
        return np.broadcast_to(self.mu, phi_hat.shape)


class Gaps(Ergodic):
    """Mind the gaps: mu proportional to phi_hat + beta max(phi_hat) u(x), floored as `adaptive`.

    u(x) = K(x)^T (I / delta + 1)^-1 K(x) / |K(x)|^2 in (0, 1] is the model's relative
    uncertainty at x: 1 where no sample has informed the features of x, falling towards 0 as
    samples near x add to the information I = sum w dts K(x_i) K(x_i)^T (the model's Gamma,
    with its own forgetting time `gaps.tau`, so that old certainty fades on moving fields).
    delta (`gaps.prior`, s) is the sampling time that halves it. beta = 0 is `adaptive`.

    Settings that make it another candidate for unseen fields:
    - `uncertainty: reduction`: u(x) is instead what a sample at x would take off the model's
      variance integrated over A, k^T P S P k / (1 + k^T P k) (P = (I / delta + 1)^-1, S = the
      mean of K K^T over the free space), relative to its value before any sample: sampling
      where it teaches the whole map most, not where the map is least known at one point.
    - `forget: residual`: certainty fades where a sample disagrees with the model: after the
      sample of robot i, I loses the share f_i = 1 - exp(-(r_i / (s max |phi_j|))^2) of its
      information along K(x_i) (directional forgetting, Kulhavy 1987), r_i the sample's
      innovation, s `gaps.scale` and max |phi_j| the largest sample yet; a moving field is
      re-explored where it moved.
    - `start: uniform`: the team covers mu = 1 / |A| until the features' variance left,
      sum_j w_j P_jj (w_j: feature j's share of K's mass on the free space), falls to
      `gaps.until`, then the target above: SMC's multiscale coverage spreads the first samples
      over all of A, before any belief is trusted.
    - `trust: informed`: phi_hat enters the target weighed by the share of A the samples
      have informed, 1 - mean u: at first the team covers the gaps alone (an unknown map is
      not trusted), and `gaps`' target as A becomes known.
    - `noise`: the SMC direction of each robot is perturbed, u = u_max (b + sigma xi) /
      |b + sigma xi| with b = -B / |B| and xi ~ N(0, I) drawn from the run's seed, which
      breaks the symmetry of a team that meets the same gradients.
    """

    @dataclass(frozen=True)
    class Config:
        beta: float = option(4.0, between(0, 1e3, "a number"), "weight of the model's relative "
                             "uncertainty in the target, a multiple of max phi_hat (0: adaptive)")
        prior: float = option(1.0, between(1e-6, 1e6, "a number of seconds"), "delta: the "
                              "sampling time near x that halves the uncertainty there [s]")
        tau: float | None = option(None, optional(TAU_FORGET), "forgetting time of the "
                                   "certainty [s] (null: model.tau_forget)")
        uncertainty: Literal["variance", "reduction"] = option(
            "variance", None, "u(x): variance (the model's relative variance at x) | "
            "reduction (the share of the variance over A a sample at x would remove)")
        forget: Literal["time", "residual"] = option(
            "time", None, "how certainty fades: time (with tau alone) | residual (also along "
            "the features of a sample that disagrees with the model)")
        scale: float = option(0.1, between(1e-6, 1e3, "a number"), "s: the innovation, as a "
                              "multiple of the largest |phi_i| sampled, that takes 1 - 1/e of "
                              "the certainty along a sample's features (forget: residual)",
                              needs={"forget": ("residual",)})
        noise: float = option(0.0, between(0, 1e3, "a number"), "sigma: the perturbation of "
                              "each robot's unit SMC direction (0: none)")
        start: Literal["gaps", "uniform"] = option(
            "gaps", None, "what the team covers first: gaps (its target from the start) | "
            "uniform (mu = 1 / |A| until the features' variance left falls to `until`)")
        until: float = option(0.3, between(0, 1, "a number"), "the features' variance left, "
                              "sum_j w_j P_jj in (0, 1], at which a uniform start hands over "
                              "to the gaps target", needs={"start": ("uniform",)})
        trust: Literal["always", "informed"] = option(
            "always", None, "the weight of phi_hat in the target: always 1 | informed: the "
            "share of A the samples have informed, 1 - mean u (the gaps alone at first)")

    def __init__(self, ctx: Context, cfg: Config):
        grid, rbf = ctx.grid, ctx.rbf
        self.grid, self.rbf, self.floor, self.free = grid, rbf, ctx.floor, ctx.free
        self.beta, self.delta, self.cfg = cfg.beta, cfg.prior, cfg
        tau = ctx.tau_forget if cfg.tau is None else cfg.tau
        self.dts = ctx.dts
        self.rho = forgetting(self.dts, tau)
        # Whose samples inform whose uncertainty: the team's when the model is pooled, else
        # each robot's own (over a disk graph that is conservative: heard samples not counted).
        M = 1 if ctx.pooled else ctx.n_robots
        self.owner = owners(ctx.n_robots, M)
        self.info = np.zeros((M, rbf.m, rbf.m))
        self.peak = 0.0  # the largest |phi_i| sampled: the innovations' scale
        self.rng = np.random.default_rng([ctx.seed, 7]) if cfg.noise > 0 else None
        self.started = cfg.start == "gaps"  # a uniform start hands over once A is informed
        self.mu_uniform = uniform_density(grid, ctx.free)
        # Per-axis feature products on the grid, (G, n_b * n_b): u factors into two products.
        gx, gy = rbf.axis_x(grid.xs), rbf.axis_y(grid.ys)
        self._Xx = (gx[:, :, None] * gx[:, None, :]).reshape(len(gx), -1)
        self._Yy = (gy[:, :, None] * gy[:, None, :]).reshape(len(gy), -1)
        self._norm = np.outer((gx**2).sum(1), (gy**2).sum(1))  # |K(x)|^2 on the grid
        self._unreached = not np.all(self._norm > 0)
        # each feature's share of K's mass on the free space: what "A informed" averages over
        mass = gx.T @ (np.ones(self._norm.shape) if ctx.free is None else ctx.free) @ gy
        self._mass = mass.ravel() / mass.sum()
        if cfg.uncertainty == "reduction":
            n = rbf.n_b
            w = np.ones((len(gx), len(gy))) if ctx.free is None else ctx.free.astype(float)
            # S = mean over the free cells of K K^T, from the same products: [a1 b1, a2 b2].
            S = (self._Xx.T @ w @ self._Yy) / w.sum()
            self.S = S.reshape(n, n, n, n).transpose(0, 2, 1, 3).reshape(n * n, n * n)
            self._r0 = self._quad(self.S[None])[0] / (1.0 + self._norm)  # before any sample

    def measure(self, sample: Sample) -> None:
        Kx = sample.K
        if self.cfg.forget == "residual":  # fade certainty along features the sample refutes
            self.peak = max(self.peak, float(np.abs(sample.phi).max()))
            fade = -np.expm1(-refutation(sample.r, self.cfg.scale, self.peak))
            for i, f in enumerate(fade):
                info = self.info[self.owner[i]]  # a view: changed in place
                v = info @ Kx[i]
                q = Kx[i] @ v
                if f > 0 and q > 0:
                    info -= (f / q) * np.outer(v, v)
        fold(self.info, Kx, self.rho, self.dts)  # the model's Gamma, own rho
        if not self.started:  # hand over once the features' variance left is `until`
            P = np.linalg.inv(self.info / self.delta + np.eye(self.rbf.m))
            left = np.einsum("mjj,j->m", P, self._mass)
            self.started = bool(left.max() <= self.cfg.until)

    def _quad(self, A: np.ndarray) -> np.ndarray:
        """k(x)^T A k(x) on the grid for stacked (M, m, m) matrices A -> (M, G, G)."""
        n = self.rbf.n_b
        # sum_{a, b} Kx_a1 Kx_b1 Ky_a2 Ky_b2 A[a1 a2, b1 b2]: regroup A as [a1 b1, a2 b2].
        Q = A.reshape(-1, n, n, n, n).transpose(0, 1, 3, 2, 4).reshape(-1, n * n, n * n)
        return self._Xx @ Q @ self._Yy.T

    def uncertainty(self) -> np.ndarray:
        """u on the grid -> (M, G, G)."""
        P = np.linalg.inv(self.info / self.delta + np.eye(self.rbf.m))  # (M, m, m)
        quad = self._quad(P)
        if self.cfg.uncertainty == "reduction":
            # Where no feature reaches x, nothing a sample there does is known: u = 1.
            gain = self._quad(P @ self.S @ P) / (1.0 + quad)
            return np.divide(gain, self._r0, out=np.ones_like(gain), where=self._r0 > 0)
        # Where no feature reaches x (|K(x)|^2 underflows to 0) nothing is known there: u = 1.
        if self._unreached:
            return np.divide(quad, self._norm, out=np.ones_like(quad), where=self._norm > 0)
        return quad / self._norm

    def _mean(self, u: np.ndarray) -> np.ndarray:
        """The mean of u over the free space, per model (M, 1, 1)."""
        if self.free is None:
            return u.mean(axis=(-2, -1), keepdims=True)
        return (u * self.free).sum(axis=(-2, -1), keepdims=True) / self.free.sum()

    def density(self, phi_hat: np.ndarray) -> np.ndarray:
        if not self.started:  # uniform until the team's samples have informed A
            return np.broadcast_to(self.mu_uniform, phi_hat.shape)
        if self.beta == 0:
            return target_density(phi_hat, self.grid, self.floor, self.free)
        on = phi_hat if self.free is None else np.where(self.free, phi_hat, 0.0)
        peak = np.maximum(on.max(axis=(-2, -1), keepdims=True), 0.0)
        u = self.uncertainty()
        if self.cfg.trust == "informed":  # phi_hat counts as much as A is known
            known = 1.0 - self._mean(u)
            return target_density(known * phi_hat + self.beta * peak * u, self.grid,
                                  self.floor, self.free)
        return target_density(phi_hat + self.beta * peak * u, self.grid, self.floor, self.free)

    def steer(self, x: np.ndarray, mu_k: np.ndarray, smc: SMC, owner: np.ndarray
              ) -> np.ndarray:
        """The SMC law, with each direction perturbed when `noise` > 0."""
        u = smc.command(x, mu_k, owner)
        if self.rng is None:
            return u
        speed = np.linalg.norm(u, axis=1, keepdims=True)
        b = u / np.where(speed > 0, speed, 1.0) + self.cfg.noise * self.rng.normal(
            size=u.shape)
        u = speed * b / np.maximum(np.linalg.norm(b, axis=1, keepdims=True), 1e-300)
        return smc.reflect(x, u)  # a perturbed direction obeys SMC's boundary rule too

    def command(self, x: np.ndarray, mu: np.ndarray, mu_k: np.ndarray, smc: SMC,
                owner: np.ndarray) -> np.ndarray:
        return self.steer(x, mu_k, smc, owner)


def lanes_per_strip(Lx: float, N: int, spacing: float) -> int:
    """Lanes at most `spacing` apart in each of N strips of A along x (a width that is a whole
    number of spacings to round-off takes that number)."""
    return max(1, math.ceil(Lx / N / spacing - 1e-9))


class Lawnmower(Base):
    """The survey baseline: the team splits A into N strips along x, and each robot sweeps
    boustrophedon lanes along y in its strip at u_max, back and forth for ever.

    Lanes are at most `lawnmower.spacing` apart (default: the RBF width sigma_b, so that every
    feature is sampled near its centre), evenly in each strip; each robot takes the strip whose
    first lane end is the cheapest in a minimum-total-distance assignment of robots to strips.
    With walls the lanes are those of the free space's cells, toured along free paths and the
    tour cut into N equal pieces (core/survey.py); a robot reaches its piece along a free path.
    """

    adaptive = False

    @dataclass(frozen=True)
    class Config:
        spacing: float | None = option(None, optional(between(1e-3, 1e4, "a number of metres")),
                                       "lane spacing [m] (null: the RBF width sigma_b)")

    def __init__(self, ctx: Context, cfg: Config):
        grid = ctx.grid
        self.mu = uniform_density(grid, ctx.free)
        self.u_max, self.dt, N = ctx.u_max, ctx.dt, ctx.n_robots
        d = cfg.spacing or ctx.rbf.sx
        Lx, Ly = grid.Lx, grid.Ly
        self.next = np.zeros(N, int)
        self.step = np.ones(N, int)  # +1 forward, -1 back along the route
        self.first = np.zeros(N, int)  # where a route's sweep begins (after its approach)
        self.route: list[np.ndarray] | None = None  # per robot, once assigned
        self.room: Domain | None = None  # where a disc fits, with walls
        if ctx.free is not None:
            from .survey import lanes, split, tour

            self.room = Domain(grid, ctx.free).eroded(ctx.radius)
            ways = lanes(self.room, d, max(ctx.radius, min(0.5 * d, 0.25 * Ly)))
            self.routes = split(tour(self.room, ways), N) if ways else [
                np.array([[Lx / 2, Ly / 2]] * 2)] * N
            return
        width = Lx / N
        n = lanes_per_strip(Lx, N, d)
        margin = min(0.5 * d, 0.25 * Ly)
        self.lanes = [x0 + (np.arange(n) + 0.5) * width / n for x0 in np.arange(N) * width]
        self.routes = []  # per strip: the lane ends in sweep order, (2 n, 2)
        for xs in self.lanes:
            ends = [(x, y) for k, x in enumerate(xs)
                    for y in ((margin, Ly - margin) if k % 2 == 0 else (Ly - margin, margin))]
            self.routes.append(np.array(ends))

    density = Uniform.density  # what it covers, for the metrics and the video

    def _assign(self, x: np.ndarray) -> None:
        starts = np.array([r[0] for r in self.routes])
        cost = np.linalg.norm(x[:, None] - starts[None], axis=-1)
        _, strip = linear_sum_assignment(cost)
        self.route = [self.routes[k] for k in strip]
        if self.room is not None:  # reach the piece along a free path first
            from .survey import path

            for i, r in enumerate(self.route):
                way = path(self.room, x[i], r[0])[1:-1]
                self.route[i] = np.concatenate([way, r]) if len(way) else r
                self.first[i] = len(way)

    def command(self, x: np.ndarray, mu: np.ndarray, mu_k: np.ndarray, smc: SMC,
                owner: np.ndarray) -> np.ndarray:
        if self.route is None:
            self._assign(x)
        reach = self.u_max * self.dt
        u = np.zeros_like(x)
        for i, route in enumerate(self.route):
            gap = route[self.next[i]] - x[i]
            if np.linalg.norm(gap) <= reach and len(route) > 1:  # at the lane end: turn
                k = self.next[i] + self.step[i]
                if k >= len(route) or (self.step[i] < 0 and k < self.first[i]):
                    self.step[i] *= -1
                    k = self.next[i] + self.step[i]
                self.next[i] = k
                gap = route[k] - x[i]
            dist = np.linalg.norm(gap)
            u[i] = gap * min(self.u_max / dist, 1.0 / self.dt) if dist > 0 else 0.0
        return u


class SweepGaps(Base):
    """A first survey, then the gaps: each robot sweeps its lawnmower route once (so that the
    model has seen all of A before any target is trusted), then covers the `gaps` target with
    the team's SMC, each robot from the moment it reaches the end of its own route. Its
    settings are `gaps`' (its section)."""

    section = "gaps"
    Config = Gaps.Config

    def __init__(self, ctx: Context, cfg: Gaps.Config):
        self.sweep = Lawnmower(ctx, Lawnmower.Config())
        self.gaps = Gaps(ctx, cfg)
        self.swept = np.zeros(ctx.n_robots, bool)  # who has finished its pass

    def measure(self, sample: Sample) -> None:
        self.gaps.measure(sample)

    def density(self, phi_hat: np.ndarray) -> np.ndarray:
        return self.gaps.density(phi_hat)

    def command(self, x: np.ndarray, mu: np.ndarray, mu_k: np.ndarray, smc: SMC,
                owner: np.ndarray) -> np.ndarray:
        u = self.sweep.command(x, mu, mu_k, smc, owner)
        self.swept |= self.sweep.step < 0  # turned back at its route's end
        if self.swept.any():
            u = np.where(self.swept[:, None], self.gaps.steer(x, mu_k, smc, owner), u)
        return u


class GeodesicCells:
    """Voronoi on a free space with walls: each free cell belongs to the robot nearest along
    free paths (Dijkstra from every robot); a robot's goal is its cell's mass centroid moved to
    the nearest cell of its own region CLEAR of the walls, reached along the shortest path that
    keeps a robot's radius from them: straight if that path is (within 1.5 cells) as long as the
    straight line, else the point of it `ahead` metres on. Recomputed every `every` ticks (one
    sample period)."""

    def __init__(self, domain: Domain, every: int, ahead: float, radius: float):
        self.domain, self.every, self.ahead = domain, max(1, every), ahead
        self.route = domain.eroded(radius)  # where a disc's centre fits
        X, Y = np.meshgrid(domain.grid.xs, domain.grid.ys, indexing="ij")
        self.centres = np.stack([X, Y], axis=-1)  # (G, G, 2)
        self.ticks, self.goal = 0, None

    def goals(self, x: np.ndarray, mu: np.ndarray, owner: np.ndarray) -> np.ndarray:
        if self.goal is None or self.ticks % self.every == 0:
            self.goal = self._goals(x, mu, owner)
        self.ticks += 1
        return self.goal

    @staticmethod
    def _home(domain: Domain, cells: np.ndarray) -> np.ndarray:
        """The free cell of `domain` nearest each of `cells` (N, 2)."""
        return np.moveaxis(domain.nearest[:, cells[:, 0], cells[:, 1]], 0, -1)

    def _goals(self, x: np.ndarray, mu: np.ndarray, owner: np.ndarray) -> np.ndarray:
        d, free = self.domain, self.domain.free
        home = self._home(d, d.cells(x))
        near = d.geodesic(home).argmin(axis=0)  # (G, G): whose region each cell is in
        w = mu[0] if len(mu) == 1 else mu[owner[near], *np.indices(near.shape)]
        w = np.where(free, w, 0.0)
        goal = x.copy()
        targets = np.zeros_like(home)
        for i in range(len(x)):
            mine = free & (near == i)
            mass = w[mine].sum()
            if mass <= 0:
                targets[i] = home[i]
                continue
            c = (w[mine, None] * self.centres[mine]).sum(axis=0) / mass
            clear = mine & (d.distance >= CLEAR)  # a goal a robot can sit at, off the walls
            pick = clear if clear.any() else mine
            cells = np.argwhere(pick)
            targets[i] = cells[np.argmin(((self.centres[pick] - c) ** 2).sum(axis=1))]
        targets = self._home(self.route, targets)
        start = self._home(self.route, home)
        paths = self.route.geodesic(targets)  # (N, G, G): distance to each robot's target
        free = self.route.free
        h = d.h.min()
        for i in range(len(x)):
            t = self.centres[tuple(targets[i])]
            here = paths[i][tuple(start[i])]
            if here - np.linalg.norm(t - x[i]) <= 1.5 * h or not np.isfinite(here):
                goal[i] = t if np.isfinite(here) else x[i]
                continue
            cell = start[i]
            for _ in range(max(1, int(self.ahead / h) + 1)):  # down the distance to the target
                nb = cell + STEPS
                ok = np.all((nb >= 0) & (nb < free.shape[0]), axis=1)
                nb = nb[ok]
                cell = nb[np.argmin(paths[i][nb[:, 0], nb[:, 1]])]
            goal[i] = self.centres[tuple(cell)]
        return goal


STEPS = np.array([[1, 0], [-1, 0], [0, 1], [0, -1], [1, 1], [1, -1], [-1, 1], [-1, -1]])
CLEAR = 0.5  # m: goals at least this far from walls where the region has such cells


class Voronoi(Base):
    """Adaptive Lloyd coverage (Cortes et al. 2004; Schwager, Rus and Slotine 2009): each robot
    moves toward the centroid of its Voronoi cell weighted by the model, u_i = k (c_i - x_i)
    saturated at u_max (k = `voronoi.gain`).

    The weight is the `adaptive` target mu (phi_hat_+ floored at eps max phi_hat), so that
    every cell has mass; cells are the grid's cells nearest to each robot.
    """

    adaptive = True

    @dataclass(frozen=True)
    class Config:
        gain: float = option(1.0, between(1e-3, 1e3, "a number"),
                             "k in u_i = k (c_i - x_i), saturated at u_max [1/s]")

    def __init__(self, ctx: Context, cfg: Config):
        grid = ctx.grid
        self.grid, self.floor, self.free = grid, ctx.floor, ctx.free
        self.u_max, self.gain = ctx.u_max, cfg.gain
        X, Y = np.meshgrid(grid.xs, grid.ys, indexing="ij")
        self.cells = np.stack([X.ravel(), Y.ravel()], axis=1)  # (G * G, 2), [ix, iy] order
        # with walls: cells by geodesic distance, goals along shortest free paths
        self.walls = None if ctx.free is None else GeodesicCells(
            Domain(grid, ctx.free), round(ctx.dts / ctx.dt), ctx.u_max * ctx.dts, ctx.radius)

    density = Adaptive.density  # the weight of the cells

    def centroids(self, x: np.ndarray, mu: np.ndarray, owner: np.ndarray) -> np.ndarray:
        """Mass centroids of the robots' Voronoi cells on the grid under mu[owner[i]] -> (N, 2)."""
        # argmin_i |c - x_i|^2 = argmin_i (|x_i|^2 - 2 c . x_i): one (G * G, N) product
        near = ((x * x).sum(1) - 2.0 * self.cells @ x.T).argmin(axis=1)
        flat = mu.reshape(len(mu), -1)
        w = flat[0] if len(flat) == 1 else flat[owner[near], np.arange(len(near))]
        mass = np.bincount(near, weights=w, minlength=len(x))
        c = np.stack([np.bincount(near, weights=w * self.cells[:, a], minlength=len(x))
                      for a in range(2)], axis=1)
        return np.where(mass[:, None] > 0, c / np.where(mass > 0, mass, 1.0)[:, None], x)

    def command(self, x: np.ndarray, mu: np.ndarray, mu_k: np.ndarray, smc: SMC,
                owner: np.ndarray) -> np.ndarray:
        goal = self.centroids(x, mu, owner) if self.walls is None else \
            self.walls.goals(x, mu, owner)
        u = self.gain * (goal - x)
        speed = np.linalg.norm(u, axis=1, keepdims=True)
        return u * np.minimum(1.0, self.u_max / np.where(speed > 0, speed, 1.0))
