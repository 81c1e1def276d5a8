"""One run as a steppable episode: the paper's Fig. 2 feedback cycle as `reset` and `step`.

    physics (h)       body: the robots track the held command (MuJoCo servos or x_dot = u)
    control (dt)      coverage C_k from the actual positions -> method's u -> safety filter
    sampling (1/f_s)  sensor: phi(x_i) + noise -> model: Gamma, lambda, a_hat -> method: mu, mu_k

An `Episode` is built once from a Problem and a method, and composed of stages, each with a small
protocol of its own, that are simply absent when a scenario does not use them:

    sensor    `Sensor`: measure(x, t) -> values (N,)
    model     EnvModel or Network: measure(x, values), adapt(dts), phi_hat(), a_hat, owner
    exchange  `Exchanged` (coverage over the network's messages) or None
    method    a registered Method: density(phi_hat), measure(x, phi, r),
              command(x, mu, mu_k, smc, owner)
    safety    CBF or None: filter(x, u) -> u
    body      a registered robot backend: reset(x0), step(u), positions, velocities, totals

Its state between ticks is public (`t`, `x`, `values`, `phi_hat`, `mu`, `mu_k`, the stages), so an
environment can observe it, and observers (`Observer`) are told of each reset, sample and tick;
`simulate()` is a loop over `step` with a Recorder among them.
"""

from __future__ import annotations

from collections.abc import Iterator
from contextlib import contextmanager
from typing import Protocol

import numpy as np
from threadpoolctl import ThreadpoolController

from .core.comm import Network
from .core.ergodic import SMC, Exchanged
from .core.model import EnvModel, innovations
from .problem import Problem, initial_positions
from .registry import FILTERS, METHODS
from .robots import make_team

SPEED_TOL = 1e-9  # |u_i| within u_max (1 + SPEED_TOL) is u_max to round-off: left as it is


_BLAS: list | None = None  # this process's BLAS libraries (threadpoolctl's controllers)
_depth = 0  # numerics() scopes open: an inner one changes nothing and costs nothing


@contextmanager
def numerics() -> Iterator[None]:
    """The arithmetic of a run, whoever drives it: BLAS on one thread (the loop's matrices are
    small, threads only contend, and a thread count changes round-off), and a floating-point
    overflow, division by zero or invalid operation an error (a run never ends with NaN);
    underflow to zero is the Gaussians' normal tails. Costs about 2 us where BLAS is on more
    threads (the count is set and restored directly), 1 us where it is on one already."""
    global _BLAS, _depth
    if _depth:
        yield
        return
    if _BLAS is None:  # inspecting the loaded libraries takes ms, once
        _BLAS = [c for c in ThreadpoolController().lib_controllers if c.user_api == "blas"]
    changed = [(c, n) for c in _BLAS if (n := c.num_threads) != 1]
    for c, _ in changed:
        c.set_num_threads(1)
    _depth += 1
    try:
        with np.errstate(over="raise", divide="raise", invalid="raise", under="ignore"):
            yield
    finally:
        _depth -= 1
        for c, n in changed:
            c.set_num_threads(n)


class CommandError(ValueError):
    """A command that no robot can follow: the wrong shape, or not finite."""


class Observer(Protocol):
    """What an episode tells those who watch it (each method optional: see `Episode._tell`)."""

    def on_reset(self, ep: Episode) -> None: ...
    def on_sample(self, ep: Episode) -> None: ...  # after the model took the instant's samples
    def on_tick(self, ep: Episode, u: np.ndarray | None) -> None: ...  # u: None at the last tick


class Sensor:
    """Point measurements phi(x_i, t) with additive Gaussian noise of std `noise_std` (seeded)."""

    def __init__(self, truth, noise_std: float, rng: np.random.Generator):
        self.truth, self.noise_std, self.rng = truth, noise_std, rng

    def measure(self, x: np.ndarray, t: float) -> np.ndarray:
        values = self.truth(x, t)
        if self.noise_std > 0:
            values = values + self.rng.normal(0.0, self.noise_std, len(x))
        return values


def make_model(p: Problem, seed: int) -> EnvModel | Network:
    """The team's environment model: pooled or per robot, or each robot's own over a network."""
    s = p.scenario
    N, dts, c = s.team.n_robots, 1.0 / s.rates.sample_rate, s.team.comm
    common = dict(alpha=s.model.alpha, tau_forget=s.model.tau_forget, dts=dts,
                  integrator=s.model.integrator)
    if c.kind is None:
        return EnvModel(p.rbf, N, sharing=s.model.sharing, cells=s.model.cells,
                        forget=s.model.forget, scale=s.model.scale, **common)
    period = 1 if c.period is None else round(c.period / dts)
    return Network(p.rbf, N, kind=c.kind, radius=c.radius, period=period,
                   delay=round(c.delay / dts), drop=c.drop, seed=seed, complete=s.pooled,
                   coverage=p.basis.shape if c.coverage == "exchanged" else None,
                   zeta=c.zeta, **common)


class Episode:
    """A run of `method` on problem `p`, one control tick per `step`.

    After `reset`, the episode stands at tick 0 with the first samples taken; each `step(u)`
    holds u over one control period, then takes the next tick's coverage and, at a sampling
    instant, the samples and the model update. `done` after `n_ticks` steps.
    """

    def __init__(self, p: Problem, method: str, record_steps: bool = False):
        if method not in METHODS:
            raise ValueError(f"unknown method {method!r}; expected {METHODS.choices()}")
        s = p.scenario
        self.p, self.name = p, method
        self.N, self.u_max, self.dt = s.team.n_robots, s.team.u_max, s.rates.control_dt
        self.dts = 1.0 / s.rates.sample_rate
        self.n_ticks, self.every = s.n_ticks, s.ticks_per_sample
        self._s2_max = (self.u_max * (1 + SPEED_TOL)) ** 2  # |u_i|^2 within u_max
        self._who = f"method {method!r}"  # who gave the commands, for a CommandError
        self.body = make_team(s, record_steps)
        self.observers: list = []
        self.j = -1  # no episode until reset

    # -- state ------------------------------------------------------------------------------

    @property
    def t(self) -> float:
        return self.j * self.dt

    @property
    def k(self) -> int:
        """The index of the latest sample instant."""
        return self.j // self.every

    @property
    def done(self) -> bool:
        return self.j >= self.n_ticks

    @property
    def coverage(self) -> SMC | Exchanged:
        """The coverage the method steers by: the team's C_k, or each robot's belief of it."""
        return self.smc if self.exchange is None else self.exchange

    # -- the cycle --------------------------------------------------------------------------

    def reset(self, seed: int | None = None) -> Episode:
        """A new episode from the seeded starts (`seed`: the scenario's if None)."""
        with numerics():
            return self._reset(seed)

    def _reset(self, seed: int | None) -> Episode:
        p, s = self.p, self.p.scenario
        self.seed = s.seed if seed is None else seed
        self.sensor = Sensor(p.truth, s.field.noise_std, np.random.default_rng([self.seed, 1]))
        self.method = p.method(self.name, seed=self.seed)
        self.model = make_model(p, self.seed)
        self.smc = SMC(p.basis, self.N, self.u_max, s.ergodic.s_k, s.ergodic.boundary)
        self.exchange = Exchanged(self.smc, lambda: self.model.others) \
            if s.team.comm.coverage == "exchanged" else None
        walled = s.walls and s.safety.walls if s.filtered else False
        self.safety = FILTERS.get(s.safety.kind)(
            self.N, self.u_max, s.safe_distance, s.safety.gamma, s.domain.size,
            s.safety.walls, boxes=p.domain.boxes if walled else None,
            radius=s.dynamics.radius + s.dynamics.lead) if s.filtered else None
        self.clipped = 0  # ticks at which a command above u_max (the method's or given) was clipped
        # a_hat(0) = 0: every method starts from its target for a model that knows nothing.
        self.phi_hat = self.model.phi_hat()
        self.mu = self.method.density(self.phi_hat)
        self.mu_k = p.basis.project(self.mu)
        self.body.reset(initial_positions(s, self.seed))
        self.j = 0
        self._tell("on_reset")
        self._arrive()
        return self

    def step(self, u: np.ndarray | None = None) -> Episode:
        """Hold u (N, 2) over one control period; None: the method's commands.

        A given u is clipped to |u_i| <= u_max; one of the wrong shape or not finite is refused
        (CommandError), and so is a method's command that is not finite.
        """
        if self.j < 0:
            raise RuntimeError("call reset() before step()")
        if self.j >= self.n_ticks:
            raise RuntimeError(f"the episode ended at t = {self.t:g} s; call reset()")
        if _depth:  # inside simulate(), or an environment's step: numerics already hold
            return self._step(u)
        with numerics():
            return self._step(u)

    def _step(self, u: np.ndarray | None) -> Episode:
        x = self.x
        if u is None:
            u = self.method.command(x, self.mu, self.mu_k, self.coverage, self.model.owner)
            u = self._bounded(u, self._who)
        else:
            u = self._bounded(u, "step(u)")
        if self.safety is not None:
            u = self.safety.filter(x, u)
        self._tell("on_tick", u)
        self.body.step(u)
        self.j += 1
        self._arrive()
        return self

    def _arrive(self) -> None:
        """The tick's coverage, and at a sampling instant: measure, adapt, retarget."""
        self.x = x = self.body.positions.copy()
        t = self.t
        self.smc.accumulate(x, t, self.mu_k)
        if self.exchange is not None:
            self.exchange.accumulate(x, t)
        if self.j % self.every == 0:
            if self.j > 0:
                self.model.adapt(self.dts)  # a_hat over (t - dts, t] with Gamma, lambda held
            self.values = self.sensor.measure(x, t)
            self.innovations = r = innovations(self.p.rbf, self.model.a_hat, self.model.owner,
                                               x, self.values)
            if self.exchange is None:
                self.model.measure(x, self.values)
            else:
                self.model.measure(x, self.values, self.exchange.own)
            self.method.measure(x, self.values, r)
            self.phi_hat = self.model.phi_hat()
            if self.method.adaptive:
                self.mu = self.method.density(self.phi_hat)
                self.mu_k = self.p.basis.project(self.mu)
            self._tell("on_sample")
        if self.done:
            self._tell("on_tick", None)

    def commands(self, u, who: str, shape: tuple[int, ...] | None = None) -> np.ndarray:
        """u as a float array of `shape` ((N, 2) by default), or CommandError naming `who`."""
        shape = (self.N, 2) if shape is None else shape
        try:
            u = np.asarray(u, dtype=float)
        except (TypeError, ValueError):
            raise CommandError(f"{who}: expected a {shape} array of numbers") from None
        if u.shape != shape:
            raise CommandError(f"{who}: expected commands of shape {shape}, got {u.shape}")
        return u

    def _bounded(self, u, who: str) -> np.ndarray:
        """u as an (N, 2) float array, finite, with |u_i| <= u_max."""
        u = self.commands(u, who)
        s2 = np.einsum("ij,ij->i", u, u)  # NaN or inf where a command is not finite
        if (s2 <= self._s2_max).all():  # every tick of a sound method: nothing more to do
            return u
        bad = ~np.isfinite(u).all(axis=1)
        if bad.any():
            raise CommandError(f"{who}: a command that is not finite for robot "
                               f"{int(np.argmax(bad))} at t = {self.t:g} s: "
                               f"{u[np.argmax(bad)].tolist()}")
        speed = np.sqrt((u * u).sum(axis=1))
        over = speed > self.u_max * (1 + SPEED_TOL)
        if over.any():
            self.clipped += 1
            u = np.where(over[:, None], u * (self.u_max / np.where(over, speed, 1.0))[:, None],
                         u)
        return u

    def _tell(self, event: str, *args) -> None:
        for o in self.observers:
            fn = getattr(o, event, None)
            if fn is not None:
                fn(self, *args)
