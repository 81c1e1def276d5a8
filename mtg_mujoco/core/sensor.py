"""The robots' sensor and what one sample instant gives: where each robot measured, what it
measured, and what follows from it (the RBF features there, each sample's innovation), computed
once and shared by the model, the method and the recorder."""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np


class Sensor:
    """Point measurements phi(x_i, t) with additive Gaussian noise of std `noise_std` (seeded)."""

    def __init__(self, truth, noise_std: float, rng: np.random.Generator):
        self.truth, self.noise_std, self.rng = truth, noise_std, rng

    def measure(self, x: np.ndarray, t: float) -> tuple[np.ndarray, np.ndarray]:
        """(what each robot at x (N, 2) measures, phi itself there), each (N,)."""
        truth = self.truth(x, t)
        values = truth
        if self.noise_std > 0:
            values = values + self.rng.normal(0.0, self.noise_std, len(x))
        return values, truth


@dataclass(frozen=True)
class Sample:
    """One sample instant, as the model and the methods see it (`truth` is the recorder's
    alone: no robot knows phi without its noise)."""

    t: float
    x: np.ndarray  # (N, 2) where each robot measured
    phi: np.ndarray  # (N,) what it measured
    K: np.ndarray  # (N, m) the RBF features K(x_i)
    r: np.ndarray  # (N,) innovations phi_i - K(x_i)^T a_hat[owner[i]], before the sample
    truth: np.ndarray | None = None  # (N,) phi(x_i) without noise

    @classmethod
    def at(cls, rbf, x: np.ndarray, phi: np.ndarray, r: np.ndarray | None = None,
           t: float = 0.0) -> Sample:
        """The sample of values phi (N,) at x (N, 2), its features from `rbf` (innovations 0
        where `r` is not given: a model that knew nothing there)."""
        x, phi = np.asarray(x, float), np.asarray(phi, float)
        return cls(t, x, phi, rbf.features(x), np.zeros(len(x)) if r is None else np.asarray(r))
