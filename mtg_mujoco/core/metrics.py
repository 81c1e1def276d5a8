"""Metrics of a run: model error, coverage, sampling efficiency, tracking, effort.

Pure functions of arrays; the simulation's recorder calls them, and so do outputs and studies.
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np

from .basis import Grid
from .bodies import tilt as tilt_of
from .bodies import wrap

# Runs are summarised by their mean over [0.1 T, 0.9 T]: on a moving field the value at T only
# measures the s-curve's final jump, and the first 10% is the transient of a_hat(0) = 0.
WINDOW = (0.1, 0.9)
# Where phi "is" (the model error there is nrmse_hi) and where it is "high" (a sample there counts
# toward the sampling efficiency), as fractions of max phi at that instant.
SUPPORT = 0.1
HIGH = 0.5


def window(t: np.ndarray, T: float) -> np.ndarray:
    """Mask of the times in [WINDOW[0] T, WINDOW[1] T]."""
    return (t >= WINDOW[0] * T) & (t <= WINDOW[1] * T)


@dataclass
class Totals:
    """Running totals a robot team keeps over a run (all zero on ideal integrators)."""

    err_sq: float = 0.0  # int sum_i |u_i - v_i|^2 dt at the physics rate
    saturated_time: float = 0.0  # robot-axis-seconds at the force limit (channel-seconds)
    channels: int = 2  # limited channels per robot: axes, wheels, or 1 (a quadrotor)
    contact_time: float = 0.0  # seconds with at least one robot-robot contact
    contact_onsets: int = 0  # contacts begun
    wall_contact_time: float = 0.0  # seconds with at least one robot-wall contact
    wall_depth: float = 0.0  # the deepest a robot went into a wall's contact margin [m]

# Per-sample columns of metrics.csv, with what each means.
COLUMNS = {
    "nrmse": "|phi_hat - phi|_2 / |phi|_2 on the grid over A (mean over models if per_robot)",
    "nrmse_hi": f"nrmse restricted to cells where phi >= {SUPPORT:g} max phi",
    "oracle": "nrmse of the best L2 fit of phi in the RBF span (no controller beats it)",
    "erg_target": "ergodic metric vs the controller's target mu",
    "erg_true": "ergodic metric vs the true normalised phi",
    "efficiency": f"fraction of all samples so far taken where phi >= {HIGH:g} max phi",
    "tracking_rms": "RMS of |u - v| over the last sample interval, m/s",
}


def nrmse(estimate: np.ndarray, truth: np.ndarray, mask: np.ndarray | None = None) -> np.ndarray:
    """|estimate - truth|_2 / |truth|_2 over the grid (or over `mask`); (..., G, G) -> (...).

    The primary metric; the authors' code prints its square, which is never mixed in here.
    """
    err = (estimate - truth) ** 2
    ref = truth**2
    if mask is not None:
        err, ref = err * mask, ref * mask
    return np.sqrt(err.sum(axis=(-2, -1)) / ref.sum(axis=(-2, -1)))


LAG_WINDOW = 5.0  # s: fit horizon of the lag, well above the slowest servo of a study


def lag_time(positions: np.ndarray, velocities: np.ndarray, commands: np.ndarray, dt: float,
             window: float = LAG_WINDOW) -> float:
    """Effective lag theta (s) of the actual path behind the commanded one.

    L(t) = int_{t-W}^t (u - v) dtau = x(t - W) + int_{t-W}^t u dtau - x(t) is the position deficit
    built over the last W seconds. A first-order servo u - v = tau v_dot gives exactly
    L = tau (v(t) - v(t - W)); a delay d adds about d (u(t) - u(t - W)). theta is the
    least-squares fit of L against the change of actual velocity over the run (robots at rest,
    u = 0, before t = 0): tau for a servo, tau + d for a held command through a delay, so the
    position lag of a robot at speed |u| is |u| theta. Contacts and saturation, which push the
    robot off the commanded path, show in the distance from the ideal path instead.
    Shapes: positions, velocities (n + 1, N, 2) at the ticks; commands (n, N, 2) held per tick.
    """
    w = max(1, round(window / dt))
    N = positions.shape[1]
    x = np.concatenate([np.repeat(positions[:1], w, axis=0), positions])
    v = np.concatenate([np.zeros((w, N, 2)), velocities])
    u = np.concatenate([np.zeros((w, N, 2)), commands])
    c = np.concatenate([np.zeros((1, N, 2)), np.cumsum(u * dt, axis=0)])  # int u up to tick
    deficit = x[:-w] + (c[w:] - c[:-w]) - x[w:]  # at ticks 0 .. n (padded index w .. n + w)
    dv = v[w:] - v[:-w]
    den = np.sum(dv * dv)
    return float(np.sum(deficit * dv) / den) if den > 0 else 0.0


def tracking(positions: np.ndarray, velocities: np.ndarray, commands: np.ndarray, dt: float,
             u_max: float, totals: Totals) -> dict[str, float]:
    """Low-level tracking and effort over the whole run (arrays as in `lag_time`).

    - tracking_rms: sqrt(int sum_i |u_i - v_i|^2 dt / (N T)) at the physics rate, m/s, and its
      ratio to u_max;
    - lag_time: the effective lag theta of `lag_time`, s; position_lag = u_max theta, m;
    - ideal_dev_rms / _max: distance from the path an ideal integrator would fly with the same
      commands over the whole run, x0 + int u dt, m;
    - saturation: fraction of robot-axis time at the force limit (a unicycle's: wheel-time at
      its torque or speed limit; a quadrotor's: robot-time with thrust, a moment or the tilt
      at its limit); contact: fraction of time with
      a robot-robot contact; contacts_per_min: contact onsets per minute; wall_contact:
      fraction of time with a robot-wall contact; wall_depth: the deepest a robot went into a
      wall's contact margin over all physics steps, m (margin - distance; below the margin
      its hull never reached the wall itself);
      path_length and effort (int |u|^2 dt) per robot.
    """
    x = positions
    N, T = x.shape[1], len(commands) * dt
    ideal = x[0] + np.concatenate([np.zeros((1, N, 2)), np.cumsum(commands * dt, axis=0)])
    dev = np.linalg.norm(x - ideal, axis=-1)
    rms = float(np.sqrt(totals.err_sq / (N * T)))
    lag = lag_time(x, velocities, commands, dt)
    return {
        "tracking_rms": rms,
        "tracking_ratio": rms / u_max,
        "lag_time": lag,
        "position_lag": u_max * lag,
        "ideal_dev_rms": float(np.sqrt(np.mean(dev**2))),
        "ideal_dev_max": float(dev.max()),
        "saturation": float(totals.saturated_time / (totals.channels * N * T)),
        "contact": float(totals.contact_time / T),
        "contacts_per_min": float(totals.contact_onsets / (T / 60.0)),
        "wall_contact": float(totals.wall_contact_time / T),
        "wall_depth": float(totals.wall_depth),
        "path_length": float(np.linalg.norm(np.diff(x, axis=0), axis=-1).sum() / N),
        "effort": float((commands**2).sum() * dt / N),
    }


def beyond(x: np.ndarray, size: tuple[float, float]) -> np.ndarray:
    """How far each position (..., 2) is beyond the edge of A = [0, Lx] x [0, Ly] [m]: the
    largest of its coordinates' overshoots, negative inside (minus the distance to the edge)."""
    Lx, Ly = size
    return np.max(np.stack([-x[..., 0], x[..., 0] - Lx, -x[..., 1], x[..., 1] - Ly]), axis=0)


def turning(poses: np.ndarray, dt: float, u_max: float) -> dict[str, float]:
    """A unicycle team's headings over the run, poses (n + 1, N, 3) [x, y, theta] of the axle
    centres at the ticks: turn_rms, the RMS turn rate [rad/s]; reverse_time, the share of
    robot-time driving backward (the centre moving against its heading at above STUCK
    u_max)."""
    th = poses[..., 2]
    rate = wrap(np.diff(th, axis=0)) / dt
    step = np.diff(poses[..., :2], axis=0) / dt
    along = step[..., 0] * np.cos(th[:-1]) + step[..., 1] * np.sin(th[:-1])
    return {"turn_rms": float(np.sqrt(np.mean(rate**2))),
            "reverse_time": float(np.mean(along < -STUCK * u_max))}


def flight(poses: np.ndarray, altitude: float) -> dict[str, float]:
    """A quadrotor team's attitude and height, poses (n + 1, N, 7) [x, y, z, quaternion]:
    tilt_rms and tilt_max [deg] (the body's z axis from the vertical), altitude_rms and
    altitude_max [m] (|z - altitude|)."""
    tilt = np.degrees(tilt_of(poses[..., 3:]))
    dz = np.abs(poses[..., 2] - altitude)
    return {"tilt_rms": float(np.sqrt(np.mean(tilt**2))), "tilt_max": float(tilt.max()),
            "altitude_rms": float(np.sqrt(np.mean(dz**2))), "altitude_max": float(dz.max())}


REACH = 1.0  # m: a cell is covered once a robot's path came this close to its centre
STUCK = 0.1  # a robot is stuck below this fraction of u_max
BLOCKS = 4  # the free space's partition for block_tv: BLOCKS x BLOCKS blocks of A


def blocks(grid: Grid) -> np.ndarray:
    """Each cell's block of the BLOCKS x BLOCKS partition of A, (G, G) ints."""
    b = np.minimum((np.arange(grid.G) * BLOCKS) // grid.G, BLOCKS - 1)
    return b[:, None] * BLOCKS + b[None, :]


def spread(positions: np.ndarray, velocities: np.ndarray, u_max: float, grid: Grid,
           free: np.ndarray, mass: np.ndarray) -> dict[str, float]:
    """How the team spread over the free space `free` (G, G) during a run (positions and
    velocities (n + 1, N, 2) at the control ticks):

    - coverage_1m: share of free cells whose centre some robot's path came within REACH of;
    - stuck_time: share of robot-time spent below STUCK u_max;
    - block_tv: total variation 0.5 sum_b |time share in b - target mass in b| over the
      BLOCKS x BLOCKS blocks of A (their free parts), `mass` (BLOCKS^2,) the target's mass
      per block averaged over the run.
    """
    from scipy.spatial import cKDTree

    X, Y = np.meshgrid(grid.xs, grid.ys, indexing="ij")
    centres = np.stack([X[free], Y[free]], axis=1)
    x = positions.reshape(-1, 2)
    near, _ = cKDTree(x).query(centres, distance_upper_bound=REACH * (1 + 1e-9))  # <= REACH
    covered = float(np.mean(np.isfinite(near))) if len(centres) else 0.0
    speed = np.linalg.norm(velocities[1:], axis=-1)
    cells = grid.cells(x)
    share = np.bincount(blocks(grid)[cells[:, 0], cells[:, 1]], minlength=BLOCKS**2) / len(x)
    return {"coverage_1m": covered, "stuck_time": float(np.mean(speed < STUCK * u_max)),
            "block_tv": float(0.5 * np.abs(share - mass).sum())}
