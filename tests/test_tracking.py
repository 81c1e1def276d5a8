"""Low-level tracking: lag, delay, force limits, contacts, distance from x_dot = u."""

import numpy as np
import pytest

from mtg_mujoco import simulate
from mtg_mujoco.core.metrics import lag_time
from mtg_mujoco.problem import Problem
from mtg_mujoco.robots import MujocoTeam

from .conftest import scenario

START = np.array([[3.0, 8.0], [3.0, 14.0], [9.0, 8.0], [9.0, 14.0]])
U = (0.18, -0.24)  # |u| = 0.3 m/s: 20 s of ramp stay well inside A, robots 6 m apart


def ramp(seconds=2.0, u=U, **changes):
    """Hold one command from rest; returns positions and velocities at the ticks, commands."""
    s = scenario("static", **changes)
    team = MujocoTeam(Problem(s), record_steps=True)
    team.reset(START)
    n = round(seconds / s.rates.control_dt)
    U = np.tile(np.asarray(u), (n, 4, 1))
    x, v = [team.positions.copy()], [team.velocities.copy()]
    for j in range(n):
        team.step(U[j])
        x.append(team.positions.copy())
        v.append(team.velocities.copy())
    team.tick_velocities = np.array(v)
    return s, team, np.array(x), U


@pytest.mark.parametrize("tau", [0.05, 0.2])
def test_lag_of_a_constant_velocity_ramp_is_u_tau(tau):
    s, team, x, U = ramp(20.0, **{"dynamics.tau": tau})
    # The deficit behind the ideal path settles at |u| tau ...
    ideal = x[0] + np.cumsum(U * s.rates.control_dt, axis=0)
    np.testing.assert_allclose(np.linalg.norm(ideal[-1] - x[-1], axis=-1), 0.3 * tau, rtol=1e-6)
    # ... and the fitted lag time is tau.
    theta = lag_time(x, team.tick_velocities, U, s.rates.control_dt)
    assert theta == pytest.approx(tau, rel=1e-3)


def test_delay_shifts_the_response_by_the_delay():
    d = 0.1
    s0, t0, _, _ = ramp(20.0)
    s1, t1, x1, U = ramp(20.0, **{"dynamics.delay": d})
    v0, v1 = np.concatenate(t0.steps), np.concatenate(t1.steps)
    k = round(d / s0.rates.physics_dt)
    np.testing.assert_allclose(v1[:k], 0.0, atol=1e-15)
    np.testing.assert_allclose(v1[k:], v0[: len(v0) - k], rtol=1e-12, atol=1e-15)
    ideal = x1[0] + np.cumsum(U * s1.rates.control_dt, axis=0)
    np.testing.assert_allclose(np.linalg.norm(ideal[-1] - x1[-1], axis=-1),
                               0.3 * (s1.dynamics.tau + d), rtol=1e-6)
    theta = lag_time(x1, t1.tick_velocities, U, s1.rates.control_dt)
    # the delay's share d (u(t) - u(t - W)) is fitted against v(t) - v(t - W): exact once v
    # has caught up with u, so only the first few ticks of the ramp bias it
    assert theta == pytest.approx(s1.dynamics.tau + d, rel=0.02)


def test_force_limit_bounds_the_acceleration_at_every_step():
    F = 1.5
    s, team, _, _ = ramp(1.0, u=(1.0, 0.0), **{"dynamics.force_limit": F})
    v = np.concatenate([np.zeros((1, 4, 2)), *team.steps])
    accel = np.abs(np.diff(v, axis=0)) / s.rates.physics_dt
    assert accel.max() <= F / s.dynamics.mass * (1 + 1e-9)
    assert accel.max() >= 0.99 * F / s.dynamics.mass  # and it binds
    assert team.totals.saturated_time > 0


@pytest.mark.parametrize("contact", [True, False])
def test_contacts_are_counted(contact):
    s = scenario("static", **{"dynamics.contact": contact})
    team = MujocoTeam(Problem(s))
    team.reset(np.array([[8.0, 10.0], [12.0, 10.0], [3.0, 3.0], [17.0, 17.0]]))
    u = np.array([[1.0, 0.0], [-1.0, 0.0], [0.0, 0.0], [0.0, 0.0]])
    for _ in range(30):  # they meet after ~1.75 s and keep pushing
        team.step(u)
    if contact:
        tot = team.totals
        assert tot.contact_onsets == 1 and tot.contact_time == pytest.approx(1.25, abs=0.1)
    else:
        assert team.totals.contact_onsets == 0 and team.totals.contact_time == 0


def distance_from_ideal(tau):
    base = {"duration": 20.0, "methods": ["adaptive"], "dynamics.contact": False}
    a = simulate(scenario("static", **base, **{"dynamics.tau": tau}), "adaptive")
    b = simulate(scenario("static", **base, **{"dynamics.backend": "ideal"}), "adaptive")
    return np.linalg.norm(a.positions - b.positions, axis=-1).max()


def test_fast_servo_stays_near_the_ideal_trajectory_and_a_slow_one_does_not():
    assert distance_from_ideal(0.004) < 0.25  # tau = 2 physics steps: within a robot radius
    assert distance_from_ideal(1.0) > 2.0
