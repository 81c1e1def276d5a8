"""The point mass (models/robot.xml): a disc on two slide joints driven by two velocity servos,
the integrator x_dot = u realised with mass, gain, force limits and contacts.

The servo force kv (u - v) on mass m is a first-order lag with tau = m / kv (`dynamics.tau`),
and `implicitfast` makes the discrete step v+ = (v + a u) / (1 + a), a = h kv / m, stable for
any kv. Its settings are the MuJoCo backend's own (`dynamics.tau`, `mass`, `force_limit`;
the joints' range is `dynamics.wall_margin`); its ideal twin integrates x_dot = u exactly.
"""

from __future__ import annotations

import numpy as np

from .base import Body, Driver, IdealPoint

__all__ = ["IdealPoint", "Point", "PointDriver", "servo_gain"]


def servo_gain(mass: float, tau: float) -> float:
    """kv of the velocity servo with time constant tau = m / kv."""
    return mass / tau


class Point(Body):
    """The disc of models/robot.xml; its pose is its centre (x, y), the point a method reads.
    Its slide joints' range is the backstop `dynamics.wall_margin` beyond A."""

    fenced = True

    def configure(self, spec) -> None:
        from ..gl import mujoco as load

        mj = load()
        c, d = self.ctx, self.ctx.mujoco
        spec.body("robot").pos = [0.0, 0.0, c.radius]  # resting on the ground plane
        spec.geom("hull").mass = d.mass
        for name, L in (("x", c.size[0]), ("y", c.size[1])):
            spec.joint(name).range = [-c.wall_margin, L + c.wall_margin]
        for name in ("vx", "vy"):
            act = spec.actuator(name)
            act.set_to_velocity(kv=servo_gain(d.mass, d.tau))
            act.ctrlrange = [-c.u_max, c.u_max]
            act.ctrllimited = mj.mjtLimited.mjLIMITED_TRUE
            if d.force_limit is not None:
                act.forcerange = [-d.force_limit, d.force_limit]
                act.forcelimited = mj.mjtLimited.mjLIMITED_TRUE
            else:
                act.forcelimited = mj.mjtLimited.mjLIMITED_FALSE

    def driver(self, model) -> PointDriver:
        return PointDriver(model, self.ctx.n_robots, self.ctx.mujoco.force_limit)


class PointDriver(Driver):
    """The point masses of a built scene: u goes to the servos as it is (`every` 0: no
    controller of its own), and a run's saturation is the servos' time at `limit`. Backends and
    the renderer reach the robots through a driver, never by joint names."""

    def __init__(self, model, n: int, limit: float | None = None):
        self.qadr, self.vadr, self.act = robot_indices(model, n)
        self.limit = limit

    def place(self, data, poses: np.ndarray) -> None:
        """Put the robots at poses (N, 2) (or wider: the first two columns)."""
        data.qpos[self.qadr] = poses[:, :2]

    def poses(self, data) -> np.ndarray:
        return data.qpos[self.qadr]

    def positions(self, data) -> np.ndarray:
        return data.qpos[self.qadr]

    def velocities(self, data) -> np.ndarray:
        return data.qvel[self.vadr]

    def headings(self, data) -> None:
        return None

    def command(self, data, u: np.ndarray) -> None:
        data.ctrl[self.act] = u


def robot_indices(model, n: int) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
    """qpos addresses, dof addresses and actuator ids, each (N, 2) in [x, y] order."""
    from ..gl import mujoco as load

    mj = load()

    def jid(i, a):
        return mj.mj_name2id(model, mj.mjtObj.mjOBJ_JOINT, f"r{i}_{a}")

    def aid(i, a):
        return mj.mj_name2id(model, mj.mjtObj.mjOBJ_ACTUATOR, f"r{i}_v{a}")

    qadr = np.array([[model.jnt_qposadr[jid(i, a)] for a in "xy"] for i in range(n)])
    vadr = np.array([[model.jnt_dofadr[jid(i, a)] for a in "xy"] for i in range(n)])
    act = np.array([[aid(i, a) for a in "xy"] for i in range(n)])
    return qadr, vadr, act
