"""A user's own coverage methods, imported by name as a user's package would be."""

from dataclasses import dataclass

import numpy as np

from mtg_mujoco.config import between, option
from mtg_mujoco.core.methods import Uniform


class Peak(Uniform):
    """Every robot heads for the model's peak at u_max; uniform coverage while the model is
    flat. Its target is uniform's (for the metrics), re-read at every sample for the peak."""

    adaptive = True

    def __init__(self, ctx, cfg):
        super().__init__(ctx, cfg)
        self.xs, self.ys, self.u_max = ctx.grid.xs, ctx.grid.ys, ctx.u_max
        self.phi_hat = None

    def density(self, phi_hat):
        self.phi_hat = phi_hat
        return super().density(phi_hat)

    def command(self, x, mu, mu_k, smc, owner):
        if not np.any(self.phi_hat > 0):
            return super().command(x, mu, mu_k, smc, owner)
        i, j = np.unravel_index(np.argmax(self.phi_hat[0]), self.phi_hat.shape[1:])
        gap = np.array([self.xs[i], self.ys[j]]) - x
        dist = np.linalg.norm(gap, axis=1, keepdims=True)
        return self.u_max * gap / np.maximum(dist, 1e-9)


class Runaway(Uniform):
    """A broken method: 70 m/s for ten ticks, then NaN."""

    def __init__(self, ctx, cfg):
        super().__init__(ctx, cfg)
        self.ticks = 0

    def command(self, x, mu, mu_k, smc, owner):
        self.ticks += 1
        u = np.full_like(x, 70.0)
        return u if self.ticks <= 10 else u * np.nan


@dataclass(frozen=True)
class OrbitConfig:
    radius: float = option(5.0, between(0.1, 1e3, "a number of metres"),
                           "radius of the circle about the centre of A [m]")
    gain: float = option(1.0, between(0, 100, "a number"), "pull toward the circle [1/s]")


class Orbit(Uniform):
    """A method with settings of its own (section `orbit`): every robot circles the centre of A
    at `orbit.radius`, pulled onto the circle with `orbit.gain`, at u_max."""

    Config = OrbitConfig
    section = "orbit"

    def __init__(self, ctx, cfg):
        super().__init__(ctx, cfg)
        self.c = np.array([ctx.grid.Lx, ctx.grid.Ly]) / 2
        self.radius, self.gain, self.u_max = cfg.radius, cfg.gain, ctx.u_max

    def command(self, x, mu, mu_k, smc, owner):
        d = x - self.c
        r = np.maximum(np.linalg.norm(d, axis=1, keepdims=True), 1e-9)
        u = np.c_[-d[:, 1], d[:, 0]] / r + self.gain * (self.radius - r) * d / r
        return self.u_max * u / np.maximum(np.linalg.norm(u, axis=1, keepdims=True), 1e-9)


@dataclass(frozen=True)
class RingConfig:
    radius: float = option(5.0, between(0.1, 1e3, "a number of metres"), "ring radius [m]")
    width: float = option(1.0, between(0.01, 100, "a number of metres"), "ring width [m]")


class Ring:
    """A field kind with keys of its own: phi = exp(-(|x - c| - radius)^2 / (2 width^2))
    about the centre c of A."""

    Config = RingConfig

    def __init__(self, cfg, duration, size):
        self.c, self.r, self.w = np.array(size) / 2, cfg.radius, cfg.width
        self.moving = False

    def __call__(self, x, t):
        return np.exp(-0.5 * ((np.linalg.norm(x - self.c, axis=1) - self.r) / self.w) ** 2)

    def on_grid(self, grid, t, xs=None, ys=None):
        X, Y = np.meshgrid(grid.xs if xs is None else xs, grid.ys if ys is None else ys,
                           indexing="ij")
        return self(np.stack([X.ravel(), Y.ravel()], 1), t).reshape(X.shape)

    def paths(self):
        return []


class Unnamed(Orbit):
    """Settings of its own, but no section to put them under."""

    section = None


from mtg_mujoco.bodies.point import IdealPoint  # noqa: E402


class Pointing(IdealPoint):
    """A backend of one's own: an ideal body with a heading, that turns at once to face where it
    was last commanded."""

    def __init__(self, p, record_steps=False):
        super().__init__(p.body_context, record_steps)

    def reset(self, x0):
        super().reset(x0)
        self.headings = np.zeros(self.n)

    def step(self, u):
        super().step(u)
        moving = np.linalg.norm(u, axis=1) > 0
        self.headings = np.where(moving, np.arctan2(u[:, 1], u[:, 0]), self.headings)


@dataclass(frozen=True)
class GeofenceConfig:
    margin: float = option(1.0, between(0.01, 100, "a number of metres"),
                           "the band along A's edge in which u's outward part is scaled [m]")


class Geofence:
    """A user's safety filter with a key of its own (`safety.margin`): within `margin` of A's
    edge, the part of u_i that points out of A is scaled by the distance left over the margin,
    so a robot slows to a stop at the edge instead of crossing it."""

    Config = GeofenceConfig

    @staticmethod
    def check(cfg, ctx):
        from mtg_mujoco.config import ConfigError

        if 2 * cfg.margin >= min(ctx.size):
            raise ConfigError("safety.margin", f"less than half of A's side ({min(ctx.size):g} "
                              "m): a band that leaves room inside", cfg.margin)

    def __init__(self, ctx, cfg):
        self.size, self.margin = np.array(ctx.size, float), cfg.margin
        self.ticks = self.scaled = 0

    def filter(self, x, u):
        u = np.array(u, float)
        low = np.clip(x / self.margin, 0.0, 1.0)  # distance to x = 0, y = 0, over the margin
        high = np.clip((self.size - x) / self.margin, 0.0, 1.0)
        out = np.where(u < 0, low, high)  # the edge each component heads for
        self.ticks += 1
        self.scaled += int(np.count_nonzero(out < 1))
        return u * out

    def summary(self):
        return {"geofence_scaled": self.scaled / max(self.ticks, 1)}

    def warnings(self):
        return []


from mtg_mujoco.bodies.base import Body  # noqa: E402


class NoHull(Body):
    """A body whose MJCF lacks the geom `hull`."""

    file = str(__import__("pathlib").Path(__file__).parent / "data" / "nohull.xml")


class Missing(Body):
    """A body whose MJCF file is not there."""

    file = "/nonexistent/robot.xml"


class Fragile(Body):
    """A body that cannot be built."""

    def __init__(self, ctx, cfg):
        raise ValueError("no such robot in stock")


class Broken:
    """A filter that returns what no robot can follow: another shape, NaN, or 70 m/s."""

    def __init__(self, ctx, cfg):
        self.ticks = 0

    def filter(self, x, u):
        self.ticks += 1
        return {1: u[:1], 2: u * np.nan, 3: 70.0 * u}[Broken.mode]


Broken.mode = 1
