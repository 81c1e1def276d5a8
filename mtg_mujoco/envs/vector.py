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
from ..episode import CommandError, check_seed
from .common import check_int
from .coverage import CoverageEnv

MAX_ENVS = 4096
MODES = {"next_step": AutoresetMode.NEXT_STEP, "same_step": AutoresetMode.SAME_STEP,
         "disabled": AutoresetMode.DISABLED}


def autoreset(mode: Any) -> AutoresetMode:
    """An autoreset mode: an AutoresetMode, its value ("NextStep", ...) or its name in snake
    case ("next_step", "same_step", "disabled")."""
    if isinstance(mode, str) and mode in MODES:
        return MODES[mode]
    try:
        return AutoresetMode(mode)
    except (ValueError, TypeError):
        raise ScenarioError("environment keyword arguments", "autoreset_mode", "one of "
                            + ", ".join(repr(m) for m in MODES), mode) from None


class CoverageVectorEnv(VectorEnv):
    """B CoverageEnv worlds behind Gymnasium's VectorEnv (their states: `envs[i].episode`)."""

    def __init__(self, num_envs: int = 1, autoreset_mode: str | AutoresetMode =
                 AutoresetMode.NEXT_STEP, **kwargs: Any):
        """`num_envs`: the worlds B; `autoreset_mode`: next_step, same_step or disabled;
        `kwargs`: CoverageEnv's (the scenario, its dotted keys, reward, layout, ...)."""
        self.num_envs = check_int("num_envs", num_envs, 1, MAX_ENVS)
        self.autoreset_mode = autoreset(autoreset_mode)
        # make_vec's or the caller's step limit, as gymnasium.make's TimeLimit would apply it
        limit = kwargs.pop("max_episode_steps", None)
        if limit is not None and limit != -1:
            limit = check_int("max_episode_steps", limit, 1, 2**62)
        self._limit = None if limit == -1 else limit
        first = CoverageEnv(**kwargs)
        self.envs = [first] + [first.twin() for _ in range(self.num_envs - 1)]
        self.p = first.p
        self.render_mode = first.render_mode
        self.metadata = {**first.metadata, "autoreset_mode": self.autoreset_mode}
        self.max_episode_steps = first.max_episode_steps if self._limit is None else \
            min(self._limit, first.max_episode_steps)
        self._steps = np.zeros(self.num_envs, int)  # each world's steps since its reset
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
        B = self.num_envs
        if seed is None:
            seeds: list = [None] * B
        elif isinstance(seed, int | np.integer) and not isinstance(seed, bool | np.bool_):
            seeds = [int(seed) + i for i in range(B)]
        elif isinstance(seed, list | tuple | np.ndarray) and np.ndim(seed) == 1:
            seeds = list(seed)
            if len(seeds) != B:
                raise ValueError(f"reset: expected a seed or a list of {B} seeds (one per "
                                 f"world), got a list of {len(seeds)}")
        else:
            raise ValueError(f"reset: expected a seed (an integer: world i gets seed + i) or a "
                             f"list of {B} seeds, got {seed!r}")
        for i, s in enumerate(seeds):
            try:
                check_seed(s)
            except ValueError as e:
                raise ValueError(f"reset: world {i}'s seed: {e}") from None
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
        self._steps[mask] = 0
        self._terminations[mask] = self._truncations[mask] = self._autoreset[mask] = False
        self._reset_once = True
        self._obs = concatenate(self.single_observation_space, self._each, self._obs)
        return deepcopy(self._obs), infos

    def step(self, actions):
        """Every world one step (or reset, with next_step autoreset, where it ended). Every
        world's action is checked before any world steps."""
        try:
            a = np.asarray(actions, float)
        except (TypeError, ValueError):
            raise CommandError(f"step(actions): expected a {self.action_space.shape} array of "
                               "real numbers") from None
        if a.shape != self.action_space.shape:
            raise CommandError(f"step(actions): expected a {self.action_space.shape} array "
                               f"(a row per world), got {a.shape}")
        bad = ~np.isfinite(a.reshape(self.num_envs, -1)).all(axis=1)
        if bad.any():
            raise CommandError(f"step(actions): world {int(np.argmax(bad))}'s action is not "
                               "finite")
        infos: dict[str, Any] = {}
        for i, action in enumerate(iterate(self.action_space, actions)):
            env = self.envs[i]
            if self.autoreset_mode == AutoresetMode.NEXT_STEP and self._autoreset[i]:
                self._each[i], info = env.reset()
                self._steps[i] = 0
                self._rewards[i], self._terminations[i], self._truncations[i] = 0.0, False, False
            elif self.autoreset_mode == AutoresetMode.DISABLED and self._autoreset[i]:
                raise RuntimeError(f"step: world {i} has ended; with autoreset_mode disabled, "
                                   "reset it first (options={'reset_mask': ...})")
            else:
                (self._each[i], self._rewards[i], self._terminations[i], self._truncations[i],
                 info) = env.step(action)
                self._steps[i] += 1
                if self._limit is not None and self._steps[i] >= self._limit:
                    self._truncations[i] = True  # as TimeLimit truncates
                if self.autoreset_mode == AutoresetMode.SAME_STEP and (
                        self._terminations[i] or self._truncations[i]):
                    infos = self._add_info(infos, {"final_obs": self._each[i],
                                                   "final_info": info}, i)
                    self._each[i], info = env.reset()
                    self._steps[i] = 0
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
