"""What one method did in a run, as arrays: `Result`. Plain data (numpy and the scenario's
schema), so that a stored run is read back without MuJoCo or any plug-in's code."""

from __future__ import annotations

from dataclasses import dataclass, field

import numpy as np

from .core import metrics
from .schema import Scenario


@dataclass
class Result:
    """What one method did: arrays at the control ticks and at the sample instants."""

    method: str
    scenario: Scenario
    t: np.ndarray  # (n + 1,) control tick times
    positions: np.ndarray  # (n + 1, N, 2) actual positions at the ticks
    velocities: np.ndarray  # (n + 1, N, 2) actual velocities at the ticks
    commands: np.ndarray  # (n, N, 2) u held over [t_j, t_j+1)
    t_s: np.ndarray  # (n_s,) sample instants
    samples: np.ndarray  # (n_s, N, 2) where each robot measured
    values: np.ndarray  # (n_s, N) what it measured
    a_hat: np.ndarray  # (n_s, M, m) model parameters in use at each sample instant
    metrics: dict[str, np.ndarray]  # each (n_s,), see metrics.COLUMNS
    tracking: dict[str, float] = field(default_factory=dict)
    warnings: list[str] = field(default_factory=list)
    wall_time: float = 0.0
    step_velocities: np.ndarray | None = None  # (n * substeps, N, 2) if asked for
    headings: np.ndarray | None = None  # (n + 1, N) [rad] at the ticks, for bodies with one
    poses: np.ndarray | None = None  # (n + 1, N, P) the bodies' whole poses, for P > 2
    crashed: np.ndarray | None = None  # (N,) [s] when each robot crashed (inf: never), if any did
    search: list[str] = field(default_factory=list)  # folders its plug-ins' modules were in

    def summary(self) -> dict:
        """Final values, means over the metrics.WINDOW of T and the tracking statistics."""
        w = metrics.window(self.t_s, self.scenario.duration)
        out: dict = {"final": {}, "window_mean": {}}
        for key, v in self.metrics.items():
            out["final"][key] = float(v[-1])
            out["window_mean"][key] = float(np.nanmean(v[w])) if w.any() else None
        out["tracking"] = dict(self.tracking)
        out["warnings"] = list(self.warnings)
        out["wall_time_s"] = self.wall_time
        return out
