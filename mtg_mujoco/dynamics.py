"""The robot backends' own settings (the `dynamics` section beyond `backend` and `radius`),
declared apart from the backends so that a scenario is validated without importing MuJoCo."""

from __future__ import annotations

from dataclasses import dataclass

from .config import NONNEG, between, option, optional


@dataclass(frozen=True)
class MujocoConfig:
    """The MJCF team's robots: velocity servos on slide joints (robots.MujocoTeam)."""

    tau: float = option(0.05, between(1e-4, 100, "a number"), "servo time constant m / kv in s")
    mass: float = option(1.0, between(1e-3, 1e3, "a number"), "robot mass in kg")
    force_limit: float | None = option(None, optional(between(1e-6, 1e6, "a number")),
                                       "actuator force bound per axis in N")
    contact: bool = option(True, None, "robot-robot contact")
    delay: float = option(0.0, between(0, 10, "a number"), "actuation delay of the servo "
                          "command in s (a history of delay / h commands)")
    wall_margin: float = option(0.5, NONNEG, "slide-joint range beyond the domain in m")
