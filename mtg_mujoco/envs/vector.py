"""The native vector environment: B worlds of one scenario in one process.

    envs = gymnasium.make_vec("mtg_mujoco/Coverage-v0", num_envs=16, scenario="moving",
                              vectorization_mode="vector_entry_point")

Its worlds are the worlds of one batched episode (mtg_mujoco.batch.Batch) over one Problem
(built once, not B times), stepped together in this process: no pipes, no copies between
processes; each world's observations and rewards are a CoverageEnv's, read from its world of
the batch. Each step equals a SyncVectorEnv of B CoverageEnv's step for step, bit for bit,
with the same seeds and the same autoreset mode (Gymnasium's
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
from gymnasium.vector.utils import batch_space, concatenate, create_empty_array

from ..batch import MAX_THREADS, Batch
from ..config import ScenarioError
from ..episode import CommandError, check_seeds, real
from ..numerics import numerics
from .common import check_int, velocities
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
    """B CoverageEnv worlds of one Batch behind Gymnasium's VectorEnv (the batch: `batch`;
    world i's state as an Episode shows it: `envs[i].episode`)."""

    def __init__(self, num_envs: int = 1, autoreset_mode: str | AutoresetMode =
                 AutoresetMode.NEXT_STEP, threads: int | None = None, **kwargs: Any):
        """`num_envs`: the worlds B; `autoreset_mode`: next_step, same_step or disabled;
        `threads`: the batch's (the cores if None; the numbers do not depend on it);
        `kwargs`: CoverageEnv's (the scenario, its dotted keys, reward, layout, ...)."""
        self.num_envs = check_int("num_envs", num_envs, 1, MAX_ENVS)
        self.autoreset_mode = autoreset(autoreset_mode)
        # make_vec's or the caller's step limit, as gymnasium.make's TimeLimit would apply it
        limit = kwargs.pop("max_episode_steps", None)
        if limit is not None and limit != -1:
            limit = check_int("max_episode_steps", limit, 1, 2**62)
        self._limit = None if limit == -1 else limit
        first = CoverageEnv(**kwargs)
        self.p = first.p
        if threads is not None:
            threads = check_int("threads", threads, 1, MAX_THREADS)
        self.batch = Batch(self.p, first._method, self.num_envs, threads)
        self.envs = [first.twin(self.batch.view(i)) for i in range(self.num_envs)]
        first.close()
        self._ticks = first.ticks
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
        check_seeds(seeds)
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
        """Every world one step (or reset, with next_step autoreset, where it ended): the
        worlds that step hold their actions over `ticks` control ticks of the batch together.
        Every world's action is checked before any world steps."""
        shape = self.action_space.shape
        a = real(actions, "step(actions)", shape, f"a {shape} array (a row per world)")
        # the worlds that ended at the last step (same_step: reset already, they step on);
        # their actions are ignored, as SyncVectorEnv ignores them, whatever they hold
        ended = self._autoreset & (self.autoreset_mode != AutoresetMode.SAME_STEP)
        bad = ~np.isfinite(a.reshape(self.num_envs, -1)).all(axis=1) & ~ended
        if bad.any():
            raise CommandError(f"step(actions): world {int(np.argmax(bad))}'s action is not "
                               "finite")
        if self.autoreset_mode == AutoresetMode.DISABLED and ended.any():
            raise RuntimeError(f"step: world {int(np.argmax(ended))} has ended; with "
                               "autoreset_mode disabled, reset it first (options="
                               "{'reset_mask': ...})")
        infos: dict[str, Any] = {}
        for i in np.flatnonzero(ended):  # next_step: the step that resets, its action ignored
            self._each[i], info = self.envs[i].reset()
            self._steps[i] = 0
            self._rewards[i], self._terminations[i], self._truncations[i] = 0.0, False, False
            infos = self._add_info(infos, info, i)
        rewards = self._hold(a, ~ended)
        for i in np.flatnonzero(~ended):
            env = self.envs[i]
            with numerics():  # as CoverageEnv.step observes
                self._each[i], info = env._obs(), env._info()
            self._rewards[i] = rewards[i]
            self._terminations[i], self._truncations[i] = False, env.episode.done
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

    def _hold(self, a: np.ndarray, on: np.ndarray) -> list[float]:
        """The worlds `on` hold their actions a (B, N, 2) over the step's ticks, stepped as one
        batch; each world's reward, summed over its ticks as its CoverageEnv sums them."""
        b, rewards = self.batch, [0.0] * self.num_envs
        if not on.any():
            return rewards
        u = velocities(a, self.p.u_max)
        with numerics():
            for _ in range(self._ticks):
                live = on & ~b.done
                if not live.any():
                    break
                b.step(u, live, "step(action)")
                for i in np.flatnonzero(live):
                    rewards[i] += self.envs[i].reward.step(self.envs[i].episode)
        return rewards

    def render(self):
        return tuple(env.render() for env in self.envs)

    def close_extras(self, **kwargs: Any) -> None:
        for env in self.envs:
            env.close()
        self.batch.close()
