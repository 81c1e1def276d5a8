"""Builds the MuJoCo scene: models/scene.xml plus N copies of models/robot.xml (MjSpec).

One robot definition serves every team size; the scenario's `dynamics` values are set on it
here, the only place they enter the model. `to_xml` writes the built team out as one MJCF file
that MuJoCo's viewer opens as it is.
"""

from __future__ import annotations

import math
from importlib import resources
from pathlib import Path

import numpy as np

from .colors import robot_color
from .core import bodies
from .dynamics import MujocoConfig
from .gl import mujoco as _mujoco
from .scenario import Scenario

MODELS = Path(str(resources.files("mtg_mujoco") / "models"))

def servo_gain(mass: float, tau: float) -> float:
    """kv of the velocity servo with time constant tau = m / kv."""
    return mass / tau

mujoco = _mujoco()


def settings(s: Scenario) -> MujocoConfig:
    """The MuJoCo robots' settings: the scenario's own on the MuJoCo backend, else the defaults
    (the scene that renders an ideal run)."""
    own = s.dynamics.own
    return own if isinstance(own, MujocoConfig) else MujocoConfig()


def _robot_spec(s: Scenario) -> mujoco.MjSpec:
    spec = mujoco.MjSpec.from_file(str(MODELS / BODIES[s.dynamics.robot].file))
    d = settings(s)
    hull = spec.geom("hull")
    hull.size[0] = s.dynamics.radius
    hull.contype = hull.conaffinity = 1 if d.contact else 0
    if s.walls:  # walls (conaffinity 2) always touch the robots
        hull.contype |= 2
    BODIES[s.dynamics.robot].configure(spec, s)
    for act in spec.actuators:
        if d.delay > 0:  # MuJoCo's own actuator delay: a ctrl history of delay / h steps
            act.delay = d.delay
            act.nsample = math.ceil(d.delay / s.rates.physics_dt) + 2
    return spec


def _point(spec: mujoco.MjSpec, s: Scenario) -> None:
    d = settings(s)
    Lx, Ly = s.domain.size
    radius = s.dynamics.radius
    spec.body("robot").pos = [0.0, 0.0, radius]  # resting on the floor plane
    spec.geom("hull").mass = d.mass
    for name, L in (("x", Lx), ("y", Ly)):
        spec.joint(name).range = [-d.wall_margin, L + d.wall_margin]
    for name in ("vx", "vy"):
        act = spec.actuator(name)
        act.set_to_velocity(kv=servo_gain(d.mass, d.tau))
        act.ctrlrange = [-s.team.u_max, s.team.u_max]
        act.ctrllimited = mujoco.mjtLimited.mjLIMITED_TRUE
        if d.force_limit is not None:
            act.forcerange = [-d.force_limit, d.force_limit]
            act.forcelimited = mujoco.mjtLimited.mjLIMITED_TRUE
        else:
            act.forcelimited = mujoco.mjtLimited.mjLIMITED_FALSE


def _unicycle(spec: mujoco.MjSpec, s: Scenario) -> None:
    c, r = s.dynamics.unicycle, s.dynamics.radius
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
    if s.dynamics.lead == 0:
        lead.rgba = [0, 0, 0, 0]
    for side, sign in (("left", 1.0), ("right", -1.0)):
        spec.body(side).pos = [0.0, sign * c.track / 2, rw]
        tyre = spec.geom(side)
        tyre.size[0] = rw
        tyre.mass = wheel
        tyre.friction[0] = c.friction
        for g in spec.body(side).geoms:
            if g.type == mujoco.mjtGeom.mjGEOM_CYLINDER:
                g.size[0] = rw
        act = spec.actuator(side)
        # the wheel's share of the robot's inertia, m r_w^2 / 2, lags by tau = J / kv
        act.set_to_velocity(kv=c.mass * rw**2 / (2 * settings(s).tau))
        act.ctrlrange = [-c.wheel_speed, c.wheel_speed]
        act.forcerange = [-c.torque, c.torque]
    for name, x in (("front", 0.68 * r), ("rear", -0.68 * r)):
        spec.geom(name).pos = [x, 0.0, 0.03]
        spec.geom(name).mass = caster


QUAD_MASS = 0.027  # kg, the Crazyflie 2 of quadrotor.xml (its inertia scales with the mass)


def _quadrotor(spec: mujoco.MjSpec, s: Scenario) -> None:
    c, r = s.dynamics.quadrotor, s.dynamics.radius
    body = spec.body("robot")
    body.pos = [0.0, 0.0, c.altitude]
    body.mass = c.mass
    body.inertia = [v * c.mass / QUAD_MASS for v in body.inertia]
    scale = r / 0.25  # the drawing, at the size of the safety disc
    for g in body.geoms:
        if g.name != "hull":
            g.size = [v * scale for v in g.size]
            g.pos = [v * scale for v in g.pos]
    ratio = c.mass / QUAD_MASS
    T = c.thrust_to_weight * c.mass * 9.81
    spec.actuator("thrust").ctrlrange = [0.0, T]
    for name, m in (("mx", 0.01), ("my", 0.01), ("mz", 0.002)):
        spec.actuator(name).ctrlrange = [-m * ratio, m * ratio]


def build_spec(s: Scenario) -> mujoco.MjSpec:
    """The whole scene as an MjSpec, sized to the scenario's domain, team and video."""
    Lx, Ly = s.domain.size
    spec = mujoco.MjSpec.from_file(str(MODELS / "scene.xml"))
    spec.copy_during_attach = True  # attach copies, so one robot definition serves N robots
    spec.option.timestep = s.rates.physics_dt
    spec.visual.global_.offwidth = s.video.width
    spec.visual.global_.offheight = s.video.height
    tex = spec.texture("heatmap")
    tex.width = tex.height = s.video.texture
    floor = spec.geom("floor")
    floor.pos = [Lx / 2, Ly / 2, 0.0]
    floor.size = [Lx / 2, Ly / 2, 0.1]
    # Top-down camera that frames A with a 14% margin (room for the text), at any aspect ratio.
    cam = spec.camera("top")
    aspect = s.video.width / s.video.height
    half = 0.5 * max(Ly, Lx / aspect) * 1.14
    fovy = 40.0
    cam.fovy = fovy
    cam.pos = [Lx / 2, Ly / 2, half / math.tan(math.radians(fovy / 2))]
    spec.light("sun").pos = [Lx / 2, Ly / 2, 2 * max(Lx, Ly)]

    body = BODIES[s.dynamics.robot]
    if body.gravity:  # a body that stands on the floor, or flies: gravity on, floor contact
        spec.option.gravity = [0.0, 0.0, -9.81]
        floor.conaffinity = 4
    _walls(spec, s)
    robot = _robot_spec(s)
    for i in range(s.team.n_robots):
        frame = spec.worldbody.add_frame()
        spec.attach(robot, prefix=f"r{i}_", frame=frame)
        for name in body.painted:
            spec.geom(f"r{i}_{name}").rgba = [*robot_color(i), 1.0]
    if body.gravity:  # its hull's contacts, counted in C: with anything, and with walls
        for i in range(s.team.n_robots):
            for name, ref in (("touch", None), ("walls", "world")):
                sensor = spec.add_sensor(name=f"r{i}_{name}", type=mujoco.mjtSensor.mjSENS_CONTACT,
                                         objtype=mujoco.mjtObj.mjOBJ_GEOM, objname=f"r{i}_hull")
                if ref is not None:
                    sensor.reftype, sensor.refname = mujoco.mjtObj.mjOBJ_BODY, ref
                sensor.intprm[:3] = [1, 0, 1]  # data "found": the number of contacts
    return spec


WALL = "wall"  # the prefix of the walls' geom names
WALL_RGBA = [0.32, 0.32, 0.36, 1.0]
IMPACT = 0.01  # s: the walls' contact margin per m/s of u_max (see contact_margin)
WIDEST = 0.2  # the widest contact margin, in robot radii (starts are 1.25 radii clear)


def contact_margin(s: Scenario) -> float:
    """How far from a wall a robot's contact with it begins [m]: IMPACT u_max, at most WIDEST
    radii. MuJoCo's contacts are soft: a disc that meets a wall head-on at v presses about
    v / (e omega) into it before it stops (a critically damped spring, omega = 51 rad/s at the
    default solref's time constant of 0.02 s: 7.5 mm at 1 m/s), where pressing on at rest
    takes 0.6 mm. The contact begins half a time constant per m/s out (1 cm at 1 m/s), so the
    hull stops short of the wall itself; a wider margin would start robots inside it and
    narrow the corridors, so faster robots (above 5 m/s at a radius of 0.25 m) may press into
    a wall, which `wall_depth` then shows."""
    return min(IMPACT * s.team.u_max, WIDEST * s.dynamics.radius)


def _walls(spec: mujoco.MjSpec, s: Scenario) -> None:
    """Static boxes where the domain is occupied (cells merged into rectangles) and a rim just
    outside A, three robot radii taller than the robots fly; they touch robots only (contype
    0, conaffinity 2), from `contact_margin` out."""
    if not s.walls:
        return
    from .domains import team_region

    Lx, Ly = s.domain.size
    height = 3.0 * s.dynamics.radius  # above the discs, and above a quadrotor's altitude
    if s.dynamics.robot == "quadrotor":
        height += s.dynamics.quadrotor.altitude
    boxes = [((x0 + x1) / 2, (y0 + y1) / 2, (x1 - x0) / 2, (y1 - y0) / 2)
             for x0, x1, y0, y1 in team_region(s)[0].boxes]
    rim, margin = 0.5, contact_margin(s)
    boxes += [(Lx / 2, -rim / 2, Lx / 2 + rim, rim / 2),
              (Lx / 2, Ly + rim / 2, Lx / 2 + rim, rim / 2),
              (-rim / 2, Ly / 2, rim / 2, Ly / 2), (Lx + rim / 2, Ly / 2, rim / 2, Ly / 2)]
    for k, (x, y, sx, sy) in enumerate(boxes):
        g = spec.worldbody.add_geom()
        g.name = f"{WALL}{k}"
        g.type = mujoco.mjtGeom.mjGEOM_BOX
        g.pos = [x, y, height / 2]
        g.size = [sx, sy, height / 2]
        g.contype, g.conaffinity = 0, 2
        g.margin = margin
        g.rgba = WALL_RGBA


def build_model(s: Scenario) -> mujoco.MjModel:
    return build_spec(s).compile()


def to_xml(s: Scenario) -> str:
    """The scenario's whole scene (floor, camera, N robots) as one self-contained MJCF text."""
    spec = build_spec(s)
    spec.compile()
    return spec.to_xml()


class PointMass:
    """The body of models/robot.xml in a built scene: a disc on two slide joints, driven by two
    velocity servos; its pose is its centre (x, y), with no heading. The backends and the
    renderer reach the robots through a body, never by joint names."""

    file, painted, gravity = "robot.xml", ("hull",), False
    configure = staticmethod(_point)
    pose_size = 2  # (x, y)
    every = 0  # physics steps between its own controller's updates (0: none, u goes to ctrl)
    channels = 2  # what can be at a limit, per robot (Totals.channels): its two servos

    def __init__(self, model: mujoco.MjModel, s: Scenario):
        self.qadr, self.vadr, self.act = robot_indices(model, s.team.n_robots)

    def reset(self) -> None:
        pass

    def place(self, data: mujoco.MjData, poses: np.ndarray) -> None:
        """Put the robots at poses (N, 2) (or wider: the first two columns)."""
        data.qpos[self.qadr] = poses[:, :2]

    def poses(self, data: mujoco.MjData) -> np.ndarray:
        return data.qpos[self.qadr]

    def positions(self, data: mujoco.MjData) -> np.ndarray:
        return data.qpos[self.qadr]

    def velocities(self, data: mujoco.MjData) -> np.ndarray:
        return data.qvel[self.vadr]

    def headings(self, data: mujoco.MjData) -> None:
        return None

    def command(self, data: mujoco.MjData, u: np.ndarray) -> None:
        data.ctrl[self.act] = u


class FreeBody:
    """A robot on a free joint (prefix r{i}_, joint `root`): its pose (x, y, z, quaternion)."""

    def __init__(self, model: mujoco.MjModel, s: Scenario, actuators: tuple[str, ...]):
        n = s.team.n_robots

        def jid(i):
            return mujoco.mj_name2id(model, mujoco.mjtObj.mjOBJ_JOINT, f"r{i}_root")

        self.qadr = np.array([model.jnt_qposadr[jid(i)] for i in range(n)])[:, None] + \
            np.arange(7)  # (N, 7): x, y, z, qw, qx, qy, qz
        self.vadr = np.array([model.jnt_dofadr[jid(i)] for i in range(n)])[:, None] + \
            np.arange(6)  # (N, 6): world linear velocity, body angular velocity
        self.act = np.array([[mujoco.mj_name2id(model, mujoco.mjtObj.mjOBJ_ACTUATOR,
                                                f"r{i}_{a}") for a in actuators]
                             for i in range(n)])
        # the robots' coordinates lie in order (as attached), so (N, per robot) views of them
        # serve the controllers, which read and write them at hundreds of Hz
        nq, nv, nu = model.nq // n, model.nv // n, model.nu // n
        assert model.nq == n * nq and model.nv == n * nv and model.nu == n * nu \
            and np.array_equal(self.qadr[:, 0], nq * np.arange(n)) \
            and np.array_equal(self.vadr[:, 0], nv * np.arange(n)) \
            and np.array_equal(self.act, nu * np.arange(n)[:, None] + np.arange(nu)), \
            "unexpected coordinate order"
        self.shapes = (n, nq), (n, nv), (n, nu)

    def views(self, data: mujoco.MjData) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
        """Views of each robot's free-joint pose (N, 7), velocity (N, 6) and actuator commands
        (N, actuators) in `data`, made once per MjData: the controllers use them at hundreds
        of Hz, where making them (data.qpos is a new array each time) costs as much as using
        them."""
        if data is not getattr(self, "_data", None):
            self._data = data
            self._views = (data.qpos.reshape(self.shapes[0])[:, :7],
                           data.qvel.reshape(self.shapes[1])[:, :6],
                           data.ctrl.reshape(self.shapes[2]))
        return self._views

    def quats(self, data: mujoco.MjData) -> np.ndarray:
        return data.qpos[self.qadr[:, 3:]]


class Unicycle(FreeBody):
    """The body of models/unicycle.xml: a differential-drive robot. Its pose is (x, y, theta)
    of the axle's centre; the point the method reads is `dynamics.unicycle.reads`: the
    projected point l ahead of the axle, or the centre. Its own controller maps u to wheel
    speeds at `dynamics.unicycle.rate` (core.bodies)."""

    file, painted, gravity = "unicycle.xml", ("chassis",), True
    configure = staticmethod(_unicycle)
    pose_size = 3  # (x, y, theta)

    channels = 2  # its wheels

    def __init__(self, model: mujoco.MjModel, s: Scenario):
        super().__init__(model, s, ("left", "right"))
        self.c, self.lead = s.dynamics.unicycle, s.dynamics.lead
        self.every = max(1, round(1.0 / (self.c.rate * s.rates.physics_dt)))
        self.reset()

    def reset(self) -> None:
        self.flags = np.zeros((len(self.act), 2), bool)  # wheel commands at the speed limit

    def limits(self, force: np.ndarray, flags: np.ndarray) -> np.ndarray:
        """Which wheels were at their torque or speed limit, from the actuator forces
        (steps, nu) and the flags (steps, N, 2) of each step."""
        return (np.abs(force[:, self.act]) >= self.c.torque * (1 - 1e-9)) | flags

    def place(self, data: mujoco.MjData, poses: np.ndarray) -> None:
        """Axle centres at poses (N, 2) facing +x, or (N, 3) with headings; on the floor."""
        th = poses[:, 2] if poses.shape[1] > 2 else np.zeros(len(poses))
        q = np.zeros((len(poses), 7))
        q[:, :2] = poses[:, :2]
        q[:, 3], q[:, 6] = np.cos(th / 2), np.sin(th / 2)
        data.qpos[self.qadr] = q

    def poses(self, data: mujoco.MjData) -> np.ndarray:
        q = data.qpos[self.qadr]
        return np.c_[q[:, :2], bodies.yaw(q[:, 3:])]

    def headings(self, data: mujoco.MjData) -> np.ndarray:
        return bodies.yaw(self.quats(data))

    def positions(self, data: mujoco.MjData) -> np.ndarray:
        q = data.qpos[self.qadr]
        th = bodies.yaw(q[:, 3:])
        return q[:, :2] + self.lead * np.c_[np.cos(th), np.sin(th)]

    def velocities(self, data: mujoco.MjData) -> np.ndarray:
        return self.read_velocities(data.qpos[self.qadr], data.qvel[self.vadr])

    def read_velocities(self, q: np.ndarray, v: np.ndarray) -> np.ndarray:
        """The read point's velocity (..., N, 2) from poses q (..., N, 7), velocities (..., N, 6)
        (body angular velocity: about an upright body's z, the yaw rate)."""
        th = bodies.yaw(q[..., 3:].reshape(-1, 4)).reshape(q.shape[:-1])
        w = v[..., 5] * self.lead
        return np.stack([v[..., 0] - w * np.sin(th), v[..., 1] + w * np.cos(th)], axis=-1)

    def command(self, data: mujoco.MjData, u: np.ndarray) -> None:
        c, (q, _, wheel) = self.c, self.views(data)
        if c.control == "projection":
            v, omega = bodies.projection(bodies.forward(q[:, 3:]), u, c.projection)
        else:
            v, omega = bodies.heading(bodies.yaw(q[:, 3:]), u, c.turn_gain)
        wheel[:, 0], wheel[:, 1] = bodies.wheels(v, omega, c.wheel_radius, c.track,
                                                 c.wheel_speed)
        self.flags = np.abs(wheel) >= c.wheel_speed * (1 - 1e-9)


class Quadrotor(FreeBody):
    """The body of models/quadrotor.xml, flown at `dynamics.quadrotor.altitude` by the cascade
    of core.bodies at `dynamics.quadrotor.rate`. Its pose is (x, y, z, qw, qx, qy, qz); the
    method reads its horizontal position."""

    file, painted, gravity = "quadrotor.xml", ("frame", "rotor1", "rotor2", "rotor3",
                                               "rotor4"), True
    configure = staticmethod(_quadrotor)
    pose_size = 7

    channels = 1  # the robot: its thrust, a moment or its tilt at a limit

    def __init__(self, model: mujoco.MjModel, s: Scenario):
        super().__init__(model, s, ("thrust", "mx", "my", "mz"))
        c = s.dynamics.quadrotor
        rng = model.actuator_ctrlrange[self.act]  # (N, 4, 2)
        self._top = np.where(rng[..., 1] > 0, rng[..., 1], -rng[..., 0]) * (1 - 1e-9)
        self.z_ref = c.altitude
        self.every = max(1, round(1.0 / (c.rate * s.rates.physics_dt)))
        self.outer = max(1, round(c.rate / c.velocity_rate))  # attitude updates per outer one
        body = mujoco.mj_name2id(model, mujoco.mjtObj.mjOBJ_BODY, "r0_robot")
        T = c.thrust_to_weight * c.mass * 9.81
        self.cascade = bodies.Cascade(c.mass, model.body_inertia[body].copy(), c.altitude,
                                      c.velocity_tau, c.attitude_bandwidth,
                                      c.altitude_bandwidth, math.radians(c.tilt), T)

    def place(self, data: mujoco.MjData, poses: np.ndarray) -> None:
        """At poses (N, 2) level at the flight altitude, or (N, 7) as recorded."""
        if poses.shape[1] >= 7:
            data.qpos[self.qadr] = poses[:, :7]
            return
        q = np.zeros((len(poses), 7))
        q[:, :2], q[:, 2], q[:, 3] = poses[:, :2], self.z_ref, 1.0
        data.qpos[self.qadr] = q

    def poses(self, data: mujoco.MjData) -> np.ndarray:
        return data.qpos[self.qadr]

    def headings(self, data: mujoco.MjData) -> np.ndarray:
        return bodies.yaw(self.quats(data))

    def positions(self, data: mujoco.MjData) -> np.ndarray:
        return data.qpos[self.qadr[:, :2]]

    def velocities(self, data: mujoco.MjData) -> np.ndarray:
        return data.qvel[self.vadr[:, :2]]

    def read_velocities(self, q: np.ndarray, v: np.ndarray) -> np.ndarray:
        return v[..., :2]

    def reset(self) -> None:
        self.flags = np.zeros((len(self.act), 1), bool)
        self.updates = 0

    def limits(self, force: np.ndarray, flags: np.ndarray) -> np.ndarray:
        """Which robots had their thrust or a moment at its bound (the motors' forces
        (steps, nu) are their clamped commands), or the commanded acceleration cut to the
        tilt limit (flags (steps, N, 1)), at each step."""
        return (np.abs(force[:, self.act]) >= self._top).any(axis=2, keepdims=True) | flags

    def command(self, data: mujoco.MjData, u: np.ndarray) -> None:
        q, v, ctrl = self.views(data)
        c = self.cascade
        if self.updates % self.outer == 0:  # the velocity and altitude loops
            c.outer(q[:, :3], v[:, :3], q[:, 3:], u)
            self.flags = c.tilted[:, None]
            ctrl[:, 0] = c.thrust
        self.updates += 1
        c.inner(q[:, 3:], v[:, 3:], out=ctrl[:, 1:])


BODIES = {"point": PointMass, "unicycle": Unicycle, "quadrotor": Quadrotor}


def body(s: Scenario, model: mujoco.MjModel):
    """The scenario's body in a scene built from it."""
    return BODIES[s.dynamics.robot](model, s)


def robot_indices(model: mujoco.MjModel, n: int) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
    """qpos addresses, dof addresses and actuator ids, each (N, 2) in [x, y] order."""
    def jid(i, a):
        return mujoco.mj_name2id(model, mujoco.mjtObj.mjOBJ_JOINT, f"r{i}_{a}")

    def aid(i, a):
        return mujoco.mj_name2id(model, mujoco.mjtObj.mjOBJ_ACTUATOR, f"r{i}_v{a}")

    qadr = np.array([[model.jnt_qposadr[jid(i, a)] for a in "xy"] for i in range(n)])
    vadr = np.array([[model.jnt_dofadr[jid(i, a)] for a in "xy"] for i in range(n)])
    act = np.array([[aid(i, a) for a in "xy"] for i in range(n)])
    return qadr, vadr, act
