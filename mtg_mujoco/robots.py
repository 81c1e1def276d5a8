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
from .core import bodies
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
    poses: np.ndarray  # (N, P): the body's whole pose (scene.BODIES[...].pose_size columns)
    totals: Totals  # tracking error, saturation and contact totals since reset
    steps: list[np.ndarray] | None  # per-physics-step velocities (substeps, N, 2) per tick

    def reset(self, x0: np.ndarray) -> None: ...
    def step(self, u: np.ndarray) -> None: ...
    def warnings(self) -> list[str]: ...


class IdealTeam:
    """x_dot = u integrated exactly over the hold: the paper's integrator assumption (and a
    quadrotor's ideal: its horizontal position)."""

    headings = None

    def __init__(self, s: Scenario, record_steps: bool = False):
        self.n, self.dt, self.substeps = s.team.n_robots, s.rates.control_dt, s.substeps
        self.record = record_steps
        # walls: a move into one keeps its part along it (the robots' centres never enter)
        self.domain = team_region(s)[0] if s.walls else None

    @property
    def poses(self) -> np.ndarray:
        return self.positions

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


class IdealUnicycle:
    """The kinematic unicycle (x, y, theta) without wheel limits or slip. Under the
    projection map the point l ahead of the axle moves exactly with u (core.bodies'
    closed form); the heading controller holds (v, omega) for 1 / rate and moves along exact
    arcs. With walls a move of the centre into one keeps its part along it. `positions` is
    the point the method reads (dynamics.unicycle.reads)."""

    def __init__(self, s: Scenario, record_steps: bool = False):
        self.n, self.dt, self.substeps = s.team.n_robots, s.rates.control_dt, s.substeps
        self.c, self.lead = s.dynamics.unicycle, s.dynamics.lead
        self.parts = max(1, round(self.c.rate * self.dt))  # heading: updates per hold
        self.record = record_steps
        self.domain = team_region(s)[0] if s.walls else None

    def reset(self, x0: np.ndarray) -> None:
        x0 = np.asarray(x0, float)
        self.pose = np.c_[x0[:, :2], np.zeros(len(x0))]  # the axle centres, facing +x
        self.velocities = np.zeros((self.n, 2))
        self.totals = Totals()
        self.steps = [] if self.record else None

    @property
    def positions(self) -> np.ndarray:
        th = self.pose[:, 2]
        return self.pose[:, :2] + self.lead * np.c_[np.cos(th), np.sin(th)]

    @property
    def headings(self) -> np.ndarray:
        return bodies.wrap(self.pose[:, 2])

    @property
    def poses(self) -> np.ndarray:
        return np.c_[self.pose[:, :2], self.headings]

    def step(self, u: np.ndarray) -> None:
        c, before = self.c, self.positions
        u = np.asarray(u, float)
        if c.control == "projection":
            new = bodies.projected_step(self.pose, u, c.projection, self.dt)
        else:
            new, h = self.pose, self.dt / self.parts
            for _ in range(self.parts):
                v, omega = bodies.heading(new[:, 2], u, c.turn_gain)
                new = bodies.arc(new, v, omega, h)
        if self.domain is not None:
            moved = slide(self.domain, self.pose[:, :2], new[:, :2] - self.pose[:, :2])
            new = np.c_[moved, new[:, 2]]
        self.pose = new
        self.velocities = (self.positions - before) / self.dt
        if self.steps is not None:
            self.steps.append(np.repeat(self.velocities[None], self.substeps, axis=0))

    def warnings(self) -> list[str]:
        return []


def ideal(s: Scenario, record_steps: bool = False):
    """The ideal backend of the scenario's body: the kinematic unicycle, or x_dot = u."""
    cls = IdealUnicycle if s.dynamics.robot == "unicycle" else IdealTeam
    return cls(s, record_steps=record_steps)


class MujocoTeam:
    """The MJCF team of the scenario's body (scene.BODIES).

    The point mass: per robot two slide joints and two velocity servos; the servo force
    kv (u - v) on mass m is a first-order lag with tau = m / kv, and `implicitfast` makes the
    discrete step v+ = (v + a u) / (1 + a), a = h kv / m, stable for any kv. A unicycle or a
    quadrotor runs its own controller (between u and its actuators) every `body.every`
    physics steps within the hold. `positions` and `velocities` are those of the point the
    method reads; the tracking error is that point's velocity against u, at every step.
    """

    def __init__(self, s: Scenario, model: mujoco.MjModel | None = None,
                 record_steps: bool = False):
        self.n = s.team.n_robots
        self.model = model if model is not None else scene.build_model(s)
        self.data = mujoco.MjData(self.model)
        self.substeps, self.h = s.substeps, s.rates.physics_dt
        self.body = scene.body(s, self.model)
        self.qadr, self.vadr, self.act = self.body.qadr, self.body.vadr, self.body.act
        self.point = s.dynamics.robot == "point"
        if self.point:
            assert np.array_equal(self.body.vadr.ravel(), np.arange(2 * self.n)), \
                "unexpected dof order"
        self._vel = np.empty((self.substeps, self.model.nv))
        self._pos = None if self.point else np.empty((self.substeps, self.model.nq))
        self._ncon = np.empty(self.substeps, int)
        limit = s.dynamics.force_limit if self.point else None
        self._frc = None if limit is None else np.empty((self.substeps, self.model.nu))
        self._limit = None if limit is None else limit * (1 - 1e-9)
        if not self.point:  # per step: the body's limits at its last update, forces, contacts
            self._flags = np.zeros((self.substeps, self.n, self.body.channels), bool)
            self._force = np.empty((self.substeps, self.model.nu))
            self._touch = np.empty((self.substeps, 2 * self.n))
        self.record = record_steps
        walls = [i for i in range(self.model.ngeom)
                 if (mujoco.mj_id2name(self.model, mujoco.mjtObj.mjOBJ_GEOM, i) or "")
                 .startswith(scene.WALL)] if s.walls else []
        self._wall = None
        if walls:
            self._wall = np.zeros(self.model.ngeom, bool)
            self._wall[walls] = True
            self.margin = scene.contact_margin(s)
            self._wcon = np.zeros(self.substeps, int)

    def reset(self, x0: np.ndarray) -> None:
        mujoco.mj_resetData(self.model, self.data)
        self.body.place(self.data, np.asarray(x0, float))
        mujoco.mj_forward(self.model, self.data)
        self.totals = Totals(channels=self.body.channels)
        self.body.reset()
        self._ncon_last = self.data.ncon if self.point else 0
        self.steps = [] if self.record else None

    @property
    def positions(self) -> np.ndarray:
        return self.body.positions(self.data)

    @property
    def velocities(self) -> np.ndarray:
        return self.body.velocities(self.data)

    @property
    def headings(self) -> np.ndarray | None:
        return self.body.headings(self.data)

    @property
    def poses(self) -> np.ndarray:
        return self.body.poses(self.data)

    def step(self, u: np.ndarray) -> None:
        if not self.point:
            self._step_body(u)
            return
        m, d, h, tot, body = self.model, self.data, self.h, self.totals, self.body
        body.command(d, u)
        ctrl = d.ctrl[body.act.ravel()]  # what the servos really get (after ctrlrange)
        qvel, frc, vel, ncon = d.qvel, d.actuator_force, self._vel, self._ncon
        # Every physics step is recorded (a cheap copy each) for the tracking statistics.
        for j in range(self.substeps):
            mujoco.mj_step(m, d)
            vel[j] = qvel
            ncon[j] = d.ncon
            if self._wall is not None and d.ncon:  # contacts with walls are counted apart
                walls = self._on_walls(d)
                ncon[j] -= walls
                self._wcon[j] = walls
            if self._frc is not None:
                self._frc[j] = frc
        v = vel[:, : 2 * self.n]  # the robots' dofs are the first 2N, in [x, y] order
        if self._wall is not None:
            tot.wall_time += np.count_nonzero(self._wcon) * h
            self._wcon[:] = 0
        self._totals(v, ctrl, ncon)
        if self._frc is not None:
            tot.saturated_time += np.count_nonzero(np.abs(self._frc) >= self._limit) * h

    def _step_body(self, u: np.ndarray) -> None:
        """A body with its own controller (run every `body.every` steps of the hold); its
        hull's contacts come from contact sensors (a body on the floor always touches it)."""
        m, d, body, every = self.model, self.data, self.body, self.body.every
        qvel, qpos, frc, sens = d.qvel, d.qpos, d.actuator_force, d.sensordata
        vel, pos, force, touch, flags = self._vel, self._pos, self._force, self._touch, \
            self._flags
        for j in range(self.substeps):
            if j % every == 0:
                body.command(d, u)
            mujoco.mj_step(m, d)
            vel[j], pos[j], force[j], touch[j], flags[j] = qvel, qpos, frc, sens, body.flags
            if self._wall is not None and d.ncon:  # a quadrotor in flight has none
                self._on_walls(d)
        walls = touch[:, 1::2].sum(axis=1)
        pairs = (touch[:, 0::2].sum(axis=1) - walls) / 2  # each robot-robot contact twice
        if self._wall is not None:
            self.totals.wall_time += np.count_nonzero(walls) * self.h
        v = body.read_velocities(pos[:, body.qadr], vel[:, body.vadr]).reshape(
            self.substeps, -1)
        self._totals(v, np.asarray(u, float).ravel(), pairs.astype(int))
        self.totals.saturated_time += np.count_nonzero(body.limits(force, flags)) * self.h

    def _on_walls(self, d) -> int:
        """The robot-wall contacts of this step; the deepest into a wall's margin is kept."""
        g = d.contact.geom
        on = self._wall[g[:, 0]] | self._wall[g[:, 1]]
        walls = int(np.count_nonzero(on))
        if walls:
            depth = self.margin - float(d.contact.dist[on].min())
            self.totals.wall_depth = max(self.totals.wall_depth, depth)
        return walls

    def _totals(self, v: np.ndarray, ctrl: np.ndarray, ncon: np.ndarray) -> None:
        """Tracking error of v (steps, 2N) against ctrl (2N,), and robot-robot contacts."""
        tot, h = self.totals, self.h
        e = v - ctrl
        tot.err_sq += float(np.einsum("ij,ij->", e, e)) * h
        if self._ncon_last or ncon.any():  # most ticks touch nothing
            tot.contact_time += np.count_nonzero(ncon) * h
            rises = np.diff(ncon, prepend=self._ncon_last)
            tot.contact_onsets += int(rises[rises > 0].sum())
            self._ncon_last = ncon[-1]
        if self.steps is not None:
            self.steps.append(v.reshape(-1, self.n, 2).copy())

    def warnings(self) -> list[str]:
        return [f"{mujoco.mjtWarning(i).name}: {w.number}x"
                for i, w in enumerate(self.data.warning) if w.number > 0]


def make_team(s: Scenario, record_steps: bool = False) -> Team:
    """The scenario's registered backend."""
    return BACKENDS.get(s.dynamics.backend)(s, record_steps=record_steps)
