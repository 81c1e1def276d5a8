"""The native vector environment: B worlds of one scenario in one process.

    envs = gymnasium.make_vec("mtg_mujoco/Coverage-v0", num_envs=16, scenario="moving",
                              vectorization_mode="vector_entry_point")

Its worlds are CoverageEnv's over one Problem (built once, not B times), stepped in turn in
this process: no pipes, no copies between processes. Each step equals a SyncVectorEnv of B
CoverageEnv's step for step, with the same seeds and the same autoreset mode (Gymnasium's
NEXT_STEP by default: a world that ended is reset by the next step, which ignores its action
and returns its first observation with reward 0). `reset(seed=s)` seeds world i with s + i, as
SyncVectorEnv does; the first `reset()` without a seed gives world i the scenario's seed + i
(distinct worlds, the same on every run), later ones draw from each world's own generator.
"""

from __future__ import annotations

from copy import deepcopy
from typing import Any

import numpy as np
from gymnasium.vector import AutoresetMode, VectorEnv
from gymnasium.vector.utils import batch_space, concatenate, create_empty_array, iterate

from ..config import ScenarioError
from .common import check_int
from .coverage import CoverageEnv

MAX_ENVS = 4096


class CoverageVectorEnv(VectorEnv):
    """B CoverageEnv worlds behind Gymnasium's VectorEnv (their states: `envs[i].episode`)."""

    def __init__(self, num_envs: int = 1, autoreset_mode: str | AutoresetMode =
                 AutoresetMode.NEXT_STEP, **kwargs: Any):
        """`num_envs`: the worlds B; `autoreset_mode`: next_step, same_step or disabled;
        `kwargs`: CoverageEnv's (the scenario, its dotted keys, reward, layout, ...)."""
        self.num_envs = check_int("num_envs", num_envs, 1, MAX_ENVS)
        try:
            self.autoreset_mode = AutoresetMode(autoreset_mode)
        except ValueError:
            raise ScenarioError("environment keyword arguments", "autoreset_mode", "one of "
                                + ", ".join(repr(m.value) for m in AutoresetMode),
                                autoreset_mode) from None
        kwargs.pop("max_episode_steps", None)  # make_vec's: the worlds truncate themselves
        first = CoverageEnv(**kwargs)
        self.envs = [first] + [first.twin() for _ in range(self.num_envs - 1)]
        self.p = first.p
        self.render_mode = first.render_mode
        self.metadata = {**first.metadata, "autoreset_mode": self.autoreset_mode}
        self.max_episode_steps = first.max_episode_steps
        self.single_observation_space = first.observation_space
        self.single_action_space = first.action_space
        self.observation_space = batch_space(first.observation_space, self.num_envs)
        self.action_space = batch_space(first.action_space, self.num_envs)
        self._obs = create_empty_array(self.single_observation_space, self.num_envs)
        self._each: list[Any] = [None] * self.num_envs
        self._rewards = np.zeros(self.num_envs)
        self._terminations = np.zeros(self.num_envs, bool)
        self._truncations = np.zeros(self.num_envs, bool)
        self._autoreset = np.zeros(self.num_envs, bool)
        self._reset_once = False

    # make_vec sets the spec without a step limit; the worlds have one
    _spec = None
    spec = CoverageEnv.spec

    def reset(self, *, seed: int | list[int | None] | None = None,
              options: dict[str, Any] | None = None):
        """Every world (or those of options["reset_mask"]) anew; `seed`: an int (world i gets
        seed + i), a list of B seeds or None (see the module's doc)."""
        if seed is None and not self._reset_once:
            seed = self.p.scenario.seed
        if seed is None:
            seeds: list[int | None] = [None] * self.num_envs
        elif isinstance(seed, int | np.integer) and not isinstance(seed, bool):
            seeds = [int(seed) + i for i in range(self.num_envs)]
        else:
            seeds = list(seed)
            if len(seeds) != self.num_envs:
                raise ValueError(f"reset: expected a seed or a list of {self.num_envs} seeds "
                                 f"(one per world), got {len(seeds)}")
        options = dict(options or {})
        mask = options.pop("reset_mask", None)
        if mask is None:
            mask = np.ones(self.num_envs, bool)
        elif not (isinstance(mask, np.ndarray) and mask.shape == (self.num_envs,)
                  and mask.dtype == np.bool_ and mask.any()):
            raise ValueError(f"reset: expected options['reset_mask'], a boolean array of shape "
                             f"({self.num_envs},) with a True, got {mask!r}")
        infos: dict[str, Any] = {}
        for i in np.flatnonzero(mask):
            self._each[i], info = self.envs[i].reset(seed=seeds[i], options=options or None)
            infos = self._add_info(infos, info, i)
        self._terminations[mask] = self._truncations[mask] = self._autoreset[mask] = False
        self._reset_once = True
        self._obs = concatenate(self.single_observation_space, self._each, self._obs)
        return deepcopy(self._obs), infos

    def step(self, actions):
        infos: dict[str, Any] = {}
        for i, action in enumerate(iterate(self.action_space, actions)):
            env = self.envs[i]
            if self.autoreset_mode == AutoresetMode.NEXT_STEP and self._autoreset[i]:
                self._each[i], info = env.reset()
                self._rewards[i], self._terminations[i], self._truncations[i] = 0.0, False, False
            elif self.autoreset_mode == AutoresetMode.DISABLED and self._autoreset[i]:
                raise RuntimeError(f"step: world {i} has ended; with autoreset_mode disabled, "
                                   "reset it first (options={'reset_mask': ...})")
            else:
                (self._each[i], self._rewards[i], self._terminations[i], self._truncations[i],
                 info) = env.step(action)
                if self.autoreset_mode == AutoresetMode.SAME_STEP and (
                        self._terminations[i] or self._truncations[i]):
                    infos = self._add_info(infos, {"final_obs": self._each[i],
                                                   "final_info": info}, i)
                    self._each[i], info = env.reset()
            infos = self._add_info(infos, info, i)
        self._obs = concatenate(self.single_observation_space, self._each, self._obs)
        self._autoreset = self._terminations | self._truncations
        return (deepcopy(self._obs), self._rewards.copy(), self._terminations.copy(),
                self._truncations.copy(), infos)

    def render(self):
        return tuple(env.render() for env in self.envs)

    def close_extras(self, **kwargs: Any) -> None:
        for env in self.envs:
            env.close()
