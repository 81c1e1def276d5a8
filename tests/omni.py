"""A user's robot body, written outside the package: an omnidirectional base whose own
controller is a second-order velocity loop. Nothing in mtg_mujoco knows of it; a test registers
it (or names it as "tests.omni:Omni").

Its controller (at `rate`) is a PI loop on each axis's velocity, a = k_p (u - v) + k_i int (u - v),
so that the velocity follows u as a second-order system, v'' + k_p v' + k_i v = k_p u' + k_i u,
natural frequency w = sqrt(k_i) (`bandwidth`) and damping k_p / (2 w) (`damping`); the force
m a is limited to `force`, and the integral stops growing while it is. A PD loop holds its
heading at 0. Its ideal twin is the same linear loop without limits, integrated exactly over
each hold.
"""

from __future__ import annotations

from dataclasses import dataclass
from pathlib import Path

import numpy as np
from scipy.linalg import expm

from mtg_mujoco.bodies.base import Body, Driver, check_rate
from mtg_mujoco.config import ConfigError, between, option
from mtg_mujoco.core.metrics import Totals


@dataclass(frozen=True)
class OmniConfig:
    bandwidth: float = option(8.0, between(0.1, 100, "a number"), "w: natural frequency of the "
                              "velocity loop [rad/s]")
    damping: float = option(0.8, between(0.1, 5, "a number"), "its damping ratio")
    rate: float = option(100.0, between(1, 10000, "a number of Hz"), "its rate [Hz]")
    mass: float = option(4.0, between(0.1, 100, "a number of kg"), "[kg]")
    force: float = option(40.0, between(0.1, 1e4, "a number of N"), "force limit per axis [N]")


class Omni(Body):
    Config = OmniConfig
    section = "omni"
    file = str(Path(__file__).parent / "data" / "omni.xml")
    painted = ("base",)
    pose = ("x", "y", "theta")

    def __init__(self, ctx, cfg):
        super().__init__(ctx, cfg)
        if ctx.backend == "mujoco":
            check_rate(cfg.rate, "dynamics.omni.rate", ctx)
        if cfg.force < cfg.mass * 0.5:
            raise ConfigError("dynamics.omni.force", "at least half its weight in N, "
                              f"{cfg.mass * 0.5:g} (it could hardly move)", cfg.force)

    @property
    def gains(self) -> tuple[float, float]:
        w = self.cfg.bandwidth
        return 2 * self.cfg.damping * w, w * w

    def configure(self, spec) -> None:
        c, r = self.cfg, self.ctx.radius
        spec.body("robot").pos = [0.0, 0.0, r]
        spec.geom("hull").mass = c.mass
        for name in ("fx", "fy"):
            spec.actuator(name).ctrlrange = [-c.force, c.force]
        spec.actuator("tz").ctrlrange = [-5.0, 5.0]

    def driver(self, model):
        return OmniDriver(model, self)

    def ideal(self, record_steps: bool = False):
        return IdealOmni(self, record_steps)

    def measures(self, poses: np.ndarray, dt: float) -> dict[str, float]:
        speed = np.linalg.norm(np.diff(poses[..., :2], axis=0), axis=-1) / dt
        return {"yaw_rms": float(np.degrees(np.sqrt(np.mean(poses[..., 2] ** 2)))),
                "speed_max": float(speed.max() / self.ctx.u_max)}


class OmniDriver(Driver):
    """The bases of a built scene (joints r{i}_x, r{i}_y, r{i}_yaw, motors fx, fy, tz); its
    controller runs every `every` physics steps (what Driver leaves to it: read_velocities,
    the first two coordinates; limits, its flags)."""

    channels = 2

    def __init__(self, model, body: Omni):
        import mujoco

        n, self.body = body.ctx.n_robots, body

        def jnt(i, a):
            return model.joint(f"r{i}_{a}")

        axes = ("x", "y", "yaw")
        self.qadr = np.array([[model.jnt_qposadr[jnt(i, a).id] for a in axes] for i in range(n)])
        self.vadr = np.array([[model.jnt_dofadr[jnt(i, a).id] for a in axes] for i in range(n)])
        self.act = np.array([[mujoco.mj_name2id(model, mujoco.mjtObj.mjOBJ_ACTUATOR,
                                                f"r{i}_{a}") for a in ("fx", "fy", "tz")]
                             for i in range(n)])
        self.every = max(1, round(1.0 / (body.cfg.rate * body.ctx.physics_dt)))
        self.h = self.every * body.ctx.physics_dt  # the controller's period
        self.reset()

    def reset(self) -> None:
        super().reset()
        self.integral = np.zeros((len(self.act), 2))

    def place(self, data, poses: np.ndarray) -> None:
        q = np.zeros((len(poses), 3))
        q[:, : min(3, poses.shape[1])] = poses[:, :3]
        data.qpos[self.qadr] = q

    def poses(self, data) -> np.ndarray:
        return data.qpos[self.qadr]

    def positions(self, data) -> np.ndarray:
        return data.qpos[self.qadr[:, :2]]

    def velocities(self, data) -> np.ndarray:
        return data.qvel[self.vadr[:, :2]]

    def headings(self, data) -> np.ndarray:
        return data.qpos[self.qadr[:, 2]]

    def command(self, data, u: np.ndarray) -> None:
        c = self.body.cfg
        kp, ki = self.body.gains
        v, q, w = data.qvel[self.vadr[:, :2]], data.qpos[self.qadr[:, 2]], \
            data.qvel[self.vadr[:, 2]]
        e = u - v
        f = c.mass * (kp * e + ki * (self.integral + e * self.h))
        self.flags = np.abs(f) >= c.force
        self.integral += np.where(self.flags, 0.0, e * self.h)  # no wind-up at the limit
        data.ctrl[self.act[:, :2]] = np.clip(f, -c.force, c.force)
        data.ctrl[self.act[:, 2]] = np.clip(-0.5 * (16.0 * q + 8.0 * w), -5.0, 5.0)


class IdealOmni:
    """The loop without limits: per axis, (x, v, z = int (u - v)) under u held over the hold,
    x' = v, v' = k_p (u - v) + k_i z, z' = u - v, integrated exactly (a matrix exponential)."""

    def __init__(self, body: Omni, record_steps: bool = False):
        ctx = body.ctx
        self.n, self.dt, self.substeps = ctx.n_robots, ctx.control_dt, ctx.substeps
        kp, ki = body.gains
        A = np.zeros((4, 4))  # (x, v, z, u)
        A[0, 1] = 1.0
        A[1, 1], A[1, 2], A[1, 3] = -kp, ki, kp
        A[2, 1], A[2, 3] = -1.0, 1.0
        self.step_matrix = expm(A * self.dt)
        self.record = record_steps
        self.headings = None

    def reset(self, x0: np.ndarray) -> None:
        self.state = np.zeros((self.n, 2, 4))  # per robot and axis: x, v, z, u
        self.state[:, :, 0] = np.asarray(x0, float)[:, :2]
        self.totals = Totals()
        self.steps = [] if self.record else None

    @property
    def positions(self) -> np.ndarray:
        return self.state[:, :, 0].copy()

    @property
    def velocities(self) -> np.ndarray:
        return self.state[:, :, 1].copy()

    @property
    def poses(self) -> np.ndarray:
        return np.c_[self.positions, np.zeros(self.n)]

    def step(self, u: np.ndarray) -> None:
        before = self.velocities
        self.state[:, :, 3] = u
        self.state = self.state @ self.step_matrix.T
        after = self.velocities
        # the velocity error over the hold, by the trapezoid rule on its ends
        e0, e1 = u - before, u - after
        self.totals.err_sq += float(((e0**2 + e1**2) / 2).sum()) * self.dt
        if self.steps is not None:
            self.steps.append(np.repeat(after[None], self.substeps, axis=0))

    def warnings(self) -> list[str]:
        return []
