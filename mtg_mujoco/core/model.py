"""The environment model phi_hat = K(x)^T a_hat and its adaptation law.

eq. (adaptive_Gamma), (adaptve_lambda) with the weight w(t, tau) = exp(-(t - tau) / tau_f),
sampled at f_s:
    Gamma <- rho Gamma + dts sum_i K(x_i) K(x_i)^T,   lambda <- rho lambda + dts sum_i K(x_i) phi_i,
eq. (parameter_adaptation):   a_hat_dot = -alpha (Gamma a_hat - lambda),
integrated exactly between samples, where Gamma and lambda are constant.

State is stacked over M models: M = 1 when the team pools its samples (the paper's centralized
case), M = N when each robot keeps its own (`per_robot`). `owner[i]` is robot i's model.
"""

from __future__ import annotations

import math

import numpy as np

from .basis import RBFBasis


def exact_step(a: np.ndarray, Gamma: np.ndarray, lam: np.ndarray, alpha: float,
               dt: float) -> np.ndarray:
    """Solve a_dot = -alpha (Gamma a - lam) over dt with Gamma, lam constant; stacked (M, ...).

    In Gamma's eigenbasis (Gamma = V diag(w) V^T) each mode is a scalar linear ODE:
    b(dt) = e^{-alpha w dt} b + (1 - e^{-alpha w dt}) / w * c (c = V^T lam), whose w -> 0 limit
    is alpha dt c.
    """
    w, V = np.linalg.eigh(Gamma)
    w = np.maximum(w, 0.0)  # Gamma is PSD; clip round-off
    b = np.einsum("...ji,...j->...i", V, a)
    c = np.einsum("...ji,...j->...i", V, lam)
    z = alpha * dt * w
    decay = np.exp(-z)
    # -expm1(-z)/w, written as alpha dt * (1 - e^-z)/z for accuracy at small z.
    small = z < 1e-8
    gain = alpha * dt * np.where(small, 1.0 - 0.5 * z, -np.expm1(-z) / np.where(small, 1.0, z))
    b = decay * b + gain * c
    return np.einsum("...ij,...j->...i", V, b)


def backward_euler_step(a: np.ndarray, Gamma: np.ndarray, lam: np.ndarray, alpha: float,
                        dt: float) -> np.ndarray:
    """One implicit Euler step (I + alpha dt Gamma) a+ = a + alpha dt lam; stable for any dt."""
    m = a.shape[-1]
    A = np.eye(m) + alpha * dt * Gamma
    return np.linalg.solve(A, (a + alpha * dt * lam)[..., None])[..., 0]


def fold(info: np.ndarray, Kx: np.ndarray, rho: float, dts: float) -> None:
    """info <- rho info + dts sum_i K(x_i) K(x_i)^T in place: the forgetting-weighted information
    of eq. (adaptive_Gamma), pooled (info (1, m, m)) or one robot's own each (info (N, m, m))."""
    info *= rho
    if len(info) == 1:
        info[0] += dts * Kx.T @ Kx
    else:
        info += dts * Kx[:, :, None] * Kx[:, None, :]


class EnvModel:
    """Gamma (M, m, m), lam (M, m) and a_hat (M, m) for M models over the RBF features."""

    def __init__(self, rbf: RBFBasis, n_robots: int, *, alpha: float, tau_forget: float,
                 dts: float, sharing: str = "pooled", integrator: str = "exact"):
        self.rbf, self.alpha, self.dts = rbf, alpha, dts
        self.M = 1 if sharing == "pooled" else n_robots
        self.M_max = self.M  # the number of models a run record keeps
        self.owner = np.zeros(n_robots, int) if self.M == 1 else np.arange(n_robots)
        self.rho = 1.0 if math.isinf(tau_forget) else math.exp(-dts / tau_forget)
        self._step = exact_step if integrator == "exact" else backward_euler_step
        m = rbf.m
        self.Gamma = np.zeros((self.M, m, m))
        self.lam = np.zeros((self.M, m))
        self.a_hat = np.zeros((self.M, m))

    def measure(self, x: np.ndarray, phi: np.ndarray) -> None:
        """Fold the samples phi_i = phi(x_i) (N,) at positions x (N, 2) into Gamma and lambda."""
        Kx = self.rbf.features(x)  # (N, m)
        fold(self.Gamma, Kx, self.rho, self.dts)
        self.lam *= self.rho
        if self.M == 1:
            self.lam[0] += self.dts * Kx.T @ phi
        else:
            self.lam += self.dts * Kx * phi[:, None]

    def adapt(self, duration: float) -> None:
        """Advance a_hat over `duration` with Gamma and lambda held (the time between samples)."""
        self.a_hat = self._step(self.a_hat, self.Gamma, self.lam, self.alpha, duration)

    def phi_hat(self) -> np.ndarray:
        """phi_hat on the grid -> (M, G, G)."""
        return self.rbf.evaluate(self.a_hat)
