"""The grid and the two bases of the method: SMC's cosine basis f_k and the RBF features K(x).

Pure numpy; nothing here knows of MuJoCo or files. Shapes: `x: (N, 2)` positions, cosine
coefficients `(K, K)` indexed [k1, k2], RBF parameters `(n_b * n_b,)` indexed ix * n_b + iy.
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np


@dataclass(frozen=True)
class Grid:
    """The cell-centred G x G grid over A = [0, Lx] x [0, Ly] (midpoint rule)."""

    Lx: float
    Ly: float
    G: int

    @property
    def xs(self) -> np.ndarray:
        return (np.arange(self.G) + 0.5) * (self.Lx / self.G)

    @property
    def ys(self) -> np.ndarray:
        return (np.arange(self.G) + 0.5) * (self.Ly / self.G)

    @property
    def dA(self) -> float:
        return self.Lx * self.Ly / self.G**2

    def integrate(self, values: np.ndarray) -> float:
        """Midpoint-rule integral of a (G, G) array [ix, iy] over A."""
        return float(values.sum() * self.dA)

    @property
    def h(self) -> np.ndarray:
        """The cell size per axis [m], (2,)."""
        return np.array([self.Lx / self.G, self.Ly / self.G])

    def cells(self, x: np.ndarray) -> np.ndarray:
        """The (ix, iy) cell of each position x (N, 2) -> (N, 2) ints, clamped to the grid."""
        return np.clip((np.asarray(x) / self.h).astype(int), 0, self.G - 1)


def bins(values: np.ndarray, length: float, n: int) -> np.ndarray:
    """The bin of each value in [0, length] among n equal bins (the last one closed): where a
    finer or coarser grid's cell centres fall on this one's, or on a map's pixels."""
    return np.minimum((values / length * n).astype(int), n - 1)


class CosineBasis:
    """f_k(x) = cos(k1 pi x1 / Lx) cos(k2 pi x2 / Ly) / h_k, k in {0..K-1}^2.

    Neumann boundary conditions; h_k is the analytic normalizer so that <f_k, f_k> = 1.
    """

    def __init__(self, grid: Grid, K: int):
        self.grid, self.K = grid, K
        self.shape = (K, K)  # of its coefficient arrays, [k1, k2]
        k = np.arange(K)
        self.wx = k * np.pi / grid.Lx  # (K,) angular wave numbers per axis
        self.wy = k * np.pi / grid.Ly
        hx = np.where(k == 0, grid.Lx, grid.Lx / 2)
        hy = np.where(k == 0, grid.Ly, grid.Ly / 2)
        self.norm2 = np.outer(hx, hy)  # (K, K): h_k^2 = <cos cos, cos cos> over A
        self.h_k = np.sqrt(self.norm2)
        # Lambda_k = (1 + |k|^2)^(-(n+1)/2), n = 2 (Sobolev weight of eq. sobolev_metric).
        self.Lambda_k = (1.0 + k[:, None] ** 2 + k[None, :] ** 2) ** -1.5
        # Cosine tables on the grid, for projecting densities: (G, K) per axis.
        self._Cx = np.cos(np.outer(grid.xs, self.wx))
        self._Cy = np.cos(np.outer(grid.ys, self.wy))

    def values(self, x: np.ndarray) -> np.ndarray:
        """f_k at positions x (N, 2) -> (N, K, K)."""
        cx = np.cos(x[:, :1] * self.wx)
        cy = np.cos(x[:, 1:] * self.wy)
        return cx[:, :, None] * cy[:, None, :] / self.h_k

    def values_sum(self, x: np.ndarray) -> np.ndarray:
        """sum_i f_k(x_i) for positions x (..., N, 2) -> (..., K, K), without the (N, K, K)
        array (a leading axis: a batch of teams, each summed as a team alone)."""
        return (np.swapaxes(np.cos(x[..., :1] * self.wx), -1, -2)
                @ np.cos(x[..., 1:] * self.wy)) / self.h_k

    def gradients(self, x: np.ndarray) -> np.ndarray:
        """grad f_k at positions x (N, 2) -> (N, K, K, 2)."""
        cx, sx = np.cos(x[:, :1] * self.wx), np.sin(x[:, :1] * self.wx)
        cy, sy = np.cos(x[:, 1:] * self.wy), np.sin(x[:, 1:] * self.wy)
        gx = -(self.wx * sx)[:, :, None] * cy[:, None, :]
        gy = -cx[:, :, None] * (self.wy * sy)[:, None, :]
        return np.stack([gx, gy], axis=-1) / self.h_k[..., None]

    def project(self, density: np.ndarray) -> np.ndarray:
        """<density, f_k> by the midpoint rule on the grid: (..., G, G) -> (..., K, K)."""
        return self._Cx.T @ density @ self._Cy * (self.grid.dA / self.h_k)

    def feedback(self, x: np.ndarray, W: np.ndarray) -> np.ndarray:
        """B_i = sum_k W_k grad f_k(x_i) -> (N, 2), for weights W (K, K) shared by all robots
        or (N, K, K), one set per robot.

        Separable: the sums over k1 and k2 factor, so no (N, K, K, 2) array is built.
        """
        cx, sx = np.cos(x[:, :1] * self.wx), np.sin(x[:, :1] * self.wx)
        cy, sy = np.cos(x[:, 1:] * self.wy), np.sin(x[:, 1:] * self.wy)
        Wh = W / self.h_k
        dx, dy = self.wx * sx, self.wy * sy
        B = np.empty((len(x), 2))
        if Wh.ndim == 2:
            B[:, 0] = -((dx @ Wh) * cy).sum(1)
            B[:, 1] = -((cx @ Wh) * dy).sum(1)
        else:
            B[:, 0] = -np.einsum("ik,ikl,il->i", dx, Wh, cy)
            B[:, 1] = -np.einsum("ik,ikl,il->i", cx, Wh, dy)
        return B


class RBFBasis:
    """Gaussian RBF features K(x) in R^m on an n_b x n_b grid of centres.

    Centres on linspace(0, L, n_b) per axis, width sigma_b = w_b * spacing, peak value 1.
    The features factor per axis, so grid evaluations are two small matrix products.
    """

    def __init__(self, grid: Grid, n_b: int, w_b: float):
        self.grid, self.n_b = grid, n_b
        self.m = n_b * n_b
        self.cx = np.linspace(0.0, grid.Lx, n_b)
        self.cy = np.linspace(0.0, grid.Ly, n_b)
        self.sx = w_b * (self.cx[1] - self.cx[0])
        self.sy = w_b * (self.cy[1] - self.cy[0])
        self._Gx = self.axis_x(grid.xs)  # (G, n_b)
        self._Gy = self.axis_y(grid.ys)
        self._Px = np.linalg.pinv(self._Gx)  # (n_b, G): pinv of a Kronecker product factors
        self._Py = np.linalg.pinv(self._Gy)

    def axis_x(self, x: np.ndarray) -> np.ndarray:
        return np.exp(-0.5 * ((x[:, None] - self.cx) / self.sx) ** 2)

    def axis_y(self, y: np.ndarray) -> np.ndarray:
        return np.exp(-0.5 * ((y[:, None] - self.cy) / self.sy) ** 2)

    def features(self, x: np.ndarray) -> np.ndarray:
        """K(x_i) for positions x (N, 2) -> (N, m)."""
        gx, gy = self.axis_x(x[:, 0]), self.axis_y(x[:, 1])
        return (gx[:, :, None] * gy[:, None, :]).reshape(len(x), self.m)

    def evaluate(self, a: np.ndarray, xs: np.ndarray | None = None,
                 ys: np.ndarray | None = None) -> np.ndarray:
        """phi_hat = K^T a on the grid (or on axes xs, ys): (..., m) -> (..., Gx, Gy)."""
        Gx = self._Gx if xs is None else self.axis_x(xs)
        Gy = self._Gy if ys is None else self.axis_y(ys)
        A = a.reshape(*a.shape[:-1], self.n_b, self.n_b)
        return Gx @ A @ Gy.T

    def best_fit(self, values: np.ndarray) -> np.ndarray:
        """Least-squares parameters of a (G, G) grid function in the RBF span -> (m,)."""
        return (self._Px @ values @ self._Py.T).reshape(self.m)
