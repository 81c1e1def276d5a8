"""Robot dynamics backends with one interface: MuJoCo velocity servos, or the ideal x_dot = u.

`step(u)` holds the commands u (N, 2) for one control period (zero-order hold) and advances the
team; `positions` and `velocities` are what the robots really did, which is all the controller
sees. Both backends keep the same running `totals`, so results compare one to one. A backend is
built as `Backend(scenario, record_steps=...)` and registered in `mtg_mujoco.registry.BACKENDS`.
"""

from __future__ import annotations

from typing import Protocol

import numpy as np

from . import scene
from .core.domain import slide
from .core.metrics import Totals
from .domains import team_region
from .gl import mujoco as _mujoco
from .registry import BACKENDS
from .scenario import Scenario

mujoco = _mujoco()


class Team(Protocol):
    """The embodiment: N robots that hold u (N, 2) over a control period. `positions` is the
    point a method reads (the disc's centre here); a body with a heading reports `headings`
    (N,) [rad] (None: it has none), and a body with a low-level controller of its own (between
    u and its actuators) runs it inside `step`, at its own rate."""

    n: int
    positions: np.ndarray  # (N, 2)
    velocities: np.ndarray  # (N, 2)
    headings: np.ndarray | None  # (N,) [rad], or None for a body without one
    totals: Totals  # tracking error, saturation and contact totals since reset
    steps: list[np.ndarray] | None  # per-physics-step velocities (substeps, N, 2) per tick

    def reset(self, x0: np.ndarray) -> None: ...
    def step(self, u: np.ndarray) -> None: ...
    def warnings(self) -> list[str]: ...


class IdealTeam:
    """x_dot = u integrated exactly over the hold: the paper's integrator assumption."""

    headings = None

    def __init__(self, s: Scenario, record_steps: bool = False):
        self.n, self.dt, self.substeps = s.team.n_robots, s.rates.control_dt, s.substeps
        self.record = record_steps
        # walls: a move into one keeps its part along it (the robots' centres never enter)
        self.domain = team_region(s)[0] if s.walls else None

    def reset(self, x0: np.ndarray) -> None:
        self.positions = np.array(x0, dtype=float)
        self.velocities = np.zeros_like(self.positions)
        self.totals = Totals()
        self.steps = [] if self.record else None

    def step(self, u: np.ndarray) -> None:
        if self.domain is None:
            self.positions = self.positions + self.dt * u
            self.velocities = np.array(u, dtype=float)
        else:
            new = slide(self.domain, self.positions, self.dt * np.asarray(u, float))
            self.velocities = (new - self.positions) / self.dt
            self.positions = new
        if self.steps is not None:
            self.steps.append(np.repeat(self.velocities[None], self.substeps, axis=0))

    def warnings(self) -> list[str]:
        return []


class MujocoTeam:
    """The MJCF team: per robot two slide joints and two velocity servos.

    The servo force kv (u - v) on mass m is a first-order lag with tau = m / kv; `implicitfast`
    makes the discrete step v+ = (v + a u) / (1 + a), a = h kv / m, stable for any kv. The
    servos are the low-level controller (MJCF actuators); the discs have no heading.
    """

    headings = None

    def __init__(self, s: Scenario, model: mujoco.MjModel | None = None,
                 record_steps: bool = False):
        self.n = s.team.n_robots
        self.model = model if model is not None else scene.build_model(s)
        self.data = mujoco.MjData(self.model)
        self.substeps, self.h = s.substeps, s.rates.physics_dt
        self.body = scene.PointMass(self.model, self.n)
        self.qadr, self.vadr, self.act = self.body.qadr, self.body.vadr, self.body.act
        assert np.array_equal(self.vadr.ravel(), np.arange(2 * self.n)), "unexpected dof order"
        self._vel = np.empty((self.substeps, self.model.nv))
        self._ncon = np.empty(self.substeps, int)
        limit = s.dynamics.force_limit
        self._frc = None if limit is None else np.empty((self.substeps, self.model.nu))
        self._limit = None if limit is None else limit * (1 - 1e-9)
        self.record = record_steps
        walls = [i for i in range(self.model.ngeom)
                 if mujoco.mj_id2name(self.model, mujoco.mjtObj.mjOBJ_GEOM, i)
                 .startswith(scene.WALL)] if s.walls else []
        self._wall = None
        if walls:
            self._wall = np.zeros(self.model.ngeom, bool)
            self._wall[walls] = True
            self._wcon = np.zeros(self.substeps, int)

    def reset(self, x0: np.ndarray) -> None:
        mujoco.mj_resetData(self.model, self.data)
        self.body.place(self.data, np.asarray(x0, float))
        mujoco.mj_forward(self.model, self.data)
        self.totals = Totals()
        self._ncon_last = self.data.ncon
        self.steps = [] if self.record else None

    @property
    def positions(self) -> np.ndarray:
        return self.data.qpos[self.qadr]

    @property
    def velocities(self) -> np.ndarray:
        return self.data.qvel[self.vadr]

    def step(self, u: np.ndarray) -> None:
        m, d, h, tot = self.model, self.data, self.h, self.totals
        d.ctrl[self.act] = u
        ctrl = d.ctrl[self.act.ravel()]  # what the servos really get (after ctrlrange)
        qvel, frc, vel, ncon = d.qvel, d.actuator_force, self._vel, self._ncon
        # Every physics step is recorded (a cheap copy each) for the tracking statistics;
        # the robots' dofs are the first 2N, in [x, y] order (scene.robot_indices).
        for j in range(self.substeps):
            mujoco.mj_step(m, d)
            vel[j] = qvel
            ncon[j] = d.ncon
            if self._wall is not None and d.ncon:  # contacts with walls are counted apart
                g = d.contact.geom
                walls = np.count_nonzero(self._wall[g[:, 0]] | self._wall[g[:, 1]])
                ncon[j] -= walls
                self._wcon[j] = walls
            if self._frc is not None:
                self._frc[j] = frc
        v = vel[:, : 2 * self.n]
        e = v - ctrl
        tot.err_sq += float(np.einsum("ij,ij->", e, e)) * h
        if self._wall is not None:
            tot.wall_time += np.count_nonzero(self._wcon) * h
            self._wcon[:] = 0
        if self._ncon_last or ncon.any():  # most ticks touch nothing
            tot.contact_time += np.count_nonzero(ncon) * h
            rises = np.diff(ncon, prepend=self._ncon_last)
            tot.contact_onsets += int(rises[rises > 0].sum())
            self._ncon_last = ncon[-1]
        if self.steps is not None:
            self.steps.append(v.reshape(-1, self.n, 2).copy())
        if self._frc is not None:
            tot.saturated_time += np.count_nonzero(np.abs(self._frc) >= self._limit) * h

    def warnings(self) -> list[str]:
        return [f"{mujoco.mjtWarning(i).name}: {w.number}x"
                for i, w in enumerate(self.data.warning) if w.number > 0]


def make_team(s: Scenario, record_steps: bool = False) -> Team:
    """The scenario's registered backend."""
    return BACKENDS.get(s.dynamics.backend)(s, record_steps=record_steps)
