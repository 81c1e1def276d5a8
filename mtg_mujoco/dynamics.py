"""The robot backends' own settings (the `dynamics` section beyond `backend` and `radius`),
declared apart from the backends so that a scenario is validated without importing MuJoCo."""

from __future__ import annotations

from dataclasses import dataclass
from typing import Literal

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


@dataclass(frozen=True)
class UnicycleConfig:
    """A differential-drive robot (models/unicycle.xml; the defaults are a Pioneer 3-DX's, see
    models/README.md): the method's u becomes (v, omega), then two wheel speeds."""

    control: Literal["projection", "heading"] = option(
        "projection", None, "u -> (v, omega): projection (the point l ahead of the axle is a "
        "single integrator) | heading (turn toward u, drive as aligned)")
    projection: float = option(0.1, between(1e-3, 1.0, "a number of metres"),
                               "l: distance of the projected point ahead of the axle [m]")
    reads: Literal["projected", "centre"] = option(
        "projected", None, "the point the method reads and commands: the projected point or "
        "the axle's centre")
    turn_gain: float = option(4.0, between(0.01, 100, "a number"), "heading: omega = k "
                              "wrap(atan2(u) - theta) [1/s]")
    rate: float = option(100.0, between(1.0, 10000, "a number of Hz"), "how often the robot "
                         "recomputes its wheel speeds from u [Hz]; its period a whole number "
                         "of physics steps that divides the control period")
    mass: float = option(9.0, between(0.01, 1000, "a number of kg"), "chassis and wheels [kg]")
    wheel_radius: float = option(0.0975, between(0.005, 1.0, "a number of metres"), "[m]")
    track: float = option(0.33, between(0.01, 2.0, "a number of metres"),
                          "distance between the wheels' contact points [m]")
    wheel_speed: float = option(12.3, between(0.1, 1000, "a number"),
                                "wheel speed limit [rad/s]")
    torque: float = option(1.5, between(1e-3, 1000, "a number"), "wheel torque limit [N m]")
    friction: float = option(1.0, between(0.0, 10.0, "a number"),
                             "tyre-floor friction coefficient (the casters roll freely)")


@dataclass(frozen=True)
class QuadrotorConfig:
    """A quadrotor (models/quadrotor.xml; the defaults are a Crazyflie 2's) flown at a fixed
    altitude by a cascade: horizontal velocity -> acceleration -> attitude -> body moments."""

    altitude: float = option(1.0, between(0.05, 100, "a number of metres"), "flight height [m]")
    velocity_tau: float = option(0.25, between(0.01, 10, "a number of seconds"),
                                 "time constant of the velocity loop, 1 / k_v [s]")
    attitude_bandwidth: float = option(30.0, between(0.5, 1000, "a number"),
                                       "natural frequency of the attitude loop [rad/s]")
    altitude_bandwidth: float = option(4.0, between(0.1, 100, "a number"),
                                       "natural frequency of the altitude loop [rad/s]")
    tilt: float = option(35.0, between(1.0, 80.0, "a number of degrees"),
                         "largest commanded tilt [deg]")
    rate: float = option(250.0, between(1.0, 10000, "a number of Hz"),
                         "rate of the attitude loop [Hz]; its period a whole number of physics "
                         "steps that divides the control period")
    velocity_rate: float = option(50.0, between(1.0, 10000, "a number of Hz"),
                                  "rate of the velocity and altitude loops [Hz], at most the "
                                  "attitude loop's, its period a whole number of the latter's")
    mass: float = option(0.027, between(1e-3, 100, "a number of kg"), "[kg]")
    thrust_to_weight: float = option(2.25, between(1.05, 20, "a number"),
                                     "largest total thrust over m g")
