"""A quadrotor (models/quadrotor.xml; the defaults are a Crazyflie 2's) flown at a fixed
altitude by the cascade of core.bodies: horizontal velocity -> acceleration -> attitude -> body
moments. The method reads its horizontal position; its ideal twin is x_dot = u.
"""

from __future__ import annotations

import math
from dataclasses import dataclass

import numpy as np

from ..config import ConfigError, between, option
from ..core import bodies
from ..core.bodies import G
from ..core.metrics import flight
from .base import WALL, Body, BodyContext, Crash, FreeDriver, check_rate, contact_margin, whole

MASS = 0.027  # kg, the Crazyflie 2 of quadrotor.xml (its inertia scales with the mass)


@dataclass(frozen=True)
class QuadrotorConfig:
    """`dynamics.quadrotor`: the cascade's altitude, gains, limits and rates."""

    altitude: float = option(1.0, between(0.05, 100, "a number of metres"), "flight height [m]")
    velocity_tau: float = option(0.25, between(0.01, 10, "a number of seconds"),
                                 "time constant of the velocity loop, 1 / k_v [s]")
    attitude_bandwidth: float = option(30.0, between(0.5, 1000, "a number"),
                                       "natural frequency of the attitude loop [rad/s]")
    altitude_bandwidth: float = option(4.0, between(0.1, 100, "a number"),
                                       "natural frequency of the altitude loop [rad/s]")
    tilt: float = option(35.0, between(1.0, 80.0, "a number of degrees"),
                         "largest commanded tilt [deg]")
    rate: float = option(250.0, between(1.0, 10000, "a number of Hz"),
                         "rate of the attitude loop [Hz]; its period a whole number of physics "
                         "steps that divides the control period")
    velocity_rate: float = option(50.0, between(1.0, 10000, "a number of Hz"),
                                  "rate of the velocity and altitude loops [Hz], at most the "
                                  "attitude loop's, its period a whole number of the latter's")
    mass: float = option(MASS, between(1e-3, 100, "a number of kg"), "[kg]")
    thrust_to_weight: float = option(2.25, between(1.05, 20, "a number"),
                                     "largest total thrust over m g")
    brake: bool = option(True, None, "near a wall, cut the speed toward it to what the "
                         "velocity loop can stop within the gap (its lag, and the acceleration "
                         "the tilt limit gives)")


class Quadrotor(Body):
    """Its pose is (x, y, z, qw, qx, qy, qz); the method reads its horizontal position."""

    Config = QuadrotorConfig
    file = "quadrotor.xml"
    painted = ("frame", "rotor1", "rotor2", "rotor3", "rotor4")
    gravity = True
    pose = ("x", "y", "z", "qw", "qx", "qy", "qz")

    def __init__(self, ctx: BodyContext, cfg: QuadrotorConfig):
        super().__init__(ctx, cfg)
        low = clearance(ctx.radius, cfg.tilt)
        if cfg.altitude < low:
            raise ConfigError("dynamics.quadrotor.altitude", f"at least {low:.3g} m: below it "
                              f"a rotor, tilted to dynamics.quadrotor.tilt = {cfg.tilt:g} deg, "
                              "meets the floor (and the quadrotor crashes)", cfg.altitude)
        if ctx.backend != "ideal":  # the ideal twin runs no loop at a rate
            check_rate(cfg.rate, "dynamics.quadrotor.rate", ctx)
            if not whole(1.0 / cfg.velocity_rate, 1.0 / cfg.rate):
                raise ConfigError("dynamics.quadrotor.velocity_rate", "at most the attitude "
                                  f"loop's rate {cfg.rate:g} Hz, with a period that is a whole "
                                  "number of its periods", cfg.velocity_rate)
            _sampled(cfg)

    @property
    def unstable_keys(self) -> str:
        return ("dynamics.quadrotor.attitude_bandwidth against its rate, velocity_tau, "
                "altitude_bandwidth or thrust_to_weight")

    @staticmethod
    def default_filter(cfg: QuadrotorConfig) -> str:
        """cbf: a real quadrotor that touches a teammate in flight crashes (without the filter,
        a team on `static`'s adaptive target touched 124 times a minute, with it 1.5)."""
        return "cbf"

    @property
    def height(self) -> float:
        return self.cfg.altitude

    def configure(self, spec) -> None:
        c, r = self.cfg, self.ctx.radius
        body = spec.body("robot")
        body.pos = [0.0, 0.0, c.altitude]
        body.mass = c.mass
        body.inertia = [v * c.mass / MASS for v in body.inertia]
        scale = r / SPAN  # the drawing, its rotors' tips on the safety disc
        for g in body.geoms:
            if g.name != "hull":
                g.size = [v * scale for v in g.size]
                g.pos = [v * scale for v in g.pos]
        ratio = c.mass / MASS
        T = c.thrust_to_weight * c.mass * G
        spec.actuator("thrust").ctrlrange = [0.0, T]
        for name, m in (("mx", 0.01), ("my", 0.01), ("mz", 0.002)):
            spec.actuator(name).ctrlrange = [-m * ratio, m * ratio]

    def driver(self, model) -> QuadrotorDriver:
        return QuadrotorDriver(model, self.ctx, self.cfg)

    def measures(self, poses: np.ndarray, dt: float) -> dict[str, float]:
        return flight(poses, self.cfg.altitude)


# The drawing's arm span: a rotor's centre 0.2 m out (0.141 m on each axis) and its 0.08 m
# radius. The drawing is scaled to put the tips on the safety disc (`hull`, dynamics.radius):
# the barriers, the brake and the contacts that keep the disc off a wall or a teammate keep
# the arms off too.
SPAN = 0.141 * math.sqrt(2) + 0.08


def clearance(radius: float, tilt: float) -> float:
    """The lowest altitude [m] a quadrotor of `radius` flies at: its frame's half height and a
    rotor's reach (its drawing, scaled to the safety disc) tilted to `tilt` [deg] above the
    floor, and 5 cm for the altitude loop's dips."""
    s = radius / SPAN
    return s * (0.015 + (0.141 + 0.08) * math.sin(math.radians(tilt))) + 0.05


BRAKE_CLEAR = 0.02  # m: where a braking quadrotor stops, beyond its contact margin


def lag(c: QuadrotorConfig) -> float:
    """The time the horizontal velocity takes to follow a command [s]: the velocity loop's
    time constant, the attitude loop's lag (2 / w for a critically damped loop) and the velocity
    loop's hold (one period)."""
    return c.velocity_tau + 2.0 / c.attitude_bandwidth + 1.0 / c.velocity_rate


class Brake:
    """A quadrotor's speed toward each wall cut to s / (4 tau): s the gap from its hull (at
    `reach` = radius + contact margin + a clearance) to the wall's face, tau the lag of its
    horizontal velocity (`lag`). Under a first-order lag tau, a command proportional to the gap
    with time constant T makes tau s'' + s' + s / T = 0, critically damped at T = 4 tau: the
    robot comes to rest at the reach without passing it, and decelerates at most u / (4 tau)
    (within the tilt's g tan(tilt) up to u = 4 tau g tan(tilt), 7.4 m/s at the defaults). Only
    the component toward a wall is cut: along it the robot keeps its command. The walls are
    the scene's boxes (the domain's and the rim about A), each (centre, half sizes) in the
    plane."""

    def __init__(self, centres: np.ndarray, halves: np.ndarray, reach: float, tau: float,
                 u_max: float):
        self.lo, self.hi = centres - halves, centres + halves
        self.reach, self.T = reach, 4.0 * tau
        self.near = reach + u_max * self.T  # beyond this no command is cut

    def allowed(self, s: np.ndarray) -> np.ndarray:
        """The speed toward a wall allowed at gap s (0 where s <= 0)."""
        return np.maximum(s, 0.0) / self.T

    def __call__(self, x: np.ndarray, u: np.ndarray) -> np.ndarray:
        """u (N, 2) with its speed toward every wall near x (N, 2) cut to the allowed one."""
        nearest = np.clip(x[:, None], self.lo, self.hi)  # (N, walls, 2)
        d = nearest - x[:, None]
        gap = np.hypot(d[..., 0], d[..., 1])
        near = (gap < self.near) & (gap > 0)
        if not near.any():
            return u
        u = np.array(u, float)
        for i, w in zip(*np.nonzero(near)):  # the few walls within reach
            n = d[i, w] / gap[i, w]
            toward = u[i] @ n
            cap = float(self.allowed(gap[i, w] - self.reach))
            if toward > cap:
                u[i] -= (toward - cap) * n
        return u


SAMPLED = 0.5  # a loop's bandwidth times its period at most this (ZOH-stable below 1)


def _sampled(c: QuadrotorConfig) -> None:
    """Loops that their rates can keep: a critically damped loop of natural frequency w held
    over a period h is stable only for w h < 1 (the double integrator under a zero-order hold;
    a first-order loop for h / tau < 2); at most half of that is asked, for the margin the
    loops' coupling and the physics take."""
    for key, w, rate in (("attitude_bandwidth", c.attitude_bandwidth, c.rate),
                         ("altitude_bandwidth", c.altitude_bandwidth, c.velocity_rate),
                         ("velocity_tau", 1.0 / c.velocity_tau, c.velocity_rate)):
        if w / rate > SAMPLED:
            bound = SAMPLED * rate
            what = (f"at least {1 / bound:.3g} s" if key == "velocity_tau" else
                    f"at most {bound:g} rad/s")
            rate_key = "rate" if key == "attitude_bandwidth" else "velocity_rate"
            raise ConfigError(f"dynamics.quadrotor.{key}", f"{what}: a loop its rate "
                              f"(dynamics.quadrotor.{rate_key} = {rate:g} Hz) can keep "
                              f"stable", getattr(c, key))


class QuadrotorDriver(FreeDriver):
    """The quadrotors of a built scene, flown by the cascade: the attitude loop every `every`
    physics steps, the velocity and altitude loops every `outer` attitude updates."""

    channels = 1  # the robot: its thrust, a moment or its tilt at a limit

    def __init__(self, model, ctx: BodyContext, c: QuadrotorConfig):
        from ..gl import mujoco as load

        mj = load()
        super().__init__(model, ctx.n_robots, ("thrust", "mx", "my", "mz"))
        n = ctx.n_robots
        # what the floor and a crash need: the ground, each geom's robot, each hull's contacts
        self.ground = mj.mj_name2id(model, mj.mjtObj.mjOBJ_GEOM, "ground")
        bodies_ = [mj.mj_name2id(model, mj.mjtObj.mjOBJ_BODY, f"r{i}_robot") for i in range(n)]
        of_body = np.full(model.nbody, -1)
        of_body[bodies_] = np.arange(n)
        self.robot_of = of_body[model.geom_bodyid]  # each geom's robot, -1 for none
        touch = [mj.mj_name2id(model, mj.mjtObj.mjOBJ_SENSOR, f"r{i}_touch") for i in range(n)]
        self.touch = model.sensor_adr[touch] if min(touch) >= 0 else None
        # a robot's geoms reach the floor from this altitude down (its rotors, tilted)
        self.low = 0.3 * ctx.radius / SPAN + 0.05
        rng = model.actuator_ctrlrange[self.act]  # (N, 4, 2)
        self._top = np.where(rng[..., 1] > 0, rng[..., 1], -rng[..., 0]) * (1 - 1e-9)
        self.z_ref = c.altitude
        self.every = max(1, round(1.0 / (c.rate * ctx.physics_dt)))
        self.rate = c.rate
        self.outer = max(1, round(c.rate / c.velocity_rate))  # attitude updates per outer one
        body = mj.mj_name2id(model, mj.mjtObj.mjOBJ_BODY, "r0_robot")
        T = c.thrust_to_weight * c.mass * G
        self.cascade = bodies.Cascade(c.mass, model.body_inertia[body].copy(), c.altitude,
                                      c.velocity_tau, c.attitude_bandwidth,
                                      c.altitude_bandwidth, math.radians(c.tilt), T)
        self.brake = None
        if c.brake:
            walls = [i for i in range(model.ngeom) if (mj.mj_id2name(
                model, mj.mjtObj.mjOBJ_GEOM, i) or "").startswith(WALL)]
            if walls:
                self.brake = Brake(model.geom_pos[walls, :2], model.geom_size[walls, :2],
                                   ctx.radius + contact_margin(ctx.u_max, ctx.radius)
                                   + BRAKE_CLEAR, lag(c), ctx.u_max)

    def place(self, data, poses: np.ndarray) -> None:
        """At poses (N, 2) level at the flight altitude, or (N, 7) as recorded."""
        if poses.shape[1] >= 7:
            data.qpos[self.qadr] = poses[:, :7]
            return
        q = np.zeros((len(poses), 7))
        q[:, :2], q[:, 2], q[:, 3] = poses[:, :2], self.z_ref, 1.0
        data.qpos[self.qadr] = q

    def poses(self, data) -> np.ndarray:
        return data.qpos[self.qadr]

    def headings(self, data) -> np.ndarray:
        return bodies.yaw(self.quats(data))

    def positions(self, data) -> np.ndarray:
        return data.qpos[self.qadr[:, :2]]

    def velocities(self, data) -> np.ndarray:
        return data.qvel[self.vadr[:, :2]]

    def read_velocities(self, q: np.ndarray, v: np.ndarray) -> np.ndarray:
        return v[..., :2]

    def reset(self) -> None:
        n = len(self.act)
        self.flags = np.zeros((n, 1), bool)
        self.updates = 0
        self.down = np.zeros(n, bool)  # crashed: motors off for the rest of the run
        self.crashes: list[Crash] = []
        self._touched = np.full(n, -np.inf)  # the last attitude update its hull touched

    def limits(self, force: np.ndarray, flags: np.ndarray) -> np.ndarray:
        """Which robots had their thrust or a moment at its bound (the motors' forces
        (steps, nu) are their clamped commands), or the commanded acceleration cut to the
        tilt limit (flags (steps, N, 1)), at each step."""
        return (np.abs(force[:, self.act]) >= self._top).any(axis=2, keepdims=True) | flags

    def unstable(self, data) -> str | None:
        """A quadrotor turned over with nothing touched in the last second: its loops lost it
        (one that turned over after a contact crashed: see `command`)."""
        tilt = bodies.tilt(self.quats(data))
        over = (tilt > 0.5 * np.pi) & ~self.down
        if not over.any():
            return None
        struck = over & (self.updates - self._touched <= self.rate)
        for i in np.flatnonzero(struck):
            self._crash(data, i, "it turned over after a contact")
        if (over & ~struck).any():
            worst = np.degrees(tilt[over & ~struck].max())
            return f"a quadrotor turned over (tilt {worst:.0f} deg)"
        return None

    def _crash(self, data, i: int, how: str) -> None:
        v = data.qvel[self.vadr[i, :3]]
        self.down[i] = True
        self.crashes.append(Crash(int(i), self.updates / self.rate, float(np.linalg.norm(v)),
                                  how))

    def _landed(self, data, q: np.ndarray) -> None:
        """Robots whose geoms touch the floor crash (a quadrotor does not land on purpose)."""
        low = ~self.down & (q[:, 2] < self.low)
        if not low.any() or data.ncon == 0:
            return
        g = data.contact.geom
        other = np.concatenate([g[g[:, 0] == self.ground, 1], g[g[:, 1] == self.ground, 0]])
        for i in np.unique(self.robot_of[other]):
            if i >= 0 and low[i]:
                self._crash(data, i, "it hit the floor")

    def command(self, data, u: np.ndarray) -> None:
        q, v, ctrl = self.views(data)
        c = self.cascade
        if self.updates % self.outer == 0:  # the velocity and altitude loops
            if self.brake is not None:
                u = self.brake(q[:, :2], u)
            c.outer(q[:, :3], v[:, :3], q[:, 3:], u)
            self.flags = c.tilted[:, None]
            ctrl[:, 0] = c.thrust
        self.updates += 1
        c.inner(q[:, 3:], v[:, 3:], out=ctrl[:, 1:])
        if self.touch is not None:
            self._touched[data.sensordata[self.touch] > 0] = self.updates
        self._landed(data, q)
        if self.down.any():
            ctrl[self.down] = 0.0
            self.flags[self.down] = False
