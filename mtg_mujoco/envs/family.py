"""A family of fields as one environment: each episode on a member of the `train` (or `test`)
family, so that a learner sees many fields and is judged on others.

    env = gymnasium.make("mtg_mujoco/CoverageFamily-v0", family="train", scenario="random",
                         **{"dynamics.backend": "ideal"})

Each reset draws the member from the environment's generator (or takes `options={"member":
k}`) and starts that member's CoverageEnv with a seed drawn from the same generator, so a
seeded reset fixes the member and the episode. The members' Problems are built once per
process and shared by every environment of the family (a vector environment's worlds); each
environment keeps its own CoverageEnv of each member it has met. Observations, actions and
rewards are CoverageEnv's (the members differ only in their fields), and `info["member"]`
says which member the episode is on.
"""

from __future__ import annotations

from typing import Any

import gymnasium as gym

from ..config import ScenarioError
from ..core.families import FAMILY_SIZE, STREAMS
from ..problem import Problem
from ..scenario import Scenario, replace
from .common import check_int, make_scenario
from .coverage import CoverageEnv

SETTINGS = ("reward", "scale", "grid", "ticks", "layout", "window", "render_mode")
_PROBLEMS: dict[tuple, Problem] = {}  # (scenario's settings, family, member) -> its Problem


def member_keys(family: str, k: int) -> dict[str, Any]:
    return {"field.kind": "family", "field.family": family, "field.index": k}


def key(s: Scenario, family: str, k: int) -> tuple:
    return repr(s.to_dict()), family, k


def problem(s: Scenario, family: str, k: int) -> Problem:
    """Member k's Problem, built once per process."""
    if key(s, family, k) not in _PROBLEMS:
        _PROBLEMS[key(s, family, k)] = Problem(replace(s, **member_keys(family, k)))
    return _PROBLEMS[key(s, family, k)]


class CoverageFamilyEnv(gym.Env):
    """CoverageEnv on a family's members, one episode each (see the module's doc)."""

    metadata = CoverageEnv.metadata

    def __init__(self, scenario: str | Scenario = "random", family: str = "train",
                 members: int = FAMILY_SIZE, method: str | None = None, **kwargs: Any):
        """`family`: train or test; `members`: draw from members 0..members-1; `method` and
        `kwargs`: CoverageEnv's (its settings, and dotted scenario keys)."""
        if family not in STREAMS:
            raise ScenarioError("environment keyword arguments", "family", "train or test",
                                family)
        self.members = check_int("members", members, 1, FAMILY_SIZE)
        settings = {k: kwargs.pop(k) for k in SETTINGS if k in kwargs}
        self.scenario, self.family = make_scenario(scenario, kwargs), family
        # the first member's environment checks the settings; the others share them
        s0 = replace(self.scenario, **member_keys(family, 0))
        first = CoverageEnv(s0, method, **settings)
        _PROBLEMS.setdefault(key(self.scenario, family, 0), first.p)
        self._envs: dict[int, CoverageEnv] = {0: first}
        self.observation_space, self.action_space = first.observation_space, first.action_space
        self.render_mode = first.render_mode
        self.current, self.member = first, 0

    def _env(self, k: int) -> CoverageEnv:
        if k not in self._envs:
            env = CoverageEnv.__new__(CoverageEnv)
            env._setup(problem(self.scenario, self.family, k), *self._envs[0]._settings)
            self._envs[k] = env
        return self._envs[k]

    @property
    def episode(self):
        return self.current.episode

    def reset(self, *, seed: int | None = None, options: dict | None = None):
        super().reset(seed=seed)
        k = (options or {}).get("member")
        k = int(self.np_random.integers(self.members)) if k is None else \
            check_int("member", k, 0, self.members - 1)
        self.current, self.member = self._env(k), k
        obs, info = self.current.reset(seed=int(self.np_random.integers(2**31 - 1)))
        return obs, {**info, "member": k}

    def step(self, action):
        obs, r, terminated, truncated, info = self.current.step(action)
        return obs, r, terminated, truncated, {**info, "member": self.member}

    def render(self):
        return self.current.render()

    def close(self):
        for env in self._envs.values():
            env.close()
