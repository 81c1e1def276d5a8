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
    d = settings(s)
    Lx, Ly = s.domain.size
    spec = mujoco.MjSpec.from_file(str(MODELS / "robot.xml"))
    hull = spec.geom("hull")
    radius = s.dynamics.radius
    hull.size[0] = radius
    spec.body("robot").pos = [0.0, 0.0, radius]  # resting on the floor plane
    hull.mass = d.mass
    hull.contype = hull.conaffinity = 1 if d.contact else 0
    if s.walls:  # walls (conaffinity 2) always touch the robots
        hull.contype |= 2
    for name, L in (("x", Lx), ("y", Ly)):
        spec.joint(name).range = [-d.wall_margin, L + d.wall_margin]
    for name in ("vx", "vy"):
        act = spec.actuator(name)
        act.set_to_velocity(kv=servo_gain(d.mass, d.tau))
        act.ctrlrange = [-s.team.u_max, s.team.u_max]
        act.ctrllimited = mujoco.mjtLimited.mjLIMITED_TRUE
        if d.delay > 0:  # MuJoCo's own actuator delay: a ctrl history of delay / h steps
            act.delay = d.delay
            act.nsample = math.ceil(d.delay / s.rates.physics_dt) + 2
        if d.force_limit is not None:
            act.forcerange = [-d.force_limit, d.force_limit]
            act.forcelimited = mujoco.mjtLimited.mjLIMITED_TRUE
        else:
            act.forcelimited = mujoco.mjtLimited.mjLIMITED_FALSE
    return spec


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

    _walls(spec, s)
    robot = _robot_spec(s)
    for i in range(s.team.n_robots):
        frame = spec.worldbody.add_frame()
        spec.attach(robot, prefix=f"r{i}_", frame=frame)
        spec.geom(f"r{i}_hull").rgba = [*robot_color(i), 1.0]
    return spec


WALL = "wall"  # the prefix of the walls' geom names
WALL_RGBA = [0.32, 0.32, 0.36, 1.0]


def _walls(spec: mujoco.MjSpec, s: Scenario) -> None:
    """Static boxes where the domain is occupied (cells merged into rectangles) and a rim just
    outside A, three robot radii tall; they touch robots only (contype 0, conaffinity 2)."""
    if not s.walls:
        return
    from .domains import team_region

    Lx, Ly = s.domain.size
    height = 3.0 * s.dynamics.radius
    boxes = [((x0 + x1) / 2, (y0 + y1) / 2, (x1 - x0) / 2, (y1 - y0) / 2)
             for x0, x1, y0, y1 in team_region(s)[0].boxes]
    rim = 0.5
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
    renderer reach the robots through a body, never by joint names (a body with a heading, or
    an attitude, places its own joints)."""

    heading = False  # does a pose have a heading (x, y, theta)?

    def __init__(self, model: mujoco.MjModel, n: int):
        self.qadr, self.vadr, self.act = robot_indices(model, n)

    def place(self, data: mujoco.MjData, poses: np.ndarray) -> None:
        """Put the robots at poses (N, 2) (or (N, 3) with a heading, ignored by a disc)."""
        data.qpos[self.qadr] = poses[:, :2]

    def positions(self, data: mujoco.MjData) -> np.ndarray:
        return data.qpos[self.qadr]

    def velocities(self, data: mujoco.MjData) -> np.ndarray:
        return data.qvel[self.vadr]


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
