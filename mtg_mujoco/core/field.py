"""The sensory function phi(x, t): the truth that the robots only sample.

A field kind is a class built as `Kind(cfg, duration)` from the scenario's `field` section and
registered by name in `mtg_mujoco.registry.FIELDS`. It gives phi at points (`__call__`) and on a
grid (`on_grid`), says whether it moves, and which paths its features take (for figures).
"""

from __future__ import annotations

from typing import TYPE_CHECKING, Protocol

import numpy as np
from scipy.integrate import quad

from .basis import Grid

if TYPE_CHECKING:
    from ..scenario import Field


class PhiField(Protocol):
    moving: bool

    def __call__(self, x: np.ndarray, t: float) -> np.ndarray: ...
    def on_grid(self, grid: Grid, t: float, xs: np.ndarray | None = None,
                ys: np.ndarray | None = None) -> np.ndarray: ...
    def paths(self) -> list[tuple[np.ndarray, np.ndarray]]: ...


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

    def __init__(self, cfg: Field, duration: float):
        self.cfg, self.T = cfg, duration
        self.c0 = np.array([b.center for b in cfg.bumps], dtype=float)  # (J, 2)
        self.c1 = np.array([b.end if b.end is not None else b.center for b in cfg.bumps], float)
        self.sigma = np.array([b.sigma for b in cfg.bumps])
        self.amp = np.array([b.amplitude for b in cfg.bumps])
        self.moving = bool(np.any(self.c0 != self.c1))

    def fraction(self, t: float) -> float:
        """Path fraction p(t / T) in [0, 1]."""
        s = min(max(t / self.T, 0.0), 1.0)
        if self.cfg.profile == "speed":
            # v_g(s) + v_g(1 - s) = 1, so int_0^1 v_g = 1/2 and p(s) = 2 int_0^s v_g.
            return 2.0 * quad(scurve, 0.0, s, args=(self.cfg.gamma,), epsabs=1e-12)[0]
        return float(scurve(s, self.cfg.gamma))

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
