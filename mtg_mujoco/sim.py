"""The simulation loop: the whole feedback cycle of the paper's Fig. 2 at three rates.

    physics (h)       robots track the held command (MuJoCo servos or ideal integrators)
    control (dt)      C_k from the actual positions -> u_i = -u_max B_i / |B_i|
    sampling (1/f_s)  measure phi(x_i) -> Gamma, lambda -> a_hat -> mu -> mu_k

The recorder watches (it alone sees the truth, for the metrics); nothing flows back upstream.
"""

from __future__ import annotations

import time
from collections.abc import Callable
from dataclasses import dataclass, field

import numpy as np

from . import metrics
from .basis import CosineBasis, Grid, RBFBasis
from .ergodic import SMC
from .field import Truth
from .model import EnvModel
from .robots import make_team
from .scenario import METHODS, Scenario
from .target import target_density, uniform_density


def initial_positions(s: Scenario) -> np.ndarray:
    """Seeded uniform starts in A, away from SMC's invariant sets and from each other (SPEC 1).

    The symmetry lines (mid-lines and diagonals) are invariant sets of SMC on a square
    (Lee & Martinez 2025); starts keep `team.clearance * L` from them.
    """
    if s.team.initial_positions is not None:
        return np.array(s.team.initial_positions, dtype=float)
    Lx, Ly = s.domain.size
    rng = np.random.default_rng([s.seed, 0])
    gap = s.team.clearance * min(Lx, Ly)
    spacing = 2.5 * s.dynamics.radius
    x = np.empty((s.team.n_robots, 2))
    for i in range(s.team.n_robots):
        for _ in range(10_000):
            p = rng.uniform([0.0, 0.0], [Lx, Ly])
            u, v = p[0] / Lx, p[1] / Ly  # unit-square coordinates
            lines = np.array([u - 0.5, v - 0.5, (u - v) / np.sqrt(2), (u + v - 1) / np.sqrt(2)])
            if np.all(np.abs(lines) * min(Lx, Ly) >= gap) and (
                i == 0 or np.min(np.linalg.norm(x[:i] - p, axis=1)) >= spacing):
                x[i] = p
                break
        else:
            raise RuntimeError("could not place the robots; lower team.clearance")
    return x


@dataclass
class Result:
    """What one method did: arrays at the control ticks and at the sample instants."""

    method: str
    scenario: Scenario
    t: np.ndarray  # (n + 1,) control tick times
    positions: np.ndarray  # (n + 1, N, 2) actual positions at the ticks
    velocities: np.ndarray  # (n + 1, N, 2) actual velocities at the ticks
    commands: np.ndarray  # (n, N, 2) u held over [t_j, t_j+1)
    t_s: np.ndarray  # (n_s,) sample instants
    samples: np.ndarray  # (n_s, N, 2) where each robot measured
    values: np.ndarray  # (n_s, N) what it measured
    a_hat: np.ndarray  # (n_s, M, m) model parameters in use at each sample instant
    metrics: dict[str, np.ndarray]  # each (n_s,), see metrics.COLUMNS
    tracking: dict[str, float] = field(default_factory=dict)
    warnings: list[str] = field(default_factory=list)
    wall_time: float = 0.0
    step_velocities: np.ndarray | None = None  # (n * substeps, N, 2) if asked for

    def summary(self) -> dict:
        """Final values, means over [0.1 T, 0.9 T] (SPEC 7) and the tracking statistics."""
        T = self.scenario.duration
        window = (self.t_s >= 0.1 * T) & (self.t_s <= 0.9 * T)
        out: dict = {"final": {}, "window_mean": {}}
        for key, v in self.metrics.items():
            out["final"][key] = float(v[-1])
            out["window_mean"][key] = float(np.nanmean(v[window])) if window.any() else None
        out["tracking"] = dict(self.tracking)
        out["warnings"] = list(self.warnings)
        out["wall_time_s"] = self.wall_time
        return out


class Recorder:
    """Keeps the trajectories and computes the metrics at every sample instant (SPEC 7)."""

    def __init__(self, s: Scenario, truth: Truth, grid: Grid, basis: CosineBasis, rbf: RBFBasis,
                 M: int):
        self.s, self.truth, self.grid, self.basis, self.rbf = s, truth, grid, basis, rbf
        N, n, n_s = s.team.n_robots, s.n_ticks, s.n_ticks // s.ticks_per_sample + 1
        self.positions = np.zeros((n + 1, N, 2))
        self.velocities = np.zeros((n + 1, N, 2))
        self.commands = np.zeros((n, N, 2))
        self.t_s = np.zeros(n_s)
        self.samples = np.zeros((n_s, N, 2))
        self.values = np.zeros((n_s, N))
        self.a_hat = np.zeros((n_s, M, rbf.m))
        self.metrics = {k: np.full(n_s, np.nan) for k in metrics.COLUMNS}
        self._hits = 0
        self._err_sq = 0.0
        self._static_phi = None if truth.moving else truth.on_grid(grid, 0.0)
        self._static_oracle = None if truth.moving else self._oracle(self._static_phi)

    def _oracle(self, phi: np.ndarray) -> float:
        """NRMSE of the best fit of phi in the RBF span."""
        return float(metrics.nrmse(self.rbf.evaluate(self.rbf.best_fit(phi)), phi))

    def tick(self, j: int, x: np.ndarray, v: np.ndarray, u: np.ndarray | None) -> None:
        self.positions[j], self.velocities[j] = x, v
        if u is not None:
            self.commands[j] = u

    def sample(self, k: int, t: float, x: np.ndarray, values: np.ndarray, a_hat: np.ndarray,
               phi_hat: np.ndarray, smc: SMC, mu_k: np.ndarray, err_sq: float) -> None:
        self.t_s[k], self.samples[k], self.values[k], self.a_hat[k] = t, x, values, a_hat
        phi = self._static_phi if self._static_phi is not None else self.truth.on_grid(self.grid, t)
        row = self.metrics
        row["nrmse"][k] = np.mean(metrics.nrmse(phi_hat, phi))
        row["nrmse_hi"][k] = np.mean(metrics.nrmse(phi_hat, phi, phi >= 0.1 * phi.max()))
        row["oracle"][k] = (self._static_oracle if self._static_oracle is not None
                            else self._oracle(phi))
        if smc.t > 0:
            row["erg_target"][k] = np.mean(smc.metric(mu_k))
            mu_true = self.basis.project(phi / self.grid.integrate(phi))
            row["erg_true"][k] = smc.metric(mu_true)
        # Sampling efficiency: share of all samples so far taken where phi >= 0.5 max phi.
        self._hits += np.count_nonzero(self.truth(x, t) >= 0.5 * phi.max())
        row["efficiency"][k] = self._hits / ((k + 1) * len(x))
        if k > 0:
            span = t - self.t_s[k - 1]
            row["tracking_rms"][k] = np.sqrt((err_sq - self._err_sq) / (len(x) * span))
        else:
            row["tracking_rms"][k] = 0.0
        self._err_sq = err_sq


def simulate(s: Scenario, method: str, progress: Callable[[float], None] | None = None,
             record_steps: bool = False) -> Result:
    """Run one method of a scenario from the seeded initial positions; no files are written.

    `record_steps` keeps every robot's velocity at every physics step (for velocity traces).
    """
    if method not in METHODS:
        raise ValueError(f"unknown method {method!r}; expected one of {METHODS}")
    wall = time.perf_counter()
    Lx, Ly = s.domain.size
    N, dt, dts = s.team.n_robots, s.rates.control_dt, 1.0 / s.rates.sample_rate
    grid = Grid(Lx, Ly, s.domain.grid)
    basis = CosineBasis(grid, s.ergodic.n_coeffs)
    rbf = RBFBasis(grid, s.model.n_basis, s.model.width)
    truth = Truth(s.field, s.duration)
    model = EnvModel(rbf, N, alpha=s.model.alpha, tau_forget=s.model.tau_forget, dts=dts,
                     sharing=s.model.sharing, integrator=s.model.integrator)
    smc = SMC(basis, N, s.team.u_max, s.ergodic.s_k, s.ergodic.boundary)
    team = make_team(s, record_steps)
    rec = Recorder(s, truth, grid, basis, rbf, model.M)
    noise = np.random.default_rng([s.seed, 1])

    uniform_k = basis.project(uniform_density(grid))[None]  # (1, K, K)
    mu_k = np.repeat(uniform_k, model.M, axis=0)  # a_hat(0) = 0 gives the uniform target
    team.reset(initial_positions(s))
    n, every = s.n_ticks, s.ticks_per_sample
    for j in range(n + 1):
        t = j * dt
        x = team.positions.copy()
        smc.accumulate(x, t, mu_k)
        if j % every == 0:  # sampling instant: measure, adapt, retarget
            k = j // every
            if k > 0:
                model.adapt(dts)  # a_hat over (t - dts, t] with Gamma, lambda held
            phi_i = truth(x, t)
            if s.field.noise_std > 0:
                phi_i = phi_i + noise.normal(0.0, s.field.noise_std, N)
            model.measure(x, phi_i)
            phi_hat = model.phi_hat()
            if method == "adaptive":
                mu_k = basis.project(target_density(phi_hat, grid, s.target.floor))
            rec.sample(k, t, x, phi_i, model.a_hat, phi_hat, smc, mu_k, team.err_sq)
            if progress is not None:
                progress(j / n)
        if j == n:
            rec.tick(j, x, team.velocities, None)
            break
        u = smc.command(x, mu_k, model.owner)
        rec.tick(j, x, team.velocities, u)
        team.step(u)

    result = Result(method, s, np.arange(n + 1) * dt, rec.positions, rec.velocities, rec.commands,
                    rec.t_s, rec.samples, rec.values, rec.a_hat, rec.metrics,
                    warnings=team.warnings())
    result.tracking = metrics.tracking(result, team)
    if team.steps is not None:
        result.step_velocities = np.concatenate(team.steps)
    result.wall_time = time.perf_counter() - wall
    return result
