"""Metrics of a run (SPEC 7): model error, coverage, sampling efficiency, tracking, effort."""

from __future__ import annotations

from typing import TYPE_CHECKING

import numpy as np

if TYPE_CHECKING:
    from .robots import Team
    from .sim import Result

# Per-sample columns of metrics.csv, with what each means.
COLUMNS = {
    "nrmse": "|phi_hat - phi|_2 / |phi|_2 on the grid over A (mean over models if per_robot)",
    "nrmse_hi": "nrmse restricted to cells where phi >= 0.1 max phi",
    "oracle": "nrmse of the best L2 fit of phi in the RBF span (no controller beats it)",
    "erg_target": "ergodic metric vs the controller's target mu",
    "erg_true": "ergodic metric vs the true normalised phi",
    "efficiency": "fraction of all samples so far taken where phi >= 0.5 max phi",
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


LAG_WINDOW = 5.0  # s: horizon of the position lag, well above the slowest servo of a study


def position_lag(positions: np.ndarray, commands: np.ndarray, dt: float,
                 window: float = LAG_WINDOW) -> np.ndarray:
    """|x_ideal - x| where x_ideal flies the last `window` s of commands from x(t - window).

    (n + 1, N, 2) positions at the ticks and (n, N, 2) commands -> (n + 1 - w, N). For a held
    command u through a first-order lag tau and a delay d it settles at |u| (tau + d); unlike
    the whole-run deviation it forgets old pushes (contacts, saturation).
    """
    w = min(round(window / dt), len(commands))
    c = np.concatenate([np.zeros((1, *commands.shape[1:])), np.cumsum(commands * dt, axis=0)])
    ideal = positions[:-w or None] + (c[w:] - c[:-w or None])
    return np.linalg.norm(ideal - positions[w:], axis=-1)


def tracking(result: Result, team: Team) -> dict[str, float]:
    """Low-level tracking and effort over the whole run.

    - tracking_rms: sqrt(int sum_i |u_i - v_i|^2 dt / (N T)) at the physics rate, m/s, and its
      ratio to u_max;
    - position_lag: RMS of `position_lag` (5 s horizon), m;
    - ideal_dev_rms / _max: distance from the path an ideal integrator would fly with the same
      commands over the whole run, x0 + int u dt, m;
    - saturation: fraction of robot-axis time at the force limit; contact: fraction of time with
      a robot-robot contact; contacts_per_min: contact onsets per minute;
      path_length and effort (int |u|^2 dt) per robot.
    """
    s = result.scenario
    N, T, dt = s.team.n_robots, s.duration, s.rates.control_dt
    x = result.positions
    ideal = x[0] + np.concatenate([np.zeros((1, N, 2)), np.cumsum(result.commands * dt, axis=0)])
    dev = np.linalg.norm(x - ideal, axis=-1)
    rms = float(np.sqrt(team.err_sq / (N * T)))
    return {
        "tracking_rms": rms,
        "tracking_ratio": rms / s.team.u_max,
        "position_lag": float(np.sqrt(np.mean(position_lag(x, result.commands, dt) ** 2))),
        "ideal_dev_rms": float(np.sqrt(np.mean(dev**2))),
        "ideal_dev_max": float(dev.max()),
        "saturation": float(team.saturated_time / (2 * N * T)),
        "contact": float(team.contact_time / T),
        "contacts_per_min": float(team.contact_onsets / (T / 60.0)),
        "path_length": float(np.linalg.norm(np.diff(x, axis=0), axis=-1).sum() / N),
        "effort": float((result.commands**2).sum() * dt / N),
    }
