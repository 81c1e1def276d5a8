"""The PettingZoo environment: one agent per robot (`robot_0`, ...), all acting at each tick.

    env = mtg_mujoco.envs.parallel_env(scenario="moving", **{"team.comm.kind": "disk"})

Each agent commands its own velocity over u_max, Box (2,) in [-1, 1] (clipped to the unit
disc), and observes (a Dict, float32, every entry of order one): its `position` over L and
`velocity` over u_max (2,), `time` over T (1,), its `samples` (S, 4): its own last S samples as
x / L, y / L, phi over its scale and age over T (age -1 where there is none yet), `neighbours`
(N - 1, 3): the other robots in index order as dx / L, dy / L and 1 for those it hears under
team.comm (in range of a disk, everyone with `all` or without a message model, no one with
`none`; 0, 0, 0 for the others), and `phi_hat` (n, n): its own model on a coarse grid over its
scale. A robot's scale is the larger of its model's peak magnitude and its own largest sample
magnitude. Rewards as CoverageEnv's: the team's, or with `share="own"` each robot's own model's
decrease of NRMSE or uncertainty. Truncated at T; agents leave together.
"""

from __future__ import annotations

import functools
from typing import Any

import numpy as np
from gymnasium import spaces
from pettingzoo import ParallelEnv

from ..core.comm import disk
from ..episode import CommandError, Episode, check_seed, numerics
from ..problem import Problem
from ..registry import METHODS
from ..scenario import Scenario, ScenarioError
from .common import (
    REWARDS,
    SCALES,
    Renders,
    Reward,
    Views,
    bounds,
    box,
    check_choice,
    check_int,
    clipped,
    episode_seed,
    limits,
    make_scenario,
    velocities,
)


class Samples:
    """Observes an episode: each robot's last S samples (x, y, phi, t)."""

    def __init__(self, N: int, S: int):
        self.buf = np.zeros((N, S, 4))
        self.count = 0
        self.peak = np.zeros(N)

    def on_reset(self, ep: Episode) -> None:
        self.buf[:] = 0.0
        self.count = 0
        self.peak = np.zeros(len(self.buf))  # each robot's largest sample magnitude

    def on_sample(self, ep: Episode) -> None:
        self.buf = np.roll(self.buf, 1, axis=1)  # newest first
        self.buf[:, 0, :2], self.buf[:, 0, 2], self.buf[:, 0, 3] = ep.x, ep.values, ep.t
        self.peak = np.maximum(self.peak, np.abs(ep.values))
        self.count += 1

    def view(self, i: int, t: float) -> np.ndarray:
        out = self.buf[i].copy()
        n = min(self.count, len(out))
        out[:n, 3] = t - out[:n, 3]
        out[n:] = 0.0
        out[n:, 3] = -1.0
        return out


class ParallelCoverageEnv(Renders, ParallelEnv):
    """A thin adapter over the project's own Episode (its state: `env.episode`)."""

    metadata = {"render_modes": ["rgb_array"], "name": "mtg_mujoco_coverage_v0",
                "is_parallelizable": True}

    def __init__(self, scenario: str | Scenario = "moving", method: str | None = None,
                 reward: str = "ergodic", scale: str = "initial", share: str = "team",
                 grid: int = 16, history: int = 8, ticks: int = 1,
                 render_mode: str | None = None, **overrides: Any):
        """As CoverageEnv's; `share`: every robot's reward is the team's, or its own model's;
        `history`: the samples each robot observes."""
        s = make_scenario(scenario, overrides)
        check_choice("reward", reward, REWARDS)
        check_choice("scale", scale, SCALES)
        check_choice("share", share, ("team", "own"))
        check_choice("render_mode", render_mode, (None, *self.metadata["render_modes"]))
        if share == "own" and reward in ("ergodic", "coverage"):
            raise ScenarioError("environment keyword arguments", "share", f"team with reward "
                                f"{reward} (the metric is the team's)", share)
        check_int("grid", grid, 1, 256)
        check_int("history", history, 1, 1000)
        check_int("ticks", ticks, 1, s.n_ticks)
        if method is not None and method not in s.methods and method not in METHODS:
            raise ScenarioError("environment keyword arguments", "method", "a registered "
                                "method (null: the scenario's first, " + repr(s.methods[0])
                                + ")", method)
        self._setup(Problem(s), method, reward, scale, share, grid, history, ticks, render_mode)

    @classmethod
    def over(cls, episode: Episode, method: str | None, reward: str, grid: int,
             history: int, ticks: int) -> ParallelCoverageEnv:
        """The environment as it sees `episode`, a run's own (a learned policy's eyes): its
        agents all in, its samples observed from the episode's next reset on (an earlier
        view's observer of them dropped)."""
        env = cls.__new__(cls)
        episode.observers[:] = [o for o in episode.observers if not isinstance(o, Samples)]
        env._setup(episode.p, method, reward, "initial", "team", grid, history, ticks, None,
                   episode)
        env.agents = list(env.possible_agents)
        return env

    def _setup(self, p: Problem, method: str | None, reward: str, scale: str, share: str,
               grid: int, history: int, ticks: int, render_mode: str | None,
               episode: Episode | None = None) -> None:
        s = p.scenario
        self.p, self.ticks = p, ticks
        self.episode = episode or Episode(self.p, s.methods[0] if method is None else method)
        self.samples = Samples(s.team.n_robots, history)
        self.episode.observers.append(self.samples)
        self.views = Views(self.p, grid)
        self.share, self.render_mode = share, render_mode
        N = s.team.n_robots
        self.possible_agents = [f"robot_{i}" for i in range(N)]
        self.agents: list[str] = []
        self._rewards = [Reward(self.views, reward, scale)
                         for _ in range(N if share == "own" else 1)]
        self._rng: np.random.Generator | None = None  # draws the seeds of unseeded resets
        c = s.team.comm
        # who hears whom: everyone (no message model, or all), no one (none), or a disk
        self._radius = {None: np.inf, "all": np.inf, "none": -np.inf}.get(c.kind, c.radius)
        b = bounds(self.p)
        self._action = spaces.Box(-1.0, 1.0, (2,), np.float32)
        # samples: positions, values and ages; neighbours: offsets and 0 / 1
        wide = (min(b["position"][0], -1.0), max(b["position"][1], 1.0))
        self._obs_space = spaces.Dict({
            "position": box(b["position"], (2,)),
            "velocity": box(b["velocity"], (2,)),
            "time": box(b["time"], (1,)),
            "samples": box(wide, (history, 4)),
            "neighbours": box(b["offset"], (max(N - 1, 1), 3)),
            "phi_hat": box(b["value"], (grid, grid)),
        })
        self._L = np.array(self.p.size, float)
        self._spaces = {a: (self._obs_space, self._action) for a in self.possible_agents}
        self._limits = limits(self._obs_space, ("position", "velocity", "samples", "phi_hat"))

    @functools.cache  # noqa: B019 - one env's spaces, kept with it
    def observation_space(self, agent: str) -> spaces.Space:
        return self._spaces[agent][0]

    @functools.cache  # noqa: B019
    def action_space(self, agent: str) -> spaces.Space:
        return self._spaces[agent][1]

    def _observations(self) -> dict[str, dict[str, np.ndarray]]:
        ep, L, T = self.episode, self._L, self.p.duration
        x, v = ep.x, np.asarray(ep.team.velocities)
        phi = self.views.phi_hat(ep)  # (M, n, n)
        owner = ep.model.owner
        d = (x[None] - x[:, None]) / L  # [i, j] = x_j - x_i
        hears = disk(x, self._radius)
        peak = np.abs(phi).max(axis=(1, 2))[owner]  # each robot's model's, and its samples'
        scale = np.maximum(peak, self.samples.peak)
        scale = np.where(scale > 0, scale, 1.0)
        out = {}
        for i, a in enumerate(self.agents):
            others = [j for j in range(ep.N) if j != i]
            nb = np.zeros((max(ep.N - 1, 1), 3))
            if others:
                heard = hears[i, others]
                nb[: len(others), :2] = np.where(heard[:, None], d[i, others], 0.0)
                nb[: len(others), 2] = heard
            own = self.samples.view(i, ep.t) / [L[0], L[1], scale[i], T]
            own[self.samples.count:, 3] = -1.0  # no sample yet
            out[a] = clipped({"position": x[i] / L, "velocity": v[i] / self.p.u_max,
                              "time": [ep.t / T], "samples": own, "neighbours": nb,
                              "phi_hat": phi[owner[i]] / scale[i]}, self._limits)
        return out

    def reset(self, seed: int | None = None, options: dict | None = None):
        """A new episode, as CoverageEnv.reset: without a seed, the first is the scenario's
        own episode and each later one drawn from the environment's generator."""
        check_seed(seed)
        if seed is None and self._rng is None:
            seed = self.p.scenario.seed
        given = seed is not None
        if not given:
            seed = episode_seed(self._rng)
        self.agents = list(self.possible_agents)
        with numerics():
            ep = self.episode.reset(seed)  # a bad seed is refused here, by name
            if given:  # the generator of the seed, as Gymnasium's np_random
                self._rng = np.random.default_rng(seed)
            self._reset_rewards(ep)
            return self._observations(), self._infos(ep)

    def _infos(self, ep: Episode) -> dict[str, dict]:
        """Each agent's t, the episode's seed, and whether its robot has crashed (a quadrotor
        that came down: its motors are off)."""
        down = {c.robot for c in getattr(ep.team, "crashes", ())}
        return {a: {"t": ep.t, "seed": ep.seed, "crashed": i in down}
                for i, a in enumerate(self.possible_agents) if a in self.agents}

    def _reset_rewards(self, ep: Episode) -> None:
        for i, r in enumerate(self._rewards):
            r.reset(_Own(ep, i) if self.share == "own" else ep)

    def step(self, actions: dict[str, np.ndarray]):
        if not self.agents:
            raise RuntimeError("every agent is done; call reset()")
        with numerics():
            return self._step(actions)

    def _step(self, actions: dict[str, np.ndarray]):
        ep = self.episode
        if not isinstance(actions, dict):
            raise CommandError("step: expected a dict of each agent's action "
                               f"({', '.join(self.agents[:2])}, ...), got {type(actions).__name__}")
        unknown = [a for a in actions if a not in self.agents]
        if unknown:
            raise CommandError(f"step: actions for agents that are not in the episode: "
                               f"{unknown[:3]!r}; its agents are {self.agents[0]!r} .. "
                               f"{self.agents[-1]!r}")
        u = np.zeros((ep.N, 2))
        for i, a in enumerate(self.possible_agents):
            if a in actions:
                a_i = ep.commands(actions[a], f"step: {a}", (2,))
                if not np.isfinite(a_i).all():
                    raise CommandError(f"step: {a}: a command that is not finite at t = "
                                       f"{ep.t:g} s: {a_i.tolist()}")
                u[i] = velocities(a_i, ep.u_max)
        total = np.zeros(len(self._rewards))
        for _ in range(self.ticks):
            ep.step(u)
            total += [r.step(_Own(ep, i) if self.share == "own" else ep)
                      for i, r in enumerate(self._rewards)]
            if ep.done:
                break
        rewards = {a: float(total[i if self.share == "own" else 0])
                   for i, a in enumerate(self.agents)}
        obs = self._observations()
        done = ep.done
        terminations = dict.fromkeys(self.agents, False)
        truncations = dict.fromkeys(self.agents, done)
        infos = self._infos(ep)
        if done:
            self.agents = []
        return obs, rewards, terminations, truncations, infos


class _Own:
    """Robot i's view of an episode for the rewards: its own model alone."""

    def __init__(self, ep: Episode, i: int):
        self.ep, self.i = ep, i
        m = ep.model.owner[i]
        self.j, self.every, self.t, self.p = ep.j, ep.every, ep.t, ep.p
        self.phi_hat = ep.phi_hat[m: m + 1]
        self.model = _Gamma(ep.model.Gamma[m: m + 1])


class _Gamma:
    def __init__(self, Gamma: np.ndarray):
        self.Gamma = Gamma


def parallel_env(**kwargs: Any) -> ParallelCoverageEnv:
    """PettingZoo's module-level constructor (keyword arguments as ParallelCoverageEnv's)."""
    return ParallelCoverageEnv(**kwargs)
