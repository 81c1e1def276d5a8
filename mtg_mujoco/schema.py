"""The scenario's schema: its sections, their keys, defaults, units and ranges, as frozen
dataclasses; nothing here reads a file or builds anything.

A section whose keys beyond its own depend on a kind (`Tagged`: the field's kind, the domain's,
the safety filter's, the robot backend's) holds that kind's settings in `own`, an instance of the
kind's `Config`. A section that holds plug-ins' own sections (the methods' beside the scenario's,
the bodies' beside the dynamics' keys) keeps them as (section, settings) pairs and reads them as
attributes (`s.gaps`, `s.dynamics.unicycle`). Registries are consulted lazily, when a section is
made, never when this module is imported. Loading (YAML, overrides, coercion) is scenario.py's;
the checks of one key against another are checks.py's, and those that must build something are
the Problem's.
"""

from __future__ import annotations

import dataclasses
import math
import re
from dataclasses import dataclass
from typing import Any, Literal

from .config import (
    NONNEG,
    POSITIVE,
    SEED,
    TAU_FORGET,
    UNIT_CLOSED_OPEN,
    between,
    option,
    optional,
)
from .registry import BACKENDS, BODIES, DOMAINS, FIELDS, FILTERS, METHODS, Registry

_opt, _f = optional, option


class Names:
    """The check of a key that names plug-ins of `registry` (one, or a list with `many`): a
    registered name or an importable "package.module:Class". `ok(v, resolve=False)` only asks
    for names, importing nothing (what a stored record is read with: whether what it names can
    still be had is said when it is run again)."""

    def __init__(self, registry: Registry, many: bool = False, also: tuple[str, ...] = ()):
        self.registry, self.many, self.also = registry, many, also

    def ok(self, v: Any, resolve: bool = True) -> bool:
        names = v if self.many else [v]
        if not resolve:  # a record names what it ran with; a Problem says if it is gone
            return all(isinstance(n, str) and n for n in names)
        return all(n in self.also or n in self.registry for n in names)

    def text(self, v: Any) -> str:
        names = v if self.many else [v]
        for name in names:  # an entry point that cannot be imported says why
            if isinstance(name, str) and ":" in name and name not in self.registry:
                return "an importable entry point: " + self.registry.why(name)
        choices = self.registry.choices()
        if self.also:
            choices = "one of " + ", ".join(repr(a) for a in self.also) + ", " + \
                choices[len("one of "):]
        return ("a list of " if self.many else "") + choices


AT_LEAST_1 = (lambda v: v >= 1, "an integer >= 1")


def MULTIPLE_16_UP_TO(hi: int):  # noqa: N802 - reads like the other checks
    return (lambda v: 16 <= v <= hi and v % 16 == 0,
            f"a multiple of 16 (H.264 macroblocks) in [16, {hi}]")


PAIR_SIZE = (lambda v: all(0.1 <= x <= 1e4 for x in v), "two numbers [Lx, Ly] in [0.1, 1e4] m")
NAME = (lambda v: re.fullmatch(r"[A-Za-z0-9][A-Za-z0-9._-]{0,99}", v) is not None,
        "a plain file name of letters, digits, '.', '_' and '-' (at most 100)")


class Raw:
    """A plug-in's settings kept as the data they were written as, because reading them would
    mean importing code outside the package (a stored record is read without running any):
    read as attributes, written back as they are. A Problem resolves them (scenario.resolve)."""

    def __init__(self, data: dict):
        self.data = dict(data)

    def __getattr__(self, name: str) -> Any:
        try:
            return self.__dict__["data"][name]
        except KeyError:
            raise AttributeError(name) from None

    def __eq__(self, other: object) -> bool:
        return isinstance(other, Raw) and other.data == self.data

    def __hash__(self) -> int:
        return hash(repr(sorted(self.data.items())))

    def __repr__(self) -> str:
        return f"Raw({self.data!r})"


def asdict(cfg: Any) -> dict:
    """A section's settings as a mapping (a dataclass's fields, or a Raw's data)."""
    return dict(cfg.data) if isinstance(cfg, Raw) else dataclasses.asdict(cfg)


class Plugins:
    """A section that also holds plug-ins' own sections: `PLUGINS` = (the attribute holding the
    (section, settings) pairs, the registry, the key that names those in use, the key after which
    they are written)."""

    PLUGINS: tuple[str, Registry, str, str]

    def __getattr__(self, name: str) -> Any:
        attr = type(self).PLUGINS[0]
        for section, cfg in self.__dict__.get(attr, ()):
            if section == name:
                return cfg
        raise AttributeError(f"{type(self).__name__!r} object has no attribute {name!r}")


def sections(reg: Registry, named: Any, resolve: bool = True) -> dict[str, type | None]:
    """Plug-ins' own sections: section -> Config, for every registered plug-in with settings and
    every entry point `named` (a str or a list); a plug-in's section is its `section` attribute,
    or its registered name. With `resolve` false, only the package's own entries are imported
    (those outside it map their registered name to None: settings kept as data)."""
    names = list(reg.names())
    named = [named] if isinstance(named, str) else named
    if isinstance(named, list | tuple):
        names += [m for m in named if isinstance(m, str) and m not in names]
    out: dict[str, type | None] = {}
    for name in names:
        if not resolve and not reg.trusted(name):
            if name in reg.names():
                out.setdefault(name, None)
            continue
        try:
            cls = reg.get(name)
        except KeyError:
            continue  # the key naming it says why
        config = reg.config(name)
        if config is not None:
            out.setdefault(getattr(cls, "section", None) or name, config)
    return out


class Tagged:
    """A section whose keys beyond its own depend on its kind (`TAG`: the key that names the
    kind and the registry of kinds): `own` holds that kind's settings (an instance of its
    `Config`, or None for a kind without any), read through as attributes (s.field.file)."""

    TAG: tuple[str, Registry]

    def __post_init__(self):
        if self.own is None:  # the kind's defaults (the registry is read now, not at import)
            key, reg = self.TAG
            kind = getattr(self, key)
            config = reg.config(kind) if kind in reg else None
            if config is not None:
                object.__setattr__(self, "own", config())

    def __getattr__(self, name: str) -> Any:
        own = self.__dict__.get("own")
        if isinstance(own, Raw) and name in own.data:
            return own.data[name]
        if own is not None and not isinstance(own, Raw) and \
                name in {f.name for f in dataclasses.fields(own)}:
            return getattr(own, name)
        if isinstance(self, Plugins):
            return Plugins.__getattr__(self, name)
        raise AttributeError(f"{type(self).__name__!r} of this kind has no key {name!r}")

    def data(self) -> dict:
        """Its keys and its kind's, as one mapping (as written in a scenario file)."""
        hidden = {f.name for f in dataclasses.fields(self) if f.metadata.get("hidden")}
        out = {}
        for f in dataclasses.fields(self):
            if f.name not in hidden:
                out[f.name] = data(getattr(self, f.name))
            if isinstance(self, Plugins) and f.name == self.PLUGINS[3]:
                out.update({sec: asdict(cfg) for sec, cfg in getattr(self, self.PLUGINS[0])})
        if self.own is not None:
            out.update(asdict(self.own))
        return out


def data(v: Any) -> Any:
    """A section, a plug-in's settings or a plain value as plain data."""
    if isinstance(v, Tagged | Scenario):
        return v.data()
    if isinstance(v, Raw):
        return dict(v.data)
    return dataclasses.asdict(v) if dataclasses.is_dataclass(v) else v


OWN = dataclasses.field(default=None, metadata={"hidden": True})  # a Tagged section's own keys


def _plugins():
    return dataclasses.field(default=(), metadata={"hidden": True})


@dataclass(frozen=True)
class Comm:
    kind: Literal["all", "none", "disk"] | None = _f(
        None, None, "who hears whom: all (a complete graph) | none | disk (null: model.sharing "
        "decides, without the message model); period, delay and drop apply to all and disk")
    radius: float = _f(5.0, between(0, 1e5, "a number of metres"), "disk: range [m]",
                       needs={"kind": ("disk",)})
    period: float | None = _f(None, _opt(POSITIVE), "seconds between messages, a whole number "
                              "of sample periods (null: every sample)",
                              needs={"kind": ("all", "disk")})
    delay: float = _f(0.0, between(0, 1e3, "a number of seconds"), "message latency [s], a "
                      "whole number of sample periods", needs={"kind": ("all", "disk")})
    drop: float = _f(0.0, UNIT_CLOSED_OPEN, "probability that a message is lost (seeded)",
                     needs={"kind": ("all", "disk")})
    coverage: Literal["shared", "exchanged"] = _f(
        "shared", None, "shared: every robot knows the team's C_k | exchanged: each robot its "
        "own, plus the latest of each other robot's it has heard of (in the same messages)")
    zeta: float = _f(0.0, between(0, 1e3, "a number in 1/s"), "parameter consensus gain: each "
                     "robot's a_hat is pulled toward the a_hat its neighbours last sent, "
                     "-zeta sum_j (a_i - a_j) (0: off)")


@dataclass(frozen=True)
class Team:
    n_robots: int = _f(4, between(1, 256), "N")
    u_max: float = _f(1.0, between(1e-3, 100, "a number"), "speed limit |u_i| in m/s")
    initial_positions: tuple[tuple[float, float], ...] | None = _f(
        None, None, "explicit [[x, y], ...] in m, or null for seeded uniform random starts"
    )
    clearance: float = _f(
        0.03, (lambda v: 0 <= v < 0.25, "a number in [0, 0.25)"),
        "random starts keep this fraction of L away from the symmetry lines",
    )
    comm: Comm = _f(factory=Comm)


@dataclass(frozen=True)
class Rates:
    physics_dt: float = _f(0.002, POSITIVE, "MuJoCo step h in s")
    control_dt: float = _f(0.1, POSITIVE, "high-level control period in s (zero-order hold)")
    sample_rate: float = _f(2.0, POSITIVE, "f_s: measurement + model update rate in Hz")


@dataclass(frozen=True)
class Domain(Tagged):
    """A = [0, Lx] x [0, Ly] and the free space in it; each kind's own keys in domains.py."""

    TAG = ("kind", DOMAINS)
    kind: str = _f("rectangle", Names(DOMAINS), "the free space: rectangle (all of A) | "
                   "polygon (outline, holes) | map (an occupancy file)")
    size: tuple[float, float] = _f((20.0, 20.0), PAIR_SIZE, "[Lx, Ly] in m")
    grid: int = _f(100, between(2, 1000), "G: cells per axis of the cell-centred grid")
    own: Any = OWN


@dataclass(frozen=True)
class Field(Tagged):
    """phi: the truth the robots sample. Each kind's own keys are in mtg_mujoco/fields.py."""

    TAG = ("kind", FIELDS)
    kind: str = _f("bumps", Names(FIELDS), "what phi is: a registered field kind (bumps, "
                   "random, family, grid, python)")
    noise_std: float = _f(0.0, between(0, 1e3, "a number"), "sigma_n of additive measurement "
                          "noise")
    own: Any = OWN


@dataclass(frozen=True)
class Model:
    n_basis: int = _f(10, between(2, 30), "n_b: RBF centres per axis (m = n_b^2; an m x m "
                      "eigen-decomposition per sample)")
    width: float = _f(1.0, between(1e-2, 100, "a number"),
                      "w_b: RBF width as a multiple of the centre spacing")
    alpha: float = _f(1.0, between(1e-6, 1e6, "a number"), "adaptation gain")
    tau_forget: float = _f(math.inf, TAU_FORGET, "tau_f: forgetting time constant in s")
    sharing: Literal["pooled", "per_robot"] = _f("pooled", None, "who shares Gamma, lambda")
    integrator: Literal["exact", "backward_euler"] = _f("exact", None, "a_hat ODE integrator")
    cells: int | None = _f(None, _opt(between(1, 100)), "C: Gamma and lambda kept per cell of "
                           "a C x C grid over A and summed so that every sampled cell weighs "
                           "the same (null: every sample weighs the same)")
    forget: Literal["time", "residual"] = _f(
        "time", None, "time: forgetting by tau_forget alone | residual: also a cell's past "
        "samples, by the share 1 - exp(-(r / (scale max |phi_i|))^2) for a new sample's "
        "innovation r there (needs cells)")
    scale: float = _f(0.1, between(1e-6, 1e3, "a number"), "the innovation, a multiple of the "
                      "largest |phi_i| sampled, that forgets 1 - 1/e of a cell (forget: "
                      "residual)", needs={"forget": ("residual",)})


@dataclass(frozen=True)
class Target:
    floor: float = _f(0.01, UNIT_CLOSED_OPEN, "eps: mu >= eps * max(phi_hat) before normalising")


@dataclass(frozen=True)
class Safety(Tagged):
    """The filter between a method's commands and the robots; cbf's keys in core/safety.py."""

    TAG = ("kind", FILTERS)
    kind: str = _f("auto", Names(FILTERS, also=("auto", "none")), "the filter between a "
                   "method's commands and the robots: auto (the body's own choice: cbf for the "
                   "unicycle, which cannot slide past a teammate or a wall, and the "
                   "quadrotor, since a real one that touches a teammate in flight crashes; none "
                   "for the point mass) | none | cbf (control barrier functions) | a "
                   "registered filter")
    own: Any = OWN


@dataclass(frozen=True)
class Ergodic:
    n_coeffs: int = _f(10, between(1, 100), "K: cosine wave numbers per axis (laplacian: the "
                       "first K^2 eigenfunctions)")
    basis: Literal["cosine", "laplacian"] | None = _f(
        None, None, "f_k: cosine (of the rectangle A) | laplacian (the Neumann eigenfunctions "
        "of the free space) | null: cosine on an empty rectangle, laplacian otherwise")
    s_k: Literal["paper", "integral"] = _f("paper", None, "S_k = C_k - N t mu_k | - N int mu_k")
    boundary: Literal["reflect", "none"] = _f("reflect", None, "outward u of a robot outside A")


@dataclass(frozen=True)
class Dynamics(Tagged, Plugins):
    """How the robots realise the commands: the body, and the backend it runs on. The MuJoCo
    backend's keys are in dynamics.py, each body's (under its name) in mtg_mujoco/bodies/."""

    TAG = ("backend", BACKENDS)
    PLUGINS = ("bodies", BODIES, "robot", "robot")
    backend: str = _f("mujoco", Names(BACKENDS), "robot dynamics: a registered backend "
                      "(mujoco: the body's MJCF | ideal: its ideal twin)")
    radius: float = _f(0.25, between(1e-3, 10, "a number"), "robot radius in m")
    robot: str = _f("point", Names(BODIES), "the body: point (a disc on two slide joints) | "
                    "unicycle (differential drive) | quadrotor (flown at a fixed altitude) | a "
                    "registered body")
    wall_margin: float = _f(0.5, between(0, 100, "a number"), "the backstop on the empty "
                            "rectangle: how far beyond A a robot's centre may go in m (the "
                            "point mass's joint range, a rim of walls, the ideal's limit)")
    own: Any = OWN
    # each registered body's settings, (section, Config instance), read as s.dynamics.unicycle
    bodies: tuple[tuple[str, Any], ...] = _plugins()

    def __post_init__(self):
        Tagged.__post_init__(self)
        if not self.bodies:
            made = tuple((sec, cfg()) for sec, cfg in sections(BODIES, self.robot).items()
                         if cfg is not None)
            object.__setattr__(self, "bodies", made)

    def settings(self, section: str) -> Any:
        """A body's own settings (None for a body without any)."""
        return dict(self.bodies).get(section)


@dataclass(frozen=True)
class Video:
    enabled: bool = _f(True, None, "write video_<method>.mp4")
    width: int = _f(640, MULTIPLE_16_UP_TO(3840), "pixels")
    height: int = _f(480, MULTIPLE_16_UP_TO(2160), "pixels")
    fps: float = _f(15.0, between(0.01, 240, "a number"), "video frames per second")
    speed: float = _f(15.0, POSITIVE, "simulated seconds per video second")
    shadows: bool = _f(False, None, "shadows (slow on a CPU)")
    heatmap: Literal["model", "target", "truth"] = _f("model", None, "what the heat-map on "
                                                      "the ground shows")
    trail: float = _f(30.0, NONNEG, "trail and sample-marker length in s (at most 240 / N s "
                      "for teams of more than 8 robots, to stay readable)")
    texture: int = _f(128, between(2, 2048), "heat-map texture size in texels")
    layout: Literal["separate", "side_by_side"] = _f(
        "separate", None, "one video per method, or one with every method side by side")


@dataclass(frozen=True)
class Scenario(Plugins):
    PLUGINS = ("plugins", METHODS, "methods", "target")
    name: str = _f("scenario", NAME, "run name (also the default run folder's)")
    duration: float = _f(300.0, POSITIVE, "T in s")
    seed: int = _f(0, SEED, "seed of the initial positions and of the noise")
    methods: tuple[str, ...] = _f(("adaptive", "uniform"), Names(METHODS, many=True),
                                  "methods to compare (registered names)")
    domain: Domain = _f(factory=Domain)
    team: Team = _f(factory=Team)
    rates: Rates = _f(factory=Rates)
    field: Field = _f(factory=Field)
    model: Model = _f(factory=Model)
    target: Target = _f(factory=Target)
    safety: Safety = _f(factory=Safety)
    ergodic: Ergodic = _f(factory=Ergodic)
    dynamics: Dynamics = _f(factory=Dynamics)
    video: Video = _f(factory=Video)
    # The methods' own sections (gaps, lawnmower, voronoi, and those of methods of one's own):
    # (section, its Config instance) in registry order; read as s.gaps, s.lawnmower, ...
    plugins: tuple[tuple[str, Any], ...] = _plugins()

    @property
    def filter_kind(self) -> str:
        """The filter that runs: `safety.kind`, with auto resolved by the body (its
        `default_filter`; auto where the body cannot be had, as in a record not resolved)."""
        kind = self.safety.kind
        if kind != "auto":
            return kind
        try:
            cls = BODIES.get(self.dynamics.robot)
        except Exception:  # noqa: BLE001 - a record's plug-in: the Problem names it
            return kind
        choose = getattr(cls, "default_filter", None)
        if choose is None:
            return "none"
        section = getattr(cls, "section", None) or self.dynamics.robot
        return choose(self.dynamics.settings(section))  # the Problem checks what it names

    @property
    def filtered(self) -> bool:
        """Is there a safety filter between the methods' commands and the robots?"""
        return self.filter_kind not in ("none", "auto")

    @property
    def pooled(self) -> bool:
        """Does every robot hold every sample the moment it is taken (one model for the team)?
        model.sharing pooled, or team.comm.kind all (or a disk over all of A) without delay,
        drop or a period longer than the samples'."""
        c = self.team.comm
        if c.kind is None:
            return self.model.sharing == "pooled" or self.team.n_robots == 1
        Lx, Ly = self.domain.size
        everyone = c.kind == "all" or (c.kind == "disk" and c.radius**2 >= Lx**2 + Ly**2)
        at_once = c.delay == 0 and c.drop == 0 and (
            c.period is None or round(c.period * self.rates.sample_rate) == 1)
        return self.team.n_robots == 1 or (everyone and at_once)

    # Derived counts; validation guarantees they are exact integers.
    @property
    def substeps(self) -> int:
        return round(self.rates.control_dt / self.rates.physics_dt)

    @property
    def ticks_per_sample(self) -> int:
        return round(1.0 / (self.rates.sample_rate * self.rates.control_dt))

    @property
    def n_ticks(self) -> int:
        return round(self.duration / self.rates.control_dt)

    @property
    def walls(self) -> bool:
        """Does the domain have walls (any kind but the empty rectangle)?"""
        return self.domain.kind != "rectangle"

    @property
    def basis_kind(self) -> str:
        """The ergodic basis: ergodic.basis, or cosine on an empty rectangle and laplacian on
        any other domain."""
        if self.ergodic.basis is not None:
            return self.ergodic.basis
        return "laplacian" if self.walls else "cosine"

    @property
    def resolved(self) -> bool:
        """Are all its plug-ins' settings read (none kept as data, see `Raw`)?"""
        parts = [*self.plugins, *self.dynamics.bodies,
                 *((k, getattr(self, k).own) for k in ("domain", "field", "safety",
                                                          "dynamics"))]
        return not any(isinstance(cfg, Raw) for _, cfg in parts)

    def data(self) -> dict:
        """The resolved configuration as nested dicts, each method's section after `target`
        (what scenario.from_dict reads back to an equal scenario)."""
        out = {}
        for f in dataclasses.fields(self):
            if f.name == "plugins":
                continue
            out[f.name] = data(getattr(self, f.name))
            if f.name == "target":
                out.update({sec: asdict(cfg) for sec, cfg in self.plugins})
        return out

    def to_dict(self) -> dict:
        """The resolved configuration as nested dicts and lists (floats kept, inf included)."""
        return lists(self.data())

    def to_yaml(self) -> str:
        """The resolved configuration as YAML that `load_scenario` reads back to an equal one."""
        import yaml

        return yaml.safe_dump(self.to_dict(), sort_keys=False)


def lists(x: Any) -> Any:
    """Tuples as lists, all the way down."""
    if isinstance(x, dict):
        return {k: lists(v) for k, v in x.items()}
    if isinstance(x, list | tuple):
        return [lists(v) for v in x]
    return x


def plain(x: Any) -> Any:
    """Plain data for JSON: tuples as lists, inf as 'inf', NaN as None."""
    if isinstance(x, dict):
        return {k: plain(v) for k, v in x.items()}
    if isinstance(x, list | tuple):
        return [plain(v) for v in x]
    if isinstance(x, float) and math.isinf(x):
        return "inf" if x > 0 else "-inf"
    if isinstance(x, float) and math.isnan(x):
        return None
    return x
