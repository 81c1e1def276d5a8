"""B worlds of one problem stepped together: the episode's cycle with a leading batch axis.

A `Batch` is B `Episode`s of one Problem and method, each with its own seed and its own tick,
held as arrays (B, N, ...) and stepped in one call. Each world equals its own Episode with the
same seed, bit for bit: every batched kernel does, world by world, the arithmetic the Episode
does (numpy's stacked matmul, eigh and reductions call the same routines per slice as the
Episode's 2-D ones; tests/test_batch.py holds them to it on every method, body and backend).

What batches (one call for all the worlds that are at the same point of their cycle):

    coverage  C_k (B, K, K) by the trapezoid rule; the SMC law for the ergodic methods
    model     the pooled or per-robot EnvModel: Gamma (B, M, m, m), its exact step (a stacked
              eigh, shared over the batch's threads from 2 CHUNK worlds on), lambda, a_hat and
              phi_hat
    target    mu and mu_k for the methods with a target of phi_hat alone (adaptive, uniform)
    team      the point mass's ideal twin on the empty rectangle (x_dot = u, the backstop), and
              the point mass on MuJoCo: every world stepped in C by mujoco.rollout on the
              batch's threads (robots.MujocoWorlds)

What runs per world inside the batch, on the batch's arrays: a method with state of its own
(gaps, hedac, voronoi, the lawnmower, ...: its `measure` and `command` see the world's own
coverage, a view of the batch's C_k), a model with balanced cells or over a network, a safety
filter, the sensor's noise (each world's own generator), and the other teams (the ideal twins
with walls, the unicycle and the quadrotor on both backends: each world's own backend).
"""

from __future__ import annotations

import os
from collections.abc import Sequence
from concurrent.futures import ThreadPoolExecutor

import numpy as np

from .bodies.base import IdealPoint
from .config import ConfigError
from .core.ergodic import SMC
from .core.methods import Adaptive, Base, Ergodic, Uniform
from .core.model import EnvModel, innovations
from .core.sensor import Sample
from .episode import SPEED_TOL, CommandError, check_seeds, problem_of, real, sensing, unsensed
from .numerics import ERRORS, active, numerics
from .problem import Problem
from .registry import METHODS
from .robots import MujocoTeam, MujocoWorlds
from .schema import Scenario

MAX_WORLDS = 4096
MAX_THREADS = 256
CHUNK = 8  # the fewest worlds a thread takes a share of the model's update for


def _threads(threads) -> int:
    if threads is None:
        return len(os.sched_getaffinity(0))
    if isinstance(threads, bool) or not isinstance(threads, int | np.integer) or \
            not 1 <= threads <= MAX_THREADS:
        raise ValueError(f"Batch: expected a number of threads in [1, {MAX_THREADS}], got "
                         f"{threads!r}")
    return int(threads)


def _mask(mask, B: int, who: str) -> np.ndarray:
    """A boolean array of shape (B,) (None: every world), or ValueError naming `who`."""
    if mask is None:
        return np.ones(B, bool)
    m = np.asarray(mask)
    if m.dtype != np.bool_ or m.shape != (B,):
        raise ValueError(f"{who}: expected a mask, a boolean array of shape ({B},), got "
                         f"{mask!r}")
    return m


class WorldSMC(SMC):
    """One world's coverage: views of the batch's arrays (and its time), so that a per-world
    method reads (and the law of SMC computes) exactly what the world's own Episode would."""

    def __init__(self, smc: SMC, batch: Batch, b: int):
        self.__dict__.update({k: v for k, v in smc.__dict__.items()
                              if k not in ("t", "robot_t")})
        self.C_k, self._mu_int = batch.C_k[b], batch._mu_int[b]
        self._batch, self._b = batch, b

    @property
    def robot_t(self) -> float | None:
        rt = self._batch.robot_t[self._b]
        return None if np.isnan(rt) else float(rt)

    @robot_t.setter
    def robot_t(self, value) -> None:  # the batch keeps it
        pass

    @property
    def t(self) -> float:
        return self._batch.j[self._b] * self._batch.dt

    @t.setter
    def t(self, value: float) -> None:  # the batch keeps the time: SMC's own setting is moot
        pass


class World:
    """World b of a batch as an Episode shows itself to those who observe it (an
    environment's observations, rewards and infos): its state, read from the batch's arrays,
    and `reset(seed)`, which starts that world alone anew. It is stepped with the batch."""

    def __init__(self, batch: Batch, b: int):
        self.batch, self.b = batch, b
        self.p, self.N, self.u_max = batch.p, batch.N, batch.u_max
        self.dt, self.every, self.n_ticks = batch.dt, batch.every, batch.n_ticks
        self.team = _Team(batch, b)

    def reset(self, seed: int | None = None) -> World:
        """This world anew (None: the scenario's seed + b), the others as they were."""
        seeds = [None] * self.batch.B
        seeds[self.b] = seed
        mask = np.zeros(self.batch.B, bool)
        mask[self.b] = True
        self.batch.reset(seeds, mask)
        return self

    @property
    def model(self):
        """The world's model, one object per episode (observers cache by it, as by an
        Episode's)."""
        return self.batch.model(self.b)

    name = property(lambda self: self.batch.name)
    method = property(lambda self: self.batch.methods[self.b])
    coverage = property(lambda self: self.batch.smcs[self.b])  # no exchange in a batch
    j = property(lambda self: int(self.batch.j[self.b]))
    t = property(lambda self: self.j * self.dt)
    k = property(lambda self: self.j // self.every)
    done = property(lambda self: self.j >= self.n_ticks)
    seed = property(lambda self: self.batch.seeds[self.b])
    x = property(lambda self: self.batch.x[self.b])
    phi_hat = property(lambda self: self.batch.phi_hat[self.b])
    mu = property(lambda self: self.batch.mu[self.b])
    mu_k = property(lambda self: self.batch.mu_k[self.b])
    smc = property(lambda self: self.batch.smcs[self.b])
    sample = property(lambda self: self.batch.samples[self.b])
    clipped = property(lambda self: int(self.batch.clipped[self.b]))


class _Model:
    """A world's pooled model as its Episode's EnvModel shows it (a_hat, Gamma, lam, owner)."""

    def __init__(self, batch: Batch, b: int):
        self._batch, self._b, self.owner = batch, b, batch.owner

    a_hat = property(lambda self: self._batch.a_hat[self._b])
    Gamma = property(lambda self: self._batch.Gamma[self._b])
    lam = property(lambda self: self._batch.lam[self._b])


class _Team:
    """A world's team as observers read it: its velocities and crashes."""

    def __init__(self, batch: Batch, b: int):
        self._batch, self._b = batch, b

    @property
    def velocities(self) -> np.ndarray:
        return self._batch.velocities[self._b]

    @property
    def crashes(self) -> list:
        teams = self._batch.teams
        return [] if teams is None else list(getattr(teams[self._b], "crashes", []))


class Batch:
    """B worlds of `method` on problem `p`, one control tick each per `step`.

    `reset(seeds)` starts the worlds (all, or those of `mask`) from their seeded starts; each
    `step(u)` holds u (B, N, 2) (None: the method's commands) over one control period in every
    world that has not ended. Each world keeps its own tick `j[b]`, so worlds reset at other
    times sample at other ticks, as their own Episodes would.
    """

    def __init__(self, p: Problem | Scenario, method: str, B: int, threads: int | None = None):
        """`threads`: how many share the model's update and MuJoCo's stepping (the cores by
        default, at most MAX_THREADS; the numbers do not depend on it)."""
        p = problem_of(p, method, "Batch")
        if isinstance(B, bool) or not isinstance(B, int | np.integer) or not \
                1 <= B <= MAX_WORLDS:
            raise ValueError(f"Batch: expected a number of worlds in [1, {MAX_WORLDS}], "
                             f"got {B!r}")
        self.p, self.name, self.B = p, method, int(B)
        self.N, self.u_max, self.dt, self.dts = p.n_robots, p.u_max, p.dt, p.dts
        self.n_ticks, self.every = p.n_ticks, p.every
        self._s2_max = (self.u_max * (1 + SPEED_TOL)) ** 2
        self.basis, self.rbf = p.basis, p.rbf
        s = p.scenario
        cls = METHODS.get(method)
        # The batched paths: each is taken only where the world's Episode does the same
        # arithmetic in the same order (see the module's doc).
        self.ergodic = (issubclass(cls, Ergodic) and cls.command is Ergodic.command
                        and cls.measure is Base.measure)
        self.targets = cls.density in (Adaptive.density, Uniform.density)
        probe = p.model(s.seed)
        self.pooled_model = isinstance(probe, EnvModel) and probe.cells is None
        self.M = probe.M_max
        self.owner = probe.owner
        self.filtered = s.filtered
        if s.team.comm.coverage == "exchanged":
            raise ConfigError("team.comm.coverage", "'shared' in a batch (coverage exchanged "
                              "over the network runs in an Episode of its own)", "exchanged")
        self.threads = _threads(threads)
        team = p.team()
        self.ideal = type(team) is IdealPoint and team.confine.region is None
        if self.ideal:
            self._lo, self._hi = team.confine.lo, team.confine.hi
        self.worlds = None  # MuJoCo worlds stepped in C, where the body allows it
        if isinstance(team, MujocoTeam) and MujocoWorlds.fits(team):
            self.worlds = MujocoWorlds(p, self.B, self.threads)
        self.teams = None if self.ideal else self.worlds.teams if self.worlds else \
            [team] + [p.team() for _ in range(self.B - 1)]
        self._pool = None
        if self.threads > 1 and self.pooled_model and self.B >= 2 * CHUNK:
            self._pool = ThreadPoolExecutor(self.threads, thread_name_prefix="batch")
        self._arrays(probe)

    def _arrays(self, probe) -> None:
        """The worlds' state: arrays with a leading batch axis, and each world's own stages."""
        B, N, M, p = self.B, self.N, self.M, self.p
        self.j = np.full(B, -1)  # each world's tick; -1: not reset yet
        shape = (B, *self.basis.shape)
        self.C_k, self._f_prev = np.zeros(shape), np.zeros(shape)
        self._mu_int = np.zeros((B, M, *self.basis.shape))
        self.robot_t = np.full(B, np.nan)  # SMC.robot_t: NaN while every robot senses
        self._n = np.full(B, N)  # the robots that sensed at the last tick
        self.x = np.zeros((B, N, 2))
        self.velocities = np.zeros((B, N, 2))
        self.seeds: list = [None] * B
        self.sensors: list = [None] * B
        self.methods: list = [None] * B
        self.models: list = [None] * B
        self.filters: list = [None] * B
        self.smcs: list = [None] * B
        self.samples: list = [None] * B
        self.clipped = np.zeros(B, int)
        self._views: list = [None] * B  # each world's model view, per episode
        m, G = self.rbf.m, p.grid.G
        if self.pooled_model:
            self.alpha, self.rho = probe.alpha, probe.rho
            self._integrate = probe._step
            self.Gamma = np.zeros((B, M, m, m))
            self.lam = np.zeros((B, M, m))
            self.a_hat = np.zeros((B, M, m))
        self.phi_hat = np.zeros((B, M, G, G))
        self.mu = np.zeros((B, M, G, G))
        self.mu_k = np.zeros((B, M, *self.basis.shape))

    # -- state ------------------------------------------------------------------------------

    @property
    def t(self) -> np.ndarray:
        """Each world's time (B,)."""
        return np.maximum(self.j, 0) * self.dt

    @property
    def done(self) -> np.ndarray:
        """Which worlds have ended (B,)."""
        return self.j >= self.n_ticks

    def _index(self, b, who: str) -> int:
        if isinstance(b, bool) or not isinstance(b, int | np.integer) or not 0 <= b < self.B:
            raise ValueError(f"{who}: expected a world, an integer in [0, {self.B}), got {b!r}")
        return int(b)

    def view(self, b: int) -> World:
        """World b as an Episode shows itself to observers (see World)."""
        return World(self, self._index(b, "view"))

    def model(self, b: int):
        """World b's model as its Episode's shows itself: a view of the batch's arrays (the
        same object through the episode), or the world's own model."""
        if not self.pooled_model:
            return self.models[b]
        if self._views[b] is None:
            self._views[b] = _Model(self, b)
        return self._views[b]

    def world(self, b: int) -> dict:
        """World b's state, as its Episode holds it (for tests and observers)."""
        b = self._index(b, "world")
        if self.j[b] < 0:
            raise RuntimeError(f"world {b} has no episode yet: call reset() first")
        return dict(t=float(self.t[b]), x=self.x[b], phi_hat=self.phi_hat[b], mu=self.mu[b],
                    mu_k=self.mu_k[b], C_k=self.C_k[b], sample=self.samples[b],
                    a_hat=self.a_hat[b] if self.pooled_model else self.models[b].a_hat,
                    totals=None if self.teams is None else self.teams[b].totals)

    # -- the cycle --------------------------------------------------------------------------

    def reset(self, seeds: Sequence[int | None] | None = None,
              mask: np.ndarray | None = None) -> Batch:
        """Start the worlds of `mask` (a boolean array; all if None) anew. `seeds`: one per
        world (a None in it: the scenario's seed + b for world b), or an integer s (world b:
        s + b), or None (the scenario's seed + b)."""
        s = self.p.scenario
        if seeds is None:
            seeds = [None] * self.B
        elif isinstance(seeds, int | np.integer) and not isinstance(seeds, bool | np.bool_):
            seeds = [int(seeds) + b for b in range(self.B)]
        try:
            seeds = list(seeds)
        except TypeError:
            raise ValueError(f"reset: expected {self.B} seeds (one per world), an integer or "
                             f"None, got {seeds!r}") from None
        if len(seeds) != self.B:
            raise ValueError(f"reset: expected {self.B} seeds (one per world), got "
                             f"{len(seeds)}")
        seeds = [s.seed + b if seed is None else seed for b, seed in enumerate(seeds)]
        check_seeds(seeds)
        idx = np.flatnonzero(_mask(mask, self.B, "reset"))
        if not len(idx):
            return self
        with numerics():
            self._reset(idx, seeds)
        return self

    def _reset(self, idx: np.ndarray, seeds: list) -> None:
        p = self.p
        self.j[idx] = -1  # no episode in these worlds until each is whole
        for b in idx:
            seed = int(seeds[b])
            self.seeds[b] = seed
            self._views[b] = None  # a new episode: a new model object
            self.sensors[b] = p.sensor(seed)
            self.methods[b] = p.method(self.name, seed=seed)
            model = p.model(seed)
            self.models[b] = None if self.pooled_model else model
            self.filters[b] = p.filter()
            self.smcs[b] = WorldSMC(p.coverage(), self, b)
            self.x[b] = p.initial_positions(seed)
            self.velocities[b] = 0.0
            if self.worlds is not None:
                self.worlds.reset(b, self.x[b])
                self.x[b], self.velocities[b] = self.worlds.positions(b), \
                    self.worlds.velocities(b)
            elif self.teams is not None:
                self.teams[b].reset(self.x[b])
                self.x[b], self.velocities[b] = self.teams[b].positions, \
                    self.teams[b].velocities
        self.C_k[idx] = 0.0
        self._mu_int[idx] = 0.0
        self.robot_t[idx], self._n[idx] = np.nan, self.N
        self.clipped[idx] = 0
        if self.pooled_model:
            self.Gamma[idx] = 0.0
            self.lam[idx] = 0.0
            self.a_hat[idx] = 0.0
        self._retarget(idx)
        for b in idx:  # a method that observes its world (a learned policy)
            bind = getattr(self.methods[b], "bind", None)
            if bind is not None:
                bind(World(self, b))
        self.j[idx] = 0
        self._arrive(idx)

    def step(self, u: np.ndarray | None = None, mask: np.ndarray | None = None,
             who: str = "step(u)") -> Batch:
        """Hold u (B, N, 2) over one control period in every world that has not ended (or
        those of `mask`; None: the method's commands); a given u is clipped to |u_i| <= u_max,
        one not finite is refused (CommandError naming `who` and the world)."""
        on = _mask(mask, self.B, "step")
        if (self.j[on] < 0).any():
            raise RuntimeError(f"call reset() before step(): world "
                               f"{int(np.argmax(on & (self.j < 0)))} has no episode")
        live = np.flatnonzero(on & ~self.done)
        if not len(live):
            raise RuntimeError("every world has ended; call reset()" if mask is None else
                               "step: the mask selects no world that has not ended")
        if active():
            return self._step(live, u, who)
        with numerics():
            return self._step(live, u, who)

    def _step(self, live: np.ndarray, u: np.ndarray | None, who: str) -> Batch:
        if u is None:
            u = self._commands(live)
            u = self._bounded(u, live, f"method {self.name!r}")
        else:
            u = self._given(u, who)[live]
            u = self._bounded(u, live, who)
        if self.filtered:
            u = np.stack([self.filters[b].filter(self.x[b].copy(), u[i])
                          for i, b in enumerate(live)])
            u = self._bounded(u, live, f"safety filter {self.p.scenario.filter_kind!r}")
        self._move(live, u)
        self.j[live] += 1
        self._arrive(live)
        return self

    def _given(self, u, who: str) -> np.ndarray:
        return real(u, who, (self.B, self.N, 2))

    def _commands(self, live: np.ndarray) -> np.ndarray:
        """The method's u (L, N, 2) for the live worlds."""
        if not self.ergodic:
            # each its own copy of x, as an Episode's (a method may keep it)
            return np.stack([self.methods[b].command(self.x[b].copy(), self.mu[b],
                                                     self.mu_k[b], self.smcs[b], self.owner)
                             for b in live])
        x, mu_k = self.x[live], self.mu_k[live]
        W = self.basis.Lambda_k * (self.C_k[live][:, None] - self._owed(live, mu_k))
        if self.M == 1:
            B = self._feedback(x, W[:, 0])
        else:  # one set of weights per robot: the world's own einsum
            B = np.stack([self.basis.feedback(x[i], W[i][self.owner])
                          for i in range(len(live))])
        norm = np.sqrt((B * B).sum(axis=2, keepdims=True))
        u = -self.u_max * B / np.where(norm > 0, norm, np.inf)
        smc = self.smcs[live[0]]
        if smc.boundary != "reflect":
            return u
        out = ((x < 0) & (u < 0)) | ((x > smc.size) & (u > 0))
        return np.where(out, -u, u)

    def _owed(self, live: np.ndarray, mu_k: np.ndarray) -> np.ndarray:
        """SMC.owed for each live world (L, M, K, K), in its order of operations."""
        if self.smcs[live[0]].s_k == "integral":
            return self.N * self._mu_int[live]
        T, rt = self.N * self.t[live], self.robot_t[live]
        if not np.isnan(rt).all():  # a world whose robot stopped sensing owes robot-time
            T = np.where(np.isnan(rt), T, rt)
        return T[:, None, None, None] * mu_k

    def _feedback(self, x: np.ndarray, W: np.ndarray) -> np.ndarray:
        """basis.feedback for each world's positions x (L, N, 2) and weights W (L, K, K)."""
        bs = self.basis
        if not hasattr(bs, "wx"):  # a basis without the separable form: the world's own
            return np.stack([bs.feedback(x[i], W[i]) for i in range(len(x))])
        cx, sx = np.cos(x[..., :1] * bs.wx), np.sin(x[..., :1] * bs.wx)
        cy, sy = np.cos(x[..., 1:] * bs.wy), np.sin(x[..., 1:] * bs.wy)
        Wh = W / bs.h_k
        dx, dy = bs.wx * sx, bs.wy * sy
        B = np.empty((*x.shape[:2], 2))
        B[..., 0] = -((dx @ Wh) * cy).sum(2)
        B[..., 1] = -((cx @ Wh) * dy).sum(2)
        return B

    def _bounded(self, u: np.ndarray, live: np.ndarray, who: str) -> np.ndarray:
        """u (L, N, 2) finite and within u_max, as Episode._bounded holds each world's."""
        with np.errstate(over="ignore", invalid="ignore"):
            s2 = np.einsum("bij,bij->bi", u, u)
        if (s2 <= self._s2_max).all():
            return u
        bad = ~np.isfinite(u).all(axis=2)
        if bad.any():
            i, r = np.argwhere(bad)[0]
            raise CommandError(f"{who}: a command that is not finite for robot {r} of world "
                               f"{live[i]} at t = {self.t[live[i]]:g} s: {u[i, r].tolist()}")
        with np.errstate(over="ignore"):
            speed = np.sqrt((u * u).sum(axis=2))
        huge = ~np.isfinite(speed)
        if huge.any():
            d = u[huge] / np.abs(u[huge]).max(axis=1, keepdims=True)
            u = u.copy()
            u[huge] = d * (self.u_max / np.hypot(d[:, 0], d[:, 1]))[:, None]
            speed = np.where(huge, self.u_max, speed)
        over = speed > self.u_max * (1 + SPEED_TOL)
        self.clipped[live] += (over | huge).any(axis=1)
        return np.where(over[..., None],
                        u * (self.u_max / np.where(over, speed, 1.0))[..., None], u)

    def _move(self, live: np.ndarray, u: np.ndarray) -> None:
        """The teams hold u over the control period."""
        if self.worlds is not None:
            self.worlds.step(live, u)
            self.x[live] = self.worlds.positions(live)
            self.velocities[live] = self.worlds.velocities(live)
            return
        if self.teams is not None:
            for i, b in enumerate(live):
                team = self.teams[b]
                team.step(u[i])
                self.x[b], self.velocities[b] = team.positions, team.velocities
            return
        x = self.x[live]
        new = x + self.dt * u
        outside = ((new < self._lo) | (new > self._hi)).any(axis=(1, 2))
        if outside.any():  # the backstop holds a world's robots as its IdealPoint does
            held = np.clip(new[outside], self._lo, self._hi)
            v = u.copy()
            v[outside] = (held - x[outside]) / self.dt
            new[outside] = held
            u = v
        self.x[live], self.velocities[live] = new, u

    def _arrive(self, idx: np.ndarray) -> None:
        """The tick's coverage, and for the worlds at a sampling instant: measure, adapt,
        retarget."""
        tt = self.t
        x, t = self.x[idx], tt[idx]
        f = self._values_sum(x)
        lives = self._sensing(idx)
        n = np.full(len(idx), self.N)
        for i, live in lives.items():  # as SMC.accumulate sums those that sense
            f[i], n[i] = self.basis.values_sum(x[i][live]), live.sum()
        first = self.j[idx] == 0
        # t - t_prev as SMC.accumulate takes it: j dt - (j - 1) dt, not dt itself
        dt = (t - np.maximum(self.j[idx] - 1, 0) * self.dt)[:, None, None]
        old = self._f_prev[idx]
        grow = np.flatnonzero(~first)
        if len(grow):  # C_k += dt/2 (f_prev + f), as SMC.accumulate adds it
            g = idx[grow]
            self.C_k[g] += 0.5 * dt[grow] * (old[grow] + f[grow])
            lost = ~np.isnan(self.robot_t[g]) | (np.minimum(n[grow], self._n[g]) < self.N)
            if lost.any():
                self._lost(g[lost], dt[grow][lost, 0, 0], n[grow][lost])
            g, d = g[~lost], dt[grow][~lost]
            self._mu_int[g] = self._mu_int[g] + d[:, None] * self.mu_k[g]
        self._f_prev[idx], self._n[idx] = f, n
        at = idx[self.j[idx] % self.every == 0]
        if len(at):
            self._sample(at, {int(idx[i]): live for i, live in lives.items()})

    def _sensing(self, idx: np.ndarray) -> dict[int, np.ndarray]:
        """{i: the robots of world idx[i] that sense} for the worlds where one does not."""
        if self.teams is None or self.worlds is not None:  # these bodies always sense
            return {}
        out = {}
        for i, b in enumerate(idx):
            live = sensing(self.teams[b])
            if live is not None:
                out[i] = live
        return out

    def _lost(self, g: np.ndarray, dt: np.ndarray, n: np.ndarray) -> None:
        """SMC.accumulate's robot-time for the worlds g where a robot stopped sensing."""
        for b, d, nb in zip(g, dt, n, strict=True):
            if np.isnan(self.robot_t[b]):
                self.robot_t[b] = self.N * ((self.j[b] - 1) * self.dt)
            share = 0.5 * (self._n[b] + nb)
            self.robot_t[b] += d * share
            self._mu_int[b] = self._mu_int[b] + d * (share / self.N) * self.mu_k[b]

    def _sel(self, idx: np.ndarray) -> np.ndarray | slice:
        """idx, or a slice where it is every world (a view: no copy of the batch's arrays)."""
        return slice(None) if len(idx) == self.B else idx

    def _values_sum(self, x: np.ndarray) -> np.ndarray:
        bs = self.basis
        if not hasattr(bs, "wx"):  # a basis of its own: each world's call
            return np.stack([bs.values_sum(xi) for xi in x])
        return bs.values_sum(x)  # the cosine basis takes a leading axis

    def _sample(self, at: np.ndarray, lives: dict[int, np.ndarray]) -> None:
        x = self.x[at]
        adapt = at[self.j[at] > 0]
        if self.pooled_model:
            if len(adapt):  # a_hat over (t - dts, t], Gamma and lambda held
                self._adapt(self._sel(adapt))
        else:
            for b in adapt:
                self.models[b].adapt(self.dts)
        K = self.rbf.features(x.reshape(-1, 2)).reshape(len(at), self.N, -1)
        tt = self.t
        for i, b in enumerate(at):
            values, truth = self.sensors[b].measure(x[i], float(tt[b]))
            if int(b) in lives:  # as the Episode: a robot that does not sense samples nothing
                values, K[i] = unsensed(values, K[i], lives[int(b)])
            a_hat = self.a_hat[b] if self.pooled_model else self.models[b].a_hat
            owner = self.owner if self.pooled_model else self.models[b].owner
            r = innovations(self.rbf, a_hat, owner, x[i], values, K[i])
            self.samples[b] = Sample(float(tt[b]), x[i].copy(), values, K[i], r, truth)
            if not self.pooled_model:
                self.models[b].measure(x[i], values, K=K[i], r=r)
        if self.pooled_model:
            self._fold(at, K, np.stack([self.samples[b].phi for b in at]))
        for b in at:
            self.methods[b].measure(self.samples[b])
        self._phi_hat(at)
        retarget = at if self.methods[at[0]].adaptive else at[:0]
        if len(retarget):
            self._retarget(retarget)

    def _fold(self, at: np.ndarray, K: np.ndarray, phi: np.ndarray) -> None:
        """Gamma <- rho Gamma + dts sum_i K K^T and lambda likewise, for the worlds `at`."""
        rho, dts = self.rho, self.dts
        at = self._sel(at)
        G, lam = self.Gamma[at], self.lam[at]
        G *= rho
        lam *= rho
        if self.M == 1:
            KT = K.transpose(0, 2, 1)
            G[:, 0] += (dts * KT) @ K  # as fold's `dts * Kx.T @ Kx` groups it
            lam[:, 0] += ((dts * KT) @ phi[..., None])[..., 0]
        else:
            G += dts * K[..., :, None] * K[..., None, :]
            lam += dts * K * phi[..., None]
        self.Gamma[at], self.lam[at] = G, lam

    def _adapt(self, sel: np.ndarray | slice) -> None:
        """The exact (or the scenario's) step of the adaptation law for the worlds `sel`:
        a stacked eigh per world, split over the batch's threads (LAPACK releases the GIL; each
        world's arithmetic is the same whichever thread does it)."""
        a, G, lam = self.a_hat[sel], self.Gamma[sel], self.lam[sel]
        n = len(a)
        if self._pool is None or n < 2 * CHUNK:
            self.a_hat[sel] = self._integrate(a, G, lam, self.alpha, self.dts)
            return
        parts = np.array_split(np.arange(n), min(self.threads, n // CHUNK))

        def run(c: np.ndarray) -> np.ndarray:
            with np.errstate(**ERRORS):  # a thread starts with numpy's default handling
                return self._integrate(a[c], G[c], lam[c], self.alpha, self.dts)

        self.a_hat[sel] = np.concatenate(list(self._pool.map(run, parts)))

    def close(self) -> None:
        """Stop the batch's threads: the model update's and MuJoCo's rollout's."""
        if self._pool is not None:
            self._pool.shutdown()
            self._pool = None
        if self.worlds is not None:
            self.worlds.close()

    def _phi_hat(self, idx: np.ndarray) -> None:
        if self.pooled_model:
            idx = self._sel(idx)
            self.phi_hat[idx] = self.rbf.evaluate(self.a_hat[idx])
        else:
            for b in idx:
                self.phi_hat[b] = self.models[b].phi_hat()

    def _retarget(self, idx: np.ndarray) -> None:
        """mu and mu_k for the worlds idx from their phi_hat."""
        if self.j[idx[0]] < 0:  # at reset: a_hat = 0
            self._phi_hat(idx)
        if self.targets:
            mu = self.methods[idx[0]].density(self.phi_hat[idx])
        else:
            mu = np.stack([self.methods[b].density(self.phi_hat[b]) for b in idx])
        idx = self._sel(idx)
        self.mu[idx] = mu
        self.mu_k[idx] = self.basis.project(mu)


def simulate(p: Problem | Scenario, method: str, seeds: Sequence[int]) -> Batch:
    """Run the worlds of `seeds` (a list, one per world) to their end with the method's own
    commands; the batch comes back closed (its state kept, its threads stopped)."""
    if isinstance(seeds, int | np.integer) or not hasattr(seeds, "__len__"):
        raise ValueError(f"simulate: expected a list of seeds (one per world), got {seeds!r}")
    batch = Batch(p, method, len(seeds)).reset(seeds)
    try:
        while not batch.done.all():
            batch.step()
    finally:
        batch.close()
    return batch


__all__ = ["Batch", "MAX_THREADS", "MAX_WORLDS", "World", "WorldSMC", "simulate"]
