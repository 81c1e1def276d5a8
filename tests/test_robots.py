import mujoco
import numpy as np
import pytest

from mtg_mujoco import scene
from mtg_mujoco.problem import Problem
from mtg_mujoco.robots import IdealTeam, MujocoTeam
from mtg_mujoco.studies.sweep import is_sweep, load_sweep

from .conftest import SCENARIOS, scenario

START = np.array([[4.0, 4.0], [15.0, 5.0], [5.0, 15.0], [14.0, 16.0]])


def step_response(tau, u):
    """Velocities of every robot at every physics step after a command step from rest."""
    s = scenario("static", **{"dynamics.tau": tau})
    team = MujocoTeam(Problem(s))
    team.reset(START)
    team.data.ctrl[team.act] = u
    v = []
    for _ in range(int(5 * tau / s.rates.physics_dt)):
        mujoco.mj_step(team.model, team.data)
        v.append(team.velocities.copy())
    return s, team, np.array(v)  # (steps, N, 2)


@pytest.mark.parametrize("tau", [0.05, 0.1, 0.5])
def test_velocity_servo_matches_first_order_lag(tau):
    u = np.array([0.8, -0.5])
    s, team, v = step_response(tau, u)
    h, m = s.rates.physics_dt, s.dynamics.mass
    kv = team.model.actuator_gainprm[0, 0]
    assert m / kv == pytest.approx(tau)
    # implicitfast: v_n = u (1 - (1 + a)^-n), a = h kv / m, exactly.
    n = np.arange(1, len(v) + 1)
    exact = u * (1 - (1 + h * kv / m) ** -n)[:, None]
    for i in range(s.team.n_robots):
        np.testing.assert_allclose(v[:, i], exact, rtol=1e-9, atol=1e-12)
        # The continuous lag 1 - exp(-t / tau): fit tau from log(1 - v / u), every robot and axis.
        for axis in range(2):
            slope = np.polyfit(n * h, np.log(1 - v[:, i, axis] / u[axis]), 1)[0]
            assert -1 / slope == pytest.approx(tau, rel=0.02)


def test_force_limit_bounds_the_acceleration():
    F = 2.0
    s = scenario("static", **{"dynamics.force_limit": F})
    team = MujocoTeam(Problem(s))
    team.reset(START)
    v0 = team.velocities.copy()
    team.step(np.array([[1.0, 0.0], [0.0, -1.0], [-0.6, 0.8], [0.6, 0.8]]))
    accel = (team.velocities - v0) / s.rates.control_dt
    assert np.all(np.abs(accel) <= F / s.dynamics.mass + 1e-9)
    assert team.totals.saturated_time > 0


def random_run(s, seconds=30.0, seed=0):
    team = MujocoTeam(Problem(s))
    if s.walls:
        team.reset(Problem(s).initial_positions())
    else:
        team.reset(START[: s.team.n_robots] if s.team.n_robots <= 4 else
                   np.random.default_rng(seed).uniform(1, 19, (s.team.n_robots, 2)))
    rng = np.random.default_rng(seed)
    for j in range(int(seconds / s.rates.control_dt)):
        u = rng.uniform(-1, 1, (s.team.n_robots, 2))
        if j % 150 < 100:  # drive everyone into the same corner: joint limits and contacts
            u = -np.ones((s.team.n_robots, 2))
        team.step(u)
    return team


@pytest.mark.parametrize("name", sorted(p.stem for p in SCENARIOS.glob("*.yaml")
                                         if not is_sweep(p)))
def test_every_scene_compiles_and_random_commands_raise_no_warning(name):
    s = scenario(name)
    team = random_run(s)
    assert team.warnings() == []
    # the corner pile-up made contacts (with walls: against them, from starts in the free space)
    assert team.totals.contact_time + team.totals.wall_contact_time > 0
    assert np.all(np.isfinite(team.positions))


@pytest.mark.parametrize("n", [1, 2, 7])
def test_teams_of_any_size_are_built_from_one_robot_definition(n):
    s = scenario("static", **{"team.n_robots": n})
    model = scene.build_model(Problem(s))
    assert model.nu == 2 * n and model.njnt == 2 * n
    assert model.body_mass[1:].tolist() == [s.dynamics.mass] * n
    assert random_run(s, seconds=5.0).warnings() == []


def test_contact_can_be_switched_off():
    s = scenario("static", **{"dynamics.contact": False})
    assert random_run(s).totals.contact_time == 0


def test_slide_joints_reach_a_little_beyond_the_domain():
    s = scenario("static")
    model = scene.build_model(Problem(s))
    np.testing.assert_allclose(model.jnt_range, [[-0.5, 20.5]] * model.njnt)
    assert model.opt.integrator == mujoco.mjtIntegrator.mjINT_IMPLICITFAST
    assert np.all(model.dof_damping == 0) and np.all(model.dof_frictionloss == 0)


def test_ideal_team_integrates_exactly():
    s = scenario("static", **{"dynamics.backend": "ideal"})
    team = IdealTeam(Problem(s))
    team.reset(START)
    u = np.full((4, 2), 0.3)
    for _ in range(10):
        team.step(u)
    np.testing.assert_allclose(team.positions, START + 10 * 0.1 * 0.3, atol=1e-12)
    assert team.totals.err_sq == 0.0


def test_every_sweep_in_scenarios_loads():
    for p in SCENARIOS.glob("*.yaml"):
        if is_sweep(p):
            assert len(load_sweep(p).settings) > 1


def test_the_built_team_writes_out_as_one_mjcf_file_that_loads(tmp_path):
    s = scenario("static", **{"team.n_robots": 3, "dynamics.tau": 0.2})
    path = tmp_path / "team.xml"
    path.write_text(scene.to_xml(Problem(s)))
    model = mujoco.MjModel.from_xml_path(str(path))
    built = scene.build_model(Problem(s))
    assert (model.nq, model.nu, model.ngeom) == (built.nq, built.nu, built.ngeom)
    np.testing.assert_allclose(model.actuator_gainprm[:, 0], built.actuator_gainprm[:, 0])
    assert model.actuator_gainprm[0, 0] == pytest.approx(s.dynamics.mass / 0.2)
