"""The sensory function phi(x, t): the truth that the robots only sample.

The fields here take plain parameters. A field kind is registered by name in
`mtg_mujoco.registry.FIELDS` as a callable `kind(cfg, duration, size)` of the scenario's `field`
section, T and the domain's [Lx, Ly] (mtg_mujoco/fields.py has the built-in ones). It gives phi
at points (`__call__`) and on a grid (`on_grid`), says whether it moves, and which paths its
features take (for figures). Bad input raises `FieldError` naming the key of `field`.
"""

from __future__ import annotations

from typing import Protocol

import numpy as np
from scipy.integrate import quad

from ..config import ConfigError
from .basis import Grid


class FieldError(ConfigError):
    """A field that cannot be built: `key` of the field section, what was expected, what was got
    (None: nothing to show)."""

    def __init__(self, key: str, expected: str, got: object = None):
        super().__init__(f"field.{key}", expected, got)


class PhiField(Protocol):
    moving: bool

    def __call__(self, x: np.ndarray, t: float) -> np.ndarray: ...
    def on_grid(self, grid: Grid, t: float, xs: np.ndarray | None = None,
                ys: np.ndarray | None = None) -> np.ndarray: ...
    def paths(self) -> list[tuple[np.ndarray, np.ndarray]]: ...


def on_grid_pointwise(phi, grid: Grid, t: float, xs: np.ndarray | None = None,
                      ys: np.ndarray | None = None) -> np.ndarray:
    """phi(x, t) of a field without a separable form, at the grid's cell centres (or on axes
    xs, ys) -> (Gx, Gy)."""
    xs = grid.xs if xs is None else xs
    ys = grid.ys if ys is None else ys
    X, Y = np.meshgrid(xs, ys, indexing="ij")
    return phi(np.stack([X.ravel(), Y.ravel()], axis=1), t).reshape(len(xs), len(ys))


def scurve(s: np.ndarray | float, gamma: float) -> np.ndarray:
    """The paper's s-curve v_g = s^g / (s^g + (1 - s)^g), s in [0, 1]."""
    s = np.clip(np.asarray(s, dtype=float), 0.0, 1.0)
    a, b = s**gamma, (1.0 - s) ** gamma
    return a / (a + b)


class Bumps:
    """phi(x, t) = sum_j A_j exp(-|x - c_j(t)|^2 / (2 s_j^2)), bumps moving from `center` to `end`.

    Path fraction p(s), s = t / T: `scurve` reads v_g as the position fraction (fast ends, speed
    gamma L / T at mid-run); `speed` reads it as the speed profile, p(s) = 2 int_0^s v_g.
    """

    def __init__(self, centers, ends, sigmas, amplitudes, duration: float,
                 profile: str = "scurve", gamma: float = 0.2):
        """Centres at t = 0 and T (J, 2) [m], sigmas (J,) [m], amplitudes (J,), T [s]."""
        self.c0, self.c1 = np.array(centers, float), np.array(ends, float)  # (J, 2)
        self.sigma, self.amp = np.array(sigmas, float), np.array(amplitudes, float)  # (J,)
        self.T, self.profile, self.gamma = duration, profile, gamma
        self.moving = bool(np.any(self.c0 != self.c1))

    def fraction(self, t: float) -> float:
        """Path fraction p(t / T) in [0, 1]."""
        s = min(max(t / self.T, 0.0), 1.0)
        if self.profile == "speed":
            # v_g(s) + v_g(1 - s) = 1, so int_0^1 v_g = 1/2 and p(s) = 2 int_0^s v_g.
            return 2.0 * quad(scurve, 0.0, s, args=(self.gamma,), epsabs=1e-12)[0]
        return float(scurve(s, self.gamma))

    def paths(self) -> list[tuple[np.ndarray, np.ndarray]]:
        """(start, end) of each moving bump's centre."""
        return [(a, b) for a, b in zip(self.c0, self.c1) if np.any(a != b)]

    def centers(self, t: float) -> np.ndarray:
        """Bump centres c_j(t) -> (J, 2)."""
        if not self.moving:
            return self.c0
        return self.c0 + self.fraction(t) * (self.c1 - self.c0)

    def __call__(self, x: np.ndarray, t: float) -> np.ndarray:
        """phi at positions x (N, 2) -> (N,)."""
        d2 = ((x[:, None, :] - self.centers(t)[None]) ** 2).sum(-1)  # (N, J)
        return (self.amp * np.exp(-0.5 * d2 / self.sigma**2)).sum(-1)

    def on_grid(self, grid: Grid, t: float, xs: np.ndarray | None = None,
                ys: np.ndarray | None = None) -> np.ndarray:
        """phi on the grid's cell centres (or on axes xs, ys) -> (Gx, Gy); separable per bump."""
        xs = grid.xs if xs is None else xs
        ys = grid.ys if ys is None else ys
        c = self.centers(t)
        ex = np.exp(-0.5 * ((xs[None, :] - c[:, :1]) / self.sigma[:, None]) ** 2)  # (J, Gx)
        ey = np.exp(-0.5 * ((ys[None, :] - c[:, 1:]) / self.sigma[:, None]) ** 2)
        return np.einsum("j,jx,jy->xy", self.amp, ex, ey)


def random_bumps(seed: int, count: int, sigmas: tuple[float, float], scale: float,
                 drift: float, duration: float, size: tuple[float, float],
                 profile: str = "scurve", gamma: float = 0.2) -> Bumps:
    """A seeded random field: `count` Gaussian bumps with centres uniform in A (a tenth of L from
    the walls), sigma uniform in `sigmas`, amplitudes uniform in [0.3, 1] times `scale`; with
    `drift` > 0 [m] each centre moves that far over T (in a random direction, kept in A) on the
    s-curve of `profile` and `gamma`. Seeded by `seed` alone, so one random field serves every
    run seed.
    """
    rng = np.random.default_rng([seed, 7])
    L = np.array(size, float)
    c0 = rng.uniform(0.1 * L, 0.9 * L, (count, 2))
    sigma = rng.uniform(*sigmas, count)
    amp = scale * rng.uniform(0.3, 1.0, count)
    angle = rng.uniform(0.0, 2 * np.pi, count)
    c1 = c0 + drift * np.stack([np.cos(angle), np.sin(angle)], axis=1)
    return Bumps(c0, np.clip(c1, 0.0, L), sigma, amp, duration, profile, gamma)


def _lerp_weights(c: np.ndarray, n: int, L: float) -> np.ndarray:
    """Linear interpolation weights (P, n) between cell centres (i + 0.5) L / n, clamped to the
    edge values beyond the first and last centre."""
    W = np.zeros((len(c), n))
    if n == 1:
        W[:, 0] = 1.0
        return W
    q = np.clip(c * n / L - 0.5, 0.0, n - 1.0)
    i = np.minimum(q.astype(int), n - 2)
    w = q - i
    rows = np.arange(len(c))
    W[rows, i] = 1.0 - w
    W[rows, i + 1] += w
    return W


class Gridded:
    """phi from an array of frames (F, nx, ny), [f, ix, iy], stretched over A: the value [i, j] at
    the cell centre ((i + 0.5) Lx / nx, (j + 0.5) Ly / ny), bilinear between centres, clamped to
    the edge values beyond them, and linear in time between the frames' `times` (F,) (held
    before the first and after the last). Scaled so that its peak over all frames is `scale`.
    """

    def __init__(self, values: np.ndarray, times: np.ndarray | None, size: tuple[float, float],
                 scale: float = 1.0):
        self.values = values * (scale / values.max())
        self.times = np.zeros(1) if times is None else np.asarray(times, float)
        self.size = size
        self.moving = len(values) > 1

    def frame(self, t: float) -> np.ndarray:
        """The (nx, ny) array at time t."""
        if not self.moving:
            return self.values[0]
        f = int(np.clip(np.searchsorted(self.times, t, side="right") - 1, 0,
                        len(self.times) - 2))
        a = float(np.clip((t - self.times[f]) / (self.times[f + 1] - self.times[f]), 0, 1))
        return (1.0 - a) * self.values[f] + a * self.values[f + 1]

    def _weights(self, xs: np.ndarray, ys: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
        _, nx, ny = self.values.shape
        return _lerp_weights(xs, nx, self.size[0]), _lerp_weights(ys, ny, self.size[1])

    def __call__(self, x: np.ndarray, t: float) -> np.ndarray:
        Wx, Wy = self._weights(x[:, 0], x[:, 1])
        return ((Wx @ self.frame(t)) * Wy).sum(axis=1)

    def on_grid(self, grid: Grid, t: float, xs: np.ndarray | None = None,
                ys: np.ndarray | None = None) -> np.ndarray:
        Wx, Wy = self._weights(grid.xs if xs is None else xs, grid.ys if ys is None else ys)
        return Wx @ self.frame(t) @ Wy.T

    def paths(self) -> list[tuple[np.ndarray, np.ndarray]]:
        return []
