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


def innovations(rbf: RBFBasis, a_hat: np.ndarray, owner: np.ndarray, x: np.ndarray,
                values: np.ndarray, K: np.ndarray | None = None) -> np.ndarray:
    """r_i = phi_i - K(x_i)^T a_hat[owner[i]]: how far each new sample (N,) is from what its
    robot's model predicted there, before the sample is folded in (`K`: the features K(x_i)
    (N, m), if computed already)."""
    K = rbf.features(x) if K is None else K
    return values - np.einsum("im,im->i", K, a_hat[owner])


def forgetting(dts: float, tau: float) -> float:
    """rho = exp(-dts / tau_f): the weight a sample period leaves to what came before (1 for
    tau_f = inf, no forgetting)."""
    return 1.0 if math.isinf(tau) else math.exp(-dts / tau)


def owners(n_robots: int, M: int) -> np.ndarray:
    """owner[i], the model robot i reads: the team's one (M = 1), or its own (M = N)."""
    return np.zeros(n_robots, int) if M == 1 else np.arange(n_robots)


def refutation(r: np.ndarray, scale: float, peak: float) -> np.ndarray:
    """z_i = (r_i / (scale peak))^2, how strongly each sample's innovation r_i refutes what was
    known where it was taken (residual forgetting: exp(-z_i) of it is kept, 1 - exp(-z_i)
    forgotten), `peak` the largest |phi| sampled; with no scale yet (every sample 0), z_i is
    inf where r_i != 0 (all forgotten) and 0 elsewhere."""
    s = scale * peak
    if s <= 0:
        return np.where(r != 0, np.inf, 0.0)
    with np.errstate(over="ignore"):  # a huge ratio refutes all: exp(-inf) = 0
        return np.square(r / s)


class EnvModel:
    """Gamma (M, m, m), lam (M, m) and a_hat (M, m) for M models over the RBF features."""

    def __init__(self, rbf: RBFBasis, n_robots: int, *, alpha: float, tau_forget: float,
                 dts: float, sharing: str = "pooled", integrator: str = "exact",
                 cells: int | None = None, forget: str = "time", scale: float = 0.1):
        self.rbf, self.alpha, self.dts = rbf, alpha, dts
        self.M = 1 if sharing == "pooled" else n_robots
        self.M_max = self.M  # the number of models a run record keeps
        self.owner = owners(n_robots, self.M)
        self.rho = forgetting(dts, tau_forget)
        self._step = exact_step if integrator == "exact" else backward_euler_step
        m = rbf.m
        self.Gamma = np.zeros((self.M, m, m))
        self.lam = np.zeros((self.M, m))
        self.a_hat = np.zeros((self.M, m))
        # Balanced cells: Gamma and lambda kept per cell c of a C x C grid over A, with the
        # sampling time n_c of the samples the cell holds (not discounted by tau_f), and summed
        # with weights nbar / n_c (nbar: the mean n_c of the cells sampled): every sampled cell
        # weighs the same, so a_hat tends to the least-squares fit on A whatever the time the
        # team spent where, while tau_f still discounts old samples against new ones.
        self.cells, self.forget, self.scale = cells, forget, scale
        if cells is not None:
            C = cells * cells
            self.Gc = np.zeros((self.M, C, m, m))
            self.lc = np.zeros((self.M, C, m))
            self.nc = np.zeros((self.M, C))
            self.size = np.array([rbf.grid.Lx, rbf.grid.Ly])
            self.peak = 0.0  # the largest |phi_i| sampled: the innovations' scale

    def measure(self, x: np.ndarray, phi: np.ndarray, *, K: np.ndarray | None = None,
                r: np.ndarray | None = None) -> None:
        """Fold the samples phi_i = phi(x_i) (N,) at positions x (N, 2) into Gamma and lambda
        (`K`, `r`: their features and innovations, if computed already)."""
        Kx = self.rbf.features(x) if K is None else K  # (N, m)
        if self.cells is not None:
            self._measure_cells(x, phi, Kx, r)
            return
        fold(self.Gamma, Kx, self.rho, self.dts)
        self.lam *= self.rho
        if self.M == 1:
            self.lam[0] += self.dts * Kx.T @ phi
        else:
            self.lam += self.dts * Kx * phi[:, None]

    def _measure_cells(self, x: np.ndarray, phi: np.ndarray, Kx: np.ndarray,
                       r: np.ndarray | None) -> None:
        C = self.cells
        ij = np.clip((x / self.size * C).astype(int), 0, C - 1)
        cell = ij[:, 0] * C + ij[:, 1]
        if self.rho < 1.0:  # old samples fade; the time they took does not (see nbar / n_c)
            self.Gc *= self.rho
            self.lc *= self.rho
        if self.forget == "residual":  # a cell whose new sample refutes the model forgets
            if r is None:
                r = innovations(self.rbf, self.a_hat, self.owner, x, phi, Kx)
            self.peak = max(self.peak, float(np.abs(phi).max()))
            keep = np.exp(-refutation(r, self.scale, self.peak))
            for i, c in enumerate(cell):
                o = self.owner[i]
                self.Gc[o, c] *= keep[i]
                self.lc[o, c] *= keep[i]
                self.nc[o, c] *= keep[i]
        for i, c in enumerate(cell):
            o = self.owner[i]
            self.Gc[o, c] += self.dts * np.outer(Kx[i], Kx[i])
            self.lc[o, c] += self.dts * Kx[i] * phi[i]
            self.nc[o, c] += self.dts
        seen = self.nc > 0
        nbar = self.nc.sum(axis=1, keepdims=True) / np.maximum(seen.sum(axis=1, keepdims=True), 1)
        w = np.divide(nbar, self.nc, out=np.zeros_like(self.nc), where=seen)
        self.Gamma = np.einsum("oc,ocab->oab", w, self.Gc)
        self.lam = np.einsum("oc,oca->oa", w, self.lc)

    def adapt(self, duration: float) -> None:
        """Advance a_hat over `duration` with Gamma and lambda held (the time between samples)."""
        self.a_hat = self._step(self.a_hat, self.Gamma, self.lam, self.alpha, duration)

    def phi_hat(self) -> np.ndarray:
        """phi_hat on the grid -> (M, G, G)."""
        return self.rbf.evaluate(self.a_hat)
