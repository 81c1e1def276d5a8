"""What a robot body is: its settings, its MJCF, the mapping from a method's velocity command u
to its actuators, its ideal twin, its pose and the measures it adds to a run's tracking.

A body is built once per Problem as `Body(ctx, cfg)`: `ctx` (a `BodyContext`: the team, the
rates, the MuJoCo backend's settings, the free space) and `cfg`, an instance of its `Config`
(its keys go under `dynamics.<section>`, the section its `section` attribute or its registered
name) or None. The scene attaches `spec()` once per robot; the MuJoCo backend drives the
compiled team through `driver(model)`; the ideal backend runs `ideal()`. It is registered in
`mtg_mujoco.registry.BODIES` (or named as "package.module:Class" in `dynamics.robot`).

Every body's MJCF has a geom named `hull`: the disc (sphere) of radius `dynamics.radius` that
touches the other robots and the walls, and that the safety filter keeps apart. Nothing here
imports MuJoCo; a body's MuJoCo parts import it where they run.
"""

from __future__ import annotations

from dataclasses import dataclass, field
from importlib import resources
from pathlib import Path
from typing import Any, NamedTuple

import numpy as np

from ..checks import whole
from ..config import ConfigError
from ..core.domain import Domain, slide
from ..core.metrics import Totals
from ..dynamics import MujocoConfig

MODELS = Path(str(resources.files("mtg_mujoco") / "models"))
IMPACT = 0.01  # s: the walls' contact margin per m/s of u_max (see contact_margin)
WIDEST = 0.2  # the widest contact margin, in robot radii (starts are 1.25 radii clear)
WALL = "wall"  # the prefix of the walls' geom names in a built scene


def contact_margin(u_max: float, radius: float) -> float:
    """How far from a wall a robot's contact with it begins [m]: IMPACT u_max, at most WIDEST
    radii. MuJoCo's contacts are soft: a disc that meets a wall head-on at v presses about
    v / (e omega) into it before it stops (a critically damped spring, omega = 51 rad/s at the
    default solref's time constant of 0.02 s: 7.5 mm at 1 m/s), where pressing on at rest
    takes 0.6 mm. The contact begins half a time constant per m/s out (1 cm at 1 m/s), so the
    hull stops short of the wall itself; a wider margin would start robots inside it and
    narrow the corridors, so faster robots (above 5 m/s at a radius of 0.25 m) may press into
    a wall, which `wall_depth` then shows. The ideal backend counts contacts from the same
    distance."""
    return min(IMPACT * u_max, WIDEST * radius)


@dataclass(frozen=True)
class BodyContext:
    """What a body may know of the problem and the team, as plain parameters."""

    n_robots: int
    radius: float  # of the hull [m]
    u_max: float  # m/s
    physics_dt: float  # h [s]
    control_dt: float  # the hold of u [s]
    backend: str  # the backend it runs on: "mujoco", "ideal", or one of the user's
    size: tuple[float, float] = (20.0, 20.0)  # [Lx, Ly] of A [m]
    mujoco: MujocoConfig = field(default_factory=MujocoConfig)  # the MuJoCo backend's keys
    region: Domain | None = None  # the free space the team covers, with walls (None: all of A)
    wall_margin: float = 0.5  # the backstop on the empty rectangle: this far beyond A [m]

    @property
    def substeps(self) -> int:
        """Physics steps per control period."""
        return round(self.control_dt / self.physics_dt)


class Body:
    """A robot body (see the module's docstring); subclasses set what differs."""

    Config: type | None = None
    section: str | None = None  # the key its settings go under, beside dynamics' own
    file = "robot.xml"  # its MJCF: a name in the package's models/, or a path
    painted: tuple[str, ...] = ("hull",)  # geoms drawn in each robot's colour
    gravity = False  # stands on the ground or flies: gravity, ground contact, contact sensors
    pose: tuple[str, ...] = ("x", "y")  # the columns of its pose (a run keeps wider ones)
    fenced = False  # its MJCF keeps it within wall_margin of A (else the scene adds a rim)

    def __init__(self, ctx: BodyContext, cfg: Any = None):
        self.ctx, self.cfg = ctx, cfg

    @property
    def lead(self) -> float:
        """How far ahead of its centre the point a method reads and commands is [m]."""
        return 0.0

    @property
    def holonomic(self) -> bool:
        """Does the point it reads move in any direction it is commanded, at once? A safety
        filter's corrections assume it (they are velocities of that point)."""
        return True

    @staticmethod
    def default_filter(cfg: Any) -> str:
        """The safety filter a run gets with `safety.kind: auto` (none: the point mass, a disc
        that slides past a teammate and along a wall)."""
        return "none"

    @property
    def height(self) -> float:
        """How high above the ground it goes [m] (the walls are built that much taller)."""
        return 0.0

    @property
    def unstable_keys(self) -> str:
        """The keys most likely at fault when its simulation goes unstable (said in the error)."""
        return "dynamics.tau against rates.physics_dt"

    def spec(self):
        """One robot's MjSpec with the scenario's values set on it (`configure`)."""
        from ..gl import mujoco

        spec = mujoco().MjSpec.from_file(str(self.path))
        self.configure(spec)
        return spec

    @property
    def path(self) -> Path:
        """Its MJCF file: `file` as a path, or a name in the package's models/."""
        path = Path(self.file)
        return path if path.is_absolute() or path.is_file() else MODELS / path

    def verify(self) -> None:
        """Before a run on MuJoCo: its MJCF is there, has a geom named `hull` and compiles with
        the scenario's values (else ConfigError naming `dynamics.robot`)."""
        where = type(self).__name__
        if type(self).spec is Body.spec and not self.path.is_file():
            raise ConfigError("dynamics.robot", f"a body whose MJCF file exists ({where}.file "
                              f"is {self.path})")
        try:
            spec = self.spec()
        except ConfigError:
            raise
        except Exception as e:  # noqa: BLE001 - a user's MJCF or configure may fail anyhow
            raise ConfigError("dynamics.robot", f"a body whose MJCF loads ({where}: "
                              f"{_first(e)})") from None
        hull = spec.geom("hull")
        if hull is None:
            raise ConfigError("dynamics.robot", f"a body whose MJCF has a geom named `hull` "
                              f"(the disc that touches and is kept apart; {where} has none)")
        hull.size[0] = self.ctx.radius  # as the scene sets it
        try:
            spec.compile()
        except Exception as e:  # noqa: BLE001
            raise ConfigError("dynamics.robot", f"a body whose MJCF compiles with the scenario's "
                              f"values ({where}: {_first(e)})") from None

    def configure(self, spec) -> None:
        """Set the scenario's values on one robot's MjSpec (the hull's size, contacts and the
        actuators' delay are the scene's)."""

    def driver(self, model):
        """The body's team in a compiled scene (robots prefixed r0_, r1_, ...): its coordinates,
        its own controller from u to its actuators, its pose; see `PointDriver`."""
        raise NotImplementedError(f"{type(self).__name__} has no MuJoCo model")

    def ideal(self, record_steps: bool = False):
        """Its ideal twin (the ideal backend): x_dot = u unless the body says otherwise."""
        return IdealPoint(self.ctx, record_steps)

    def measures(self, poses: np.ndarray, dt: float) -> dict[str, float]:
        """What its poses (n + 1, N, P) at the control ticks add to a run's tracking."""
        return {}


def _first(e: BaseException) -> str:
    text = str(e).strip().splitlines()
    return f"{type(e).__name__}: {text[0]}" if text else type(e).__name__


class Crash(NamedTuple):
    """A robot that crashed: it stays where it fell, its motors off, for the rest of the run."""

    robot: int
    t: float  # [s] since reset
    speed: float  # [m/s] at the impact
    how: str  # what it met ("the floor", ...)

    def __str__(self) -> str:
        return (f"robot {self.robot} crashed at t = {self.t:.2f} s: {self.how} at "
                f"{self.speed:.2f} m/s; its motors are off from then on and it lies where it "
                "fell")


class Driver:
    """The body's team in a compiled scene (robots prefixed r0_, r1_, ...), which the MuJoCo
    backend steps and the renderer places; a body's `driver(model)` makes one. The backend
    indexes MjData with `qadr`, `vadr` and `act`, and records every physics step: a body with
    a controller of its own (`every` > 0) is read back through `read_velocities` and `limits`
    from the steps' qpos, qvel, actuator forces and the `flags` its `command` set."""

    every = 0  # physics steps between its controller's updates (0: u goes to its actuators)
    channels = 2  # what can be at a limit, per robot (Totals.channels): servos, wheels
    limit: float | None = None  # with every 0: the actuator force bound counted as saturation
    qadr: np.ndarray  # (N, k) qpos addresses of each robot's coordinates
    vadr: np.ndarray  # (N, k) its dof addresses
    act: np.ndarray  # (N, a) its actuator ids
    flags: np.ndarray  # (N, channels) bools: a limit its controller met at its last update
    crashes: tuple[Crash, ...] | list[Crash] = ()  # the robots that crashed since reset

    def reset(self) -> None:
        """A new run: its controller's state (the flags: none at a limit)."""
        self.flags = np.zeros((len(self.act), self.channels), bool)

    def place(self, data, poses: np.ndarray) -> None:
        """Put the robots at poses (N, 2) (starts) or (N, P) (a run's recorded poses)."""
        raise NotImplementedError

    def poses(self, data) -> np.ndarray:
        """Each robot's pose (N, P), P the body's `pose` columns."""
        raise NotImplementedError

    def positions(self, data) -> np.ndarray:
        """The point a method reads (N, 2)."""
        raise NotImplementedError

    def velocities(self, data) -> np.ndarray:
        """That point's velocity (N, 2)."""
        raise NotImplementedError

    def headings(self, data) -> np.ndarray | None:
        """Each robot's heading (N,) [rad], or None for a body without one."""
        return None

    def command(self, data, u: np.ndarray) -> None:
        """Write what its actuators get for the commands u (N, 2) into data.ctrl (its
        controller, run every `every` physics steps; once a hold with `every` 0)."""
        raise NotImplementedError

    def read_velocities(self, q: np.ndarray, v: np.ndarray) -> np.ndarray:
        """The read point's velocity (..., N, 2) from recorded q = qpos[qadr] and
        v = qvel[vadr] (..., N, k)."""
        return v[..., :2]

    def limits(self, force: np.ndarray, flags: np.ndarray) -> np.ndarray:
        """Which channels were at a limit at each recorded step, from the actuator forces
        (steps, nu) and the flags (steps, N, channels)."""
        return flags

    def unstable(self, data) -> str | None:
        """Why its robots' motion makes no sense any more (a controller that lost them), or
        None; asked after every hold."""
        return None


def check_rate(rate: float, key: str, ctx: BodyContext) -> None:
    """A controller rate whose period is a whole number of physics steps and divides the
    control period (so that it keeps its rate across the ticks); refused, not rounded."""
    h, dt = ctx.physics_dt, ctx.control_dt
    n = round(dt / h)  # physics steps a control period
    if not (whole(1.0 / rate, h) and n % round(1.0 / (rate * h)) == 0):
        rates = ", ".join(f"{1 / (j * h):g}" for j in range(1, n + 1) if n % j == 0)
        raise ConfigError(key, "a rate whose period is a whole number of physics steps "
                          f"(rates.physics_dt = {h:g} s) and divides rates.control_dt = "
                          f"{dt:g} s: one of {rates} Hz", rate)


class FreeDriver(Driver):
    """Robots on free joints (prefix r{i}_, joint `root`): their pose (x, y, z, quaternion)."""

    def __init__(self, model, n: int, actuators: tuple[str, ...]):
        from ..gl import mujoco as load

        mj = load()

        def jid(i):
            return mj.mj_name2id(model, mj.mjtObj.mjOBJ_JOINT, f"r{i}_root")

        self.qadr = np.array([model.jnt_qposadr[jid(i)] for i in range(n)])[:, None] + \
            np.arange(7)  # (N, 7): x, y, z, qw, qx, qy, qz
        self.vadr = np.array([model.jnt_dofadr[jid(i)] for i in range(n)])[:, None] + \
            np.arange(6)  # (N, 6): world linear velocity, body angular velocity
        self.act = np.array([[mj.mj_name2id(model, mj.mjtObj.mjOBJ_ACTUATOR, f"r{i}_{a}")
                              for a in actuators] for i in range(n)])
        # the robots' coordinates lie in order (as attached), so (N, per robot) views of them
        # serve the controllers, which read and write them at hundreds of Hz
        nq, nv, nu = model.nq // n, model.nv // n, model.nu // n
        assert model.nq == n * nq and model.nv == n * nv and model.nu == n * nu \
            and np.array_equal(self.qadr[:, 0], nq * np.arange(n)) \
            and np.array_equal(self.vadr[:, 0], nv * np.arange(n)) \
            and np.array_equal(self.act, nu * np.arange(n)[:, None] + np.arange(nu)), \
            "unexpected coordinate order"
        self.shapes = (n, nq), (n, nv), (n, nu)

    def views(self, data) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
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

    def quats(self, data) -> np.ndarray:
        return data.qpos[self.qadr[:, 3:]]


class Confine:
    """Where an ideal twin's robots are stopped, as MuJoCo's are, and its wall contacts counted
    as MuJoCo counts them. With walls, a move of a centre into one keeps its part along it
    (`slide`: the centres never enter); on the empty rectangle a centre stops
    `dynamics.wall_margin` beyond A (the backstop of every backend: the point mass's joint
    ranges, the other bodies' rim). A disc is on a wall while its centre is within radius +
    `contact_margin` of one (read at the control ticks), `wall_depth` being as on MuJoCo the
    deepest into that margin (beyond it, the disc overlaps the wall)."""

    def __init__(self, ctx: BodyContext):
        self.region, self.dt = ctx.region, ctx.control_dt
        m = ctx.wall_margin
        self.lo, self.hi = np.array([-m, -m]), np.array(ctx.size, float) + m
        self.margin = contact_margin(ctx.u_max, ctx.radius)
        self.reach = ctx.radius + self.margin  # a centre nearer a wall than this touches it
        if self.region is not None:
            self.near = self.reach + float(np.hypot(*self.region.h))  # a cell's centre within

    def move(self, x: np.ndarray, step: np.ndarray) -> np.ndarray:
        """The centres x (N, 2) moved by step (N, 2), stopped where a wall or the backstop is."""
        if self.region is not None:
            return slide(self.region, x, step)
        return self.stop(x + step)

    def stop(self, x: np.ndarray) -> np.ndarray:
        """Centres x (N, 2) held within the backstop (x itself where every one is)."""
        if np.any(x < self.lo) or np.any(x > self.hi):
            return np.clip(x, self.lo, self.hi)
        return x

    def touch(self, x: np.ndarray, totals: Totals) -> None:
        """The wall contacts of the discs at centres x (N, 2), over the hold that ended."""
        d = self.region
        if d is None:
            return
        c = d.cells(x)
        near = d.distance[c[:, 0], c[:, 1]] < self.near  # most are far from any wall
        if not near.any():
            return
        gap = float(d.clearance(x[near]).min())
        if gap < self.reach:
            totals.wall_contact_time += self.dt
            totals.wall_depth = max(totals.wall_depth, self.reach - gap)


class IdealPoint:
    """x_dot = u integrated exactly over the hold: the paper's integrator assumption (and a
    quadrotor's ideal: its horizontal position), stopped by the walls and the backstop
    (`Confine`)."""

    headings = None

    def __init__(self, ctx: BodyContext, record_steps: bool = False):
        self.n, self.dt, self.substeps = ctx.n_robots, ctx.control_dt, ctx.substeps
        self.record = record_steps
        self.confine = Confine(ctx)

    @property
    def poses(self) -> np.ndarray:
        return self.positions

    def reset(self, x0: np.ndarray) -> None:
        self.positions = np.array(x0, dtype=float)
        self.velocities = np.zeros_like(self.positions)
        self.totals = Totals()
        self.steps = [] if self.record else None

    def step(self, u: np.ndarray) -> None:
        u, x = np.asarray(u, float), self.positions
        if self.confine.region is None:
            new = x + self.dt * u
            held = self.confine.stop(new)
            self.velocities = np.array(u) if held is new else (held - x) / self.dt
            new = held
        else:
            new = self.confine.move(x, self.dt * u)
            self.velocities = (new - x) / self.dt
        self.positions = new
        self.confine.touch(new, self.totals)
        if self.steps is not None:
            self.steps.append(np.repeat(self.velocities[None], self.substeps, axis=0))

    def warnings(self) -> list[str]:
        return []
