"""Limited communication: each robot's own model, from the samples it has heard of.

Every robot i keeps its own Gamma_i, lambda_i and a_hat_i (section 3 of docs/method.md) and a
record known[i, r] of the last sample of robot r it holds. At every sample instant it measures
(known[i, i] = k), and at every comm period each robot j sends its record to every robot within
`radius` (each message lost with probability `drop`, seeded); a message arrives `delay` later and
raises the receiver's record to the sender's (so samples travel further hop by hop). A robot
folds in each sample it newly holds with the weight its age has earned, rho^(k - q):

    Gamma_i <- rho Gamma_i + dts sum_new rho^(k - q) K(x_rq) K(x_rq)^T,   lambda_i likewise,

in the order (q, r), so that a robot that hears everyone at once computes exactly the pooled
model's sums. `kind: all` is every robot hearing every other at every sample instant, `none`
no messages at all (today's `pooled` and `per_robot` as special cases of the same arithmetic).
While all robots hold the same state, the team is stored as one model (M = 1), so that the
controller takes the same path as the pooled model; otherwise as N (M = N, robot i owns model i).

With coverage exchanged, the same messages carry the sender's table of the latest own coverage
int f_k(x_r) of every robot r it has heard of, stamped with the instant r sent it; a receiver
keeps the newer entry of each, and believes the team's coverage to be its own plus the others'.

With a consensus gain zeta > 0 (Schwager, Rus and Slotine 2009), the messages also carry the
sender's a_hat, and between samples each robot follows

    a_hat_i_dot = -alpha (Gamma_i a_hat_i - lambda_i) - zeta sum_j (a_hat_i - a_j),

j over the robots whose message arrived in the latest round, a_j the value each sent (held
until the next round, so a delay pulls toward old values). Over a sample period the consensus
part is solved exactly with the a_j held, a_hat_i += (1 - e^{-zeta n_i dt}) mean_j (a_j -
a_hat_i), then the robot's own law: a first-order splitting, exact where they agree.
"""

from __future__ import annotations

import numpy as np

from .basis import RBFBasis
from .model import backward_euler_step, exact_step, forgetting, owners


def disk(x: np.ndarray, radius: float) -> np.ndarray:
    """Who hears whom among robots at x (N, 2) within `radius`: [i, j] for i receiving from j
    (N, N) bools, never itself."""
    d2 = ((x[:, None] - x[None]) ** 2).sum(-1)
    near = d2 <= radius * abs(radius)  # a negative radius: no one
    return near & ~np.eye(len(x), dtype=bool)


class Network:
    """The environment models of a team that talks over a disk graph (an EnvModel's interface:
    measure, adapt, phi_hat, a_hat (M, m), owner (N,), M)."""

    def __init__(self, rbf: RBFBasis, n_robots: int, *, alpha: float, tau_forget: float,
                 dts: float, integrator: str, kind: str, radius: float, period: int,
                 delay: int, drop: float, seed: int, complete: bool,
                 coverage: tuple[int, int] | None = None,
                 zeta: float = 0.0):
        self.rbf, self.alpha, self.dts, self.N = rbf, alpha, dts, n_robots
        self.kind, self.radius, self.drop = kind, radius, drop
        self.period, self.delay = period, delay  # in sample periods
        self.rho = forgetting(dts, tau_forget)
        self._step = exact_step if integrator == "exact" else backward_euler_step
        m, N = rbf.m, n_robots
        self.Gamma = np.zeros((N, m, m))
        self.lam = np.zeros((N, m))
        self._a = np.zeros((N, m))
        self.known = np.full((N, N), -1)
        self.k = -1
        self._K: list[np.ndarray] = []  # features (N, m) and values (N,) of each sample instant
        self._phi: list[np.ndarray] = []
        self._queue: list[tuple[int, int, int, tuple]] = []  # (arrival k, receiver, sender,
        #                                                        the sender's snapshot)
        self.rng = np.random.default_rng([seed, 5])
        self.M_max = N
        self._shared = complete  # one model for the team until the robots differ
        self.messages = self.lost = 0
        # Coverage exchange (`coverage`: the shape of a coefficient array): robot i's latest
        # copy of each robot r's own coverage (N, N, *shape), its stamp (the sample instant it
        # was sent), and their sum over r != i.
        self.cov = coverage is not None
        if self.cov:
            self.cov_est = np.zeros((N, N, *coverage))
            self.cov_stamp = np.full((N, N), -1)
            self.others = np.zeros((N, *coverage))
        # Consensus (zeta > 0): the a_j robot i last received [i, j], and from whom this round.
        self.zeta = zeta
        if zeta > 0:
            self.heard_a = np.zeros((N, N, m))
            self.heard = np.zeros((N, N), bool)

    @property
    def M(self) -> int:
        return 1 if self._shared else self.N

    @property
    def owner(self) -> np.ndarray:
        return owners(self.N, self.M)

    @property
    def a_hat(self) -> np.ndarray:
        return self._a[:1] if self._shared else self._a

    def _send(self, x: np.ndarray, record: np.ndarray) -> None:
        """Messages of this instant: record[j] (and j's coverage table) from each j to each i in
        range; one snapshot per sender, shared by its messages."""
        if self.kind == "none":
            return
        links = ~np.eye(self.N, dtype=bool) if self.kind == "all" else disk(x, self.radius)
        i, j = np.nonzero(links)
        if self.drop > 0:
            kept = self.rng.random(len(i)) >= self.drop
            self.lost += int(np.count_nonzero(~kept))
            i, j = i[kept], j[kept]
        self.messages += len(i)
        snap = {b: (record[b].copy(), self._a[b].copy() if self.zeta > 0 else None,
                    *((self.cov_stamp[b].copy(), self.cov_est[b].copy()) if self.cov else ()))
                for b in set(j.tolist())}
        self._queue += [(self.k + self.delay, a, b, snap[b]) for a, b in zip(i, j)]

    def measure(self, x: np.ndarray, phi: np.ndarray, own: np.ndarray | None = None, *,
                K: np.ndarray | None = None, r: np.ndarray | None = None) -> None:
        """Sample instant k: own samples (and own coverage (N, K, K) if exchanged; `K`: their
        features, if computed already; `r`, their innovations, is not needed here), messages
        sent and delivered, models updated."""
        self.k += 1
        k = self.k
        if self.cov:
            idx = np.arange(self.N)
            self.cov_est[idx, idx] = own
            self.cov_stamp[idx, idx] = k
        self._K.append(self.rbf.features(x) if K is None else K)
        self._phi.append(np.asarray(phi, float))
        new = self.known.copy()
        new[np.arange(self.N), np.arange(self.N)] = k
        if k % self.period == 0:
            self._send(x, new)
        due = [q for q in self._queue if q[0] <= k]
        self._queue = [q for q in self._queue if q[0] > k]
        if self.zeta > 0 and k >= self.delay and (k - self.delay) % self.period == 0:
            self.heard[:] = False  # a new round: the neighbours are whom it brings
        for _, i, j, snap in due:
            np.maximum(new[i], snap[0], out=new[i])
            if self.zeta > 0:
                self.heard[i, j] = True
                self.heard_a[i, j] = snap[1]
            if self.cov:
                newer = snap[2] > self.cov_stamp[i]
                self.cov_stamp[i, newer] = snap[2][newer]
                self.cov_est[i, newer] = snap[3][newer]
        if self.cov:
            idx = np.arange(self.N)
            self.others = self.cov_est.sum(axis=1) - self.cov_est[idx, idx]
        self.Gamma *= self.rho
        self.lam *= self.rho
        for i in range(self.N):
            self._fold(i, self.known[i], new[i])
        self.known = new
        self._shared = bool(np.all(self.Gamma == self.Gamma[:1]) and
                            np.all(self.lam == self.lam[:1]) and np.all(self._a == self._a[:1]))

    def _fold(self, i: int, old: np.ndarray, new: np.ndarray) -> None:
        """Add to robot i's sums the samples (r, q), old[r] < q <= new[r], in (q, r) order."""
        changed = new > old
        if not changed.any():
            return
        k = self.k
        if np.all(old[changed] == k - 1) and np.all(new[changed] == k):  # this instant's only
            K = Kw = self._K[k][changed]
            phi = self._phi[k][changed]
        else:
            pairs = [(q, r) for q in range(int(old.min()) + 1, int(new.max()) + 1)
                     for r in range(self.N) if old[r] < q <= new[r]]
            q = np.array([p[0] for p in pairs])
            K = np.stack([self._K[a][b] for a, b in pairs])
            phi = np.array([self._phi[a][b] for a, b in pairs])
            # a weight of exactly 1 is left out, so that current samples add as the pooled do
            Kw = K * (self.rho ** (k - q))[:, None] if np.any(q < k) else K
        self.Gamma[i] += (self.dts * Kw.T) @ K
        self.lam[i] += (self.dts * Kw.T) @ phi

    def adapt(self, duration: float) -> None:
        if self.zeta > 0:
            self._consensus(duration)
        if self._shared:
            a = self._step(self._a[:1], self.Gamma[:1], self.lam[:1], self.alpha, duration)
            self._a[:] = a
        else:
            self._a = self._step(self._a, self.Gamma, self.lam, self.alpha, duration)

    def _consensus(self, duration: float) -> None:
        """a_hat_i += (1 - e^{-zeta n_i duration}) mean_j (a_j - a_hat_i), the a_j held: written
        as a mean of differences, so that neighbours that agree leave a_hat_i bit for bit."""
        n = self.heard.sum(axis=1)
        if not n.any():
            return
        diff = np.where(self.heard[:, :, None], self.heard_a - self._a[:, None], 0.0).sum(axis=1)
        pull = -np.expm1(-self.zeta * n * duration) / np.maximum(n, 1)
        step = pull[:, None] * diff
        if np.any(step):
            self._a = self._a + step
            self._shared = False

    def phi_hat(self) -> np.ndarray:
        return self.rbf.evaluate(self.a_hat)
