"""Plug-ins by name: domains, fields, coverage methods, robot bodies, robot backends and safety
filters, one small table each.

An entry is "package.module:attribute", imported only when it is first used, so a scenario can
be validated without MuJoCo or matplotlib. Adding a method is a new module and one line below,
or from user code `METHODS.register("mine", "my_pkg.mine:Mine")` (or the class itself), or no
registration at all: a scenario's `methods:` may name "my_pkg.mine:Mine" directly. What user
code registers reaches worker processes: `run_jobs` carries `added()` to each, and `restore`s it.
"""

from __future__ import annotations

import importlib
import re
import sys
from pathlib import Path
from typing import Any

ENTRY = re.compile(r"[A-Za-z_][\w.]*:[A-Za-z_][\w.]*")  # "package.module:attribute"
PACKAGE = __name__.rpartition(".")[0]  # "mtg_mujoco": entries inside it are the package's code


class RegistryError(KeyError):
    """A name that is not registered, or an entry point that cannot be imported."""

    def __str__(self) -> str:
        return str(self.args[0])


def search(*folders: str | Path) -> None:
    """Let entry points be found in `folders` too (after the import path as it is, so that no
    package is shadowed): the scenario file's folder and the working folder, the same way for
    `python -m`, the installed commands, replay and worker processes (which inherit it)."""
    for folder in folders:
        text = str(Path(folder).resolve())
        if text not in SEARCHED:
            SEARCHED.append(text)
        if text not in sys.path:
            sys.path.append(text)


SEARCHED: list[str] = []  # the folders `search` added, in order (a run record keeps them)


def load(entry: str) -> Any:
    """The object an entry point "package.module:attribute" names (attribute may be dotted)."""
    module, _, attr = entry.partition(":")
    obj = importlib.import_module(module)
    for part in attr.split("."):
        obj = getattr(obj, part)
    return obj


def origin(obj: Any) -> str | None:
    """Where an object can be imported from, "module:qualname", or None if it cannot be (it
    lives in __main__ or inside a function)."""
    module, name = getattr(obj, "__module__", None), getattr(obj, "__qualname__", None)
    if not module or not name or module in ("__main__", "__mp_main__") or "<" in name:
        return None
    return f"{module}:{name}"


class Registry:
    """Names -> lazily imported entry points. A name of the form "package.module:attribute"
    needs no registration: it is its own entry point."""

    def __init__(self, kind: str, entries: dict[str, str],
                 configs: dict[str, str | None] | None = None,
                 on_request: dict[str, str] | None = None):
        """`on_request`: entries used only where named (not among `names()`, "every
        registered one"): a method that runs nothing without a file of its own."""
        self.kind = kind
        self._entries: dict[str, Any] = dict(entries)
        self._asked: dict[str, str] = dict(on_request or {})
        self._builtin = (dict(entries), dict(configs or {}))
        self._added: set[str] = set()  # registered by user code (built-in names included)
        self._loaded: dict[str, Any] = {}
        # Settings declared apart from a heavy entry (the MuJoCo backend's: validating a
        # scenario imports no MuJoCo); others are the entry's own `Config` attribute.
        self._configs: dict[str, str | None] = dict(configs or {})

    def config(self, name: str) -> type | None:
        """The dataclass of `name`'s own settings, or None if it has none."""
        if name in self._configs:
            entry = self._configs[name]
            return None if entry is None else load(entry)
        return getattr(self.get(name), "Config", None)

    def register(self, name: str, entry: str | Any) -> None:
        """Add `name`: an entry-point string, or the object itself (remembered by where it came
        from, so that worker processes import it; see `added`). Its settings, if it has any, are
        its `Config` attribute."""
        self._configs.pop(name, None)
        self._added.add(name)
        if not isinstance(entry, str):
            where = origin(entry)
            self._loaded[name] = entry
            entry = where if where is not None else entry
        else:
            self._loaded.pop(name, None)
        self._entries[name] = entry

    def unregister(self, name: str) -> None:
        """Undo what user code registered as `name` (a built-in entry it replaced comes back)."""
        if name not in self._added:
            raise RegistryError(f"{self.kind} {name!r} was not registered by user code")
        self._added.discard(name)
        self._loaded.pop(name, None)
        entries, configs = self._builtin
        if name in entries:
            self._entries[name] = entries[name]
        else:
            self._entries.pop(name)
        if name in configs:
            self._configs[name] = configs[name]

    def names(self) -> tuple[str, ...]:
        return tuple(self._entries)

    def on_request(self) -> tuple[str, ...]:
        """The entries used only where named (see __init__)."""
        return tuple(self._asked)

    def known(self, name: object) -> bool:
        """Is `name` a registered name or of the entry-point form (nothing is imported)?"""
        return isinstance(name, str) and (name in self._entries or name in self._asked
                                          or ENTRY.fullmatch(name) is not None)

    def trusted(self, name: str) -> bool:
        """Does using `name` run the package's code alone (an entry in mtg_mujoco, or an object
        already loaded), so that it may be imported to read data that names it?"""
        if name in self._loaded:
            return True
        entry = self._entries.get(name, self._asked.get(name, name))
        return not isinstance(entry, str) or entry.startswith(PACKAGE + ".")

    def added(self) -> dict[str, Any]:
        """What was registered beyond the built-in entries: entry points, or (for objects that
        cannot be imported by name, e.g. from a script's __main__) the objects, which a spawned
        worker finds in its own copy of the main module."""
        return {n: self._entries[n] for n in self._entries if n in self._added}

    def __contains__(self, name: object) -> bool:
        if not isinstance(name, str):
            return False
        if name in self._entries:
            return True
        try:
            self.get(name)
        except RegistryError:
            return False
        return True

    def choices(self) -> str:
        return ("one of " + ", ".join(repr(n) for n in (*self._entries, *self._asked))
                + ", or an importable 'package.module:Class'")

    def why(self, name: str) -> str:
        """Why `name` is not usable, in a phrase."""
        try:
            self.get(name)
        except RegistryError as e:
            return str(e)
        return ""

    def expected(self, name: str) -> str:
        """What a scenario that names `name`, unusable, was expected to name (for its error)."""
        why = self.why(name)
        if ":" in name:
            return "an importable entry point: " + why
        return f"a {self.kind} that imports ({why})" if self.known(name) else self.choices()

    def get(self, name: str) -> Any:
        if name in self._loaded:
            return self._loaded[name]
        entry = self._entries.get(name, self._asked.get(name))
        if entry is None and not (isinstance(name, str) and ENTRY.fullmatch(name)):
            raise RegistryError(f"unknown {self.kind} {name!r}; expected {self.choices()}")
        if entry is None or isinstance(entry, str):
            text = entry or name
            try:
                entry = load(text)
            except Exception as e:  # noqa: BLE001 - a module may fail to import in any way
                raise RegistryError(f"{self.kind} {name!r}: cannot import {text!r} "
                                    f"({type(e).__name__}: {e})") from None
        self._loaded[name] = entry
        return entry


def added() -> dict[str, Any]:
    """Every registry's user registrations, and the folders `search` added, to carry to worker
    processes (`restore`)."""
    out: dict[str, Any] = {k: r.added() for k, r in REGISTRIES.items() if r.added()}
    if SEARCHED:
        out["search"] = list(SEARCHED)
    return out


def restore(extra: dict[str, Any]) -> None:
    """Register in this process what `added()` returned in another."""
    search(*extra.get("search", ()))
    for kind, entries in extra.items():
        if kind != "search":
            for name, entry in entries.items():
                REGISTRIES[kind].register(name, entry)


# phi(x, t): the truth the robots sample (core/field.py).
FIELDS = Registry("field kind", {
    "bumps": "mtg_mujoco.fields:bumps",
    "grid": "mtg_mujoco.fields:GridFile",
    "random": "mtg_mujoco.fields:random_field",
    "family": "mtg_mujoco.fields:family_field",
    "python": "mtg_mujoco.fields:PythonField",
})

# The free space of A (core/domain.py).
DOMAINS = Registry("domain kind", {
    "rectangle": "mtg_mujoco.domains:rectangle",
    "polygon": "mtg_mujoco.domains:polygon",
    "map": "mtg_mujoco.domains:occupancy",
})

# How the team moves, given what the model believes (core/methods.py).
METHODS = Registry("method", {
    "adaptive": "mtg_mujoco.core.methods:Adaptive",
    "uniform": "mtg_mujoco.core.methods:Uniform",
    "gaps": "mtg_mujoco.core.methods:Gaps",
    "lawnmower": "mtg_mujoco.core.methods:Lawnmower",
    "voronoi": "mtg_mujoco.core.methods:Voronoi",
    "hedac": "mtg_mujoco.core.hedac:Hedac",
    "sweepgaps": "mtg_mujoco.core.methods:SweepGaps",
}, on_request={"learned": "mtg_mujoco.learned:Learned"})  # runs a policy file: named only

# What a robot is: its MJCF, its own controller from u to its actuators, its ideal twin, its
# pose and measures (mtg_mujoco/bodies/).
BODIES = Registry("robot body", {
    "point": "mtg_mujoco.bodies.point:Point",
    "unicycle": "mtg_mujoco.bodies.unicycle:Unicycle",
    "quadrotor": "mtg_mujoco.bodies.quadrotor:Quadrotor",
})

# How the robots realise the commands (robots.py): the body in MuJoCo, or its ideal twin.
BACKENDS = Registry("robot backend", {
    "mujoco": "mtg_mujoco.robots:MujocoTeam",
    "ideal": "mtg_mujoco.robots:IdealTeam",
}, configs={"mujoco": "mtg_mujoco.dynamics:MujocoConfig", "ideal": None})

# What stands between a method's commands and the robots (core/safety.py); `none` is no filter.
FILTERS = Registry("safety filter", {
    "cbf": "mtg_mujoco.core.safety:CBF",
})

REGISTRIES = {"domains": DOMAINS, "fields": FIELDS, "methods": METHODS, "bodies": BODIES,
              "backends": BACKENDS, "filters": FILTERS}
