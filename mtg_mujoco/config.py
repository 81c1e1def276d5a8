"""How a plug-in declares its settings, and how bad input is refused.

Settings are frozen dataclasses whose fields carry a default, a range check and a one-line doc
with the unit:

    @dataclass(frozen=True)
    class Config:
        gain: float = option(1.0, between(1e-3, 1e3, "a number"), "k in u = k (c - x) [1/s]")

The scenario composes the sections of its plug-ins (a method's under its `section` name) and
validates them at the edge: a value of the wrong type, out of its range or under an unknown key
is refused naming the file and the key. What one key alone cannot say, a plug-in says by raising
`ConfigError(key, expected, got)` where it is built; the Problem adds the file. Nothing here
knows of any plug-in.
"""

from __future__ import annotations

import dataclasses
import math
import reprlib
from dataclasses import MISSING, field
from typing import Any

REQUIRED = MISSING  # option(REQUIRED, ...): a key without a default


class ConfigError(ValueError):
    """A setting a plug-in cannot work with: its full key path ("safety.gamma"), what was
    expected, and what was got (MISSING: nothing to show)."""

    def __init__(self, key: str, expected: str, got: Any = MISSING):
        self.key, self.expected, self.got = key, expected, got
        super().__init__(f"{key}: expected {expected}")


class ScenarioError(ValueError):
    """Bad scenario input: `file: key: expected ..., got ...`."""

    def __init__(self, source: str, key: str | None, expected: str, got: Any = MISSING):
        self.source, self.key, self.expected, self.got = source, key or "", expected, got
        # "" is the top level of a file; None the file itself (and a flag has no keys)
        where = key or ("" if key is None or source.startswith("--") else "<top>")
        msg = f"{source}: {where + ': ' if where else ''}expected {expected}"
        if got is not MISSING:
            msg += f", got {show(got)}"
        super().__init__(msg)


_REPR = reprlib.Repr()  # Python 3.11 takes its limits as attributes
_REPR.maxlevel, _REPR.maxlist, _REPR.maxtuple, _REPR.maxdict = 3, 6, 6, 6
_REPR.maxstring = _REPR.maxother = 50


def show(value: Any) -> str:
    """A value as a message shows it: short, and bounded whatever its size (a YAML of nested
    aliases can hold billions of elements)."""
    text = _REPR.repr(value)
    return text if len(text) <= 60 else text[:57] + "..."


def option(default: Any = MISSING, check=None, doc: str = "", *, factory=None,
           needs: dict[str, tuple] | None = None):
    """A field of a configuration dataclass: its default (or `factory`, called for each new
    instance: a section's own dataclass), its check (predicate, description) or None, its doc
    (what it is, with the unit), and what it `needs` to do anything: {key: values} of keys of
    its own section (a value other than the default is refused unless each such key has one
    of its values)."""
    meta: dict[str, Any] = {"doc": doc}
    if check is not None:
        meta["check"] = check
    if needs is not None:
        meta["needs"] = needs
    if factory is not None:
        return field(default_factory=factory, metadata=meta)
    return field(default=default, metadata=meta)


def default_of(f: dataclasses.Field) -> Any:
    """A dataclass field's default value (a new one, for a factory), or MISSING."""
    if f.default_factory is not MISSING:
        return f.default_factory()
    return f.default


def _positive(v: float) -> bool:
    return v > 0 and math.isfinite(v)


POSITIVE = (_positive, "a positive finite number")
NONNEG = (lambda v: v >= 0 and math.isfinite(v), "a non-negative finite number")
UNIT_OPEN_CLOSED = (lambda v: 0 < v <= 1, "a number in (0, 1]")
UNIT_CLOSED_OPEN = (lambda v: 0 <= v < 1, "a number in [0, 1)")
TAU_FORGET = (lambda v: v > 0, "a positive number of seconds, or .inf for no forgetting")
SEED = (lambda v: 0 <= v < 2**63, "an integer in [0, 2**63)")


def between(lo: float, hi: float, what: str = "an integer"):
    """A bound that keeps a run finite in memory and time (documented with each key)."""
    return (lambda v: lo <= v <= hi, f"{what} in [{lo:g}, {hi:g}]")


def optional(check):
    """`check`, or null."""
    pred, text = check
    return (lambda v: v is None or pred(v), f"{text} or null")
