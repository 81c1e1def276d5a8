"""SMC's basis on a free space that is not a rectangle: the Neumann eigenfunctions of its Laplacian.

The cosine basis "sees through" walls: its functions ignore them, so robots are drawn toward what
lies behind one and press against it. The eigenfunctions f_k of the Laplacian on the free cells
(Neumann: no flux through a wall or the edge of A) respect the walls by construction (Xu et al.
2024, measure-preserving flows for ergodic search in convoluted environments). Here they are the
eigenvectors of the free cells' graph Laplacian (4-neighbours, -Lap f = lambda f), normalised so
that sum f_k^2 dA = 1 over the free cells, sorted by eigenvalue. With lambda_k in 1/m^2 the
Sobolev weight is the cosine basis's in its units: Lambda_k = (1 + lambda_k L^2 / pi^2)^(-3/2)
with L = sqrt(Lx Ly) (on an L x L square lambda_k = pi^2 |k|^2 / L^2, today's weight exactly;
on a non-square box the geometric mean of its sides).

Coefficients are (1, n) arrays (the cosine basis's are (K, K)), so every (..., a, b) convention of
SMC holds for both.
"""

from __future__ import annotations

import numpy as np
from scipy.sparse import coo_matrix, diags
from scipy.sparse.linalg import eigsh

from .domain import Domain


def laplacian(domain: Domain):
    """The free cells' Neumann graph Laplacian (sparse, (F, F), 1/m^2) and the cells' (ix, iy)."""
    free, (hx, hy) = domain.free, domain.h
    G = domain.grid.G
    index = np.full((G, G), -1)
    cells = np.argwhere(free)
    index[free] = np.arange(len(cells))
    rows, cols, w = [], [], []
    for (a, b), weight in (((np.s_[:-1, :], np.s_[1:, :]), 1.0 / hx**2),
                           ((np.s_[:, :-1], np.s_[:, 1:]), 1.0 / hy**2)):
        ok = free[a] & free[b]
        rows.append(index[a][ok])
        cols.append(index[b][ok])
        w.append(np.full(int(ok.sum()), weight))
    r, c, v = (np.concatenate(x) for x in (rows, cols, w))
    F = len(cells)
    A = coo_matrix((v, (r, c)), shape=(F, F))
    A = (A + A.T).tocsr()
    return diags(np.asarray(A.sum(axis=1)).ravel()) - A, cells


def eigenpairs(domain: Domain, n: int) -> tuple[np.ndarray, np.ndarray]:
    """The n smallest eigenvalues (n,) [1/m^2] and eigenfunctions (n, G, G) on the free cells
    (0 on walls), orthonormal under sum f_j f_k dA.

    Shift-invert Lanczos about -sigma, sigma = Weyl's estimate of lambda_n (4 pi n / area):
    the wanted eigenvalues then map to (1/(2 sigma), 1/sigma], well apart, whatever the pieces
    (each adds a zero eigenvalue). A shift near 0 instead makes 1/(lambda + sigma) of the zero
    modes dwarf the rest and the iteration crawl. The start vector is fixed, so the result is
    deterministic; small problems are solved densely.
    """
    L, cells = laplacian(domain)
    F = L.shape[0]
    G = domain.grid.G
    n = min(n, F)
    if F <= 1500:
        lam, vec = np.linalg.eigh(L.toarray())
        lam, vec = lam[:n], vec[:, :n]
    else:
        sigma = 4.0 * np.pi * n / domain.area
        v0 = np.linspace(1.0, 2.0, F)
        lam, vec = eigsh(L.tocsc(), k=n, sigma=-sigma, which="LM", v0=v0, tol=1e-10)
        order = np.argsort(lam)
        lam, vec = lam[order], vec[:, order]
    lam = np.maximum(lam, 0.0)  # the zero modes, to rounding
    # the sign of each eigenvector is arbitrary: make its largest entry positive
    big = np.abs(vec).argmax(axis=0)
    vec = vec * np.sign(vec[big, np.arange(n)])
    f = np.zeros((n, G, G))
    f[:, cells[:, 0], cells[:, 1]] = vec.T / np.sqrt(domain.grid.dA)
    return lam, f


class LaplacianBasis:
    """f_k, the Neumann eigenfunctions of the free space, with CosineBasis's interface; between
    cell centres they are read through the domain's wall-respecting `Interpolant`."""

    def __init__(self, domain: Domain, n: int,
                 pairs: tuple[np.ndarray, np.ndarray] | None = None):
        """The first n eigenfunctions of `domain`; `pairs`: `eigenpairs(domain, n)` computed
        already (or read from a cache), else computed here."""
        self.domain, self.grid = domain, domain.grid
        lam, f = eigenpairs(domain, n) if pairs is None else pairs
        self.n = len(lam)
        self.shape = (1, self.n)
        self.lam = lam
        g = self.grid
        L2 = g.Lx * g.Ly  # L = sqrt(Lx Ly)
        self.Lambda_k = ((1.0 + lam * L2 / np.pi**2) ** -1.5)[None, :]
        self.f = f  # (n, G, G), 0 on walls
        self._at = domain.interpolant
        self._table = self._at.table(f)

    def values(self, x: np.ndarray) -> np.ndarray:
        """f_k at positions x (N, 2) -> (N, 1, n)."""
        return self._at.values(self._table, x)[:, None, :]

    def values_sum(self, x: np.ndarray) -> np.ndarray:
        """sum_i f_k(x_i) -> (1, n)."""
        return self.values(x).sum(axis=0)

    def gradients(self, x: np.ndarray) -> np.ndarray:
        """grad f_k at positions x (N, 2) -> (N, 1, n, 2)."""
        return self._at.gradients(self._table, x)[:, None]

    def project(self, density: np.ndarray) -> np.ndarray:
        """<density, f_k> over the free cells: (..., G, G) -> (..., 1, n)."""
        G = self.grid.G
        flat = density.reshape(*density.shape[:-2], G * G)
        return (flat @ self.f.reshape(self.n, G * G).T * self.grid.dA)[..., None, :]

    def feedback(self, x: np.ndarray, W: np.ndarray) -> np.ndarray:
        """B_i = sum_k W_k grad f_k(x_i) -> (N, 2), for W (1, n) or (N, 1, n)."""
        g = self.gradients(x)[:, 0]  # (N, n, 2)
        W = np.asarray(W)
        w = W[0] if W.ndim == 2 else W[:, 0]
        return np.einsum("nk,nkd->nd", np.broadcast_to(w, g.shape[:2]), g)
