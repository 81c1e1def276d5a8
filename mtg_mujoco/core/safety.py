"""A safety filter between a method's commands and the servos: control barrier functions.

Each control tick, the team's commands u_nom (N, 2) are replaced by the closest u (least squares
over the whole team) that keeps every barrier from falling faster than -gamma h:

    pairs  h_ij = |x_i - x_j|^2 - d^2:    2 (x_i - x_j)^T (u_i - u_j) >= -gamma h_ij
    walls  h = x_a - e, L_a - e - x_a (the centre stays in A, and on a domain walled about A
           its disc too: e the disc's radius there, 0 on the open rectangle, whose backstop is
           beyond A): u_a >= -gamma (x_a - e),  -u_a >= -gamma (L_a - e - x_a)
    boxes  h = |x_i - q| - r, q the box's point nearest x_i (an obstacle of the domain, the
           disc of radius r stays out): n^T u_i >= -gamma h, n = (x_i - q) / |x_i - q|
    speed  |u_i| <= u_max: for a robot the barriers alone leave faster, the circumscribed
           K-gon n_k^T u_i <= u_max, then one common scale per group s = min(1, u_max /
           max_i |u_i|) >= cos(pi / K): a uniform scale in [0, 1] keeps every barrier
           constraint (their right-hand sides are <= 0 where h >= 0).

This is the barrier certificate of Wang, Ames and Egerstedt (2017), as the Robotarium runs it.
A filter is a plug-in (`mtg_mujoco.registry.FILTERS`): built per run as `Filter(ctx, cfg)` from
a `FilterContext` and its own settings (the `safety` section's keys of its kind), it has
`filter(x, u) -> u`, and may have `check(cfg, ctx)` (raising ConfigError before anything
runs), `summary()` (what it adds to a run's tracking) and `warnings()`.
The QP separates over the groups of robots that near pairs connect (pairs and walls that no
command within u_max can make active are left out), and only a group whose commands break a
barrier is solved. Each group's QP is small and dense, so it goes to DAQP (Arnstrom, Bemporad
and Axehill's dual active-set method, 2022): exact to its 1e-12 tolerance, well inside the margin
the barriers keep, deterministic, and 2.3x faster than quadprog's Goldfarb-Idnani method on the
filter's QPs at N = 64 (which was itself 5x faster than OSQP's ADMM at the accuracy needed).
Each solve starts from the constraints active at the last tick, which the robots, moving
u_max dt per tick, mostly keep: 1.8x less solver time at N = 64 than a cold start.
With x_dot = u held over dt and gamma dt <= 1, h never turns negative at a tick:
h(t + dt) = h + dt h_dot + dt^2 |u_i - u_j|^2 >= (1 - gamma dt) h.
"""

from __future__ import annotations

import math
import time
from dataclasses import dataclass

import numpy as np
import scipy.sparse as sp
from scipy.sparse.csgraph import connected_components

from ..config import ConfigError, between, option, optional
from .domain import nearest_on_boxes

SIDES = 16  # the speed polygon: |u| <= u_max to within cos(pi / 16) = 0.981
MARGIN = 1e-9  # added to every barrier's lower bound (units of h_dot): round-off
TOL = 1e-12  # DAQP's primal and dual tolerances: well inside MARGIN, so the barriers hold


@dataclass
class FilterStats:
    """What the filter did over a run."""

    solves: int = 0  # ticks filtered
    qps: int = 0  # QPs solved: one per group of robots whose commands break a barrier
    failures: int = 0  # QPs without a solution (that group stopped for the tick)
    solve_time: float = 0.0  # s, summed
    solve_time_max: float = 0.0
    du_sum: float = 0.0  # sum over ticks and robots of |u - u_nom|
    robot_ticks: int = 0

    def summary(self) -> dict[str, float]:
        return {"qp_time_mean": self.solve_time / max(self.solves, 1),
                "qp_time_max": self.solve_time_max, "qps_per_tick": self.qps / max(self.solves, 1),
                "qp_failures": float(self.failures),
                "filter_du": self.du_sum / max(self.robot_ticks, 1)}


@dataclass(frozen=True)
class FilterContext:
    """What a safety filter may know of the problem and the team, as plain parameters."""

    n_robots: int
    u_max: float  # m/s
    dt: float  # control period [s]: a command is held that long
    size: tuple[float, float]  # [Lx, Ly] of A [m]
    distance: float  # the closest distance between the points the methods read [m]
    radius: float  # of the disc about the point a method reads that stays off walls [m]
    boxes: np.ndarray | None = None  # the walls as boxes (R, 4) [x0, x1, y0, y1] (None: none)
    rim: float = 0.0  # how far inside A's edges the read point stays [m] (its disc's radius
    #                   where A's edges are walls)


@dataclass(frozen=True)
class CBFConfig:
    """The `safety` section's keys with `kind: cbf`."""

    distance: float | None = option(None, optional(between(1e-3, 100, "a number of metres")),
                                    "d: the closest distance allowed between the points the "
                                    "methods read [m] (null: 2 (dynamics.radius + l) + 0.1, l "
                                    "the lead of that point ahead of a unicycle's axle)")
    gamma: float = option(5.0, between(1e-3, 1e3, "a number"), "barrier rate: h_dot >= "
                          "-gamma h [1/s], at most 1 / rates.control_dt")
    walls: bool = option(True, None, "the domain's walls are barriers too (centres stay in A, "
                         "discs out of its obstacles)")


class CBF:
    """min sum_i |u_i - u_nom_i|^2 subject to the barriers of the module's docstring."""

    Config = CBFConfig

    @staticmethod
    def check(cfg: CBFConfig, ctx: FilterContext) -> None:
        if cfg.gamma * ctx.dt > 1 + 1e-9:
            raise ConfigError("safety.gamma", "at most 1 / rates.control_dt = "
                              f"{1 / ctx.dt:g} (a barrier never crosses zero between ticks)",
                              cfg.gamma)

    def __init__(self, ctx: FilterContext, cfg: CBFConfig | None = None):
        cfg = cfg or CBFConfig()
        self.N, self.u_max, self.gamma = ctx.n_robots, ctx.u_max, cfg.gamma
        self.d = ctx.distance if cfg.distance is None else cfg.distance
        self.size = np.array(ctx.size, float)
        self.walls = cfg.walls  # A's edges, and the domain's obstacles
        # obstacles (R, 4) [x0, x1, y0, y1] in m that the robots' discs (radius) keep out of
        boxes = ctx.boxes if cfg.walls else None
        self.boxes = np.empty((0, 4)) if boxes is None else np.asarray(boxes, float)
        self.radius = ctx.radius
        self.rim = ctx.rim if cfg.walls else 0.0
        n_robots, u_max, gamma, distance = self.N, self.u_max, self.gamma, self.d
        k = np.arange(SIDES) * 2 * np.pi / SIDES
        self.normals = np.stack([np.cos(k), np.sin(k)], axis=1)  # (K, 2)
        # A pair can be active only if 4 u_max |x_ij| > gamma (|x_ij|^2 - d^2).
        g, r = gamma, 4 * u_max
        self.pair_reach = (r + math.sqrt(r * r + 4 * g * g * distance**2)) / (2 * g)
        self.wall_reach = u_max / gamma
        self.stats = FilterStats()
        self._pairs = np.triu_indices(n_robots, 1)  # every pair once, for every tick
        # Warm start: the keys of the constraints active at the last tick (pair i N + j, wall
        # N^2 + 4 robot + 2 axis + (sign < 0), speed side N^2 + 4 N + SIDES robot + k, box
        # N^2 + (4 + SIDES) N + R robot + box).
        self._active = np.empty(0, np.int64)

    def barriers(self, x: np.ndarray) -> tuple[np.ndarray, ...]:
        """The barrier constraints at positions x (N, 2) that can bind, as
        pairs (i, j, a (P, 2), low): a^T (u_i - u_j) >= low, and
        walls and boxes (robot, n (W, 2), low, key): n^T u_robot >= low."""
        i, j = self._pairs
        dx = x[i] - x[j]
        near = np.einsum("pk,pk->p", dx, dx) < self.pair_reach**2
        i, j, dx = i[near], j[near], dx[near]
        low = -self.gamma * (np.einsum("pk,pk->p", dx, dx) - self.d**2) + MARGIN
        r, n, wlow, key = np.empty(0, int), np.empty((0, 2)), np.empty(0), np.empty(0, int)
        if self.walls:
            gap = np.concatenate([x, self.size - x], axis=1)  # (N, 4): x, y, Lx - x, Ly - y
            if self.rim:
                gap = gap - self.rim
            r, c = np.nonzero(gap < self.wall_reach)
            sign = np.where(c < 2, 1.0, -1.0)
            n = np.zeros((len(r), 2))
            n[np.arange(len(r)), c % 2] = sign
            wlow = -self.gamma * gap[r, c] + MARGIN
            key = self.N * self.N + 4 * r + 2 * (c % 2) + (sign < 0)
        if len(self.boxes):
            r, n, wlow, key = (np.concatenate(v) for v in zip(
                (r, n, wlow, key), self._boxes(x), strict=True))
        return i, j, 2.0 * dx, low, r, n, wlow, key

    def _boxes(self, x: np.ndarray) -> tuple[np.ndarray, ...]:
        """The box barriers that can bind at x (N, 2), as (robot, n, low, key)."""
        b = self.boxes
        v = x[:, None] - nearest_on_boxes(x, b)  # (N, R, 2)
        d = np.sqrt(np.einsum("nrk,nrk->nr", v, v))
        h = d - self.radius
        r, k = np.nonzero((h < self.wall_reach) & (d > 0))  # d = 0: inside, no direction
        n = v[r, k] / d[r, k, None]
        key = self.N * self.N + (4 + SIDES) * self.N + len(b) * r + k
        return r, n, -self.gamma * h[r, k] + MARGIN, key

    def filter(self, x: np.ndarray, u_nom: np.ndarray) -> np.ndarray:
        """The safe commands (N, 2) closest to u_nom at positions x (N, 2).

        The QP separates over the groups of robots that near pairs connect: only a group with a
        barrier u_nom breaks is solved, on its own (and u_nom is kept everywhere else).
        """
        start = time.perf_counter()
        speed = np.linalg.norm(u_nom, axis=1, keepdims=True)  # methods keep it; be sure
        u_nom = u_nom * np.minimum(1.0, self.u_max / np.maximum(speed, 1e-300))
        i, j, a, low, wr, wn, wlow, wkey = self.barriers(x)
        bad_pair = np.einsum("pk,pk->p", a, u_nom[i] - u_nom[j]) < low
        bad_wall = np.einsum("wk,wk->w", wn, u_nom[wr]) < wlow
        u, active = u_nom, []
        if bad_pair.any() or bad_wall.any():
            _, label = connected_components(
                sp.coo_matrix((np.ones(len(i)), (i, j)), shape=(self.N, self.N)), directed=False)
            u = u_nom.copy()
            for g in np.unique(np.concatenate([label[i[bad_pair]], label[wr[bad_wall]]])):
                robots = np.nonzero(label == g)[0]
                keep_p, keep_w = label[i] == g, label[wr] == g
                u[robots] = self._solve(robots, u_nom[robots], i[keep_p], j[keep_p], a[keep_p],
                                        low[keep_p], wr[keep_w], wn[keep_w], wlow[keep_w],
                                        wkey[keep_w], active)
        self._active = np.sort(np.concatenate(active)) if active else self._active[:0]
        self._count(time.perf_counter() - start, float(np.linalg.norm(u - u_nom, axis=1).sum()))
        return u

    def _solve(self, robots, u_nom, i, j, a, low, wr, wn, wlow, wkey, active) -> np.ndarray:
        """One group's QP, min 1/2 |u - u_nom|^2 s.t. A u >= b, by DAQP: first with the
        barriers alone, then, only if that leaves a robot above u_max, with the speed polygon of
        those robots (a relaxation's optimum that is feasible is the optimum). Each solve starts
        from the constraints that were active at the last tick (the optimum is unique, so only
        the work, and the round-off, depend on it). If it has no solution the group stops
        (every barrier that holds now keeps holding at u = 0). Appends the keys of the active
        constraints to `active`."""
        N, n = self.N, len(robots)
        local = np.full(N, -1)
        local[robots] = np.arange(n)
        li, lj, lr = local[i], local[j], local[wr]
        P, W = len(i), len(wr)
        A = np.zeros((P + W, 2 * n))
        k = np.arange(P)
        for c in range(2):
            A[k, 2 * li + c] = a[:, c]
            A[k, 2 * lj + c] = -a[:, c]
        for c in range(2):
            A[P + np.arange(W), 2 * lr + c] = wn[:, c]
        b = np.concatenate([low, wlow])
        keys = np.concatenate([i * N + j, wkey])
        warm = self._was_active(keys)
        H, f = np.eye(2 * n), -u_nom.ravel()
        fast = np.zeros(n, bool)
        for second in (False, True):
            u, lam = self._qp(H, f, A, b, warm)
            if u is None:
                self.stats.failures += 1
                return np.zeros_like(u_nom)
            u = u.reshape(n, 2)
            over = np.linalg.norm(u, axis=1) > self.u_max * (1 + 1e-12)
            if second or not (over & ~fast).any():  # then one scale for the group below
                break
            fast |= over
            A, b, side = self._with_speed(A[: P + W], b[: P + W], np.nonzero(fast)[0], robots)
            keys = np.concatenate([keys[: P + W], side])
            warm = np.concatenate([lam[: P + W] != 0, self._was_active(side)])
        active.append(keys[lam != 0])
        speed = np.linalg.norm(u, axis=1).max()
        return u * (self.u_max / speed) if speed > self.u_max else u

    def _was_active(self, keys: np.ndarray) -> np.ndarray:
        """Which of `keys` were active at the last tick (self._active is sorted)."""
        at = np.searchsorted(self._active, keys)
        hit = at < len(self._active)
        hit[hit] = self._active[at[hit]] == keys[hit]
        return hit

    def _qp(self, H, f, A, b, warm) -> tuple[np.ndarray | None, np.ndarray | None]:
        """DAQP from the working set `warm`, and cold if that set does not fit this QP."""
        import daqp

        for start in (warm, None) if warm.any() else (None,):
            self.stats.qps += 1
            # DAQP's sense bits: 1 active, 2 at its lower bound (ours are all lower bounds)
            sense = np.zeros(len(b), np.intc) if start is None else 3 * start.astype(np.intc)
            u, _, flag, info = daqp.solve(H, f, A, np.full(len(b), np.inf), b, sense,
                                          primal_tol=TOL, dual_tol=TOL)
            if flag == 1:
                return u, info["lam"]
        return None, None  # infeasible (-1), or no answer within the iteration limit

    def _with_speed(self, A, b, fast, robots) -> tuple[np.ndarray, ...]:
        """Add -n_k^T u_r >= -u_max for the robots `fast` (local indices), with their keys."""
        S = np.zeros((SIDES * len(fast), A.shape[1]))
        for q, r in enumerate(fast):
            S[SIDES * q: SIDES * (q + 1), 2 * r: 2 * r + 2] = -self.normals
        side = (self.N * self.N + 4 * self.N + SIDES * robots[fast][:, None]
                + np.arange(SIDES)).ravel()
        return (np.vstack([A, S]), np.concatenate([b, np.full(SIDES * len(fast), -self.u_max)]),
                side)

    def _count(self, elapsed: float, du: float) -> None:
        st = self.stats
        st.solves += 1
        st.solve_time += elapsed
        st.solve_time_max = max(st.solve_time_max, elapsed)
        st.du_sum += du
        st.robot_ticks += self.N

    def summary(self) -> dict[str, float]:
        """What it adds to a run's tracking (FilterStats.summary)."""
        return self.stats.summary()

    def warnings(self) -> list[str]:
        if not self.stats.failures:
            return []
        return [f"safety filter: {self.stats.failures} QPs without a solution; those robots "
                "stopped for the tick (at rest every barrier holds)"]


def pair_distances(positions: np.ndarray, chunk: int = 256) -> np.ndarray:
    """The smallest centre-to-centre distance of the team at each tick: (n, N, 2) -> (n,)."""
    N = positions.shape[1]
    if N < 2:
        return np.full(len(positions), np.inf)
    i, j = np.triu_indices(N, 1)
    out = np.empty(len(positions))
    for s in range(0, len(positions), chunk):  # (chunk, pairs, 2) at a time: small temporaries
        d = positions[s: s + chunk, i] - positions[s: s + chunk, j]
        out[s: s + chunk] = np.sqrt(np.einsum("tpk,tpk->tp", d, d).min(axis=1))
    return out
