"""The Gymnasium environment: one agent commands the whole team, one control tick a step.

    env = gymnasium.make("mtg_mujoco/Coverage-v0", scenario="moving", reward="ergodic",
                         **{"team.n_robots": 8, "dynamics.backend": "ideal"})

Action: Box (N, 2) in [-1, 1], each robot's velocity over u_max; the episode clips each robot's
to the unit disc (|u_i| <= u_max). Observation, float32, every entry of order one: `positions`
(N, 2) over L (0..1 inside A), `velocities` (N, 2) over u_max, `time` (1,) over T, `phi_hat`
(n, n), the team's model on a coarse grid over A, [ix, iy], over its own peak magnitude, and
`deficit` (n, n), sum_k (mu_k - c_k) f_k(x) |A| over its largest magnitude at the reset: where
the team owes coverage of its target. Layouts: a Dict of those (`dict`), the same flattened by
Gymnasium (`flat`), or a row per robot (`egocentric`). Truncated at T; never terminated.
"""

from __future__ import annotations

import dataclasses
import math
from typing import Any

import gymnasium as gym
import numpy as np
from gymnasium import spaces

from ..config import ScenarioError
from ..episode import Episode, check_seed, numerics
from ..problem import Problem
from ..registry import METHODS
from ..schema import Scenario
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
    peaked,
    velocities,
)

LAYOUTS = ("dict", "flat", "egocentric")


class CoverageEnv(Renders, gym.Env):
    """A thin adapter over the project's own Episode (its state: `env.episode`)."""

    metadata = {"render_modes": ["rgb_array"], "render_fps": 10}
    _spec = None

    def __init__(self, scenario: str | Scenario = "moving", method: str | None = None,
                 reward: str = "ergodic", scale: str = "initial", grid: int = 16,
                 ticks: int = 1, layout: str = "dict", window: int = 5,
                 render_mode: str | None = None, **overrides: Any):
        """`method`: the registered method whose target the team covers (and whose commands
        `MethodPolicy` gives); the scenario's first if None. `reward`, `scale`: see Reward.
        `grid`: cells per axis of the coarse views. `ticks`: control ticks per step, the action
        held over them and their rewards added (1: a step is a tick). `layout`: dict, flat or
        egocentric; `window`: cells per side of each robot's egocentric patch. `overrides`:
        dotted scenario keys."""
        s = make_scenario(scenario, overrides)
        check_choice("reward", reward, REWARDS)
        check_choice("scale", scale, SCALES)
        check_choice("layout", layout, LAYOUTS)
        check_choice("render_mode", render_mode, (None, *self.metadata["render_modes"]))
        grid, window = check_int("grid", grid, 1, 256), check_int("window", window, 1, 255)
        if window % 2 == 0:
            raise ScenarioError("environment keyword arguments", "window", "an odd number of "
                                "cells (the robot's at its centre)", window)
        ticks = check_int("ticks", ticks, 1, s.n_ticks)
        if method is not None and method not in s.methods and method not in METHODS:
            raise ScenarioError("environment keyword arguments", "method", "a registered "
                                "method (null: the scenario's first, " + repr(s.methods[0])
                                + ")", method)
        self._setup(Problem(s), method, reward, scale, grid, ticks, layout, window,
                    render_mode)

    def twin(self, episode=None) -> CoverageEnv:
        """A new environment of the same Problem and settings, with an episode of its own (a
        vector environment's world: the Problem is built once); `episode`: one made for it
        (a batch's world), else a new Episode."""
        env = CoverageEnv.__new__(CoverageEnv)
        env._setup(self.p, *self._settings, episode=episode)
        return env

    def _setup(self, p: Problem, method: str | None, reward: str, scale: str, grid: int,
               ticks: int, layout: str, window: int, render_mode: str | None,
               episode=None) -> None:
        s = p.scenario
        self._settings = (method, reward, scale, grid, ticks, layout, window, render_mode)
        self.p, self.ticks = p, int(ticks)
        self._method = s.methods[0] if method is None else method
        self.episode = Episode(self.p, self._method) if episode is None else episode
        self.views = Views(self.p, grid)
        self.render_mode, self.layout, self.window = render_mode, layout, window
        self.reward = Reward(self.views, reward, scale)
        self.metadata = {**type(self).metadata,
                         "render_fps": 1.0 / (self.ticks * s.rates.control_dt)}
        self.max_episode_steps = math.ceil(s.n_ticks / self.ticks)
        N = s.team.n_robots
        self.action_space = spaces.Box(-1.0, 1.0, (N, 2), np.float32)
        b = bounds(self.p)
        self._dict = spaces.Dict({
            "positions": box(b["position"], (N, 2)),
            "velocities": box(b["velocity"], (N, 2)),
            "time": box(b["time"], (1,)),
            "phi_hat": box(b["value"], (grid, grid)),
            "deficit": box(b["deficit"], (grid, grid)),
        })
        self._limits = limits(self._dict, ("positions", "velocities", "deficit"))
        if layout == "dict":
            self.observation_space = self._dict
        elif layout == "flat":
            self.observation_space = spaces.flatten_space(self._dict)
        else:
            w2 = window * window
            lo = np.concatenate([[b["position"][0]] * 2, [b["velocity"][0]] * 2, [0.0],
                                 [b["offset"][0]] * 2 * (N - 1), [b["value"][0]] * w2,
                                 [b["deficit"][0]] * w2])
            hi = np.concatenate([[b["position"][1]] * 2, [b["velocity"][1]] * 2, [1.0],
                                 [b["offset"][1]] * 2 * (N - 1), [b["value"][1]] * w2,
                                 [b["deficit"][1]] * w2])
            self.observation_space = spaces.Box(np.tile(lo, (N, 1)).astype(np.float32),
                                                np.tile(hi, (N, 1)).astype(np.float32),
                                                dtype=np.float32)
        L = np.array(self.p.size, float)
        self._scale = {"positions": L, "velocities": self.p.u_max, "time": s.duration}
        self._deficit = 1.0  # the deficit's largest magnitude at the reset
        self._reset_once = False

    # Gymnasium's make() sets the spec without a step limit; the episode has one
    @property
    def spec(self):
        return self._spec

    @spec.setter
    def spec(self, spec) -> None:
        if spec is not None and spec.max_episode_steps is None:
            spec = dataclasses.replace(spec, max_episode_steps=self.max_episode_steps)
        self._spec = spec

    def _views(self) -> dict[str, np.ndarray]:
        ep, v, k = self.episode, self.views, self._scale
        return clipped({"positions": ep.x / k["positions"],
                        "velocities": np.asarray(ep.team.velocities) / k["velocities"],
                        "time": [ep.t / k["time"]], "phi_hat": peaked(v.team_phi_hat(ep)),
                        "deficit": v.deficit(ep) / self._deficit}, self._limits)

    def _obs(self):
        obs = self._views()
        if self.layout == "dict":
            return obs
        if self.layout == "flat":
            return spaces.flatten(self._dict, obs)
        return self._egocentric(obs)

    def _egocentric(self, obs: dict[str, np.ndarray]) -> np.ndarray:
        """A row per robot: its position, velocity, the time, the others' offsets in index
        order, and the window x window cells of phi_hat and of the deficit around it (the
        coarse grid's spacing, nearest cell; 0 beyond A)."""
        x, N, n, w = obs["positions"], len(obs["positions"]), self.views.n, self.window
        others = np.array([[j for j in range(N) if j != i] for i in range(N)], int)
        offsets = (x[others] - x[:, None]).reshape(N, -1) if N > 1 else np.zeros((N, 0))
        steps = (np.arange(w) - w // 2) / n  # the patch's cells, in units of L
        cx = np.floor((x[:, 0, None] + steps) * n).astype(int)  # (N, w)
        cy = np.floor((x[:, 1, None] + steps) * n).astype(int)
        inside = ((cx >= 0) & (cx < n))[:, :, None] & ((cy >= 0) & (cy < n))[:, None, :]
        ix, iy = np.clip(cx, 0, n - 1)[:, :, None], np.clip(cy, 0, n - 1)[:, None, :]
        patches = [np.where(inside, obs[k][ix, iy], 0.0).reshape(N, -1)
                   for k in ("phi_hat", "deficit")]
        rows = np.concatenate([x, obs["velocities"], np.repeat(obs["time"][None], N, 0),
                               offsets, *patches], axis=1)
        lo, hi = self.observation_space.low, self.observation_space.high
        return np.minimum(np.maximum(rows.astype(np.float32), lo), hi)

    def scale_deficit(self) -> None:
        """The deficit's scale: its largest magnitude now (an episode's start)."""
        self._deficit = 1.0
        self._deficit = float(np.abs(self.views.deficit(self.episode)).max()) or 1.0

    def _info(self) -> dict[str, float]:
        """t, the episode's seed, the model's NRMSE against the truth at the latest sample
        instant (as the metrics of a run: the model changes only there) and the robots that
        have crashed so far (a quadrotor that came down; its motors are off)."""
        ep = self.episode
        if self._nrmse[0] != ep.k:
            self._nrmse = (ep.k, self.views.nrmse(ep))
        return {"t": ep.t, "seed": ep.seed, "nrmse": self._nrmse[1],
                "crashes": len(getattr(ep.team, "crashes", ()))}

    def reset(self, *, seed: int | None = None, options: dict | None = None):
        """A new episode; `seed` sets the starts, the noise and the messages. Without one, the
        first reset is the scenario's own episode (its seed) and each later one a new episode
        drawn from the environment's generator (seeded by the last seed given)."""
        check_seed(seed)  # before the generator is touched: a refused seed changes nothing
        if seed is None and not self._reset_once:
            seed = self.p.scenario.seed
        if seed is None:
            seed = episode_seed(self.np_random)
        else:
            super().reset(seed=int(seed))
        self._reset_once = True
        with numerics():
            self.episode.reset(seed)
            self.reward.reset(self.episode)
            self.scale_deficit()
            self._nrmse = (-1, np.nan)
            return self._obs(), self._info()

    def step(self, action):
        ep = self.episode
        u, r = velocities(ep.commands(action, "step(action)"), ep.u_max), 0.0
        with numerics():
            for _ in range(self.ticks):
                ep.step(u, "step(action)")
                r += self.reward.step(ep)
                if ep.done:
                    break
            return self._obs(), r, False, ep.done, self._info()
