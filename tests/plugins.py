"""A user's own coverage methods, imported by name as a user's package would be."""

import numpy as np

from mtg_mujoco.core.methods import Uniform


class Peak(Uniform):
    """Every robot heads for the model's peak at u_max; uniform coverage while the model is
    flat. Its target is uniform's (for the metrics), re-read at every sample for the peak."""

    adaptive = True

    def __init__(self, s, grid, rbf):
        super().__init__(s, grid, rbf)
        self.xs, self.ys, self.u_max = grid.xs, grid.ys, s.team.u_max
        self.phi_hat = None

    def density(self, phi_hat):
        self.phi_hat = phi_hat
        return super().density(phi_hat)

    def command(self, x, mu, mu_k, smc, owner):
        if not np.any(self.phi_hat > 0):
            return super().command(x, mu, mu_k, smc, owner)
        i, j = np.unravel_index(np.argmax(self.phi_hat[0]), self.phi_hat.shape[1:])
        gap = np.array([self.xs[i], self.ys[j]]) - x
        dist = np.linalg.norm(gap, axis=1, keepdims=True)
        return self.u_max * gap / np.maximum(dist, 1e-9)


class Runaway(Uniform):
    """A broken method: 70 m/s for ten ticks, then NaN."""

    def __init__(self, s, grid, rbf):
        super().__init__(s, grid, rbf)
        self.ticks = 0

    def command(self, x, mu, mu_k, smc, owner):
        self.ticks += 1
        u = np.full_like(x, 70.0)
        return u if self.ticks <= 10 else u * np.nan
