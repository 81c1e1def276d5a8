"""What both environments share: the scenario from keyword arguments, the coarse views of the
model and of the coverage, the rewards, and the frames."""

from __future__ import annotations

import math
from pathlib import Path
from typing import Any

import numpy as np

from ..core.methods import relative_uncertainty
from ..core.metrics import nrmse
from ..episode import Episode
from ..problem import Problem
from ..scenario import Scenario, ScenarioError, load_scenario, replace

REWARDS = ("ergodic", "nrmse", "information")
BIG = 1e6  # the bound of what has none of its own (a model's values, in units of phi's peak)


def bounds(p: Problem) -> dict[str, tuple[float, float]]:
    """Finite bounds of the observed quantities. A robot starts in A and moves at most u_max:
    it stays within u_max T of A; its velocity within 4 u_max (only a collision exceeds
    u_max: velocities are clipped to it, as model values to BIG)."""
    Lx, Ly = p.size
    reach = p.u_max * p.duration
    far = max(Lx, Ly) + reach
    # |mu_k|, |c_k| and |f_k| are at most max |f_k| (1 / h_k for the cosine basis; the largest
    # cell value for the Laplacian one, whose interpolant mixes cell values): the deficit's bound
    basis = p.basis
    peak2 = np.abs(basis.f).max(axis=(1, 2)) ** 2 if hasattr(basis, "f") else 1.0 / basis.norm2
    owed = float(Lx * Ly * (2.0 * peak2).sum())
    return {"position": (-reach, far), "velocity": (-4 * p.u_max, 4 * p.u_max),
            "offset": (-far - reach, far + reach), "time": (-1.0, p.duration),
            "value": (-BIG, BIG), "deficit": (-owed, owed)}


def box(spec: tuple[float, float], shape: tuple[int, ...]):
    from gymnasium import spaces

    return spaces.Box(np.float32(spec[0]), np.float32(spec[1]), shape, np.float32)


def limits(space, keys: tuple[str, ...]) -> dict[str, tuple[np.float32, np.float32]]:
    """The scalar bounds of the boxes `keys` of a Dict space: those a value may leave (every
    box here has one low and one high)."""
    return {k: (space[k].low.flat[0], space[k].high.flat[0]) for k in keys}


def clipped(obs: dict[str, np.ndarray], lims: dict[str, tuple[np.float32, np.float32]]
            ) -> dict[str, np.ndarray]:
    """Each entry as a new float32 array; those in `lims` clipped to their bounds (by the two
    ufuncs: np.clip's checks cost twice their work on arrays this small)."""
    out = {}
    for k, v in obs.items():
        a = np.array(v, np.float32)
        if k in lims:
            lo, hi = lims[k]
            np.minimum(np.maximum(a, lo, out=a), hi, out=a)
        out[k] = a
    return out


def make_scenario(scenario: str | Scenario, overrides: dict[str, Any]) -> Scenario:
    """A packaged scenario's name, a file or a Scenario, with dotted-key overrides given as
    keyword arguments ("team.n_robots": 8, or team__n_robots=8, not both)."""
    if not isinstance(scenario, str | Path | Scenario):
        raise ScenarioError("environment keyword arguments", "scenario", "a packaged "
                            "scenario's name, a scenario file or a Scenario", scenario)
    s = load_scenario(scenario) if not isinstance(scenario, Scenario) else scenario
    changes: dict[str, Any] = {}
    for k, v in overrides.items():
        key = k.replace("__", ".")
        if key in changes:
            raise ScenarioError("environment keyword arguments", key, "each key once (it is "
                                f"given both as {key!r} and with __)", v)
        changes[key] = v
    return replace(s, "environment keyword arguments", **changes) if changes else s


def check_int(name: str, value: Any, lo: int, hi: int) -> int:
    if isinstance(value, bool | np.bool_) or not isinstance(value, int | np.integer) or \
            not lo <= value <= hi:
        raise ScenarioError("environment keyword arguments", name,
                            f"an integer in [{lo}, {hi}]", value)
    return int(value)


def check_choice(name: str, value: Any, choices: tuple[str, ...]) -> None:
    if value not in choices:
        raise ScenarioError("environment keyword arguments", name,
                            "one of " + ", ".join(repr(c) for c in choices), value)


class Views:
    """The model's phi_hat and the coverage deficit on a coarse n x n grid, and the quantities
    the rewards decrease, all read from an episode's state.

    deficit(x) = sum_k (mu_k - c_k) f_k(x), c_k = C_k / (N t) the team's time-averaged coverage
    (at t = 0 its limit, the mean of f_k at the starts): positive where the team owes time.
    uncertainty: the mean over the coarse grid of K(x)^T (Gamma / delta + I)^-1 K(x) / |K(x)|^2,
    the model's relative uncertainty (1 where nothing was sampled; delta = gaps.prior).
    """

    def __init__(self, p: Problem, n: int):
        s = p.scenario
        self.p, self.n = p, n
        self.grid, self.rbf = p.texels(n)  # a coarse grid over A, the model's RBFs on it
        X, Y = np.meshgrid(self.grid.xs, self.grid.ys, indexing="ij")
        self.points = np.stack([X.ravel(), Y.ravel()], axis=1)  # (n * n, 2), [ix, iy]
        self.f = p.basis.values(self.points)  # (n * n, K, K)
        self._F = s.domain.size[0] * s.domain.size[1] * self.f.reshape(len(self.f), -1)
        self.Lambda_k = p.basis.Lambda_k
        self._phi_hat = (None, -1, None)  # (episode's model, sample index, phi_hat) last made
        self.K = self.rbf.features(self.points)  # (n * n, m)
        self.delta = s.gaps.prior
        self.scale = p.phi_max  # phi / scale is about 1 at the truth's peak

    def phi_hat(self, ep: Episode) -> np.ndarray:
        """Each model's phi_hat / max phi(0) on the coarse grid, (M, n, n); it changes only at
        sample instants."""
        return self._phi(ep)[0]

    def team_phi_hat(self, ep: Episode) -> np.ndarray:
        """The team's model on the coarse grid (the mean of the robots' own), (n, n)."""
        return self._phi(ep)[1]

    def _phi(self, ep: Episode) -> tuple[np.ndarray, np.ndarray]:
        model, k, phi = self._phi_hat
        if model is not ep.model or k != ep.k:
            each = self.rbf.evaluate(ep.model.a_hat) / self.scale
            phi = (each, each[0] if len(each) == 1 else each.mean(axis=0))
            self._phi_hat = (ep.model, ep.k, phi)
        return phi

    def c_k(self, ep: Episode) -> np.ndarray:
        smc = ep.smc
        if smc.t > 0:
            return smc.C_k / (ep.N * smc.t)
        return ep.p.basis.values_sum(ep.x) / ep.N

    def deficit(self, ep: Episode) -> np.ndarray:
        """(n, n), in units of 1 / |A| (a uniform target owes 1 where nothing was covered)."""
        mu_k = ep.mu_k[0] if len(ep.mu_k) == 1 else ep.mu_k.mean(axis=0)
        return (self._F @ (mu_k - self.c_k(ep)).ravel()).reshape(self.n, self.n)

    def ergodic(self, ep: Episode, c_k: np.ndarray) -> float:
        """The ergodic metric of coverage c_k against the episode's current target (the mean
        over the targets, one per model)."""
        d = c_k - ep.mu_k
        return float(np.vdot(self.Lambda_k * d, d)) / len(d)

    def nrmse(self, ep: Episode) -> float:
        """The model's NRMSE against the truth now (privileged: the truth is not observed)."""
        return float(np.mean(nrmse(ep.phi_hat, ep.p.phi(ep.t), ep.p.free)))

    def uncertainty(self, Gamma: np.ndarray) -> float:
        return float(np.mean(relative_uncertainty(self.K, Gamma, self.delta)))


class Reward:
    """The decrease, over one step, of the quantity `kind` names (REWARDS)."""

    def __init__(self, views: Views, kind: str):
        self.views, self.kind = views, kind
        self.last = math.nan
        self.c_k: np.ndarray | None = None  # ergodic: the coverage after the last step

    def value(self, ep: Episode) -> float:
        v = self.views
        if self.kind == "ergodic":
            self.c_k = v.c_k(ep)
            return v.ergodic(ep, self.c_k)
        if self.kind == "nrmse":
            return v.nrmse(ep)
        return v.uncertainty(ep.model.Gamma)

    def reset(self, ep: Episode) -> None:
        self.last = self.value(ep)

    def step(self, ep: Episode) -> float:
        """The reward of the step just taken. For `ergodic`, the metric before and after are
        both taken against the current target. The model, and so `nrmse` and `information`,
        change only at sample instants: 0 between them."""
        if self.kind != "ergodic" and ep.j % ep.every != 0:
            return 0.0
        if self.kind == "ergodic":
            before = self.views.ergodic(ep, self.c_k)
            now = self.value(ep)
            return before - now
        now = self.value(ep)
        r, self.last = self.last - now, now
        return float(r)


class Frames:
    """rgb_array frames from the video's renderer: the model's heat-map under the robots."""

    def __init__(self, p: Problem):
        from ..outputs.video import Renderer, _colormap

        self.p = p
        self.renderer = Renderer(p)
        self.texels, self.rbf = p.texels(p.scenario.video.texture)
        self.lut = _colormap()

    def __call__(self, ep: Episode) -> np.ndarray:
        heat = self.rbf.evaluate(ep.model.a_hat).mean(axis=0) / self.p.phi_max
        idx = np.clip(heat * 255, 0, 255).astype(np.uint8)
        self.renderer.ground(np.take(self.lut, idx.T[::-1], axis=0))
        return self.renderer.frame(ep.x, f"t = {ep.t:.1f} s")

    def close(self) -> None:
        self.renderer.close()


class Renders:
    """An environment's rgb_array frames of its episode (`p`, `episode`, `render_mode`), the
    renderer made at the first frame and freed by `close`."""

    _frames: Frames | None = None

    def render(self):
        if self.render_mode != "rgb_array":
            return None
        if self._frames is None:
            self._frames = Frames(self.p)
        return self._frames(self.episode)

    def close(self):
        if self._frames is not None:
            self._frames.close()
            self._frames = None
