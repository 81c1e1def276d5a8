"""Builds the MuJoCo scene of a Problem: models/scene.xml, the walls of its free space, and N
copies of its body's robot (MjSpec).

One robot definition serves every team size; the body sets its own values on it (bodies/), the
scene what every body shares (the hull's size and contacts, the actuators' delay). `to_xml`
writes the built team out as one MJCF file that MuJoCo's viewer opens as it is.
"""

from __future__ import annotations

import math

from .bodies.base import MODELS, WALL, contact_margin
from .colors import robot_color
from .core.bodies import G
from .gl import mujoco as _mujoco
from .problem import Problem

mujoco = _mujoco()


def _robot_spec(p: Problem):
    """One robot: the body's MJCF with the scenario's values, its hull the disc of
    `dynamics.radius` that touches the other robots (if `dynamics.contact`) and the walls."""
    d = p.body_context.mujoco
    spec = p.body.spec()
    hull = spec.geom("hull")
    hull.size[0] = p.radius
    hull.contype = hull.conaffinity = 1 if d.contact else 0
    if rimmed(p):  # walls (conaffinity 2) always touch the robots
        hull.contype |= 2
    for act in spec.actuators:
        if d.delay > 0:  # MuJoCo's own actuator delay: a ctrl history of delay / h steps
            act.delay = d.delay
            act.nsample = math.ceil(d.delay / p.h) + 2
    return spec


def build_spec(p: Problem) -> mujoco.MjSpec:
    """The whole scene as an MjSpec, sized to the problem's domain and team, and to the video's
    frames and heat-map (the `video` section)."""
    Lx, Ly = p.size
    video = p.scenario.video
    spec = mujoco.MjSpec.from_file(str(MODELS / "scene.xml"))
    spec.copy_during_attach = True  # attach copies, so one robot definition serves N robots
    spec.option.timestep = p.h
    spec.visual.global_.offwidth = video.width
    spec.visual.global_.offheight = video.height
    tex = spec.texture("heatmap")
    tex.width = tex.height = video.texture
    ground = spec.geom("ground")
    ground.pos = [Lx / 2, Ly / 2, 0.0]
    ground.size = [Lx / 2, Ly / 2, 0.1]
    # Top-down camera that frames A with a 14% margin (room for the text), at any aspect ratio.
    cam = spec.camera("top")
    aspect = video.width / video.height
    half = 0.5 * max(Ly, Lx / aspect) * 1.14
    fovy = 40.0
    cam.fovy = fovy
    cam.pos = [Lx / 2, Ly / 2, half / math.tan(math.radians(fovy / 2))]
    spec.light("sun").pos = [Lx / 2, Ly / 2, 2 * max(Lx, Ly)]

    body = p.body
    if body.gravity:  # a body that stands on the ground, or flies: gravity, ground contact
        spec.option.gravity = [0.0, 0.0, -G]
        ground.conaffinity = 4
    _walls(spec, p)
    robot = _robot_spec(p)
    for i in range(p.n_robots):
        frame = spec.worldbody.add_frame()
        spec.attach(robot, prefix=f"r{i}_", frame=frame)
        for name in body.painted:
            spec.geom(f"r{i}_{name}").rgba = [*robot_color(i), 1.0]
    if body.gravity:  # its hull's contacts, counted in C: with anything, and with walls
        for i in range(p.n_robots):
            for name, ref in (("touch", None), ("walls", "world")):
                sensor = spec.add_sensor(name=f"r{i}_{name}", type=mujoco.mjtSensor.mjSENS_CONTACT,
                                         objtype=mujoco.mjtObj.mjOBJ_GEOM, objname=f"r{i}_hull")
                if ref is not None:
                    sensor.reftype, sensor.refname = mujoco.mjtObj.mjOBJ_BODY, ref
                sensor.intprm[:3] = [1, 0, 1]  # data "found": the number of contacts
    return spec


WALL_RGBA = [0.32, 0.32, 0.36, 1.0]
def _walls(spec: mujoco.MjSpec, p: Problem) -> None:
    """Static boxes where the domain is occupied (cells merged into rectangles) and a rim about
    A, three robot radii taller than the robots go (`body.height`: a quadrotor's altitude);
    they touch robots only (contype 0, conaffinity 2), from `contact_margin` out. With walls
    the rim is A's edge; on the empty rectangle it is the backstop `dynamics.wall_margin`
    beyond it (no rim for a body whose own joints are the backstop: `body.fenced`)."""
    if not rimmed(p):
        return
    Lx, Ly = p.size
    height = 3.0 * p.radius + p.body.height  # above the discs, and above a quadrotor
    boxes = [((x0 + x1) / 2, (y0 + y1) / 2, (x1 - x0) / 2, (y1 - y0) / 2)
             for x0, x1, y0, y1 in p.domain.boxes] if p.walls else []
    out = 0.0 if p.walls else p.scenario.dynamics.wall_margin + p.radius  # the rim's inner face
    rim, margin = 0.5, contact_margin(p.u_max, p.radius)
    w, hx, hy = out + rim / 2, Lx / 2 + out + rim, Ly / 2 + out  # closed at the corners
    boxes += [(Lx / 2, -w, hx, rim / 2), (Lx / 2, Ly + w, hx, rim / 2),
              (-w, Ly / 2, rim / 2, hy), (Lx + w, Ly / 2, rim / 2, hy)]
    for k, (x, y, sx, sy) in enumerate(boxes):
        g = spec.worldbody.add_geom()
        g.name = f"{WALL}{k}"
        g.type = mujoco.mjtGeom.mjGEOM_BOX
        g.pos = [x, y, height / 2]
        g.size = [sx, sy, height / 2]
        g.contype, g.conaffinity = 0, 2
        g.margin = margin
        g.rgba = WALL_RGBA


def rimmed(p: Problem) -> bool:
    """Does the scene have walls (the domain's, or a rim about A as a backstop)?"""
    return p.walls or not p.body.fenced


def build_model(p: Problem) -> mujoco.MjModel:
    return build_spec(p).compile()


def to_xml(p: Problem) -> str:
    """The problem's whole scene (ground, camera, N robots) as one self-contained MJCF text."""
    spec = build_spec(p)
    spec.compile()
    return spec.to_xml()
