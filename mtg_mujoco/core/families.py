"""Families of fields for choosing a method and for judging it: `train` and `test`, each of
FAMILY_SIZE fields drawn from seeds, the two from disjoint seed streams.

Each member is one of two kinds, alternately (even index: bumps, odd: shapes):

- random bumps: 1-8 Gaussian bumps, sigma uniform in [0.5, 4] m, amplitude uniform in
  [0.2, 1], centres uniform in the middle 80% of A; in a third of the members every bump drifts
  3-8 m in its own direction over T;
- shapes: 1-3 of ridge (a long Gaussian ridge), ring, plume (a source and a widening, fading
  tail), front (a sigmoid step: high on one side) and patch (a sharp-edged rectangle), each of
  amplitude uniform in [0.3, 1], at random places, sizes and orientations; in a third of the
  members every shape drifts 3-8 m over T.

Drift follows the paper's s-curve (gamma = 0.2). A member depends only on (family, index) and
A's size, never on a run's seed, so every method and seed meets the same field. Pure numpy.
"""

from __future__ import annotations

import numpy as np

from .basis import Grid
from .field import on_grid_pointwise, scurve

FAMILY_SIZE = 60
STREAMS = {"train": 101, "test": 202}  # the families' seed streams: disjoint
KINDS = ("ridge", "ring", "plume", "front", "patch")
EDGE = 0.1  # m: the width of a patch's edge


def _sigmoid(z: np.ndarray) -> np.ndarray:
    return 0.5 * (1.0 + np.tanh(0.5 * z))  # 1 / (1 + e^-z), without overflow


class Shapes:
    """phi(x, t) = sum_j A_j s_j(R_j^T (x - c_j(t))): shapes in their own frames (u along the
    shape's direction, v across it), centres moving from c0 to c1 on the s-curve."""

    def __init__(self, kinds, centers, ends, angles, sizes, amplitudes, duration: float,
                 gamma: float = 0.2):
        self.kinds = list(kinds)
        self.c0, self.c1 = np.array(centers, float), np.array(ends, float)
        self.angle = np.array(angles, float)
        self.size = np.array(sizes, float)  # (J, 2): the kind's two lengths [m]
        self.amp = np.array(amplitudes, float)
        self.T, self.gamma = duration, gamma
        self.moving = bool(np.any(self.c0 != self.c1))

    def centers(self, t: float) -> np.ndarray:
        if not self.moving:
            return self.c0
        s = min(max(t / self.T, 0.0), 1.0)
        return self.c0 + float(scurve(s, self.gamma)) * (self.c1 - self.c0)

    def paths(self) -> list[tuple[np.ndarray, np.ndarray]]:
        return [(a, b) for a, b in zip(self.c0, self.c1) if np.any(a != b)]

    def __call__(self, x: np.ndarray, t: float) -> np.ndarray:
        """phi at positions x (P, 2) -> (P,)."""
        out = np.zeros(len(x))
        for j, c in enumerate(self.centers(t)):
            d = x - c
            ca, sa = np.cos(self.angle[j]), np.sin(self.angle[j])
            u, v = ca * d[:, 0] + sa * d[:, 1], -sa * d[:, 0] + ca * d[:, 1]
            out += self.amp[j] * shape(self.kinds[j], u, v, *self.size[j])
        return out

    def on_grid(self, grid: Grid, t: float, xs: np.ndarray | None = None,
                ys: np.ndarray | None = None) -> np.ndarray:
        return on_grid_pointwise(self, grid, t, xs, ys)


def shape(kind: str, u: np.ndarray, v: np.ndarray, a: float, b: float) -> np.ndarray:
    """A unit shape at frame coordinates (u, v) [m], lengths a, b [m]."""
    if kind == "ridge":  # width a across, length b along (Gaussian ends)
        return np.exp(-0.5 * (v / a) ** 2 - 0.5 * (u / b) ** 2)
    if kind == "ring":  # radius b, width a
        return np.exp(-0.5 * ((np.hypot(u, v) - b) / a) ** 2)
    if kind == "plume":  # a source at 0 of width a, a tail along +u fading over b
        along = np.maximum(u, 0.0)
        width = a + 0.25 * along  # it widens downstream
        return np.exp(-0.5 * (v / width) ** 2 - along / b - 0.5 * (np.minimum(u, 0) / a) ** 2)
    if kind == "front":  # high for u > 0, a step of width a
        return _sigmoid(u / a)
    if kind == "patch":  # a sharp-edged a x b rectangle
        return _sigmoid((0.5 * a - np.abs(u)) / EDGE) * _sigmoid((0.5 * b - np.abs(v)) / EDGE)
    raise ValueError(f"unknown shape {kind!r}")


def member(family: str, index: int, duration: float, size: tuple[float, float]):
    """Field `index` of `family` on A of `size`: a core.field.Bumps or a Shapes."""
    from .field import Bumps

    if family not in STREAMS or not 0 <= index < FAMILY_SIZE:
        raise ValueError(f"no field {index} in family {family!r}")
    rng = np.random.default_rng([STREAMS[family], index])
    L = np.array(size, float)
    drifting = rng.random() < 1 / 3
    if index % 2 == 0:
        n = int(rng.integers(1, 9))
        c0 = rng.uniform(0.1 * L, 0.9 * L, (n, 2))
        sigma = rng.uniform(0.5, 4.0, n)
        amp = rng.uniform(0.2, 1.0, n)
        c1 = _drift(rng, c0, L, drifting)
        return Bumps(c0, c1, sigma, amp, duration)
    n = int(rng.integers(1, 4))
    kinds = [KINDS[k] for k in rng.integers(0, len(KINDS), n)]
    c0 = rng.uniform(0.15 * L, 0.85 * L, (n, 2))
    angle = rng.uniform(0.0, 2 * np.pi, n)
    Lm = float(min(L))
    lengths = {"ridge": ((0.4, 1.5), (0.2 * Lm, 0.6 * Lm)), "ring": ((0.4, 1.2), (1.5, 0.3 * Lm)),
               "plume": ((0.5, 1.5), (2.0, 0.4 * Lm)), "front": ((0.3, 2.0), (0.0, 0.0)),
               "patch": ((1.5, 0.35 * Lm), (1.5, 0.35 * Lm))}
    sizes = [[rng.uniform(*lengths[k][0]), rng.uniform(*lengths[k][1])] for k in kinds]
    amp = rng.uniform(0.3, 1.0, n)
    c1 = _drift(rng, c0, L, drifting)
    return Shapes(kinds, c0, c1, angle, sizes, amp, duration)


def _drift(rng: np.random.Generator, c0: np.ndarray, L: np.ndarray, drifting: bool):
    """Where each centre ends: 3-8 m away in its own direction (kept in A), or where it is."""
    if not drifting:
        return c0.copy()
    d = rng.uniform(3.0, 8.0, len(c0))
    a = rng.uniform(0.0, 2 * np.pi, len(c0))
    return np.clip(c0 + d[:, None] * np.stack([np.cos(a), np.sin(a)], 1), 0.05 * L, 0.95 * L)
