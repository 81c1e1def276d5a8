"""The simulation loop: the whole feedback cycle of the paper's Fig. 2 at three rates.

    physics (h)       robots track the held command (MuJoCo servos or ideal integrators)
    control (dt)      C_k from the actual positions -> the method's u (SMC: -u_max B_i / |B_i|)
    sampling (1/f_s)  measure phi(x_i) -> Gamma, lambda -> a_hat -> mu -> mu_k

The recorder watches (it alone sees the truth, for the metrics); nothing flows back upstream.
"""

from __future__ import annotations

import time
from collections.abc import Callable
from dataclasses import dataclass, field

import numpy as np
from threadpoolctl import threadpool_limits

from .core import metrics
from .core.comm import Network
from .core.ergodic import SMC
from .core.model import EnvModel
from .core.safety import CBF, pair_distances
from .problem import Problem
from .registry import METHODS
from .robots import make_team
from .scenario import Scenario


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
        """Final values, means over [0.1 T, 0.9 T] and the tracking statistics."""
        w = metrics.window(self.t_s, self.scenario.duration)
        out: dict = {"final": {}, "window_mean": {}}
        for key, v in self.metrics.items():
            out["final"][key] = float(v[-1])
            out["window_mean"][key] = float(np.nanmean(v[w])) if w.any() else None
        out["tracking"] = dict(self.tracking)
        out["warnings"] = list(self.warnings)
        out["wall_time_s"] = self.wall_time
        return out


class Recorder:
    """Keeps the trajectories and computes the metrics at every sample instant."""

    def __init__(self, p: Problem, M: int):
        s = p.scenario
        self.p = p
        N, n, n_s = s.team.n_robots, s.n_ticks, s.n_ticks // s.ticks_per_sample + 1
        self.positions = np.zeros((n + 1, N, 2))
        self.velocities = np.zeros((n + 1, N, 2))
        self.commands = np.zeros((n, N, 2))
        self.t_s = np.zeros(n_s)
        self.samples = np.zeros((n_s, N, 2))
        self.values = np.zeros((n_s, N))
        self.a_hat = np.zeros((n_s, M, p.rbf.m))
        self.metrics = {k: np.full(n_s, np.nan) for k in metrics.COLUMNS}
        self._hits = 0
        self._err_sq = 0.0
        self._static_oracle = None if p.truth.moving else p.oracle(p.phi0)

    def tick(self, j: int, x: np.ndarray, v: np.ndarray, u: np.ndarray | None) -> None:
        self.positions[j], self.velocities[j] = x, v
        if u is not None:
            self.commands[j] = u

    def sample(self, k: int, t: float, x: np.ndarray, values: np.ndarray, a_hat: np.ndarray,
               phi_hat: np.ndarray, smc: SMC, mu_k: np.ndarray, err_sq: float) -> None:
        p = self.p
        self.t_s[k], self.samples[k], self.values[k], self.a_hat[k] = t, x, values, a_hat
        phi = p.phi(t)
        row = self.metrics
        row["nrmse"][k] = np.mean(metrics.nrmse(phi_hat, phi))
        row["nrmse_hi"][k] = np.mean(metrics.nrmse(phi_hat, phi, phi >= 0.1 * phi.max()))
        row["oracle"][k] = self._static_oracle if self._static_oracle is not None else \
            p.oracle(phi)
        if smc.t > 0:
            row["erg_target"][k] = np.mean(smc.metric(mu_k))
            row["erg_true"][k] = smc.metric(p.basis.project(phi / p.grid.integrate(phi)))
        # Sampling efficiency: share of all samples so far taken where phi >= 0.5 max phi.
        self._hits += np.count_nonzero(p.truth(x, t) >= 0.5 * phi.max())
        row["efficiency"][k] = self._hits / ((k + 1) * len(x))
        if k > 0:
            span = t - self.t_s[k - 1]
            row["tracking_rms"][k] = np.sqrt((err_sq - self._err_sq) / (len(x) * span))
        else:
            row["tracking_rms"][k] = 0.0
        self._err_sq = err_sq


def simulate(s: Scenario | Problem, method: str, progress: Callable[[float], None] | None = None,
             record_steps: bool = False) -> Result:
    """Run one method of a scenario from the seeded initial positions; no files are written.

    `record_steps` keeps every robot's velocity at every physics step (for velocity traces).
    BLAS runs on one thread here: the loop's matrices are small, and threads only contend.
    A floating-point overflow, division by zero or invalid operation is an error here (a run
    never ends with NaN); underflow to zero is the Gaussians' normal tails.
    """
    p = s if isinstance(s, Problem) else Problem(s)
    if method not in METHODS:
        raise ValueError(f"unknown method {method!r}; expected {METHODS.choices()}")
    wall = time.perf_counter()
    with threadpool_limits(limits=1, user_api="blas"), \
            np.errstate(over="raise", divide="raise", invalid="raise", under="ignore"):
        result = _loop(p, method, progress, record_steps)
    result.wall_time = time.perf_counter() - wall
    return result


def _loop(p: Problem, method: str, progress, record_steps: bool) -> Result:
    s = p.scenario
    N, dt, dts = s.team.n_robots, s.rates.control_dt, 1.0 / s.rates.sample_rate
    rule = p.method(method)
    model = make_model(p)
    exchanged = s.team.comm.coverage == "exchanged"
    smc = SMC(p.basis, N, s.team.u_max, s.ergodic.s_k, s.ergodic.boundary, own=exchanged)
    team = make_team(s, record_steps)
    safe = CBF(N, s.team.u_max, s.safe_distance, s.safety.gamma, s.domain.size,
               s.safety.walls) if s.safety.kind == "cbf" else None
    rec = Recorder(p, model.M_max)
    noise = np.random.default_rng([s.seed, 1])
    # a_hat(0) = 0: every method starts from its target for a model that knows nothing.
    mu = rule.density(model.phi_hat())
    mu_k = p.basis.project(mu)
    team.reset(p.initial_positions())
    n, every = s.n_ticks, s.ticks_per_sample
    for j in range(n + 1):
        t = j * dt
        x = team.positions.copy()
        smc.accumulate(x, t, mu_k)
        if j % every == 0:  # sampling instant: measure, adapt, retarget
            k = j // every
            if k > 0:
                model.adapt(dts)  # a_hat over (t - dts, t] with Gamma, lambda held
            phi_i = p.truth(x, t)
            if s.field.noise_std > 0:
                phi_i = phi_i + noise.normal(0.0, s.field.noise_std, N)
            model.measure(x, phi_i, smc.own) if exchanged else model.measure(x, phi_i)
            rule.measure(x)
            phi_hat = model.phi_hat()
            if rule.adaptive:
                mu = rule.density(phi_hat)
                mu_k = p.basis.project(mu)
            rec.sample(k, t, x, phi_i, model.a_hat, phi_hat, smc, mu_k, team.totals.err_sq)
            if progress is not None:
                progress(j / n)
        if j == n:
            rec.tick(j, x, team.velocities, None)
            break
        if exchanged:  # what each robot believes the team has covered
            smc.estimates = smc.own + model.others
        u = rule.command(x, mu, mu_k, smc, model.owner)
        if safe is not None:
            u = safe.filter(x, u)
        rec.tick(j, x, team.velocities, u)
        team.step(u)
    return _result(p, method, rec, team, safe, model)


def make_model(p: Problem) -> EnvModel | Network:
    """The team's environment model: pooled or per robot, or each robot's own over a network."""
    s = p.scenario
    N, dts, c = s.team.n_robots, 1.0 / s.rates.sample_rate, s.team.comm
    common = dict(alpha=s.model.alpha, tau_forget=s.model.tau_forget, dts=dts,
                  integrator=s.model.integrator)
    if c.kind is None:
        return EnvModel(p.rbf, N, sharing=s.model.sharing, **common)
    period = 1 if c.period is None else round(c.period / dts)
    return Network(p.rbf, N, kind=c.kind, radius=c.radius, period=period,
                   delay=round(c.delay / dts), drop=c.drop, seed=s.seed, complete=s.pooled,
                   coverage=s.ergodic.n_coeffs if c.coverage == "exchanged" else 0,
                   zeta=c.zeta, **common)


def _result(p: Problem, method: str, rec: Recorder, team, safe: CBF | None,
            model: EnvModel | Network) -> Result:
    s = p.scenario
    dt = s.rates.control_dt
    result = Result(method, s, np.arange(s.n_ticks + 1) * dt, rec.positions, rec.velocities,
                    rec.commands, rec.t_s, rec.samples, rec.values, rec.a_hat, rec.metrics,
                    warnings=team.warnings())
    result.tracking = metrics.tracking(rec.positions, rec.velocities, rec.commands, dt,
                                       s.team.u_max, team.totals)
    if s.team.n_robots > 1:  # the closest approach, at the control ticks
        closest = pair_distances(rec.positions)
        result.tracking["min_distance"] = float(closest.min())
        result.tracking["below_time"] = float(np.count_nonzero(closest < s.safe_distance) * dt)
    if safe is not None:
        result.tracking.update(safe.stats.summary())
    if isinstance(model, Network):
        result.tracking.update(comm_messages=float(model.messages), comm_lost=float(model.lost))
    if team.steps is not None:
        result.step_velocities = np.concatenate(team.steps)
    return result
