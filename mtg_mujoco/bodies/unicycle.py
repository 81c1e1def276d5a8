"""A differential-drive robot (models/unicycle.xml; the defaults are a Pioneer 3-DX's, see
models/README.md): the chassis on a free joint, under gravity, on two driven wheels and two ball
casters. Its own controller maps the method's u to (v, omega), then to two wheel speeds
(core.bodies), at `dynamics.unicycle.rate`; its ideal twin is the kinematic unicycle.
"""

from __future__ import annotations

from dataclasses import dataclass
from typing import Literal

import numpy as np

from ..config import between, option
from ..core import bodies
from ..core.metrics import Totals, turning
from .base import Body, BodyContext, Confine, FreeDriver, check_rate


@dataclass(frozen=True)
class UnicycleConfig:
    """`dynamics.unicycle`: the method's u becomes (v, omega), then two wheel speeds."""

    control: Literal["projection", "heading"] = option(
        "projection", None, "u -> (v, omega): projection (the point l ahead of the axle is a "
        "single integrator) | heading (turn toward u, drive as aligned)")
    projection: float = option(0.1, between(1e-3, 1.0, "a number of metres"),
                               "l: distance of the projected point ahead of the axle [m]")
    reads: Literal["projected", "centre"] = option(
        "projected", None, "the point the method reads and commands: the projected point or "
        "the axle's centre")
    turn_gain: float = option(4.0, between(0.01, 100, "a number"), "heading: omega = k "
                              "wrap(atan2(u) - theta) [1/s]", needs={"control": ("heading",)})
    rate: float = option(100.0, between(1.0, 10000, "a number of Hz"), "how often the robot "
                         "recomputes its wheel speeds from u [Hz]; its period a whole number "
                         "of physics steps that divides the control period")
    mass: float = option(9.0, between(0.01, 1000, "a number of kg"), "chassis and wheels [kg]")
    wheel_radius: float = option(0.0975, between(0.005, 1.0, "a number of metres"), "[m]")
    track: float = option(0.33, between(0.01, 2.0, "a number of metres"),
                          "distance between the wheels' contact points [m]")
    wheel_speed: float = option(12.3, between(0.1, 1000, "a number"),
                                "wheel speed limit [rad/s]")
    torque: float = option(1.5, between(1e-3, 1000, "a number"), "wheel torque limit [N m]")
    friction: float = option(1.0, between(0.05, 10.0, "a number"),
                             "tyre-ground friction coefficient (the casters roll freely; a "
                             "tyre without grip drives nothing)")


class Unicycle(Body):
    """Its pose is (x, y, theta) of the axle's centre; the point the method reads is
    `dynamics.unicycle.reads`: the projected point l ahead of the axle, or the centre."""

    Config = UnicycleConfig
    file = "unicycle.xml"
    painted = ("chassis",)
    gravity = True
    pose = ("x", "y", "theta")

    def __init__(self, ctx: BodyContext, cfg: UnicycleConfig):
        super().__init__(ctx, cfg)
        # the ideal backend has no controller at a rate, but for the heading controller
        if ctx.backend != "ideal" or cfg.control == "heading":
            check_rate(cfg.rate, "dynamics.unicycle.rate", ctx)

    @property
    def lead(self) -> float:
        c = self.cfg
        return c.projection if c.reads == "projected" else 0.0

    @staticmethod
    def default_filter(cfg: UnicycleConfig) -> str:
        """cbf: a hull that cannot slide sideways stops where it meets a teammate or a wall,
        so the barriers keep it off them; none where the read point is the axle's centre (a
        filter's sideways corrections would not be realised)."""
        return "cbf" if cfg.reads == "projected" else "none"

    @property
    def holonomic(self) -> bool:
        """The projected point is (a single integrator); the axle's centre cannot move sideways."""
        return self.cfg.reads == "projected"

    @property
    def unstable_keys(self) -> str:
        return ("dynamics.unicycle.friction, torque, mass or rate, or dynamics.tau against "
                "rates.physics_dt")

    def configure(self, spec) -> None:
        from ..gl import mujoco as load

        mj = load()
        c, r = self.cfg, self.ctx.radius
        rw = c.wheel_radius
        wheel, caster = 0.05 * c.mass, 0.001 * c.mass  # each; the chassis has the rest
        hull = spec.geom("hull")
        hull.pos = [0.0, 0.0, r]
        hull.mass = c.mass - 2 * (wheel + caster)
        chassis = spec.geom("chassis")
        chassis.size = [0.84 * r, 0.06, 0]
        chassis.pos = [0.0, 0.0, rw + 0.06]
        spec.geom("nose").pos = [0.56 * r, 0.0, rw + 0.13]
        lead = spec.geom("lead")
        lead.pos = [c.projection, 0.0, rw + 0.14]
        if self.lead == 0:
            lead.rgba = [0, 0, 0, 0]
        for side, sign in (("left", 1.0), ("right", -1.0)):
            spec.body(side).pos = [0.0, sign * c.track / 2, rw]
            tyre = spec.geom(side)
            tyre.size[0] = rw
            tyre.mass = wheel
            tyre.friction[0] = c.friction
            for g in spec.body(side).geoms:
                if g.type == mj.mjtGeom.mjGEOM_CYLINDER:
                    g.size[0] = rw
            act = spec.actuator(side)
            # the wheel's share of the robot's inertia, m r_w^2 / 2, lags by tau = J / kv
            act.set_to_velocity(kv=c.mass * rw**2 / (2 * self.ctx.mujoco.tau))
            act.ctrlrange = [-c.wheel_speed, c.wheel_speed]
            act.forcerange = [-c.torque, c.torque]
        for name, x in (("front", 0.68 * r), ("rear", -0.68 * r)):
            spec.geom(name).pos = [x, 0.0, 0.03]
            spec.geom(name).mass = caster

    def driver(self, model) -> UnicycleDriver:
        return UnicycleDriver(model, self.ctx, self.cfg, self.lead)

    def ideal(self, record_steps: bool = False) -> IdealUnicycle:
        return IdealUnicycle(self.ctx, self.cfg, self.lead, record_steps)

    def measures(self, poses: np.ndarray, dt: float) -> dict[str, float]:
        return turning(poses, dt, self.ctx.u_max)


class UnicycleDriver(FreeDriver):
    """The unicycles of a built scene; their controller maps u to wheel speeds every `every`
    physics steps."""

    channels = 2  # its wheels

    def __init__(self, model, ctx: BodyContext, cfg: UnicycleConfig, lead: float):
        super().__init__(model, ctx.n_robots, ("left", "right"))
        self.c, self.lead = cfg, lead
        self.every = max(1, round(1.0 / (cfg.rate * ctx.physics_dt)))
        self.reset()

    def reset(self) -> None:
        self.flags = np.zeros((len(self.act), 2), bool)  # wheel commands at the speed limit

    def limits(self, force: np.ndarray, flags: np.ndarray) -> np.ndarray:
        """Which wheels were at their torque or speed limit, from the actuator forces
        (steps, nu) and the flags (steps, N, 2) of each step."""
        return (np.abs(force[:, self.act]) >= self.c.torque * (1 - 1e-9)) | flags

    def place(self, data, poses: np.ndarray) -> None:
        """Axle centres at poses (N, 2) facing +x, or (N, 3) with headings; on the ground."""
        th = poses[:, 2] if poses.shape[1] > 2 else np.zeros(len(poses))
        q = np.zeros((len(poses), 7))
        q[:, :2] = poses[:, :2]
        q[:, 3], q[:, 6] = np.cos(th / 2), np.sin(th / 2)
        data.qpos[self.qadr] = q

    def poses(self, data) -> np.ndarray:
        q = data.qpos[self.qadr]
        return np.c_[q[:, :2], bodies.yaw(q[:, 3:])]

    def headings(self, data) -> np.ndarray:
        return bodies.yaw(self.quats(data))

    def positions(self, data) -> np.ndarray:
        q = data.qpos[self.qadr]
        th = bodies.yaw(q[:, 3:])
        return q[:, :2] + self.lead * np.c_[np.cos(th), np.sin(th)]

    def velocities(self, data) -> np.ndarray:
        return self.read_velocities(data.qpos[self.qadr], data.qvel[self.vadr])

    def read_velocities(self, q: np.ndarray, v: np.ndarray) -> np.ndarray:
        """The read point's velocity (..., N, 2) from poses q (..., N, 7), velocities (..., N, 6)
        (body angular velocity: about an upright body's z, the yaw rate)."""
        th = bodies.yaw(q[..., 3:].reshape(-1, 4)).reshape(q.shape[:-1])
        w = v[..., 5] * self.lead
        return np.stack([v[..., 0] - w * np.sin(th), v[..., 1] + w * np.cos(th)], axis=-1)

    def command(self, data, u: np.ndarray) -> None:
        c, (q, _, wheel) = self.c, self.views(data)
        if c.control == "projection":
            v, omega = bodies.projection(bodies.forward(q[:, 3:]), u, c.projection)
        else:
            v, omega = bodies.heading(bodies.yaw(q[:, 3:]), u, c.turn_gain)
        wheel[:, 0], wheel[:, 1] = bodies.wheels(v, omega, c.wheel_radius, c.track,
                                                 c.wheel_speed)
        self.flags = np.abs(wheel) >= c.wheel_speed * (1 - 1e-9)


class IdealUnicycle:
    """The kinematic unicycle (x, y, theta) without wheel limits or slip. Under the
    projection map the point l ahead of the axle moves exactly with u (core.bodies'
    closed form); the heading controller holds (v, omega) for 1 / rate and moves along exact
    arcs. The walls and the backstop stop its centre (`Confine`). `positions` is the point
    the method reads (dynamics.unicycle.reads)."""

    def __init__(self, ctx: BodyContext, cfg: UnicycleConfig, lead: float,
                 record_steps: bool = False):
        self.n, self.dt, self.substeps = ctx.n_robots, ctx.control_dt, ctx.substeps
        self.c, self.lead = cfg, lead
        self.parts = max(1, round(cfg.rate * self.dt))  # heading: updates per hold
        self.record = record_steps
        self.confine = Confine(ctx)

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
        if self.confine.region is not None:
            moved = self.confine.move(self.pose[:, :2], new[:, :2] - self.pose[:, :2])
            new = np.c_[moved, new[:, 2]]
        else:
            xy = new[:, :2]
            if (held := self.confine.stop(xy)) is not xy:
                new = np.c_[held, new[:, 2]]
        self.pose = new
        self.confine.touch(new[:, :2], self.totals)
        self.velocities = (self.positions - before) / self.dt
        if self.steps is not None:
            self.steps.append(np.repeat(self.velocities[None], self.substeps, axis=0))

    def warnings(self) -> list[str]:
        return []

