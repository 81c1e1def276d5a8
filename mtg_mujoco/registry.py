"""Plug-ins by name: fields, coverage methods and robot backends, one small table each.

An entry is "package.module:attribute", imported only when it is first used, so a scenario can
be validated without MuJoCo or matplotlib. Adding a method is a new module and one line below
(or `METHODS.register("mine", "my_pkg.mine:Mine")` from user code).
"""

from __future__ import annotations

import importlib
from typing import Any


class Registry:
    """Names -> lazily imported entry points."""

    def __init__(self, kind: str, entries: dict[str, str]):
        self.kind = kind
        self._entries = dict(entries)
        self._loaded: dict[str, Any] = {}

    def register(self, name: str, entry: str | Any) -> None:
        """Add `name`: an entry-point string or the object itself."""
        self._entries[name] = entry
        self._loaded.pop(name, None)

    def names(self) -> tuple[str, ...]:
        return tuple(self._entries)

    def __contains__(self, name: object) -> bool:
        return name in self._entries

    def choices(self) -> str:
        return "one of " + ", ".join(repr(n) for n in self._entries)

    def get(self, name: str) -> Any:
        if name not in self._entries:
            raise KeyError(f"unknown {self.kind} {name!r}; expected {self.choices()}")
        if name not in self._loaded:
            entry = self._entries[name]
            if isinstance(entry, str):
                module, _, attr = entry.partition(":")
                entry = getattr(importlib.import_module(module), attr)
            self._loaded[name] = entry
        return self._loaded[name]


# phi(x, t): the truth the robots sample (core/field.py).
FIELDS = Registry("field kind", {
    "bumps": "mtg_mujoco.core.field:Bumps",
    "grid": "mtg_mujoco.fields:GridFile",
    "random": "mtg_mujoco.core.field:RandomBumps",
    "python": "mtg_mujoco.fields:PythonField",
})

# How the team moves, given what the model believes (core/methods.py).
METHODS = Registry("method", {
    "adaptive": "mtg_mujoco.core.methods:Adaptive",
    "uniform": "mtg_mujoco.core.methods:Uniform",
    "gaps": "mtg_mujoco.core.methods:Gaps",
    "lawnmower": "mtg_mujoco.core.methods:Lawnmower",
    "voronoi": "mtg_mujoco.core.methods:Voronoi",
})

# How the robots realise the commands (robots.py).
BACKENDS = Registry("robot backend", {
    "mujoco": "mtg_mujoco.robots:MujocoTeam",
    "ideal": "mtg_mujoco.robots:IdealTeam",
})
