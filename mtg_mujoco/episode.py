"""One run as a steppable episode: the paper's Fig. 2 feedback cycle as `reset` and `step`.

    physics (h)       team: the bodies track the held command (MuJoCo, or their ideal twin)
    control (dt)      coverage C_k from the actual positions -> method's u -> safety filter
    sampling (1/f_s)  sensor: phi(x_i) + noise -> model: Gamma, lambda, a_hat -> method: mu, mu_k

An `Episode` is built once from a Problem and a method, and composed of stages, each with a small
protocol of its own, that are simply absent when a scenario does not use them:

    sensor    core.sensor.Sensor: measure(x, t) -> (values, truth) (N,)
    model     EnvModel or Network: measure(x, values, K, r), adapt(dts), phi_hat(), a_hat, owner
    exchange  `Exchanged` (coverage over the network's messages) or None
    method    a registered Method: density(phi_hat), measure(sample),
              command(x, mu, mu_k, smc, owner)
    safety    a registered filter (CBF) or None: filter(x, u) -> u
    team      the robot body on a registered backend: reset(x0), step(u), positions,
              velocities, totals

Each stage is made by the Problem, from its own section and what the Problem has built. At a
sample instant the features K(x_i) and the innovations are computed once (`sample`, a
core.sensor.Sample) and shared by the model, the method and the recorder. Its state between
ticks is public (`t`, `x`, `sample`, `phi_hat`, `mu`, `mu_k`, the stages), so an environment can
observe it, and observers (`Observer`) are told of each reset, sample and tick; `simulate()` is
a loop over `step` with a Recorder among them.
"""

from __future__ import annotations

from typing import Protocol

import numpy as np

from .core.ergodic import SMC, Exchanged
from .core.model import innovations
from .core.sensor import Sample
from .numerics import active, numerics
from .problem import Problem
from .registry import METHODS
from .schema import Scenario

SPEED_TOL = 1e-9  # |u_i| within u_max (1 + SPEED_TOL) is u_max to round-off: left as it is


class CommandError(ValueError):
    """A command that no robot can follow: the wrong shape, or not finite."""


class Observer(Protocol):
    """What an episode tells those who watch it (each method optional: see `Episode._tell`)."""

    def on_reset(self, ep: Episode) -> None: ...
    def on_sample(self, ep: Episode) -> None: ...  # after the model took the instant's samples
    def on_tick(self, ep: Episode, u: np.ndarray | None) -> None: ...  # u: None at the last tick


def check_seed(seed) -> None:
    """A run's seed: None (the scenario's) or an integer in [0, 2**63); else ValueError."""
    if seed is not None and (isinstance(seed, bool | np.bool_)
                             or not isinstance(seed, int | np.integer) or not 0 <= seed < 2**63):
        raise ValueError(f"reset: expected a seed, an integer in [0, 2**63), got {seed!r}")


def check_seeds(seeds: list) -> None:
    """A seed per world (see check_seed); else ValueError naming the world."""
    for i, seed in enumerate(seeds):
        try:
            check_seed(seed)
        except ValueError as e:
            raise ValueError(f"reset: world {i}'s seed: "
                             f"{str(e).removeprefix('reset: ')}") from None


def real(u, who: str, shape: tuple[int, ...], what: str | None = None) -> np.ndarray:
    """u as a float array of `shape`, or CommandError naming `who` (complex numbers, text and
    objects are no velocity); `what`: what was expected, said when the shape differs."""
    try:
        a = np.asarray(u)
        if a.dtype.kind not in "biuf":
            raise TypeError
        a = a.astype(float, copy=False)
    except (TypeError, ValueError):
        raise CommandError(f"{who}: expected a {shape} array of real numbers") from None
    if a.shape != shape:
        what = f"commands of shape {shape}" if what is None else what
        raise CommandError(f"{who}: expected {what}, got {a.shape}")
    return a


def problem_of(p: Problem | Scenario, method: str, who: str) -> Problem:
    """The Problem a run of `method` is built on (`p` itself, or built from a Scenario);
    TypeError or ValueError naming `who`."""
    if isinstance(p, Scenario):
        p = Problem(p)
    if not isinstance(p, Problem):
        raise TypeError(f"{who}: expected a Problem or a Scenario, got {type(p).__name__}")
    if method not in METHODS:
        raise ValueError(f"unknown method {method!r}; expected {METHODS.choices()}")
    return p


def sensing(team) -> np.ndarray | None:
    """Which robots of a team sense (N,) bools, or None while every one does (a team
    without `sensing`: always)."""
    return getattr(team, "sensing", None)


def unsensed(values: np.ndarray, K: np.ndarray, live: np.ndarray) -> tuple[np.ndarray, ...]:
    """A sample instant's values and features with the rows of the robots that do not sense
    set to 0: they add nothing to Gamma or lambda, their innovation is 0 (no cell forgets by
    them) and no method counts them."""
    return np.where(live, values, 0.0), K * live[:, None]


class Episode:
    """A run of `method` on problem `p`, one control tick per `step`.

    After `reset`, the episode stands at tick 0 with the first samples taken; each `step(u)`
    holds u over one control period, then takes the next tick's coverage and, at a sampling
    instant, the samples and the model update. `done` after `n_ticks` steps.
    """

    def __init__(self, p: Problem | Scenario, method: str, record_steps: bool = False):
        p = problem_of(p, method, "Episode")
        self.p, self.name = p, method
        self.N, self.u_max, self.dt, self.dts = p.n_robots, p.u_max, p.dt, p.dts
        self.n_ticks, self.every = p.n_ticks, p.every
        self._s2_max = (self.u_max * (1 + SPEED_TOL)) ** 2  # |u_i|^2 within u_max
        self._who = f"method {method!r}"  # who gave the commands, for a CommandError
        self._filter = f"safety filter {p.scenario.filter_kind!r}"
        self.team = p.team(record_steps)
        self.observers: list = []
        self.j = -1  # no episode until reset

    # -- state ------------------------------------------------------------------------------

    @property
    def t(self) -> float:
        if self.j < 0:
            raise RuntimeError("no episode yet: call reset() first")
        return self.j * self.dt

    @property
    def k(self) -> int:
        """The index of the latest sample instant."""
        return self.j // self.every

    @property
    def done(self) -> bool:
        return self.j >= self.n_ticks

    @property
    def values(self) -> np.ndarray:
        """What the robots measured at the latest sample instant (N,)."""
        return self.sample.phi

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
        p = self.p
        check_seed(seed)
        self.j = -1  # no episode until this one is whole
        self.seed = p.scenario.seed if seed is None else int(seed)
        self.sensor = p.sensor(self.seed)
        self.method = p.method(self.name, seed=self.seed)
        self.model = p.model(self.seed)
        self.smc = p.coverage()
        self.exchange = p.exchange(self.smc, self.model)
        self.safety = p.filter()
        self.clipped = 0  # ticks at which a command above u_max (the method's, the filter's or
        #                   a given one) was clipped
        # a_hat(0) = 0: every method starts from its target for a model that knows nothing.
        self.phi_hat = self.model.phi_hat()
        self.mu = self.method.density(self.phi_hat)
        self.mu_k = p.basis.project(self.mu)
        self.team.reset(p.initial_positions(self.seed))
        bind = getattr(self.method, "bind", None)
        if bind is not None:  # a method that observes the episode (a learned policy)
            bind(self)
        self.j = 0
        try:
            self._tell("on_reset")
            self._arrive()
        except BaseException:  # an observer that failed leaves no half-made episode to step
            self.j = -1
            raise
        return self

    def step(self, u: np.ndarray | None = None, who: str = "step(u)") -> Episode:
        """Hold u (N, 2) over one control period; None: the method's commands.

        A given u is clipped to |u_i| <= u_max; one of the wrong shape or not finite is refused
        (CommandError, naming `who`), and so is a method's command that is not finite.
        """
        if self.j < 0:
            raise RuntimeError("call reset() before step()")
        if self.j >= self.n_ticks:
            raise RuntimeError(f"the episode ended at t = {self.t:g} s; call reset()")
        if active():  # inside simulate(), or an environment's step: numerics already hold
            return self._step(u, who)
        with numerics():
            return self._step(u, who)

    def _step(self, u: np.ndarray | None, who: str = "step(u)") -> Episode:
        x = self.x
        if u is None:
            u = self.method.command(x, self.mu, self.mu_k, self.coverage, self.model.owner)
            u = self._bounded(u, self._who)
        else:
            u = self._bounded(u, who)
        if self.safety is not None:  # a filter's commands are held to what a method's are
            u = self._bounded(self.safety.filter(x, u), self._filter)
        u = np.array(u)  # the command held: observers see it, and none may change it
        u.setflags(write=False)
        self._tell("on_tick", u)
        self.team.step(u)
        self.j += 1
        self._arrive()
        return self

    def _arrive(self) -> None:
        """The tick's coverage, and at a sampling instant: measure, adapt, retarget."""
        self.x = x = self.team.positions.copy()
        t = self.t
        live = sensing(self.team)
        self.smc.accumulate(x, t, self.mu_k, live)
        if self.exchange is not None:
            self.exchange.accumulate(x, t, live)
        if self.j % self.every == 0:
            if self.j > 0:
                self.model.adapt(self.dts)  # a_hat over (t - dts, t] with Gamma, lambda held
            values, truth = self.sensor.measure(x, t)
            K = self.p.rbf.features(x)  # once: the model, the method and the recorder share it
            if live is not None:  # a robot that does not sense samples nothing
                values, K = unsensed(values, K, live)
            r = innovations(self.p.rbf, self.model.a_hat, self.model.owner, x, values, K)
            self.sample = Sample(t, x, values, K, r, truth)
            if self.exchange is None:
                self.model.measure(x, values, K=K, r=r)
            else:
                self.model.measure(x, values, self.exchange.own, K=K)
            self.method.measure(self.sample)
            self.phi_hat = self.model.phi_hat()
            if self.method.adaptive:
                self.mu = self.method.density(self.phi_hat)
                self.mu_k = self.p.basis.project(self.mu)
            self._tell("on_sample")
        if self.done:
            self._tell("on_tick", None)

    def commands(self, u, who: str, shape: tuple[int, ...] | None = None) -> np.ndarray:
        """u as a float array of `shape` ((N, 2) by default), or CommandError naming `who`."""
        return real(u, who, (self.N, 2) if shape is None else shape)

    def _bounded(self, u, who: str) -> np.ndarray:
        """u as an (N, 2) float array, finite, with |u_i| <= u_max."""
        u = self.commands(u, who)
        with np.errstate(over="ignore"):  # a huge but finite command is clipped below
            s2 = np.einsum("ij,ij->i", u, u)  # NaN or inf where a command is not finite
        if (s2 <= self._s2_max).all():  # every tick of a sound method: nothing more to do
            return u
        bad = ~np.isfinite(u).all(axis=1)
        if bad.any():
            raise CommandError(f"{who}: a command that is not finite for robot "
                               f"{int(np.argmax(bad))} at t = {self.t:g} s: "
                               f"{u[np.argmax(bad)].tolist()}")
        with np.errstate(over="ignore"):
            speed = np.sqrt((u * u).sum(axis=1))
        huge = ~np.isfinite(speed)  # beyond 1e154 m/s: |u|^2 overflows, maybe |u| too
        if huge.any():  # its direction at u_max, from the row over its largest component
            d = u[huge] / np.abs(u[huge]).max(axis=1, keepdims=True)
            u = u.copy()
            u[huge] = d * (self.u_max / np.hypot(d[:, 0], d[:, 1]))[:, None]
            speed = np.where(huge, self.u_max, speed)
        over = speed > self.u_max * (1 + SPEED_TOL)
        if over.any() or huge.any():
            self.clipped += 1
            u = np.where(over[:, None], u * (self.u_max / np.where(over, speed, 1.0))[:, None],
                         u)
        return u

    def _tell(self, event: str, *args) -> None:
        for o in self.observers:
            fn = getattr(o, event, None)
            if fn is not None:
                fn(self, *args)
