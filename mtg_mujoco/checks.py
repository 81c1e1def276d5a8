"""The checks of one key against another that need nothing built: rates that divide each other,
a run that fits in memory and time, settings that go together. Those that must build something
(the domain, the field, the starts, the plug-ins' own) are the Problem's."""

from __future__ import annotations

import dataclasses
from typing import Any

from .config import ScenarioError, default_of, show
from .registry import BODIES, METHODS, Registry
from .schema import Raw, Scenario

MAX_FRAMES = 100_000
MAX_TICKS = 10_000_000  # control ticks of one run
MAX_RECORD = 100_000_000  # values a run record keeps at the ticks (800 MB)
MAX_ROBOT_STEPS = 2e10  # robot physics steps of one run (about 10 h of MuJoCo here)
MIN_PHYSICS_DT = 1e-5  # s
MAX_CELL_BYTES = 2**30  # model.cells: the per-cell Gamma of every model


def whole(a: float, b: float) -> bool:
    """Is a a whole multiple (>= 1) of b, to round-off?"""
    n = round(a / b)
    return n >= 1 and abs(n * b - a) <= 1e-9 * max(a, 1.0)


def check(s: Scenario, source: str) -> None:
    """Every check of this module, in order; raises ScenarioError naming `source`."""
    _rates(s, source)
    _size(s, source)
    if not s.methods or len(set(s.methods)) != len(s.methods):
        raise ScenarioError(source, "methods", "a non-empty list of distinct methods, each "
                            + METHODS.choices(), list(s.methods))
    _comm(s, source)
    _model(s, source)
    _needless(s, source)
    frames = s.duration * s.video.fps / s.video.speed
    if s.video.enabled and frames > MAX_FRAMES:
        raise ScenarioError(source, "video.speed", f"at most {MAX_FRAMES} frames (duration x "
                            f"fps / speed; this is {frames:.3g}): a higher speed or a lower fps",
                            s.video.speed)


def _rates(s: Scenario, source: str) -> None:
    r = s.rates
    if not whole(r.control_dt, r.physics_dt):
        raise ScenarioError(source, "rates.control_dt",
                            f"a whole multiple of rates.physics_dt = {r.physics_dt}", r.control_dt)
    if r.sample_rate * r.control_dt > 1 + 1e-9:
        raise ScenarioError(source, "rates.sample_rate",
                            f"at most the control rate 1/control_dt = {1 / r.control_dt:g} Hz",
                            r.sample_rate)
    if not whole(1.0 / r.sample_rate, r.control_dt):
        raise ScenarioError(source, "rates.sample_rate",
                            "a rate whose period is a whole number of control periods",
                            r.sample_rate)
    delay = getattr(s.dynamics, "delay", 0.0)
    if delay > 0 and not whole(delay, r.physics_dt):
        raise ScenarioError(source, "dynamics.delay",
                            f"a whole multiple of rates.physics_dt = {r.physics_dt}", delay)
    if r.physics_dt < MIN_PHYSICS_DT:
        raise ScenarioError(source, "rates.physics_dt", f"at least {MIN_PHYSICS_DT:g} s (a "
                            "MuJoCo step of the robots' servos)", r.physics_dt)


def _size(s: Scenario, source: str) -> None:
    """A run that fits: its ticks, its record and its physics steps bounded."""
    r = s.rates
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
    if not whole(s.duration, r.control_dt):
        raise ScenarioError(source, "duration", "a whole number of control periods", s.duration)
    if s.n_ticks // s.ticks_per_sample < 2:  # metrics need a sample after the first one
        raise ScenarioError(source, "duration", "at least two sample periods (2 / "
                            f"rates.sample_rate = {2 / r.sample_rate:g} s)", s.duration)


def _comm(s: Scenario, source: str) -> None:
    c, dts = s.team.comm, 1.0 / s.rates.sample_rate
    if c.coverage == "exchanged" and c.kind is None:
        raise ScenarioError(source, "team.comm.coverage", "shared unless team.comm.kind is set "
                            "(who hears whom)", c.coverage)
    if c.kind is not None and s.model.sharing != "pooled":
        raise ScenarioError(source, "model.sharing", "pooled (the default) with team.comm.kind "
                            "set: team.comm.kind none is each robot alone", s.model.sharing)
    if c.zeta > 0 and c.kind is None:
        raise ScenarioError(source, "team.comm.zeta", "0 unless team.comm.kind is set (who hears "
                            "whom)", c.zeta)
    if c.period is not None and not whole(c.period, dts):
        raise ScenarioError(source, "team.comm.period", f"a whole number of sample periods "
                            f"({dts:g} s)", c.period)
    if c.delay > 0 and not whole(c.delay, dts):
        raise ScenarioError(source, "team.comm.delay", f"0 or a whole number of sample periods "
                            f"({dts:g} s)", c.delay)


def _model(s: Scenario, source: str) -> None:
    m, c = s.model, s.team.comm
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


def _needed(cfg: Any, prefix: str, siblings: dict[str, Any], source: str) -> None:
    """Each key of `cfg` away from its default whose `needs` its siblings do not meet."""
    if cfg is None or isinstance(cfg, Raw):
        return
    for f in dataclasses.fields(cfg):
        needs = f.metadata.get("needs")
        v = getattr(cfg, f.name)
        if not needs or v == default_of(f):
            continue
        for key, values in needs.items():
            if siblings.get(key) not in values:
                raise ScenarioError(source, f"{prefix}.{f.name}", f"its default "
                                    f"{show(default_of(f))} unless {prefix}.{key} is "
                                    + " or ".join(map(repr, values)) + " (it does nothing "
                                    "otherwise)", v)


def _mine(cfg: Any) -> dict[str, Any]:
    return {f.name: getattr(cfg, f.name) for f in dataclasses.fields(cfg)}


def _unused(cfg: Any, prefix: str, unless: str, source: str) -> None:
    """A plug-in's section that nothing in use reads: refused if a key is off its default."""
    if isinstance(cfg, Raw):
        return
    for f in dataclasses.fields(cfg):
        if getattr(cfg, f.name) != default_of(f):
            raise ScenarioError(source, f"{prefix}.{f.name}", f"to be left out unless {unless} "
                                "(nothing else reads it)", getattr(cfg, f.name))


def _plugin(reg: Registry, name: str, key: str, source: str) -> Any:
    """The plug-in `name`, or ScenarioError naming `key` (a module that does not import)."""
    try:
        return reg.get(name)
    except KeyError:
        raise ScenarioError(source, key, reg.expected(name), name) from None


def _loaded(reg: Registry, name: str) -> Any:
    """The plug-in `name`, or None where it does not import (the key naming it says why)."""
    try:
        return reg.get(name)
    except KeyError:
        return None


def _needless(s: Scenario, source: str) -> None:
    """Settings that would do nothing: a key set without what it `needs`, and the section of a
    method or a body that the scenario does not use, away from its defaults."""
    _needed(s.team.comm, "team.comm", _mine(s.team.comm), source)
    _needed(s.model, "model", _mine(s.model), source)
    for name in ("domain", "field", "safety", "dynamics"):
        sec = getattr(s, name)
        own = sec.own
        if own is not None and not isinstance(own, Raw):
            siblings = {f.name: getattr(sec, f.name) for f in dataclasses.fields(sec)}
            _needed(own, name, {**siblings, **_mine(own)}, source)
    if not s.resolved:  # a record's plug-ins, not imported: their sections stay as written
        return
    used = {}
    for m in s.methods:
        cls = _plugin(METHODS, m, "methods", source)
        if getattr(cls, "Config", None) is not None:
            used.setdefault(getattr(cls, "section", None) or m, m)
    for sec, cfg in s.plugins:
        if sec in used:
            _needed(cfg, sec, _mine(cfg), source)
        else:
            owners = [n for n in METHODS.names() if (getattr(_loaded(METHODS, n), "section",
                                                             None) or n) == sec]
            _unused(cfg, sec, "methods lists " + " or ".join(owners or [sec]), source)
    body = _plugin(BODIES, s.dynamics.robot, "dynamics.robot", source)
    mine = getattr(body, "section", None) or s.dynamics.robot
    for sec, cfg in s.dynamics.bodies:
        if sec == mine:
            _needed(cfg, f"dynamics.{sec}", _mine(cfg), source)
        else:
            _unused(cfg, f"dynamics.{sec}", f"dynamics.robot is {sec}", source)
