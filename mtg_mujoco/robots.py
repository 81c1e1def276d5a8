"""Robot dynamics backends with one interface: MuJoCo velocity servos, or the ideal x_dot = u.

`step(u)` holds the commands u (N, 2) for one control period (zero-order hold) and advances the
team; `positions` and `velocities` are what the robots really did, which is all the controller
sees. Both backends accumulate the same tracking statistics, so results compare one to one.
"""

from __future__ import annotations

from typing import Protocol

import mujoco
import numpy as np

from . import scene
from .scenario import Scenario


class Team(Protocol):
    n: int
    positions: np.ndarray  # (N, 2)
    velocities: np.ndarray  # (N, 2)
    err_sq: float  # int sum_i |u_i - v_i|^2 dt since reset
    saturated_time: float  # robot-axis-seconds spent at the force limit
    contact_time: float  # seconds with at least one robot-robot contact

    def reset(self, x0: np.ndarray) -> None: ...
    def step(self, u: np.ndarray) -> None: ...
    def warnings(self) -> list[str]: ...


class IdealTeam:
    """x_dot = u integrated exactly over the hold: the paper's integrator assumption."""

    def __init__(self, s: Scenario):
        self.n, self.dt = s.team.n_robots, s.rates.control_dt

    def reset(self, x0: np.ndarray) -> None:
        self.positions = np.array(x0, dtype=float)
        self.velocities = np.zeros_like(self.positions)
        self.err_sq = self.saturated_time = self.contact_time = 0.0

    def step(self, u: np.ndarray) -> None:
        self.positions = self.positions + self.dt * u
        self.velocities = np.array(u, dtype=float)

    def warnings(self) -> list[str]:
        return []


class MujocoTeam:
    """The MJCF team: per robot two slide joints and two velocity servos (SPEC 6).

    The servo force kv (u - v) on mass m is a first-order lag with tau = m / kv; `implicitfast`
    makes the discrete step v+ = (v + a u) / (1 + a), a = h kv / m, stable for any kv.
    """

    def __init__(self, s: Scenario, model: mujoco.MjModel | None = None):
        self.n = s.team.n_robots
        self.model = model if model is not None else scene.build_model(s)
        self.data = mujoco.MjData(self.model)
        self.substeps, self.h = s.substeps, s.rates.physics_dt
        self.qadr, self.vadr, self.act = scene.robot_indices(self.model, self.n)
        self.force_limit = s.dynamics.force_limit

    def reset(self, x0: np.ndarray) -> None:
        mujoco.mj_resetData(self.model, self.data)
        self.data.qpos[self.qadr] = x0
        mujoco.mj_forward(self.model, self.data)
        self.err_sq = self.saturated_time = self.contact_time = 0.0

    @property
    def positions(self) -> np.ndarray:
        return self.data.qpos[self.qadr]

    @property
    def velocities(self) -> np.ndarray:
        return self.data.qvel[self.vadr]

    def step(self, u: np.ndarray) -> None:
        m, d, h = self.model, self.data, self.h
        d.ctrl[self.act] = u
        # The tracking statistics need every physics step, so step one at a time.
        ctrl = d.ctrl[self.act.ravel()]  # what the servo really gets (after ctrlrange)
        vadr = self.vadr.ravel()
        err = sat = con = 0
        limit = None if self.force_limit is None else self.force_limit * (1 - 1e-9)
        for _ in range(self.substeps):
            mujoco.mj_step(m, d)
            e = ctrl - d.qvel[vadr]
            err += e @ e
            if limit is not None:
                sat += np.count_nonzero(np.abs(d.actuator_force) >= limit)
            con += d.ncon > 0
        self.err_sq += err * h
        self.saturated_time += sat * h
        self.contact_time += con * h

    def warnings(self) -> list[str]:
        return [f"{mujoco.mjtWarning(i).name}: {w.number}x"
                for i, w in enumerate(self.data.warning) if w.number > 0]


def make_team(s: Scenario) -> Team:
    return MujocoTeam(s) if s.dynamics.backend == "mujoco" else IdealTeam(s)
