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

REWARDS = ("ergodic", "coverage", "nrmse", "information")
SCALES = ("initial", "none")
READ_AHEAD = 1.0  # [m] the farthest a body reads ahead of its hull (a unicycle's lead, <= 1 m)


def bounds(p: Problem) -> dict[str, tuple[float, float]]:
    """The bounds of the normalised observations, those they reach. Positions over L: every
    backend keeps a robot's hull within dynamics.wall_margin of A, and the point it reads at most
    READ_AHEAD further; velocities over u_max (a command is at most u_max, only a push exceeds
    it: clipped at 2); time over T; a model over its own peak magnitude; the deficit over its
    largest magnitude at the reset (the starts' coverage is about the most concentrated it
    gets: a team driven into a corner reaches 1.37 times it; clipped at 2)."""
    m = (p.scenario.dynamics.wall_margin + READ_AHEAD) / min(p.size)
    return {"position": (-m, 1.0 + m), "velocity": (-2.0, 2.0), "offset": (-1.0 - 2 * m,
            1.0 + 2 * m), "time": (0.0, 1.0), "value": (-1.0, 1.0), "deficit": (-2.0, 2.0),
            "age": (-1.0, 1.0)}


def peaked(a: np.ndarray) -> np.ndarray:
    """Each model's values (..., n, n) over its own largest magnitude (a model that knows
    nothing stays 0): the target mu = phi_hat / int(phi_hat) depends on the shape alone."""
    peak = np.abs(a).max(axis=(-2, -1), keepdims=True)
    return a / np.where(peak > 0, peak, 1.0)


def velocities(a: Any, u_max: float) -> np.ndarray:
    """Velocity commands u_max a from actions a (float, (..., 2)) in the unit disc; the
    episode clips |u_i| to u_max. A huge but finite action keeps its direction at full speed
    (u_max a would overflow); one that is not finite stays so (the episode names it)."""
    with np.errstate(over="ignore", invalid="ignore"):
        u = a * u_max
    rows = np.isinf(u).any(axis=-1) & np.isfinite(a).all(axis=-1)
    if rows.any():
        b = a[rows] / np.abs(a[rows]).max(axis=-1, keepdims=True)
        u[rows] = u_max * b / np.hypot(b[..., :1], b[..., 1:])
    return u


def episode_seed(rng: np.random.Generator) -> int:
    """A new episode's seed drawn from an environment's generator."""
    return int(rng.integers(0, 2**31 - 1))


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
    if not (value is None or isinstance(value, str)) or value not in choices:
        raise ScenarioError("environment keyword arguments", name,
                            "one of " + ", ".join(repr(c) for c in choices), value)


class Views:
    """The model's phi_hat and the coverage deficit on a coarse n x n grid, and the quantities
    the rewards decrease, all read from an episode's state.

    deficit(x) = sum_k (mu_k - c_k) f_k(x) |A|, c_k = C_k / (N t) the team's time-averaged
    coverage (at t = 0 its limit, the mean of f_k at the starts): positive where the team owes
    time (a uniform target owes 1 where nothing was covered).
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
        self._truth = (math.nan, None)  # (t, mu*_k) last made
        self.K = self.rbf.features(self.points)  # (n * n, m)
        self.delta = s.gaps.prior

    def phi_hat(self, ep: Episode) -> np.ndarray:
        """Each model's phi_hat on the coarse grid, (M, n, n); it changes only at sample
        instants."""
        return self._phi(ep)[0]

    def team_phi_hat(self, ep: Episode) -> np.ndarray:
        """The team's model on the coarse grid (the mean of the robots' own), (n, n)."""
        return self._phi(ep)[1]

    def _phi(self, ep: Episode) -> tuple[np.ndarray, np.ndarray]:
        model, k, phi = self._phi_hat
        if model is not ep.model or k != ep.k:
            each = self.rbf.evaluate(ep.model.a_hat)
            phi = (each, each[0] if len(each) == 1 else each.mean(axis=0))
            self._phi_hat = (ep.model, ep.k, phi)
        return phi

    def c_k(self, ep: Episode) -> np.ndarray:
        smc = ep.smc
        if smc.t > 0:
            return smc.C_k / smc.time
        return ep.p.basis.values_sum(ep.x) / ep.N

    def deficit(self, ep: Episode) -> np.ndarray:
        """(n, n), in units of 1 / |A|."""
        mu_k = ep.mu_k[0] if len(ep.mu_k) == 1 else ep.mu_k.mean(axis=0)
        return (self._F @ (mu_k - self.c_k(ep)).ravel()).reshape(self.n, self.n)

    def ergodic(self, ep: Episode, c_k: np.ndarray) -> float:
        """The ergodic metric of coverage c_k against the episode's current target (the mean
        over the targets, one per model)."""
        d = c_k - ep.mu_k
        return float(np.vdot(self.Lambda_k * d, d)) / len(d)

    def truth_k(self, ep: Episode) -> np.ndarray:
        """mu*_k: the true field's density phi(t) / int(phi(t)) over the free space, (K, K)."""
        t, mu_k = self._truth
        if mu_k is None or (t != ep.t and self.p.truth.moving):
            p = self.p
            phi = p.phi(ep.t)
            mu_k = p.basis.project(phi / (phi.sum() * p.grid.dA))
            self._truth = (ep.t, mu_k)
        return mu_k

    def coverage(self, ep: Episode, c_k: np.ndarray) -> float:
        """The ergodic metric of coverage c_k against the true field's density now
        (privileged: the truth is not observed)."""
        d = c_k - self.truth_k(ep)
        return float(np.vdot(self.Lambda_k * d, d))

    def nrmse(self, ep: Episode) -> float:
        """The model's NRMSE against the truth now (privileged: the truth is not observed)."""
        return float(np.mean(nrmse(ep.phi_hat, ep.p.phi(ep.t), ep.p.free)))

    def uncertainty(self, Gamma: np.ndarray) -> float:
        return float(np.mean(relative_uncertainty(self.K, Gamma, self.delta)))


class Reward:
    """The decrease, over one step, of the quantity `kind` names (REWARDS), over its value at
    the reset (`scale` "initial": returns of order one) or as it is ("none").

    ergodic: the metric against the team's current target, before and after the step both
    against the target after it (a target that moves is not the team's doing; the return is
    not the metric's decrease when it moves). coverage: the metric against the true field's
    density, which telescopes: the return is exactly E(0) - E(T) (over E(0)). nrmse,
    information: the model's NRMSE against the truth, its mean relative uncertainty; both
    telescope, and change only at sample instants (0 between them).
    """

    def __init__(self, views: Views, kind: str, scale: str = "initial"):
        self.views, self.kind, self.scale = views, kind, scale
        self.last = math.nan
        self.unit = 1.0  # the value at the reset, with scale "initial"
        self.c_k: np.ndarray | None = None  # ergodic: the coverage after the last step

    def value(self, ep: Episode) -> float:
        """The quantity now (not scaled)."""
        v = self.views
        if self.kind in ("ergodic", "coverage"):
            self.c_k = v.c_k(ep)
            return v.ergodic(ep, self.c_k) if self.kind == "ergodic" else \
                v.coverage(ep, self.c_k)
        if self.kind == "nrmse":
            return v.nrmse(ep)
        return v.uncertainty(ep.model.Gamma)

    def reset(self, ep: Episode) -> None:
        self.last = self.value(ep)
        self.unit = self.last if self.scale == "initial" and self.last > 0 else 1.0

    def step(self, ep: Episode) -> float:
        """The reward of the step just taken (one tick)."""
        if self.kind in ("nrmse", "information") and ep.j % ep.every != 0:
            return 0.0
        if self.kind == "ergodic":
            before = self.views.ergodic(ep, self.c_k)
            self.last = self.value(ep)
            return (before - self.last) / self.unit
        now = self.value(ep)
        r, self.last = self.last - now, now
        return float(r) / self.unit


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
