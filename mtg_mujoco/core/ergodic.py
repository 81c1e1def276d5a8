"""Spectral multiscale coverage (Mathew & Mezic 2011): the ergodic feedback law.

C_k(t) = sum_i int_0^t f_k(x_i) dtau, accumulated from the robots' actual positions (trapezoid rule
at the control tick); S_k = C_k - N t mu_k (eq. cost_function, S_k = N t s_k), or optionally
C_k - N int_0^t mu_k dtau; B_i = sum_k Lambda_k S_k grad f_k(x_i); u_i = -u_max B_i / |B_i|
(eq. feedback_law). Coefficients are arrays of the basis' `shape` ((K, K) for the cosine basis,
(1, n) for the Laplacian one); targets are stacked (M, *shape).
"""

from __future__ import annotations

from collections.abc import Callable

import numpy as np

from .basis import CosineBasis
from .laplacian import LaplacianBasis


class SMC:
    """Coverage state and feedback law for a team of N robots sharing one C_k."""

    def __init__(self, basis: CosineBasis | LaplacianBasis, n_robots: int, u_max: float,
                 s_k: str = "paper", boundary: str = "reflect"):
        self.basis, self.N, self.u_max, self.s_k = basis, n_robots, u_max, s_k
        self.boundary = boundary
        self.size = np.array([basis.grid.Lx, basis.grid.Ly])
        self.C_k = np.zeros(basis.shape)
        self.t = 0.0
        self._f_prev: np.ndarray | None = None  # sum_i f_k(x_i) at the last tick
        self._mu_int: np.ndarray | None = None  # int_0^t mu_k dtau, for s_k = "integral"
        self.robot_t: float | None = None  # int_0^t n(tau) dtau once a robot stopped sensing
        self._n = n_robots  # the robots that sensed at the last tick

    def accumulate(self, x: np.ndarray, t: float, mu_k: np.ndarray,
                   live: np.ndarray | None = None) -> None:
        """Advance C_k (and int mu_k) to time t with the robots at x (N, 2); `live` (N,)
        bools: the robots that sense (None: all). A robot that does not (a quadrotor on the
        floor) covers nothing, and the team owes only the robot-time of those that do."""
        f = self.basis.values_sum(x if live is None else x[live])
        n = self.N if live is None else int(live.sum())
        if self._f_prev is None:
            self._mu_int = np.zeros_like(mu_k)
            self.robot_t, self._n = None, n
        else:
            dt = t - self.t
            self.C_k += 0.5 * dt * (self._f_prev + f)
            if self.robot_t is None and min(n, self._n) < self.N:
                self.robot_t = self.N * self.t  # the team's time until the first loss
            if self.robot_t is None:
                self._mu_int = self._mu_int + dt * mu_k  # mu_k is held over the tick
            else:  # the trapezoid of the robots that sensed, as C_k's
                share = 0.5 * (self._n + n)
                self.robot_t += dt * share
                self._mu_int = self._mu_int + dt * (share / self.N) * mu_k
        self._f_prev, self.t, self._n = f, t, n

    @property
    def time(self) -> float:
        """The robot-time covered so far: N t, or int n dtau once a robot stopped sensing."""
        return self.N * self.t if self.robot_t is None else self.robot_t

    def owed(self, mu_k: np.ndarray) -> np.ndarray:
        """The coverage the team owes each target by now (M, K, K): N t mu_k (eq. cost_function),
        or N int_0^t mu_k dtau."""
        if self.s_k == "integral":
            return self.N * self._mu_int
        if self.robot_t is not None:
            return self.robot_t * mu_k
        return self.N * self.t * mu_k

    def S_k(self, mu_k: np.ndarray) -> np.ndarray:
        """S_k = C_k - owed for each target (M, K, K)."""
        return self.C_k - self.owed(mu_k)

    def command(self, x: np.ndarray, mu_k: np.ndarray, owner: np.ndarray,
                C: np.ndarray | None = None) -> np.ndarray:
        """u_i = -u_max B_i / |B_i| (eq. feedback_law) for positions x (N, 2) -> (N, 2).

        Robot i steers toward target owner[i]; u_i = 0 where B_i = 0. `C` (N, K, K), if given,
        is what each robot believes the team's C_k to be (coverage exchanged over a network).
        The law is equivariant under the basis' even extension, so a robot that crosses a wall
        would go on covering the mirror image of A from outside it; `reflect` turns the outward
        component of u back inward for a robot outside A, which keeps |u_i| = u_max and never
        clips positions.
        """
        if C is not None:  # each robot's S_k from its own belief of C_k
            W = self.basis.Lambda_k * (C - self.owed(mu_k)[owner])
            B = self.basis.feedback(x, W)
        else:
            W = self.basis.Lambda_k * self.S_k(mu_k)  # (M, K, K)
            B = self.basis.feedback(x, W[0] if len(W) == 1 else W[owner])
        norm = np.sqrt((B * B).sum(axis=1, keepdims=True))
        u = -self.u_max * B / np.where(norm > 0, norm, np.inf)  # 0 where B_i = 0
        return self.reflect(x, u)

    def reflect(self, x: np.ndarray, u: np.ndarray) -> np.ndarray:
        """u with its outward components turned inward for robots outside A (`reflect`)."""
        if self.boundary != "reflect":
            return u
        out = ((x < 0) & (u < 0)) | ((x > self.size) & (u > 0))
        return np.where(out, -u, u)

    def metric(self, mu_k: np.ndarray) -> np.ndarray:
        """Ergodic metric eps^2 = sum_k Lambda_k (c_k - mu_k)^2, c_k = C_k / (N t).

        mu_k: (..., K, K) -> (...).
        """
        c_k = self.C_k / self.time
        return (self.basis.Lambda_k * (c_k - mu_k) ** 2).sum(axis=(-2, -1))


class Exchanged:
    """Coverage as each robot believes it when the team exchanges it over messages: its own
    int_0^t f_k(x_i) dtau (trapezoid rule at the tick, as C_k) plus the latest of every other
    robot's that it has heard of (`others()`, (N, K, K), from the network). The ergodic law then
    runs on each robot's belief instead of the team's C_k; everything else is the team's `smc`.
    """

    def __init__(self, smc: SMC, others: Callable[[], np.ndarray]):
        self.smc, self.others = smc, others
        self.own = np.zeros((smc.N, *smc.basis.shape))
        self.t = 0.0
        self._prev: np.ndarray | None = None

    def accumulate(self, x: np.ndarray, t: float, live: np.ndarray | None = None) -> None:
        g = self.smc.basis.values(x)
        if live is not None:  # a robot that does not sense covers nothing
            g = g * live[:, None, None]
        if self._prev is not None:
            self.own += 0.5 * (t - self.t) * (self._prev + g)
        self._prev, self.t = g, t

    @property
    def estimates(self) -> np.ndarray:
        """What each robot believes the team has covered, (N, K, K)."""
        return self.own + self.others()

    @property
    def C_k(self) -> np.ndarray:
        return self.smc.C_k

    def command(self, x: np.ndarray, mu_k: np.ndarray, owner: np.ndarray) -> np.ndarray:
        return self.smc.command(x, mu_k, owner, self.estimates)

    def reflect(self, x: np.ndarray, u: np.ndarray) -> np.ndarray:
        return self.smc.reflect(x, u)
