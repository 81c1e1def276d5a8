"""How a plug-in declares its settings: frozen dataclasses whose fields carry a default, a range
check and a one-line doc with the unit.

    @dataclass(frozen=True)
    class Config:
        gain: float = option(1.0, between(1e-3, 1e3, "a number"), "k in u = k (c - x) [1/s]")

The scenario composes the sections of its plug-ins (a method's under its `section` name) and
validates them at the edge: a value of the wrong type, out of its range or under an unknown key
is refused naming the file and the key. Nothing here knows of any plug-in.
"""

from __future__ import annotations

import math
from dataclasses import MISSING, field
from typing import Any

REQUIRED = MISSING  # option(REQUIRED, ...): a key without a default


def option(default: Any, check=None, doc: str = ""):
    """A field of a configuration dataclass: its default, its check (predicate, description) or
    None, and its doc (what it is, with the unit)."""
    meta = {"doc": doc}
    if check is not None:
        meta["check"] = check
    return field(default=default, metadata=meta)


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
