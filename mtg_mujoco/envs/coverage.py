"""The Gymnasium environment: one agent commands the whole team, one control tick a step.

    env = gymnasium.make("mtg_mujoco/Coverage-v0", scenario="moving", reward="ergodic",
                         **{"team.n_robots": 8, "dynamics.backend": "ideal"})

Action: the team's velocity commands, Box (N, 2) in [-u_max, u_max] per axis; the episode clips
each robot's to |u_i| <= u_max. Observation (a Dict, float32): `positions` and `velocities`
(N, 2) [m, m/s], `time` (1,) [s], `phi_hat` (n, n), the team's model on a coarse grid over
A, [ix, iy], in units of the truth's peak at t = 0, and `deficit` (n, n), sum_k (mu_k - c_k)
f_k(x) times |A|: where the team owes coverage of its target. Truncated at T; never terminated.
"""

from __future__ import annotations

from typing import Any

import gymnasium as gym
import numpy as np
from gymnasium import spaces

from ..config import ScenarioError
from ..episode import Episode, numerics
from ..problem import Problem
from ..registry import METHODS
from ..schema import Scenario
from .common import (
    REWARDS,
    Renders,
    Reward,
    Views,
    bounds,
    box,
    check_choice,
    check_int,
    clipped,
    limits,
    make_scenario,
)


class CoverageEnv(Renders, gym.Env):
    """A thin adapter over the project's own Episode (its state: `env.episode`)."""

    metadata = {"render_modes": ["rgb_array"], "render_fps": 10}

    def __init__(self, scenario: str | Scenario = "moving", method: str | None = None,
                 reward: str = "ergodic", grid: int = 16, ticks: int = 1,
                 render_mode: str | None = None, **overrides: Any):
        """`method`: the registered method whose target the team covers (and whose commands
        `MethodPolicy` gives); the scenario's first if None. `grid`: cells per axis of the
        coarse views. `ticks`: control ticks per step, the action held over them and their
        rewards added (1: a step is a tick). `overrides`: dotted scenario keys."""
        s = make_scenario(scenario, overrides)
        check_choice("reward", reward, REWARDS)
        check_choice("render_mode", render_mode, (None, *self.metadata["render_modes"]))
        check_int("grid", grid, 1, 256)
        self.ticks = check_int("ticks", ticks, 1, s.n_ticks)
        self.p = Problem(s)
        if method is not None and method not in s.methods and method not in METHODS:
            raise ScenarioError("environment keyword arguments", "method", "a registered "
                                "method (null: the scenario's first, " + repr(s.methods[0])
                                + ")", method)
        self.episode = Episode(self.p, s.methods[0] if method is None else method)
        self.views = Views(self.p, grid)
        self.render_mode = render_mode
        self.reward = Reward(self.views, reward)
        self.metadata = {**self.metadata, "render_fps": 1.0 / (ticks * s.rates.control_dt)}
        N, u = s.team.n_robots, s.team.u_max
        self.action_space = spaces.Box(-u, u, (N, 2), np.float32)
        b = bounds(self.p)
        self.observation_space = spaces.Dict({
            "positions": box(b["position"], (N, 2)),
            "velocities": box(b["velocity"], (N, 2)),
            "time": box((0.0, s.duration), (1,)),
            "phi_hat": box(b["value"], (grid, grid)),
            "deficit": box(b["deficit"], (grid, grid)),
        })
        self._limits = limits(self.observation_space, ("velocities", "phi_hat"))

    def _obs(self) -> dict[str, np.ndarray]:
        ep, v = self.episode, self.views
        return clipped({"positions": ep.x, "velocities": ep.team.velocities, "time": [ep.t],
                        "phi_hat": v.team_phi_hat(ep), "deficit": v.deficit(ep)}, self._limits)

    def _info(self) -> dict[str, float]:
        """t, and the model's NRMSE against the truth at the latest sample instant (as the
        metrics of a run: the model changes only there)."""
        ep = self.episode
        if self._nrmse[0] != ep.k:
            self._nrmse = (ep.k, self.views.nrmse(ep))
        return {"t": ep.t, "nrmse": self._nrmse[1]}

    def reset(self, *, seed: int | None = None, options: dict | None = None):
        """A new episode; `seed` sets the starts, the noise and the messages (the scenario's
        seed if None)."""
        super().reset(seed=seed)
        with numerics():
            self.episode.reset(seed)
            self.reward.reset(self.episode)
            self._nrmse = (-1, np.nan)
            return self._obs(), self._info()

    def step(self, action):
        ep = self.episode
        u, r = ep.commands(action, "step(action)"), 0.0
        with numerics():
            for _ in range(self.ticks):
                ep.step(u)
                r += self.reward.step(ep)
                if ep.done:
                    break
            return self._obs(), r, False, ep.done, self._info()
