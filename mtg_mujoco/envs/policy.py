"""A registered method as a baseline policy: `policy(observation) -> action` on either
environment, computed from the environment's own episode (a method may read the model, the
coverage and the targets, which no observation holds in full)."""

from __future__ import annotations

import numpy as np

from ..episode import numerics
from ..problem import Problem
from .coverage import CoverageEnv
from .parallel import ParallelCoverageEnv
from .vector import CoverageVectorEnv


class MethodPolicy:
    """The commands method `name` would give in the environment's current state.

    The method keeps state of its own (a lawnmower's lanes, gaps' information), so the policy
    holds its own instance, fed each new sample of the environment's episode and started again
    when the episode is. Its actions are the commands over u_max (the environments' unit);
    through the Gymnasium environment, its rollout is `simulate()` bit for bit when `name` is
    the environment's method and u_max a power of two (u_max (u / u_max) = u exactly; else
    within a rounding of u); with another method, the team covers this method's target with
    the environment's model.
    """

    def __init__(self, name: str, env):
        base = getattr(env, "unwrapped", env)
        if isinstance(base, CoverageVectorEnv):  # a policy per world, actions stacked (B, N, 2)
            self.name, self.env = name, base
            self.worlds = [MethodPolicy(name, e) for e in base.envs]
            return
        if not isinstance(base, CoverageEnv | ParallelCoverageEnv):
            raise TypeError("MethodPolicy needs a mtg_mujoco environment, got "
                            f"{type(base).__name__}")
        self.worlds = None
        self.name, self.env = name, base
        self.ep = base.episode
        self.own = name == self.ep.name  # the episode's own method: use its instance
        self._method = None
        self._seen = (-1, -1)  # (episode id, sample index) the policy's method has taken
        Problem.method(self.ep.p, name)  # unknown names fail here, not at the first step

    def _sync(self):
        ep = self.ep
        key = (id(ep.method), ep.k)
        if self._method is None or key[0] != self._seen[0]:
            self._method = ep.p.method(self.name)
            self._seen = (key[0], -1)
            self._mu = self._mu_k = None
        if self._seen[1] != ep.k:  # a new sample: the method sees it and retargets
            self._method.measure(ep.sample)
            if self._method.adaptive or self._mu is None:
                self._mu = self._method.density(ep.phi_hat)
                self._mu_k = ep.p.basis.project(self._mu)
            self._seen = (key[0], ep.k)
        return self._method, self._mu, self._mu_k

    def commands(self) -> np.ndarray:
        """The team's velocity commands (N, 2) now [m/s], computed as a run computes them (BLAS
        on one thread)."""
        if self.worlds is not None:
            return np.stack([w.commands() for w in self.worlds])
        ep = self.ep
        if ep.j < 0:
            raise RuntimeError("MethodPolicy: reset the environment before asking for actions")
        with numerics():
            if self.own:
                return ep.method.command(ep.x, ep.mu, ep.mu_k, ep.coverage, ep.model.owner)
            method, mu, mu_k = self._sync()
            return method.command(ep.x, mu, mu_k, ep.coverage, ep.model.owner)

    def __call__(self, observation=None):
        """The action: the commands over u_max, (N, 2), each agent's (2,), or each world's
        (B, N, 2)."""
        if self.worlds is not None:
            return np.stack([w() for w in self.worlds])
        u = self.commands() / self.ep.u_max
        if isinstance(self.env, ParallelCoverageEnv):
            return {a: u[i] for i, a in enumerate(self.env.possible_agents)
                    if a in self.env.agents}
        return u
