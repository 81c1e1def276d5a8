"""A run to its end: an Episode (the feedback cycle, episode.py) stepped with the method's own
commands while a Recorder watches and makes its `Result` (result.py); the recorder alone sees
the truth, for the metrics, and nothing flows back upstream.
"""

from __future__ import annotations

import math
import time
from collections.abc import Callable, Sequence

import numpy as np

from .bodies.base import contact_margin
from .core import metrics
from .core.comm import Network
from .core.safety import pair_distances
from .episode import Episode, numerics
from .problem import Problem
from .result import Result
from .schema import Scenario


class Recorder:
    """Observes an episode: keeps the trajectories and computes the metrics at every sample
    instant (it alone sees the truth)."""

    def __init__(self, p: Problem):
        self.p = p

    def on_reset(self, ep: Episode) -> None:
        p, M = self.p, ep.model.M_max
        N, n, n_s = p.n_robots, p.n_ticks, p.n_ticks // p.every + 1
        self.positions = np.zeros((n + 1, N, 2))
        self.velocities = np.zeros((n + 1, N, 2))
        self.commands = np.zeros((n, N, 2))
        self.t_s = np.zeros(n_s)
        self.samples = np.zeros((n_s, N, 2))
        self.values = np.zeros((n_s, N))
        self.a_hat = np.zeros((n_s, M, p.rbf.m))
        self.metrics = {k: np.full(n_s, np.nan) for k in metrics.COLUMNS}
        self._blocks = metrics.blocks(p.grid).ravel()
        self._mass, self._n = np.zeros(metrics.BLOCKS**2), 0  # the target's, summed per sample
        self.headings: np.ndarray | None = None
        self.poses: np.ndarray | None = None
        self._hits = 0
        self._err_sq = 0.0
        self._static_oracle = None if p.truth.moving else p.oracle(p.phi0)

    def on_tick(self, ep: Episode, u: np.ndarray | None) -> None:
        j = ep.j
        team = ep.team
        self.positions[j], self.velocities[j] = ep.x, team.velocities
        heading = team.headings
        if heading is not None:
            if self.headings is None:
                self.headings = np.zeros(self.positions.shape[:2])
            self.headings[j] = heading
        pose = getattr(team, "poses", None)  # a backend of one's own may not have them
        if pose is not None and pose.shape[1] > 2:
            if self.poses is None:
                self.poses = np.zeros((*self.positions.shape[:2], pose.shape[1]))
            self.poses[j] = pose
        if u is not None:
            self.commands[j] = u

    def on_sample(self, ep: Episode) -> None:
        p, k, t, x, smc = self.p, ep.k, ep.t, ep.x, ep.smc
        self.t_s[k], self.samples[k], self.values[k] = t, x, ep.values
        self.a_hat[k] = ep.model.a_hat
        phi, phi_hat = p.phi(t), ep.phi_hat
        row = self.metrics
        free = p.free  # None: all of A
        row["nrmse"][k] = np.mean(metrics.nrmse(phi_hat, phi, free))
        hi = phi >= metrics.SUPPORT * phi.max()
        row["nrmse_hi"][k] = np.mean(metrics.nrmse(phi_hat, phi, hi if free is None else
                                                   hi & free))
        row["oracle"][k] = self._static_oracle if self._static_oracle is not None else \
            p.oracle(phi)
        if smc.t > 0:
            row["erg_target"][k] = np.mean(smc.metric(ep.mu_k))
            row["erg_true"][k] = smc.metric(p.basis.project(phi / p.grid.integrate(phi)))
        # Sampling efficiency: share of all samples so far taken where phi is high.
        mu = ep.mu.mean(axis=0).ravel()
        self._mass += np.bincount(self._blocks, weights=mu, minlength=len(self._mass)) * p.grid.dA
        self._n += 1
        self._hits += np.count_nonzero(ep.sample.truth >= metrics.HIGH * phi.max())
        row["efficiency"][k] = self._hits / ((k + 1) * len(x))
        err_sq = ep.team.totals.err_sq
        if k > 0:
            span = t - self.t_s[k - 1]
            row["tracking_rms"][k] = np.sqrt((err_sq - self._err_sq) / (len(x) * span))
        else:
            row["tracking_rms"][k] = 0.0
        self._err_sq = err_sq

    def result(self, ep: Episode) -> Result:
        """The episode's Result, once it is done."""
        p, s, team = self.p, self.p.scenario, ep.team
        dt = p.dt
        warnings = team.warnings()
        if ep.clipped:
            warnings.append(f"commands above u_max clipped: {ep.clipped}x")
        if ep.safety is not None and hasattr(ep.safety, "warnings"):
            warnings += ep.safety.warnings()
        if self.p.left_out > 0:
            total = self.p.domain.area + self.p.left_out
            warnings.append(f"domain: the free space is in pieces; the team covers the ones it "
                            f"starts in ({self.p.domain.area:.4g} of {total:.4g} m^2) and leaves "
                            f"out {self.p.left_out:.4g} m^2 (targets and metrics too)")
        centres = self.positions if self.poses is None else self.poses[..., :2]
        lost = p.unreachable(centres[0])
        if lost > math.pi * p.radius**2:  # room for a robot, not a sliver along a wall
            warnings.append(f"domain: {lost:.4g} m^2 ({lost / p.domain.area:.1%}) of the free "
                            "space lies behind passages narrower than the robots' discs (2 "
                            f"dynamics.radius = {2 * p.radius:g} m): no robot can reach it "
                            "from where they start")
        beyond = metrics.beyond(centres, p.size)  # (n + 1, N) [m], < 0 inside A
        stop = s.dynamics.wall_margin - contact_margin(p.u_max, p.radius) - 1e-3
        if not p.walls and (beyond >= stop).any():
            warnings.append(f"dynamics.wall_margin: robots were driven to the backstop "
                            f"{s.dynamics.wall_margin:g} m beyond A (at it "
                            f"{np.mean(beyond >= stop):.1%} of robot-time, outside A "
                            f"{np.mean(beyond > 0):.1%}): the commands lead out of A")
        result = Result(ep.name, s, np.arange(p.n_ticks + 1) * dt, self.positions,
                        self.velocities, self.commands, self.t_s, self.samples, self.values,
                        self.a_hat, self.metrics, warnings=warnings)
        result.tracking = metrics.tracking(self.positions, self.velocities, self.commands, dt,
                                           p.u_max, team.totals)
        if self.poses is not None:  # what the body's own pose adds
            result.tracking.update(p.body.measures(self.poses, dt))
        crashed(result, team, ep)
        result.tracking.update(unreachable=lost / p.domain.area,
                               outside=float(np.mean(beyond > 0)),
                               outside_max=float(max(beyond.max(), 0.0)))
        result.tracking.update(metrics.spread(self.positions, self.velocities, p.u_max, p.grid,
                                              p.domain.free, self._mass / max(self._n, 1)))
        if p.n_robots > 1:  # the closest approach, at the control ticks
            closest = pair_distances(self.positions)
            result.tracking["min_distance"] = float(closest.min())
            result.tracking["below_time"] = float(np.count_nonzero(closest < p.safe_distance)
                                                  * dt)
        if ep.safety is not None and hasattr(ep.safety, "summary"):
            result.tracking.update(ep.safety.summary())
        if ep.safety is not None:
            result.warnings += unheld(result.tracking, p.safe_distance)
        if isinstance(ep.model, Network):
            result.tracking.update(comm_messages=float(ep.model.messages),
                                   comm_lost=float(ep.model.lost))
        if team.steps is not None:
            result.step_velocities = np.concatenate(team.steps)
        result.headings, result.poses = self.headings, self.poses
        return result


def unheld(tracking: dict, distance: float) -> list[str]:
    """Hulls that touched each other while a safety filter ran: its distance keeps the discs
    0.1 m apart for x_dot = u, and a body that lags its commands overshoots it. (A disc may rest
    on a wall behind the filter: its barrier lets it reach the wall, inside the contact margin.)"""
    if tracking.get("contacts_per_min", 0.0) <= 0:
        return []
    closest = tracking.get("min_distance")
    below = f"; the closest pair {closest:.3g} m apart against its {distance:.3g} m" \
        if closest is not None and closest < distance else ""
    return [f"safety filter: hulls touched {tracking['contacts_per_min']:.3g} times a minute"
            + below + " (the body lags its commands and overshoots the barriers)"]


def crashed(result: Result, team, ep: Episode) -> None:
    """The run's crashes: their count, when each robot crashed (`crashed`, inf for none), and
    the share of the robot-time in which the robots sensed (a crashed one does not)."""
    crashes = list(getattr(team, "crashes", ()))
    result.tracking["crashes"] = float(len(crashes))
    result.tracking["sensing"] = ep.smc.time / (ep.N * ep.smc.t) if ep.smc.t > 0 else 1.0
    if crashes:
        result.crashed = np.full(ep.N, np.inf)
        for c in crashes:
            result.crashed[c.robot] = c.t


class Progress:
    """Observes an episode: its fraction done, at every sample instant."""

    def __init__(self, report: Callable[[float], None]):
        self.report = report

    def on_sample(self, ep: Episode) -> None:
        self.report(ep.j / ep.n_ticks)


def simulate(s: Scenario | Problem, method: str, progress: Callable[[float], None] | None = None,
             record_steps: bool = False, observers: Sequence = ()) -> Result:
    """Run one method of a scenario from the seeded initial positions; no files are written.

    `record_steps` keeps every robot's velocity at every physics step (for velocity traces);
    `observers` watch the episode after the Recorder (e.g. a live Rerun stream).
    The problem is built, and the run made, with the `numerics()` of every episode.
    """
    wall = time.perf_counter()
    with numerics():
        p = s if isinstance(s, Problem) else Problem(s)
        ep = Episode(p, method, record_steps)
        rec = Recorder(p)
        ep.observers.append(rec)
        ep.observers.extend(observers)
        if progress is not None:
            ep.observers.append(Progress(progress))
        ep.reset()
        while not ep.done:
            ep.step()
        result = rec.result(ep)
    result.wall_time = time.perf_counter() - wall
    return result

