"""The MuJoCo backend's own settings (the `dynamics` section's keys beside `backend`, `radius`,
`robot` and the bodies' sections), declared apart from the backend so that a scenario is
validated without importing MuJoCo. The point mass reads all of them; every body the contacts
and the actuation delay; the unicycle the servo time constant too (its wheels')."""

from __future__ import annotations

from dataclasses import dataclass

from .config import between, option, optional


@dataclass(frozen=True)
class MujocoConfig:
    """The MJCF team's robots (robots.MujocoTeam): the point mass's servos, and what every body
    shares (contact, delay)."""

    tau: float = option(0.05, between(1e-4, 100, "a number"), "servo time constant m / kv in s")
    mass: float = option(1.0, between(1e-3, 1e3, "a number"), "robot mass in kg (the point "
                         "mass's; other bodies have their own)", needs={"robot": ("point",)})
    force_limit: float | None = option(None, optional(between(1e-6, 1e6, "a number")),
                                       "actuator force bound per axis in N (the point mass's)",
                                       needs={"robot": ("point",)})
    contact: bool = option(True, None, "robot-robot contact")
    delay: float = option(0.0, between(0, 10, "a number"), "actuation delay of the servo "
                          "command in s (a history of delay / h commands)")
