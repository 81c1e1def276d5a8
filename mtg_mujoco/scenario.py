"""Scenarios: frozen, validated configuration built once from YAML.

Every parameter has a default (docs/method.md says where each comes from); a YAML file overrides
any subset. Validation happens here, at the edge: an unknown key, a wrong type or an
out-of-range value raises `ScenarioError`, whose message names the file, the key path and what
was expected. A resolved scenario written back out (`to_yaml`) loads to an equal one.
"""

from __future__ import annotations

import dataclasses
import functools
import math
import re
import reprlib
import types
import typing
from dataclasses import dataclass
from importlib import resources
from pathlib import Path
from typing import Any, Literal

import numpy as np
import yaml

from . import registry
from .config import NONNEG, POSITIVE, SEED, TAU_FORGET, UNIT_CLOSED_OPEN, between, option, optional
from .domains import build_domain, stamp, team_region
from .dynamics import QuadrotorConfig, UnicycleConfig
from .registry import BACKENDS, DOMAINS, FIELDS, FILTERS, METHODS, Registry

# The scenario files shipped inside the package, found by name from anywhere.
PACKAGED = Path(str(resources.files("mtg_mujoco") / "scenarios"))


class ScenarioError(ValueError):
    """Bad scenario input: `file: key: expected ..., got ...`."""

    def __init__(self, source: str, key: str | None, expected: str,
                 got: Any = dataclasses.MISSING):
        self.source, self.key, self.expected, self.got = source, key or "", expected, got
        # "" is the top level of a file; None the file itself (and a flag has no keys)
        where = key or ("" if key is None or source.startswith("--") else "<top>")
        msg = f"{source}: {where + ': ' if where else ''}expected {expected}"
        if got is not dataclasses.MISSING:
            msg += f", got {_show(got)}"
        super().__init__(msg)


_REPR = reprlib.Repr()  # Python 3.11 takes its limits as attributes
_REPR.maxlevel, _REPR.maxlist, _REPR.maxtuple, _REPR.maxdict = 3, 6, 6, 6
_REPR.maxstring = _REPR.maxother = 50


def _show(value: Any) -> str:
    """A value as a message shows it: short, and bounded whatever its size (a YAML of nested
    aliases can hold billions of elements)."""
    text = _REPR.repr(value)
    return text if len(text) <= 60 else text[:57] + "..."


# Range checks, attached to fields as metadata; each is (predicate, description).
AT_LEAST_1 = (lambda v: v >= 1, "an integer >= 1")
AT_LEAST_2 = (lambda v: v >= 2, "an integer >= 2")


def MULTIPLE_16_UP_TO(hi: int):  # noqa: N802 - reads like the other checks
    return (lambda v: 16 <= v <= hi and v % 16 == 0,
            f"a multiple of 16 (H.264 macroblocks) in [16, {hi}]")


PAIR_SIZE = (lambda v: all(0.1 <= x <= 1e4 for x in v), "two numbers [Lx, Ly] in [0.1, 1e4] m")


def _one_of(reg: Registry):
    return (lambda v: v in reg, lambda v: _why(reg, [v]) or reg.choices())


def _all_of(reg: Registry):
    return (lambda v: all(x in reg for x in v),
            lambda v: _why(reg, v) or "a list of " + reg.choices())


def _why(reg: Registry, names) -> str:
    """Why the first of `names` that names an entry point cannot be used (it cannot be
    imported), or "" if none does."""
    for name in names:
        if isinstance(name, str) and ":" in name and name not in reg:
            return "an importable entry point: " + reg.why(name)
    return ""


NAME = (lambda v: re.fullmatch(r"[A-Za-z0-9][A-Za-z0-9._-]{0,99}", v) is not None,
        "a plain file name of letters, digits, '.', '_' and '-' (at most 100)")


_opt, _f = optional, option


@dataclass(frozen=True)
class Comm:
    kind: Literal["all", "none", "disk"] | None = _f(
        None, None, "who hears whom: all (a complete graph) | none | disk (null: model.sharing "
        "decides, without the message model); period, delay and drop apply to all and disk")
    radius: float = _f(5.0, between(0, 1e5, "a number of metres"), "disk: range [m]")
    period: float | None = _f(None, _opt(POSITIVE), "seconds between messages, a whole number "
                              "of sample periods (null: every sample)")
    delay: float = _f(0.0, between(0, 1e3, "a number of seconds"), "message latency [s], a "
                      "whole number of sample periods")
    drop: float = _f(0.0, UNIT_CLOSED_OPEN, "probability that a message is lost (seeded)")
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
    comm: Comm = _f(Comm())


@dataclass(frozen=True)
class Rates:
    physics_dt: float = _f(0.002, POSITIVE, "MuJoCo step h in s")
    control_dt: float = _f(0.1, POSITIVE, "high-level control period in s (zero-order hold)")
    sample_rate: float = _f(2.0, POSITIVE, "f_s: measurement + model update rate in Hz")


class Tagged:
    """A section whose keys beyond its own depend on its kind (`TAG`: the key that names the
    kind and the registry of kinds): `own` holds that kind's settings (an instance of its
    `Config`, or None for a kind without any), read through as attributes (s.field.file)."""

    TAG: tuple[str, Registry]

    def __post_init__(self):
        if self.own is None:  # the kind's defaults
            key, reg = self.TAG
            config = reg.config(getattr(self, key)) if getattr(self, key) in reg else None
            if config is not None:
                object.__setattr__(self, "own", config())

    def __getattr__(self, name: str) -> Any:
        own = self.__dict__.get("own")
        if own is not None and name in {f.name for f in dataclasses.fields(own)}:
            return getattr(own, name)
        raise AttributeError(f"{type(self).__name__!r} of this kind has no key {name!r}")

    def data(self) -> dict:
        """Its keys and its kind's, as one mapping (as written in a scenario file)."""
        out = {f.name: _data(getattr(self, f.name)) for f in dataclasses.fields(self)
               if f.name != "own"}
        if self.own is not None:
            out.update(dataclasses.asdict(self.own))
        return out


def _data(v: Any) -> Any:
    if isinstance(v, Tagged):
        return v.data()
    return dataclasses.asdict(v) if dataclasses.is_dataclass(v) else v


OWN = dataclasses.field(default=None, metadata={"hidden": True})  # a Tagged section's own keys


@dataclass(frozen=True)
class Domain(Tagged):
    """A = [0, Lx] x [0, Ly] and the free space in it; each kind's own keys in domains.py."""

    TAG = ("kind", DOMAINS)
    kind: str = _f("rectangle", _one_of(DOMAINS), "the free space: rectangle (all of A) | "
                   "polygon (outline, holes) | map (an occupancy file)")
    size: tuple[float, float] = _f((20.0, 20.0), PAIR_SIZE, "[Lx, Ly] in m")
    grid: int = _f(100, between(2, 1000), "G: cells per axis of the cell-centred grid")
    own: Any = OWN


@dataclass(frozen=True)
class Field(Tagged):
    """phi: the truth the robots sample. Each kind's own keys are in mtg_mujoco/fields.py."""

    TAG = ("kind", FIELDS)
    kind: str = _f("bumps", _one_of(FIELDS), "what phi is: a registered field kind (bumps, "
                   "grid, random, python)")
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
                      "residual)")


@dataclass(frozen=True)
class Target:
    floor: float = _f(0.01, UNIT_CLOSED_OPEN, "eps: mu >= eps * max(phi_hat) before normalising")


@dataclass(frozen=True)
class Safety(Tagged):
    """The filter between a method's commands and the servos; cbf's keys in core/safety.py."""

    TAG = ("kind", FILTERS)
    kind: str = _f("none", (lambda v: v == "none" or v in FILTERS,
                            lambda v: "one of 'none', " + FILTERS.choices()[len("one of "):]),
                   "the filter between a method's commands and the servos: none | cbf "
                   "(control barrier functions)")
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
class Dynamics(Tagged):
    """How the robots realise the commands; the MuJoCo backend's keys in dynamics.py."""

    TAG = ("backend", BACKENDS)
    backend: str = _f("mujoco", _one_of(BACKENDS), "robot dynamics: a registered backend")
    radius: float = _f(0.25, between(1e-3, 10, "a number"), "robot radius in m")
    robot: Literal["point", "unicycle", "quadrotor"] = _f(
        "point", None, "the body: point (a disc on two slide joints) | unicycle (differential "
        "drive) | quadrotor (flown at a fixed altitude)")
    unicycle: UnicycleConfig = _f(UnicycleConfig())
    quadrotor: QuadrotorConfig = _f(QuadrotorConfig())
    own: Any = OWN

    @property
    def lead(self) -> float:
        """How far ahead of the body's centre the point the method reads is [m]."""
        u = self.unicycle
        return u.projection if self.robot == "unicycle" and u.reads == "projected" else 0.0


@dataclass(frozen=True)
class Video:
    enabled: bool = _f(True, None, "write video_<method>.mp4")
    width: int = _f(640, MULTIPLE_16_UP_TO(3840), "pixels")
    height: int = _f(480, MULTIPLE_16_UP_TO(2160), "pixels")
    fps: float = _f(15.0, between(0.01, 240, "a number"), "video frames per second")
    speed: float = _f(15.0, POSITIVE, "simulated seconds per video second")
    shadows: bool = _f(False, None, "shadows (slow on a CPU)")
    floor: Literal["model", "target", "truth"] = _f("model", None, "what the floor shows")
    trail: float = _f(30.0, NONNEG, "trail and sample-marker length in s (at most 240 / N s "
                      "for teams of more than 8 robots, to stay readable)")
    texture: int = _f(128, between(2, 2048), "heat-map texture size in texels")
    layout: Literal["separate", "side_by_side"] = _f(
        "separate", None, "one video per method, or one with every method side by side")


@dataclass(frozen=True)
class Scenario:
    name: str = _f("scenario", NAME, "run name (also the default run folder's)")
    duration: float = _f(300.0, POSITIVE, "T in s")
    seed: int = _f(0, SEED, "seed of the initial positions and of the noise")
    methods: tuple[str, ...] = _f(("adaptive", "uniform"), _all_of(METHODS),
                                  "methods to compare (registered names)")
    domain: Domain = _f(Domain())
    team: Team = _f(Team())
    rates: Rates = _f(Rates())
    field: Field = _f(Field())
    model: Model = _f(Model())
    target: Target = _f(Target())
    safety: Safety = _f(Safety())
    ergodic: Ergodic = _f(Ergodic())
    dynamics: Dynamics = _f(Dynamics())
    video: Video = _f(Video())
    # The methods' own sections (gaps, lawnmower, voronoi, and those of methods of one's own):
    # (section, its Config instance) in registry order; read as s.gaps, s.lawnmower, ...
    plugins: tuple[tuple[str, Any], ...] = dataclasses.field(default=(),
                                                              metadata={"hidden": True})

    def __getattr__(self, name: str) -> Any:
        for section, cfg in self.__dict__.get("plugins", ()):
            if section == name:
                return cfg
        raise AttributeError(f"'Scenario' object has no attribute {name!r}")

    @property
    def filtered(self) -> bool:
        """Is there a safety filter between the methods' commands and the robots?"""
        return self.safety.kind != "none"

    @property
    def safe_distance(self) -> float:
        """d of the safety filter (and of the minimum-distance statistics of every run)."""
        d = getattr(self.safety, "distance", None)
        if d is not None:
            return d
        # between the points the methods read: a unicycle's disc is l behind its own
        return 2 * (self.dynamics.radius + self.dynamics.lead) + 0.1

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

    def data(self) -> dict:
        """The resolved configuration as nested dicts, each method's section after `target`
        (what `from_dict` reads back to an equal scenario)."""
        out = {}
        for f in dataclasses.fields(self):
            if f.name == "plugins":
                continue
            out[f.name] = _data(getattr(self, f.name))
            if f.name == "target":
                out.update({sec: dataclasses.asdict(cfg) for sec, cfg in self.plugins})
        return out

    def to_dict(self) -> dict:
        """The resolved configuration as nested dicts and lists (floats kept, inf included)."""
        return _lists(self.data())

    def to_yaml(self) -> str:
        """The resolved configuration as YAML that `load_scenario` reads back to an equal one."""
        return yaml.safe_dump(self.to_dict(), sort_keys=False)


def _lists(x: Any) -> Any:
    if isinstance(x, dict):
        return {k: _lists(v) for k, v in x.items()}
    if isinstance(x, list | tuple):
        return [_lists(v) for v in x]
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


# --- building and validation -------------------------------------------------------------


def _type_name(tp: Any) -> str:
    origin = typing.get_origin(tp)
    if origin is Literal:
        return "one of " + ", ".join(repr(a) for a in typing.get_args(tp))
    if origin in (typing.Union, types.UnionType):
        args = [a for a in typing.get_args(tp) if a is not type(None)]
        return " or ".join(_type_name(a) for a in args) + " or null"
    if origin is tuple:
        args = typing.get_args(tp)
        if len(args) == 2 and args[1] is Ellipsis:
            return f"a list of ({_type_name(args[0])})"
        return f"a list of {len(args)} numbers"
    if dataclasses.is_dataclass(tp) or origin is dict:
        return "a mapping"
    if tp is Any:
        return "a value"
    return {float: "a number", int: "an integer", bool: "true or false", str: "a string"}[tp]


INF = re.compile(r"[+-]?\.?inf(inity)?", re.IGNORECASE)


def _coerce(tp: Any, value: Any, key: str, source: str) -> Any:
    """Convert YAML data to the annotated type, or raise ScenarioError naming `key`."""
    origin = typing.get_origin(tp)
    def bad() -> ScenarioError:  # built only when raised: a message costs a repr
        return ScenarioError(source, key, _type_name(tp), value)

    if tp is Any:
        return value
    if origin is dict:  # dotted keys to values, checked where they are used
        if not isinstance(value, dict) or not all(isinstance(k, str) for k in value):
            raise bad()
        return dict(value)
    if origin in (typing.Union, types.UnionType):
        args = [a for a in typing.get_args(tp) if a is not type(None)]
        if value is None:
            return None
        return _coerce(args[0], value, key, source)
    if origin is Literal:
        if value not in typing.get_args(tp):
            raise bad()
        return value
    if origin is tuple:
        args = typing.get_args(tp)
        if not isinstance(value, list | tuple):
            raise bad()
        if len(args) == 2 and args[1] is Ellipsis:
            return tuple(_coerce(args[0], v, f"{key}[{i}]", source) for i, v in enumerate(value))
        if len(value) != len(args):
            raise bad()
        return tuple(_coerce(a, v, f"{key}[{i}]", source)
                     for i, (a, v) in enumerate(zip(args, value)))
    if dataclasses.is_dataclass(tp):
        if not isinstance(value, dict):
            raise bad()
        return _build(tp, value, key, source)
    if tp is bool:
        if not isinstance(value, bool):
            raise bad()
        return value
    if tp is int:  # numpy's integers too (np.int64 from arrays), never a bool
        if isinstance(value, bool | np.bool_) or not isinstance(value, int | np.integer):
            raise bad()
        return int(value)
    if tp is float:
        if isinstance(value, str) and INF.fullmatch(value.strip()):
            # 'inf' as written by hand (YAML's own spelling is .inf), or by JSON writers.
            return -math.inf if value.strip().startswith("-") else math.inf
        if isinstance(value, bool | np.bool_) or not isinstance(value, int | float | np.integer
                                                                 | np.floating) \
                or math.isnan(value):
            raise bad()
        return float(value)
    if tp is str:
        if not isinstance(value, str):
            raise bad()
        return value
    raise TypeError(f"unsupported annotation {tp!r}")


def _build(cls: type, data: dict, prefix: str, source: str, also: tuple[str, ...] = ()) -> Any:
    """`cls` from `data`, every key checked; `also`: further keys to offer in the message."""
    if issubclass(cls, Tagged):
        return _build_tagged(cls, data, prefix, source)
    hints = typing.get_type_hints(cls)
    fields = {f.name: f for f in dataclasses.fields(cls) if not f.metadata.get("hidden")}
    for key in data:
        if key not in fields:
            where = f"{prefix}.{key}" if prefix else str(key)
            raise ScenarioError(source, where, "one of the keys " + ", ".join([*fields, *also]))
    for name, f in fields.items():
        if name not in data and f.default is dataclasses.MISSING \
                and f.default_factory is dataclasses.MISSING:
            raise ScenarioError(source, f"{prefix}.{name}" if prefix else name, "a value "
                                "(this key is required)")
    kwargs = {}
    for name, value in data.items():
        key = f"{prefix}.{name}" if prefix else name
        v = _coerce(hints[name], value, key, source)
        check = fields[name].metadata.get("check")
        if check is not None and not check[0](v):
            text = check[1](v) if callable(check[1]) else check[1]
            raise ScenarioError(source, key, text, value)
        kwargs[name] = v
    return cls(**kwargs)


def _kind_keys(reg: Registry, kind: str) -> list[str]:
    """The keys of a kind's own settings ([] for one without, or one that cannot be loaded)."""
    try:
        config = reg.config(kind)
    except KeyError:
        return []
    return [f.name for f in dataclasses.fields(config)] if config is not None else []


def _build_tagged(cls: type, data: dict, prefix: str, source: str) -> Any:
    """A Tagged section: its own keys, then its kind's, each checked; a key of another kind is
    refused naming the kinds it belongs to."""
    tag, reg = cls.TAG
    common = [f.name for f in dataclasses.fields(cls) if not f.metadata.get("hidden")]
    section = _build(_Plain.of(cls), {k: v for k, v in data.items() if k in common}, prefix,
                     source)
    kind = getattr(section, tag)
    keys = _kind_keys(reg, kind)
    for key in data:
        if key in common or key in keys:
            continue
        owners = [n for n in reg.names() if key in _kind_keys(reg, n)]
        where = f"{prefix}.{key}"
        if owners:
            raise ScenarioError(source, where, f"to be left out unless {prefix}.{tag} is "
                                + " or ".join(owners), data[key])
        raise ScenarioError(source, where, "one of the keys " + ", ".join(common + keys))
    config = reg.config(kind) if kind in reg else None
    own = None if config is None else _build(config, {k: data[k] for k in keys if k in data},
                                             prefix, source)
    return cls(**{k: getattr(section, k) for k in common}, own=own)


class _Plain:
    """A Tagged section's own keys alone, as a plain dataclass to build and check."""

    _made: dict[type, type] = {}

    @classmethod
    def of(cls, tagged: type) -> type:
        if tagged not in cls._made:
            fields = [(f.name, typing.get_type_hints(tagged)[f.name], dataclasses.field(
                default=f.default, metadata=f.metadata)) for f in dataclasses.fields(tagged)
                if not f.metadata.get("hidden")]
            cls._made[tagged] = dataclasses.make_dataclass(f"{tagged.__name__}Keys", fields,
                                                           frozen=True)
        return cls._made[tagged]


def _is_multiple(a: float, b: float) -> bool:
    n = round(a / b)
    return n >= 1 and abs(n * b - a) <= 1e-9 * max(a, 1.0)


def _check(s: Scenario, source: str) -> None:
    """Cross-field checks: what one key alone cannot say."""
    r = s.rates
    if not _is_multiple(r.control_dt, r.physics_dt):
        raise ScenarioError(source, "rates.control_dt",
                            f"a whole multiple of rates.physics_dt = {r.physics_dt}", r.control_dt)
    if r.sample_rate * r.control_dt > 1 + 1e-9:
        raise ScenarioError(source, "rates.sample_rate",
                            f"at most the control rate 1/control_dt = {1 / r.control_dt:g} Hz",
                            r.sample_rate)
    if not _is_multiple(1.0 / r.sample_rate, r.control_dt):
        raise ScenarioError(source, "rates.sample_rate",
                            "a rate whose period is a whole number of control periods",
                            r.sample_rate)
    delay = getattr(s.dynamics, "delay", 0.0)
    if delay > 0 and not _is_multiple(delay, r.physics_dt):
        raise ScenarioError(source, "dynamics.delay",
                            f"a whole multiple of rates.physics_dt = {r.physics_dt}", delay)
    if r.physics_dt < MIN_PHYSICS_DT:
        raise ScenarioError(source, "rates.physics_dt", f"at least {MIN_PHYSICS_DT:g} s (a "
                            "MuJoCo step of the robots' servos)", r.physics_dt)
    if s.duration / r.control_dt > MAX_TICKS:
        raise ScenarioError(source, "duration", f"at most {MAX_TICKS:g} control ticks (duration "
                            f"/ rates.control_dt; this is {s.duration / r.control_dt:.3g})",
                            s.duration)
    record = 6 * s.team.n_robots * (s.duration / r.control_dt)  # positions, velocities, u
    if record > MAX_RECORD:
        raise ScenarioError(source, "duration", f"a run record of at most {MAX_RECORD:g} values "
                            f"(6 N duration / rates.control_dt = {record:.3g}: "
                            f"{8 * record / 2**30:.2g} GiB): a shorter run or a longer "
                            "control period", s.duration)
    steps = s.team.n_robots * s.duration / r.physics_dt
    if steps > MAX_ROBOT_STEPS:
        raise ScenarioError(source, "rates.physics_dt", f"at most {MAX_ROBOT_STEPS:g} robot "
                            f"physics steps (N duration / physics_dt; this is {steps:.3g}, hours "
                            "of MuJoCo): a longer step or a shorter run", r.physics_dt)
    if not _is_multiple(s.duration, r.control_dt):
        raise ScenarioError(source, "duration", "a whole number of control periods", s.duration)
    if s.n_ticks // s.ticks_per_sample < 2:  # metrics need a sample after the first one
        raise ScenarioError(source, "duration", "at least two sample periods (2 / "
                            f"rates.sample_rate = {2 / r.sample_rate:g} s)", s.duration)
    if not s.methods or len(set(s.methods)) != len(s.methods):
        raise ScenarioError(source, "methods", "a non-empty list of distinct methods, each "
                            + METHODS.choices(), list(s.methods))
    _check_domain(s, source)
    _check_field(s, source)
    _check_plugins(s, source)
    _check_methods(s, source)
    _check_body(s, source)
    _check_comm(s, source)
    if getattr(s.safety, "gamma", 0.0) * r.control_dt > 1 + 1e-9:
        raise ScenarioError(source, "safety.gamma", "at most 1 / rates.control_dt = "
                            f"{1 / r.control_dt:g} (a barrier never crosses zero between ticks)",
                            s.safety.gamma)
    frames = s.duration * s.video.fps / s.video.speed
    if s.video.enabled and frames > MAX_FRAMES:
        raise ScenarioError(source, "video.speed", f"at most {MAX_FRAMES} frames (duration x "
                            f"fps / speed; this is {frames:.3g}): a higher speed or a lower fps",
                            s.video.speed)
    _check_starts(s, source)


def _check_starts(s: Scenario, source: str) -> None:
    """Starts that exist: explicit ones inside A (and apart by the filter's distance, which the
    barriers must hold from the first tick), or seeded ones that can be placed."""
    pos = s.team.initial_positions
    Lx, Ly = s.domain.size
    if pos is None:
        _check_placement(s, source)
        return
    if len(pos) != s.team.n_robots:
        raise ScenarioError(source, "team.initial_positions",
                            f"{s.team.n_robots} positions (team.n_robots)", len(pos))
    for i, (x, y) in enumerate(pos):
        if not (0 <= x <= Lx and 0 <= y <= Ly):
            raise ScenarioError(source, f"team.initial_positions[{i}]",
                                f"a point inside [0, {Lx}] x [0, {Ly}]", [x, y])
    dom = build_domain(s)
    if not dom.empty:
        x = np.array(pos, float)
        c = dom.cells(x)
        room = dom.distance[c[:, 0], c[:, 1]]
        for i in np.flatnonzero(room < s.dynamics.radius):
            raise ScenarioError(source, f"team.initial_positions[{i}]", "a point in the free "
                                f"space at least dynamics.radius = {s.dynamics.radius:g} m from "
                                f"any wall ({room[i]:.3g} m here)", list(pos[i]))
    if s.filtered and len(pos) > 1:
        x = np.array(pos, float)
        d = np.sqrt(((x[:, None] - x[None]) ** 2).sum(-1)) + np.diag(np.full(len(x), np.inf))
        i, k = np.unravel_index(np.argmin(d), d.shape)
        if d[i, k] < s.safe_distance:
            raise ScenarioError(source, "team.initial_positions", f"starts at least the safety "
                                f"filter's distance {s.safe_distance:g} m apart (robots {i} and "
                                f"{k} are {d[i, k]:.3g} m apart)", [list(pos[i]), list(pos[k])])


def _check_placement(s: Scenario, source: str) -> None:
    """The seeded starts can be placed: their discs fit in A away from the symmetry lines (an
    area bound first, then the placement itself), else the key at fault is named."""
    from .starts import initial_positions, start_spacing

    Lx, Ly = s.domain.size
    spacing = start_spacing(s)
    key = "safety.distance" if s.filtered and spacing > 2.5 * s.dynamics.radius else \
        "dynamics.radius"
    c = s.team.clearance
    free = max(0.0, 1.0 - 4 * c - 4 * math.sqrt(2) * c)  # A less the strips about the lines
    free *= team_region(s)[0].area / (Lx * Ly)  # of the free space the team starts in
    if s.team.n_robots > 1 and s.team.n_robots * 0.866 * spacing**2 > free * Lx * Ly:
        key = "team.clearance" if free < 0.5 else key
        raise ScenarioError(source, key, f"starts that fit: {s.team.n_robots} robots "
                            f"{spacing:.3g} m apart need more than the {free * Lx * Ly:.3g} "
                            f"m^2 of A clear of its symmetry lines (team.clearance {c:g})",
                            getattr(s.safety, "distance", None) if key == "safety.distance"
                            else s.dynamics.radius if key == "dynamics.radius" else c)
    try:
        initial_positions(s)
    except RuntimeError:
        raise ScenarioError(source, key, f"starts that can be placed: {s.team.n_robots} robots "
                            f"{spacing:.3g} m apart in A clear of its symmetry lines (a lower "
                            "team.clearance, fewer robots, or a smaller distance)") from None


def resolve(path: str | Path) -> Path:
    """A scenario file by path, or by the name of a packaged one ('static', 'moving.yaml')."""
    p = Path(path)
    if not p.exists() and p.parent == Path(".") and (PACKAGED / f"{p.stem}.yaml").is_file():
        return PACKAGED / f"{p.stem}.yaml"
    return p


def packaged() -> list[str]:
    """Names of the scenario files shipped with the package."""
    return sorted(p.stem for p in PACKAGED.glob("*.yaml"))


MAX_ALIASES = 100  # a configuration repeats a few things; a YAML "billion laughs" repeats many


class Loader(yaml.SafeLoader):
    """YAML for configuration: a key given twice, a key that is not a plain value, or more than
    MAX_ALIASES aliases are errors, and 1e6 is a number (YAML 1.1 wants 1.0e+6)."""

    def compose_node(self, parent, index):
        if self.check_event(yaml.AliasEvent):
            self._aliases = getattr(self, "_aliases", 0) + 1
            if self._aliases > MAX_ALIASES:
                raise BadYaml(self.peek_event().start_mark.line + 1,
                              f"at most {MAX_ALIASES} aliases (*name)")
        return super().compose_node(parent, index)

    def construct_mapping(self, node, deep=False):
        seen = set()
        for key_node, _ in node.value:
            key = self.construct_object(key_node, deep=deep)
            line = key_node.start_mark.line + 1
            if not isinstance(key, str | int | float | bool) and key is not None:
                raise BadYaml(line, "keys that are plain values (a list or mapping is given)")
            if key in seen:
                raise BadYaml(line, f"each key once ('{key}' is given again)")
            seen.add(key)
        return super().construct_mapping(node, deep=deep)


class BadYaml(yaml.YAMLError):
    """YAML that parses but is not configuration: where (a line) and what was expected."""

    def __init__(self, line: int, expected: str):
        self.line, self.expected = line, expected


Loader.add_implicit_resolver(
    "tag:yaml.org,2002:float",
    re.compile(r"^[-+]?(?:[0-9][0-9_]*(?:\.[0-9_]*)?|\.[0-9_]+)[eE][-+]?[0-9]+$"),
    list("-+0123456789."))


def parse_yaml(text: str, source: str) -> Any:
    """YAML text to plain data with `Loader`; raises ScenarioError naming the line."""
    try:
        return yaml.load(text, Loader=Loader)  # noqa: S506 - a SafeLoader subclass
    except BadYaml as e:
        raise ScenarioError(source, f"line {e.line}", e.expected) from None
    except yaml.YAMLError as e:
        mark = getattr(e, "problem_mark", None)
        where = f"line {mark.line + 1}" if mark else "file"
        raise ScenarioError(source, where, "valid YAML") from None


def read_text(path: Path) -> str:
    """A configuration file's text (UTF-8); raises ScenarioError otherwise."""
    source = str(path)
    if not path.is_file():
        raise ScenarioError(source, None, "an existing scenario file, or one of the names "
                            + ", ".join(packaged()))
    try:
        return path.read_bytes().decode("utf-8")
    except UnicodeDecodeError as e:
        raise ScenarioError(source, None, f"a UTF-8 text file (byte {e.start} is not)") from None
    except OSError as e:
        raise ScenarioError(source, None, f"a readable file ({e.strerror})") from None


MAX_FRAMES = 100_000
MAX_TICKS = 10_000_000  # control ticks of one run
MAX_RECORD = 100_000_000  # values a run record keeps at the ticks (800 MB)
MAX_ROBOT_STEPS = 2e10  # robot physics steps of one run (about 10 h of MuJoCo here)
MIN_PHYSICS_DT = 1e-5  # s


def _check_bumps(s: Scenario, source: str) -> None:
    """Finite centres, and a field that is not zero on A at t = 0 (every metric divides by it)."""
    Lx, Ly = s.domain.size
    peaks = []
    for i, b in enumerate(s.field.bumps):
        for name, c in (("center", b.center), ("end", b.end)):
            if c is not None and not all(math.isfinite(v) for v in c):
                raise ScenarioError(source, f"field.bumps[{i}].{name}", "finite coordinates",
                                    list(c))
        dx = max(0.0, -b.center[0], b.center[0] - Lx)  # distance from A
        dy = max(0.0, -b.center[1], b.center[1] - Ly)
        peaks.append(-(dx * dx + dy * dy) / (2 * b.sigma**2))  # log of its largest share on A
    if max(peaks) < math.log(1e-9):
        raise ScenarioError(source, "field.bumps", "a bump that reaches A at t = 0 (within "
                            "about 6 sigma of it): phi is zero on A otherwise")


MAX_EIGEN_CELLS = 40_000  # free cells of a laplacian basis (G = 200 on an open map)


def _check_domain(s: Scenario, source: str) -> None:
    """A free space that exists, a basis it can carry, methods that know of walls."""
    from .domains import DomainError

    try:
        dom = build_domain(s)
    except DomainError as e:
        raise ScenarioError(source, f"domain.{e.key}", e.expected, e.got) from None
    if not dom.free.any():
        key = {"map": "file", "polygon": "outline"}.get(s.domain.kind, "kind")
        raise ScenarioError(source, f"domain.{key}",
                            f"a free space with at least one free cell of the {s.domain.grid} x "
                            f"{s.domain.grid} grid (it is all wall)",
                            getattr(s.domain, key, s.domain.kind))
    if dom.empty:
        return
    region, _ = team_region(s)
    cells = int(region.free.sum())
    if s.basis_kind == "laplacian" and s.ergodic.n_coeffs**2 > cells:
        raise ScenarioError(source, "ergodic.n_coeffs", f"K^2 at most the {cells} free cells "
                            "the team can reach (laplacian basis)", s.ergodic.n_coeffs)
    if s.basis_kind == "laplacian" and cells > MAX_EIGEN_CELLS:
        raise ScenarioError(source, "domain.grid", f"at most {MAX_EIGEN_CELLS} free cells for "
                            f"the laplacian basis (this is {cells})", s.domain.grid)


def _check_field(s: Scenario, source: str) -> None:
    """Bumps are checked here; every other kind is built once, which reads and checks its input
    (a file, a function) and names the key it rejects. (A key of another kind was refused when
    the section was built.)"""
    if s.field.kind == "bumps":
        if not s.field.bumps:
            raise ScenarioError(source, "field.bumps", "at least one bump", [])
        _check_bumps(s, source)
    from .core.field import FieldError

    try:
        _check_over_the_run(s, build_field(s), source)
    except FieldError as e:
        raise ScenarioError(source, f"field.{e.key}", e.expected,
                            dataclasses.MISSING if e.got is None else e.got) from None


PHI_RANGE = (1e-150, 1e150)  # max phi on the grid: its squares sum over the grid, finitely
FIELD_KEY = {"bumps": "bumps", "grid": "file", "random": "sigmas", "python": "callable",
             "family": "index"}


def _check_over_the_run(s: Scenario, truth, source: str) -> None:
    """phi on the grid the run uses, at 11 instants over [0, T] (once if static): finite, and
    its peak in PHI_RANGE (every metric divides by it, the target normalises by it)."""
    from .core.basis import Grid

    grid = Grid(*s.domain.size, s.domain.grid)
    times = np.linspace(0.0, s.duration, 11) if truth.moving else [0.0]
    key = f"field.{FIELD_KEY.get(s.field.kind, 'kind')}"
    free = team_region(s)[0].free if s.walls else None
    for t in times:
        with np.errstate(all="ignore"):
            phi = truth.on_grid(grid, float(t))
        if free is not None:  # what counts is phi on the free space the team covers
            phi = np.where(free, phi, 0.0)
        peak = float(np.max(phi)) if np.all(np.isfinite(phi)) else math.inf
        if not PHI_RANGE[0] <= peak <= PHI_RANGE[1]:
            what = ("zero (or nearly) on the grid" if free is None else "zero (or nearly) on "
                    "the free space") if peak < PHI_RANGE[0] else \
                "not finite" if math.isinf(peak) else "too large"
            raise ScenarioError(source, key, f"a field whose peak on the {s.domain.grid} x "
                                f"{s.domain.grid} grid stays in [{PHI_RANGE[0]:g}, "
                                f"{PHI_RANGE[1]:g}] over the run (it is {what} at t = {t:g} "
                                "s)")


def build_field(s: Scenario):
    """The scenario's true field phi(x, t), built once per process for the same settings and
    the same file (validation and the Problem share it: a file is read, a function probed, once).
    """
    f = s.field
    return _field(f, s.duration, s.domain.size, stamp(getattr(f, "file", None)))


@functools.lru_cache(maxsize=8)
def _field(f: Field, duration: float, size: tuple[float, float], stamp):
    return FIELDS.get(f.kind)(f, duration, size)




def _check_plugins(s: Scenario, source: str) -> None:
    """Each method is a method (not any object an entry point names), and one with settings of
    its own names the section they go under."""
    for name in s.methods:
        cls = METHODS.get(name)
        if not isinstance(cls, type) or not callable(getattr(cls, "command", None)):
            raise ScenarioError(source, "methods", "method classes (with density, measure and "
                                "command: core/methods.py)", name)
        if getattr(cls, "Config", None) is not None and ":" in name and \
                not getattr(cls, "section", None):
            raise ScenarioError(source, "methods", "a method with settings of its own to name "
                                "its `section` (the key they go under)", name)


def _check_comm(s: Scenario, source: str) -> None:
    c, dts = s.team.comm, 1.0 / s.rates.sample_rate
    if c.coverage == "exchanged" and c.kind is None:
        raise ScenarioError(source, "team.comm.coverage", "shared unless team.comm.kind is set "
                            "(who hears whom)", c.coverage)
    if c.kind is not None and s.model.sharing != "pooled":
        raise ScenarioError(source, "model.sharing", "pooled (the default) with team.comm.kind "
                            "set: team.comm.kind none is each robot alone", s.model.sharing)
    m = s.model
    if m.forget == "residual" and m.cells is None:
        raise ScenarioError(source, "model.forget", "time unless model.cells is set (residual "
                            "forgetting is per cell)", m.forget)
    if m.cells is not None and c.kind is not None:
        raise ScenarioError(source, "model.cells", "null with team.comm.kind set (a network's "
                            "models weigh every sample the same)", m.cells)
    if m.cells is not None:
        M = 1 if m.sharing == "pooled" else s.team.n_robots
        size = 8 * M * m.cells**2 * m.n_basis**4
        if size > MAX_CELL_BYTES:
            raise ScenarioError(source, "model.cells", f"at most {MAX_CELL_BYTES / 2**30:g} GiB "
                                "of per-cell Gamma (8 M C^2 n_b^4 bytes; this is "
                                f"{size / 2**30:.3g} GiB): fewer cells or RBFs", m.cells)
    if c.zeta > 0 and c.kind is None:
        raise ScenarioError(source, "team.comm.zeta", "0 unless team.comm.kind is set (who hears "
                            "whom)", c.zeta)
    if c.period is not None and not _is_multiple(c.period, dts):
        raise ScenarioError(source, "team.comm.period", f"a whole number of sample periods "
                            f"({dts:g} s)", c.period)
    if c.delay > 0 and not _is_multiple(c.delay, dts):
        raise ScenarioError(source, "team.comm.delay", f"0 or a whole number of sample periods "
                            f"({dts:g} s)", c.delay)


MAX_LANES = 10_000  # lawnmower lanes over A
MAX_CELL_BYTES = 2**30  # model.cells: the per-cell Gamma of every model
MAX_CELL_ROBOTS = 50_000_000  # voronoi: G^2 N distances at every control tick


def _check_body(s: Scenario, source: str) -> None:
    """A body's own controller runs every whole number of physics steps, a whole number of
    times a control period (so that it keeps its rate across the ticks); a quadrotor's
    velocity loop every whole number of attitude updates. Rates that cannot be kept are
    refused rather than rounded."""
    r, robot = s.rates, s.dynamics.robot
    if robot not in ("unicycle", "quadrotor"):
        return
    c = getattr(s.dynamics, robot)
    if s.dynamics.backend == "ideal" and getattr(c, "control", None) != "heading":
        return  # the ideal backend has no controller at a rate here (an exact map, x_dot = u)
    n = round(r.control_dt / r.physics_dt)  # physics steps a control period
    if not (_is_multiple(1.0 / c.rate, r.physics_dt)
            and n % round(1.0 / (c.rate * r.physics_dt)) == 0):
        rates = ", ".join(f"{1 / (k * r.physics_dt):g}" for k in range(1, n + 1) if n % k == 0)
        raise ScenarioError(source, f"dynamics.{robot}.rate", "a rate whose period is a whole "
                            f"number of physics steps (rates.physics_dt = {r.physics_dt:g} s) "
                            f"and divides rates.control_dt = {r.control_dt:g} s: one of "
                            f"{rates} Hz", c.rate)
    if robot == "quadrotor" and not _is_multiple(1.0 / c.velocity_rate, 1.0 / c.rate):
        raise ScenarioError(source, "dynamics.quadrotor.velocity_rate", "at most the attitude "
                            f"loop's rate {c.rate:g} Hz, with a period that is a whole number "
                            "of its periods", c.velocity_rate)


def _check_methods(s: Scenario, source: str) -> None:
    """What a method's own keys cost: the lawnmower's lanes, Voronoi's distances per tick."""
    spacing = getattr(getattr(s, "lawnmower", None), "spacing", None)  # the built-in's key
    if "lawnmower" in s.methods and spacing is not None:
        from .core.methods import lanes_per_strip

        lanes = s.team.n_robots * lanes_per_strip(s.domain.size[0], s.team.n_robots, spacing)
        if lanes > MAX_LANES:
            raise ScenarioError(source, "lawnmower.spacing", f"at most {MAX_LANES} lanes over A "
                                f"(this is {lanes}): a wider spacing", spacing)
    if "voronoi" in s.methods and s.domain.grid**2 * s.team.n_robots > MAX_CELL_ROBOTS:
        raise ScenarioError(source, "domain.grid", f"G^2 N <= {MAX_CELL_ROBOTS:g} for voronoi "
                            "(the distances of every cell to every robot, each tick)",
                            s.domain.grid)


FILES = ("field", "domain")  # the sections whose `file` is a path


def _field_paths(data: dict, base: Path) -> None:
    """Make a relative `field.file` or `domain.file` absolute, from `base` (a resolved scenario
    re-runs anywhere)."""
    for section in FILES:
        f = data.get(section)
        if isinstance(f, dict) and isinstance(f.get("file"), str) and f["file"]:
            f["file"] = str((base / Path(f["file"]).expanduser()).resolve())


def read_yaml(path: Path) -> dict:
    source = str(path)
    data = parse_yaml(read_text(path), source)
    if data is None:
        data = {}
    if not isinstance(data, dict):
        raise ScenarioError(source, "", "a mapping of keys at the top level", data)
    return data


def sections(methods: Any) -> dict[str, type]:
    """The methods' own sections: section -> Config, for every registered method with settings
    and every entry point named in `methods` (a method's section is its `section` attribute,
    or its registered name)."""
    names = list(METHODS.names())
    if isinstance(methods, list | tuple):
        names += [m for m in methods if isinstance(m, str) and m not in names]
    out: dict[str, type] = {}
    for name in names:
        try:
            cls = METHODS.get(name)
        except KeyError:
            continue  # `methods` itself says why
        config = getattr(cls, "Config", None)
        if config is not None:
            out.setdefault(getattr(cls, "section", None) or name, config)
    return out


def _set_key(data: dict, dotted: str, value: Any) -> None:
    """Put `value` at `a.b.c` in nested dicts, checking the path against the schema."""
    parts = dotted.split(".")
    cls: Any = Scenario
    extra = sections(data.get("methods", Scenario.methods))
    node = data
    for i, part in enumerate(parts):
        names = [f.name for f in dataclasses.fields(cls) if not f.metadata.get("hidden")] \
            if dataclasses.is_dataclass(cls) else []
        if i == 0:
            names += list(extra)
        tagged = isinstance(cls, type) and issubclass(cls, Tagged)
        if tagged:  # any kind's key: which kind it must belong to is checked when built
            tag, reg = cls.TAG
            names += [k for n in reg.names() for k in _kind_keys(reg, n) if k not in names]
        if part not in names:
            raise ScenarioError("--set", ".".join(parts[: i + 1]),
                                "one of the keys " + ", ".join(names) if names else "no sub-key")
        if i == len(parts) - 1:
            if tagged and part == tag and node.get(tag) != value:  # another kind: its keys
                common = [f.name for f in dataclasses.fields(cls)]
                keep = common + (_kind_keys(reg, value) if value in reg else [])
                for k in [k for k in node if k not in keep]:
                    del node[k]
            node[part] = value
            return
        sub = None if tagged and part not in {f.name for f in dataclasses.fields(cls)} else \
            extra[part] if i == 0 and part in extra else typing.get_type_hints(cls)[part]
        if tagged and not dataclasses.is_dataclass(sub):  # a kind's key, or a plain value
            raise ScenarioError("--set", ".".join(parts[: i + 2]), "no sub-key")
        cls = sub
        child = node.get(part)
        if not isinstance(child, dict):
            child = {}
            node[part] = child
        node = child


def parse_overrides(items: list[str]) -> list[tuple[str, Any]]:
    """`key.path=value` strings to (key, YAML-parsed value) pairs."""
    out = []
    for item in items:
        key, sep, text = item.partition("=")
        if not sep or not key:
            raise ScenarioError("--set", item, "key.path=value")
        try:
            value = yaml.load(text, Loader=Loader)  # noqa: S506 - a SafeLoader subclass
        except yaml.YAMLError:
            raise ScenarioError("--set", key, "a YAML value", text) from None
        out.append((key.strip(), value))
    return out


def from_dict(data: dict, source: str = "<dict>") -> Scenario:
    """Build and validate a Scenario from plain data: its own keys, and each method's section
    checked against that method's Config."""
    extra = sections(data.get("methods", Scenario.methods))
    own = {k: v for k, v in data.items() if k not in extra}
    scenario = _build(Scenario, own, "", source, tuple(extra))
    plugins = tuple((sec, _coerce(config, data.get(sec, {}), sec, source))
                    for sec, config in extra.items())
    scenario = dataclasses.replace(scenario, plugins=plugins)
    _check(scenario, source)
    return scenario


def load_scenario(
    path: str | Path, overrides: list[tuple[str, Any]] | None = None, seed: int | None = None
) -> Scenario:
    """Read a scenario YAML file (or a packaged one by name), apply `--set` style overrides and a
    seed, and validate."""
    path = resolve(path)
    data = read_yaml(path)
    data.setdefault("name", path.stem)
    registry.search(path.parent, Path.cwd())  # where its fields' and methods' modules live
    _field_paths(data, path.parent)  # the file's paths are relative to the file
    for key, value in overrides or []:
        _set_key(data, key, value)
    _field_paths(data, Path.cwd())  # and those given with --set to the working directory
    if seed is not None:
        data["seed"] = seed
    try:
        return from_dict(data, str(path))
    except ScenarioError as e:  # a key given with --set is named as given there
        given = [k for k, _ in overrides or []]
        if any(e.key == k or e.key.startswith((k + ".", k + "[")) for k in given):
            raise ScenarioError("--set", e.key, e.expected, e.got) from None
        raise


def replace(scenario: Scenario, source: str = "<replace>", /, **changes: Any) -> Scenario:
    """A copy with nested changes, e.g. replace(s, **{"dynamics.backend": "ideal"}); validated,
    with errors naming `source` (where the changes came from). A relative `field.file` is
    relative to the working directory, as with --set (the copy's scenario.yaml re-runs from
    anywhere)."""
    data = scenario.data()
    for key, value in changes.items():
        try:
            _set_key(data, key, value)
        except ScenarioError as e:
            raise ScenarioError(source, e.key, e.expected) from None
    if any(f"{sec}.file" in changes for sec in FILES):
        _field_paths(data, Path.cwd())
    return from_dict(data, source)


# For other configuration files built the same way (sweeps): the builder.
build = _build

