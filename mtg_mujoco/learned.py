"""A trained policy as a coverage method: `methods: [learned]` with `learned.policy: FILE`.

A policy file (.npz) holds a multilayer perceptron's weights and what it was trained on: the
environment's settings (layout, coarse grid, egocentric window, ticks a step, the method whose
target the team covered), the team's size, A's size and the observation's shape. Run as a
method, the policy sees exactly what the environment showed it in training: the observation is
made by the environment's own code (`CoverageEnv._obs`) over the run's episode, so nothing is
re-implemented; it acts every `ticks` control ticks and its action is held in between, as in
training; the team covers the target of the method it was trained with. Inference is numpy
alone: a run needs no learning library.

The network: x -> tanh(W_1 x + b_1) -> ... -> W_L h + b_L, the mean action (the policy's
deterministic part), clipped to [-1, 1] and then, per robot, to the unit disc (velocities over
u_max). Layout `flat`: one network for the team, (obs) -> (N, 2); `egocentric`: one network
shared by the robots, each row of the observation to its own (2,); `parallel`: one network
shared by the agents of the PettingZoo environment, each agent's own observation (flattened in
Gymnasium's order) to its (2,), what a robot sees of the others being what team.comm lets it
hear.
"""

from __future__ import annotations

import json
from dataclasses import dataclass, field
from pathlib import Path

import numpy as np
from gymnasium import spaces

from .config import ConfigError, option
from .core.methods import Context
from .core.sensor import Sample
from .envs.common import REWARDS, velocities
from .envs.coverage import CoverageEnv
from .envs.parallel import ParallelCoverageEnv

FORMAT = 1
LAYOUTS = ("flat", "egocentric", "parallel")  # parallel: PettingZoo's, an agent per robot
TARGETS = ("adaptive", "uniform")  # targets without settings of their own


@dataclass
class Policy:
    """A trained multilayer perceptron and what it was trained on (see the module's doc)."""

    weights: list[np.ndarray]  # W_1 (in, h_1), ..., W_L (h_{L-1}, out)
    biases: list[np.ndarray]
    env: dict  # layout, grid, window, ticks, method, reward
    team: int
    size: tuple[float, float]
    observation: tuple[int, ...]
    trained: dict = field(default_factory=dict)  # how: library, steps, seeds, wall time

    def act(self, obs: np.ndarray) -> np.ndarray:
        """The mean action of observations (..., in) -> (..., out), in [-1, 1]."""
        h = np.asarray(obs, np.float32)
        for i, (W, b) in enumerate(zip(self.weights, self.biases, strict=True)):
            h = h @ W + b
            if i < len(self.weights) - 1:
                h = np.tanh(h)
        return np.clip(h, -1.0, 1.0)

    def save(self, path: str | Path) -> None:
        meta = {"format": FORMAT, "env": self.env, "team": self.team, "size": list(self.size),
                "observation": list(self.observation), "trained": self.trained,
                "layers": len(self.weights)}
        arrays = {f"W{i}": W for i, W in enumerate(self.weights)}
        arrays.update({f"b{i}": b for i, b in enumerate(self.biases)})
        path = Path(path)
        tmp = path.with_name(f".{path.stem}.part.npz")
        np.savez(tmp, meta=np.array(json.dumps(meta)), **arrays)
        tmp.replace(path)

    @classmethod
    def load(cls, path: str | Path) -> Policy:
        """The policy in `path`, or ConfigError naming `learned.policy` and what is wrong."""
        key = "learned.policy"
        try:
            with np.load(path, allow_pickle=False) as z:
                meta = json.loads(str(z["meta"]))
                n = int(meta["layers"]) if isinstance(meta, dict) else 0
                arrays = [z[f"{k}{i}"] for i in range(n) for k in "Wb"]
        except Exception as e:  # noqa: BLE001 - a broken file fails in many ways (zip, json)
            why = str(e).splitlines()[0][:80] if str(e) else ""
            raise ConfigError(key, "a policy file written by `experiments learn` "
                              f"({type(e).__name__}: {why})", str(path)) from None
        if not isinstance(meta, dict) or meta.get("format") != FORMAT:
            raise ConfigError(key, f"a policy file of format {FORMAT}",
                              meta.get("format") if isinstance(meta, dict) else meta)
        if any(a.dtype.kind not in "fiu" for a in arrays):  # no complex, no objects
            raise ConfigError(key, "a network of real weights", [str(a.dtype) for a in arrays])
        described(meta, key)
        p = cls([a.astype(np.float32) for a in arrays[0::2]],
                [a.astype(np.float32) for a in arrays[1::2]], meta["env"], meta["team"],
                tuple(float(v) for v in meta["size"]), tuple(meta["observation"]),
                meta.get("trained") or {})
        p._check(key)
        return p

    def _check(self, key: str) -> None:
        shapes = [(W.shape, b.shape) for W, b in zip(self.weights, self.biases, strict=True)]
        chained = all(W.ndim == 2 and b.shape == (W.shape[1],) for W, b in
                      zip(self.weights, self.biases, strict=True)) and all(
            a.shape[1] == b.shape[0] for a, b in zip(self.weights, self.weights[1:]))
        finite = all(np.isfinite(a).all() for a in (*self.weights, *self.biases))
        if not self.weights or not chained or not finite:
            raise ConfigError(key, "a network of finite weights whose layers chain", shapes)
        layout = self.env["layout"]
        out = self.weights[-1].shape[1]
        want = 2 * self.team if layout == "flat" else 2
        inputs = self.observation[-1] if self.observation else -1
        if out != want or self.weights[0].shape[0] != inputs:
            raise ConfigError(key, f"a network from its observation ({inputs}) to "
                              f"{want} actions", [W.shape for W in self.weights])


def _int(lo: int, hi: int):
    return lambda v: isinstance(v, int) and not isinstance(v, bool) and lo <= v <= hi


# what a policy file must say it was trained on: key -> (check, what it must be)
ENV_KEYS = {
    "layout": (lambda v: v in LAYOUTS, f"one of {', '.join(LAYOUTS)}"),
    "grid": (_int(1, 256), "an integer in [1, 256]"),
    "ticks": (_int(1, 10**9), "a positive integer"),
    "method": (lambda v: v in TARGETS, f"one of {', '.join(TARGETS)}"),
}
ENV_OPTIONAL = {
    "window": (lambda v: _int(1, 255)(v) and v % 2 == 1, "an odd integer in [1, 255]"),
    "history": (_int(1, 1000), "an integer in [1, 1000]"),
    "reward": (lambda v: v in REWARDS, f"one of {', '.join(REWARDS)}"),
}


def described(meta: dict, key: str) -> None:
    """The metadata's keys and their types (ConfigError naming `key` and the first wrong)."""
    env = meta.get("env")
    if not isinstance(env, dict):
        raise ConfigError(key, "a policy file whose env says how it was trained", env)
    for name, (ok, what) in (*ENV_KEYS.items(), *ENV_OPTIONAL.items()):
        if (name in ENV_KEYS or name in env) and not ok(env.get(name)):
            raise ConfigError(key, f"a policy file whose env.{name} is {what}", env.get(name))
    size, obs = meta.get("size"), meta.get("observation")
    if not _int(1, 10**6)(meta.get("team")):
        raise ConfigError(key, "a policy file whose team is a positive integer",
                          meta.get("team"))
    if not (isinstance(size, list) and len(size) == 2 and all(
            isinstance(v, int | float) and not isinstance(v, bool) and v > 0 for v in size)):
        raise ConfigError(key, "a policy file whose size is [Lx, Ly] in m", size)
    if not (isinstance(obs, list) and obs and all(_int(1, 10**7)(v) for v in obs)):
        raise ConfigError(key, "a policy file whose observation is a shape", obs)


class Learned:
    """A trained policy's commands (see the module's doc)."""

    section = "learned"

    @dataclass(frozen=True)
    class Config:
        policy: str | None = option(None, None, "the policy file (.npz) `experiments learn` "
                                    "wrote, relative to the scenario file")

    @staticmethod
    def check(cfg: Config, ctx: Context) -> None:
        Learned.trained(cfg, ctx)

    @staticmethod
    def trained(cfg: Config, ctx: Context) -> Policy:
        """The policy, refused in one line naming what differs from this scenario."""
        if cfg is None or cfg.policy is None:
            raise ConfigError("learned.policy", "the policy file to run (methods: [learned])")
        pol = Policy.load(cfg.policy)
        size = (ctx.grid.Lx, ctx.grid.Ly)
        if pol.team != ctx.n_robots:
            raise ConfigError("learned.policy", f"a policy for {ctx.n_robots} robots "
                              f"(team.n_robots; it was trained for {pol.team})", cfg.policy)
        if not np.allclose(pol.size, size):
            raise ConfigError("learned.policy", f"a policy for A of {size[0]:g} x {size[1]:g} "
                              f"m (domain.size; it was trained on {pol.size[0]:g} x "
                              f"{pol.size[1]:g} m)", cfg.policy)
        return pol

    def __init__(self, ctx: Context, cfg: Config):
        from .registry import METHODS

        self.policy = self.trained(cfg, ctx)
        self.target = METHODS.get(self.policy.env["method"])(ctx, None)
        self.adaptive = self.target.adaptive
        self.ticks = int(self.policy.env.get("ticks", 1))
        self.u_max, self.view, self.j, self.u = ctx.u_max, None, 0, None

    def bind(self, ep) -> None:
        """See the run's episode (an Episode, or a batch's World) as the environment did."""
        e = self.policy.env
        if e["layout"] == "parallel":
            if not hasattr(ep, "observers"):
                raise ConfigError("learned.policy", "a flat or egocentric policy in a batch "
                                  "of worlds (a parallel one's robots observe their own "
                                  "samples, which a world of a batch does not keep)")
            env = ParallelCoverageEnv.over(ep, e["method"], e.get("reward", "ergodic"),
                                           e["grid"], e.get("history", 8), self.ticks)
            space = env._obs_space
            shape = spaces.flatten_space(space).shape
            self.observe = lambda: np.stack([spaces.flatten(space, o)
                                             for o in env._observations().values()])
        else:
            env = CoverageEnv.__new__(CoverageEnv)
            env._setup(ep.p, e["method"], e.get("reward", "ergodic"), "initial", e["grid"],
                       self.ticks, e["layout"], e.get("window", 5), None, episode=ep)
            shape = env.observation_space.shape
            self.observe = env._obs
        if tuple(shape) != tuple(self.policy.observation):
            raise ConfigError("learned.policy", f"a policy for observations of shape {shape} "
                              f"(it was trained on {tuple(self.policy.observation)})")
        self.view, self.j = env, 0

    def density(self, phi_hat: np.ndarray) -> np.ndarray:
        return self.target.density(phi_hat)

    def measure(self, sample: Sample) -> None:
        self.target.measure(sample)

    def command(self, x: np.ndarray, mu: np.ndarray, mu_k: np.ndarray, smc,
                owner: np.ndarray) -> np.ndarray:
        if self.view is None:
            raise RuntimeError("learned: bind(episode) first (the Episode does it)")
        if self.j % self.ticks == 0:
            if self.j == 0 and isinstance(self.view, CoverageEnv):  # as its reset does
                self.view.scale_deficit()
            a = self.policy.act(self.observe()).reshape(len(x), 2)
            self.u = velocities(a.astype(np.float64), self.u_max)
        self.j += 1
        return self.u
