"""Robot backends with one interface: the body's MJCF team on MuJoCo, or its ideal twin.

`step(u)` holds the commands u (N, 2) for one control period (zero-order hold) and advances the
team; `positions` and `velocities` are what the robots really did (of the point a method reads),
which is all the controller sees. Every backend keeps the same running `totals`, so results
compare one to one. A backend is built as `Backend(problem, record_steps=...)` from the
Problem's body (mtg_mujoco/bodies/) and registered in `mtg_mujoco.registry.BACKENDS`.
"""

from __future__ import annotations

from typing import Protocol

import numpy as np

from . import scene
from .core.metrics import Totals
from .gl import mujoco as _mujoco
from .problem import Problem

mujoco = _mujoco()
# MuJoCo's warnings of a state it cannot integrate (it resets the state and goes on)
UNSTABLE = (mujoco.mjtWarning.mjWARN_BADQACC, mujoco.mjtWarning.mjWARN_BADQVEL,
            mujoco.mjtWarning.mjWARN_BADQPOS)


class UnstableError(RuntimeError):
    """A simulation that went unstable: the run stops, naming the body and the likely keys."""


class Team(Protocol):
    """The embodiment: N robots that hold u (N, 2) over a control period. `positions` is the
    point a method reads; a body with a heading reports `headings` (N,) [rad] (None: it has
    none), and a body with a low-level controller of its own (between u and its actuators)
    runs it inside `step`, at its own rate."""

    n: int
    positions: np.ndarray  # (N, 2)
    velocities: np.ndarray  # (N, 2)
    headings: np.ndarray | None  # (N,) [rad], or None for a body without one
    poses: np.ndarray  # (N, P): the body's whole pose (its `pose` columns)
    totals: Totals  # tracking error, saturation and contact totals since reset
    steps: list[np.ndarray] | None  # per-physics-step velocities (substeps, N, 2) per tick

    def reset(self, x0: np.ndarray) -> None: ...
    def step(self, u: np.ndarray) -> None: ...
    def warnings(self) -> list[str]: ...


def IdealTeam(p: Problem, record_steps: bool = False) -> Team:  # noqa: N802 - a backend
    """The ideal backend: the body's ideal twin (x_dot = u for the point mass and the
    quadrotor, the kinematic unicycle for the unicycle)."""
    return p.body.ideal(record_steps)


class MujocoTeam:
    """The MJCF team of the problem's body (scene.build_model).

    A body without a controller of its own (the point mass: its `driver.every` is 0) gets u at
    its actuators once per hold; one with a controller (a unicycle, a quadrotor) runs it every
    `driver.every` physics steps within the hold. `positions` and `velocities` are those of the
    point the method reads; the tracking error is that point's velocity against u, at every
    step. Robot-robot and robot-wall contacts come from MuJoCo's contacts, or, for a body on
    the ground (`body.gravity`: it always touches it), from its hull's contact sensors.
    """

    def __init__(self, p: Problem, model: mujoco.MjModel | None = None,
                 record_steps: bool = False):
        self.n = p.n_robots
        self.body, self.dt = p.body, p.dt
        self.model = model if model is not None else scene.build_model(p)
        self.data = mujoco.MjData(self.model)
        self.substeps, self.h = round(p.dt / p.h), p.h
        self.driver = p.body.driver(self.model)
        self.qadr, self.vadr, self.act = self.driver.qadr, self.driver.vadr, self.driver.act
        self.direct = self.driver.every == 0  # u goes to the actuators as it is
        self.sensors = p.body.gravity  # contacts from the hull's sensors
        d = self.driver
        if self.direct:
            self._dofs = np.array_equal(d.vadr.ravel(), np.arange(2 * self.n))
        self._vel = np.empty((self.substeps, self.model.nv))
        self._pos = None if self.direct else np.empty((self.substeps, self.model.nq))
        self._ncon = np.empty(self.substeps, int)
        limit = getattr(d, "limit", None) if self.direct else None
        self._frc = None if limit is None else np.empty((self.substeps, self.model.nu))
        self._limit = None if limit is None else limit * (1 - 1e-9)
        if not self.direct:  # per step: the body's limits at its last update, forces, contacts
            self._flags = np.zeros((self.substeps, self.n, d.channels), bool)
            self._force = np.empty((self.substeps, self.model.nu))
            self._touch = np.empty((self.substeps, 2 * self.n)) if self.sensors else None
        self.record = record_steps
        walls = [i for i in range(self.model.ngeom)
                 if (mujoco.mj_id2name(self.model, mujoco.mjtObj.mjOBJ_GEOM, i) or "")
                 .startswith(scene.WALL)] if scene.rimmed(p) else []
        self._wall = None
        if walls:
            self._wall = np.zeros(self.model.ngeom, bool)
            self._wall[walls] = True
            self.margin = scene.contact_margin(p.u_max, p.radius)
            self._wcon = np.zeros(self.substeps, int)

    def reset(self, x0: np.ndarray) -> None:
        mujoco.mj_resetData(self.model, self.data)
        self.driver.place(self.data, np.asarray(x0, float))
        mujoco.mj_forward(self.model, self.data)
        self.totals = Totals(channels=self.driver.channels)
        self.driver.reset()
        self._ncon_last = 0 if self.sensors else self.data.ncon
        self.steps = [] if self.record else None
        self.ticks = 0

    @property
    def positions(self) -> np.ndarray:
        return self.driver.positions(self.data)

    @property
    def velocities(self) -> np.ndarray:
        return self.driver.velocities(self.data)

    @property
    def headings(self) -> np.ndarray | None:
        return self.driver.headings(self.data)

    @property
    def poses(self) -> np.ndarray:
        return self.driver.poses(self.data)

    def step(self, u: np.ndarray) -> None:
        if self.direct:
            self._step_direct(u)
        else:
            self._step_controlled(u)
        self.ticks += 1
        self._stable()

    def _stable(self) -> None:
        """Raise UnstableError if MuJoCo met a state it cannot integrate during the hold, or
        the body's controller lost its robots."""
        w = self.data.warning
        bad = next((k for k in UNSTABLE if w[k].number), None)
        why = f"MuJoCo's {mujoco.mjtWarning(bad).name}" if bad is not None else \
            self.driver.unstable(self.data)
        if why:
            raise UnstableError(f"the {type(self.body).__name__.lower()} simulation went "
                                f"unstable by t = {self.ticks * self.dt:g} s ({why}); look at "
                                f"{self.body.unstable_keys}")

    def _step_direct(self, u: np.ndarray) -> None:
        m, d, h, tot, driver = self.model, self.data, self.h, self.totals, self.driver
        driver.command(d, u)
        ctrl = d.ctrl[driver.act.ravel()]  # what the servos really get (after ctrlrange)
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
        # the robots' dofs, in [x, y] order (the first 2N for the point mass)
        v = vel[:, : 2 * self.n] if self._dofs else vel[:, driver.vadr.ravel()]
        if self._wall is not None:
            tot.wall_contact_time += np.count_nonzero(self._wcon) * h
            self._wcon[:] = 0
        self._totals(v, ctrl, ncon)
        if self._frc is not None:
            tot.saturated_time += np.count_nonzero(np.abs(self._frc) >= self._limit) * h

    def _step_controlled(self, u: np.ndarray) -> None:
        """A body with its own controller (run every `driver.every` steps of the hold); its
        hull's contacts from its contact sensors, or from MuJoCo's contacts for a body off the
        ground."""
        m, d, driver, every = self.model, self.data, self.driver, self.driver.every
        qvel, qpos, frc, sens = d.qvel, d.qpos, d.actuator_force, d.sensordata
        vel, pos, force, touch, flags = self._vel, self._pos, self._force, self._touch, \
            self._flags
        ncon = self._ncon
        for j in range(self.substeps):
            if j % every == 0:
                driver.command(d, u)
            mujoco.mj_step(m, d)
            vel[j], pos[j], force[j], flags[j] = qvel, qpos, frc, driver.flags
            if self.sensors:
                touch[j] = sens
                if self._wall is not None and d.ncon and touch[j, 1::2].any():
                    self._on_walls(d)  # the hull on a wall: how deep
                continue
            ncon[j] = d.ncon
            if self._wall is not None and d.ncon:  # contacts with walls are counted apart
                walls = self._on_walls(d)
                ncon[j] -= walls
                self._wcon[j] = walls
        if self.sensors:
            walls = touch[:, 1::2].sum(axis=1)
            pairs = ((touch[:, 0::2].sum(axis=1) - walls) / 2).astype(int)  # each one twice
        else:
            pairs = ncon
            if self._wall is not None:
                walls = self._wcon.copy()
                self._wcon[:] = 0
        if self._wall is not None:
            self.totals.wall_contact_time += np.count_nonzero(walls) * self.h
        v = driver.read_velocities(pos[:, driver.qadr], vel[:, driver.vadr]).reshape(
            self.substeps, -1)
        self._totals(v, np.asarray(u, float).ravel(), pairs)
        self.totals.saturated_time += np.count_nonzero(driver.limits(force, flags)) * self.h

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

    @property
    def crashes(self) -> list:
        """The robots that crashed since reset (bodies.base.Crash), in order."""
        return list(self.driver.crashes)

    @property
    def sensing(self) -> np.ndarray | None:
        """Which robots sense (N,) bools: not those that crashed; None while every one does."""
        down = getattr(self.driver, "down", None)
        return None if down is None or not down.any() else ~down

    def warnings(self) -> list[str]:
        return [f"{mujoco.mjtWarning(i).name}: {w.number}x"
                for i, w in enumerate(self.data.warning) if w.number > 0] + \
            [f"dynamics.robot: {c}" for c in self.driver.crashes]


class MujocoWorlds:
    """B MJCF teams of a body without a controller of its own (the point mass), each control
    period stepped in C by `mujoco.rollout` on a pool of threads: no Python per physics step.

    Each world is its own MujocoTeam's bit for bit. The rollout starts each world from its
    full physics state and its warm start; the model is the team's with sensors added that
    change nothing in the dynamics and give, at each step, what MujocoTeam reads from MjData:
    each robot's linear acceleration (the slide joints' qacc, which MuJoCo keeps as the next
    step's warm start), the contacts (all, and those with the world body: the walls, the
    nearest of them) and the servos' forces. A hold in which MuJoCo met a state it cannot
    integrate (BADQPOS, BADQVEL, BADQACC: it resets the state) stops the run, naming the world.
    """

    @staticmethod
    def fits(team: MujocoTeam) -> bool:
        """Can the team's worlds be rolled out exactly? A body without a controller of its own
        whose only joints are its robots' slides (their qacc is what sensors read exactly),
        each robot the body `r{i}_robot`."""
        m = team.model
        return team.direct and m.nv == 2 * team.n and all(
            mujoco.mj_name2id(m, mujoco.mjtObj.mjOBJ_BODY, f"r{i}_robot") >= 0
            for i in range(team.n))

    def __init__(self, p: Problem, B: int, threads: int):
        from mujoco import rollout

        spec = scene.build_spec(p)
        self.n, self.B = p.n_robots, B
        for i in range(self.n):
            spec.add_sensor(name=f"r{i}_acc", type=mujoco.mjtSensor.mjSENS_FRAMELINACC,
                            objtype=mujoco.mjtObj.mjOBJ_BODY, objname=f"r{i}_robot")
        found = spec.add_sensor(name="contacts", type=mujoco.mjtSensor.mjSENS_CONTACT)
        found.intprm[:3] = [1, 0, 1]  # "found": the number of contacts, of any geoms
        walls = spec.add_sensor(name="walls", type=mujoco.mjtSensor.mjSENS_CONTACT,
                                reftype=mujoco.mjtObj.mjOBJ_BODY, refname="world")
        walls.intprm[:3] = [1 | 1 << 3, 1, 1]  # found and dist, the nearest (mindist)
        for k, a in enumerate(spec.actuators):  # the servos' forces, in actuator order
            spec.add_sensor(name=f"force{k}", type=mujoco.mjtSensor.mjSENS_ACTUATORFRC,
                            objtype=mujoco.mjtObj.mjOBJ_ACTUATOR, objname=a.name)
        self.model = spec.compile()
        self.teams = [MujocoTeam(p, self.model) for _ in range(B)]
        t0 = self.teams[0]
        if not self.fits(t0):
            raise ValueError("MujocoWorlds: a body with a controller of its own, or other "
                             "joints than the robots' slides, steps in a MujocoTeam per world")
        m = self.model
        for f in ("r0_acc", "contacts", "walls"):
            setattr(self, f"_{f[:3]}", m.sensor_adr[mujoco.mj_name2id(
                m, mujoco.mjtObj.mjOBJ_SENSOR, f)])
        for i in range(self.n):  # the robots' accelerations in dof order
            assert m.sensor_adr[mujoco.mj_name2id(m, mujoco.mjtObj.mjOBJ_SENSOR,
                                                  f"r{i}_acc")] == self._r0_ + 3 * i
        self._acc = (self._r0_ + 3 * np.arange(self.n)[:, None] + np.arange(2)).ravel()
        first = m.sensor_adr[mujoco.mj_name2id(m, mujoco.mjtObj.mjOBJ_SENSOR, "force0")]
        self._frc = first + np.arange(m.nu)
        self.spec = mujoco.mjtState.mjSTATE_FULLPHYSICS
        size = lambda s: mujoco.mj_stateSize(m, s)  # noqa: E731
        self.nstate = size(self.spec)
        self._qpos = size(mujoco.mjtState.mjSTATE_TIME)
        self._qvel = self._qpos + m.nq
        self.state = np.zeros((B, self.nstate))
        self.warm = np.zeros((B, m.nv))
        self.threads, self._rollout = threads, rollout
        self.pool = self._pool()
        self.datas = [mujoco.MjData(m) for _ in range(max(threads, 1))]
        self.substeps, self.h, self.dt = t0.substeps, t0.h, t0.dt
        self.ctrl = np.zeros((B, m.nu))
        # the robots' coordinates in the state, in [x, y] order
        self._x = self._qpos + t0.driver.qadr
        self._dofs = self._qvel + t0.driver.vadr

    def reset(self, b: int, x0: np.ndarray) -> None:
        team = self.teams[b]
        team.reset(x0)
        mujoco.mj_getState(self.model, team.data, self.state[b], self.spec)
        self.warm[b] = team.data.qacc_warmstart

    def positions(self, idx) -> np.ndarray:
        return self.state[idx][..., self._x]

    def velocities(self, idx) -> np.ndarray:
        return self.state[idx][..., self._dofs]

    def step(self, live: np.ndarray, u: np.ndarray) -> None:
        """The worlds `live` hold u (L, N, 2) over one control period."""
        act = self.teams[0].driver.act.ravel()
        ctrl = self.ctrl[live]
        ctrl[:, act] = u.reshape(len(live), -1)
        start = self.state[live, 0]  # the worlds' times before the hold
        if self.pool is None:  # closed, and stepped again
            self.pool = self._pool()
        states, sensed = self.pool.rollout(
            self.model, self.datas, self.state[live], ctrl[:, None, :].repeat(self.substeps, 1),
            nstep=self.substeps, initial_warmstart=self.warm[live])
        # MuJoCo resets a state it cannot integrate (its time to 0) and a rollout stops there
        # (the steps after it repeat it): a hold whose time did not advance at every step met
        # one. Checked before any world's state or totals change, so that the batch stands
        # where it stood, and the worlds reset anew can go on.
        t = np.concatenate([start[:, None], states[:, :, 0]], axis=1)
        bad = ~(np.diff(t, axis=1) > 0).all(axis=1)
        if bad.any():
            b = live[int(np.argmax(bad))]
            team = self.teams[b]
            raise UnstableError(f"the {type(team.body).__name__.lower()} simulation went "
                                f"unstable in world {b} by t = {(team.ticks + 1) * self.dt:g} s "
                                f"(MuJoCo met a state it cannot integrate and reset it); look "
                                f"at {team.body.unstable_keys}; no world moved (reset it to go on)")
        self.state[live] = states[:, -1]
        self.warm[live] = sensed[:, -1, self._acc]
        for i, b in enumerate(live):
            self._account(b, states[i], sensed[i], ctrl[i, act])

    def _pool(self):
        """A rollout's pool of threads (none with one thread: it runs on the caller's)."""
        return self._rollout.Rollout(nthread=self.threads if self.threads > 1 else 0)

    def close(self) -> None:
        """Stop the rollout's threads."""
        if self.pool is not None:
            self.pool.close()
            self.pool = None

    def _account(self, b: int, states: np.ndarray, sensed: np.ndarray,
                 ctrl: np.ndarray) -> None:
        """World b's totals over the hold, as its MujocoTeam keeps them."""
        team, h = self.teams[b], self.h
        ncon = sensed[:, self._con].astype(int)
        if team._wall is not None:
            walls = sensed[:, self._wal].astype(int)
            ncon = ncon - walls
            on = walls > 0
            team.totals.wall_contact_time += np.count_nonzero(walls) * h
            if on.any():
                depth = team.margin - float(sensed[on, self._wal + 1].min())
                team.totals.wall_depth = max(team.totals.wall_depth, depth)
        # C order, as MujocoTeam's own copy: einsum's order of summation follows the layout
        team._totals(np.ascontiguousarray(states[:, self._dofs.ravel()]), ctrl, ncon)
        if team._frc is not None:
            team.totals.saturated_time += np.count_nonzero(
                np.abs(sensed[:, self._frc]) >= team._limit) * h
        team.ticks += 1
