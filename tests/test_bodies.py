"""Robot bodies: the unicycle's maps against closed forms, the MuJoCo unicycle and quadrotor
against what they are commanded, every body under every method, records and bad keys."""

import imageio.v3 as iio
import mujoco
import numpy as np
import pytest

from mtg_mujoco import load_run, simulate
from mtg_mujoco.cli import replay_main, run_main
from mtg_mujoco.core import bodies
from mtg_mujoco.episode import numerics
from mtg_mujoco.problem import Problem
from mtg_mujoco.record import load, save
from mtg_mujoco.robots import MujocoTeam
from mtg_mujoco.scenario import ScenarioError, replace

from .conftest import needs_egl, scenario
from .test_domains import SERPENTINE

BODY = {"unicycle": {"dynamics.robot": "unicycle"},
        "quadrotor": {"dynamics.robot": "quadrotor"}}


def rk4(f, y, dt, n):
    h = dt / n
    for _ in range(n):
        k1 = f(y)
        k2 = f(y + 0.5 * h * k1)
        k3 = f(y + 0.5 * h * k2)
        k4 = f(y + h * k3)
        y = y + h / 6 * (k1 + 2 * k2 + 2 * k3 + k4)
    return y


def test_the_projected_point_moves_exactly_with_u():
    rng = np.random.default_rng(0)
    pose = np.c_[rng.uniform(0, 10, (50, 2)), rng.uniform(-np.pi, np.pi, 50)]
    u = rng.normal(0, 1, (50, 2))
    ell, dt = 0.1, 0.3
    new = bodies.projected_step(pose, u, ell, dt)

    def ahead(p):
        return p[:, :2] + ell * np.c_[np.cos(p[:, 2]), np.sin(p[:, 2])]

    np.testing.assert_allclose(ahead(new), ahead(pose) + u * dt, atol=1e-12)

    def closed_loop(p):  # the unicycle under the map, integrated numerically
        v, w = bodies.projection(np.c_[np.cos(p[:, 2]), np.sin(p[:, 2])], u, ell)
        return np.c_[v * np.cos(p[:, 2]), v * np.sin(p[:, 2]), w]

    ref = rk4(closed_loop, pose, dt, 3000)
    np.testing.assert_allclose(new[:, :2], ref[:, :2], atol=1e-9)
    np.testing.assert_allclose(bodies.wrap(new[:, 2] - ref[:, 2]), 0, atol=1e-9)


def test_a_quaternions_heading_is_its_yaw():
    rng = np.random.default_rng(2)
    th = rng.uniform(-np.pi, np.pi, 30)
    tilt = rng.normal(0, 0.05, (30, 2))  # a little roll and pitch, as on a real floor
    q = np.c_[np.cos(th / 2), tilt, np.sin(th / 2)]
    q /= np.linalg.norm(q, axis=1, keepdims=True)
    e = bodies.forward(q)
    np.testing.assert_allclose(np.arctan2(e[:, 1], e[:, 0]), bodies.yaw(q), atol=1e-12)
    np.testing.assert_allclose(np.linalg.norm(e, axis=1), 1.0)


def test_arcs_and_wheel_speeds_are_exact():
    rng = np.random.default_rng(1)
    pose = np.c_[rng.uniform(0, 10, (20, 2)), rng.uniform(-np.pi, np.pi, 20)]
    v, w = rng.normal(0, 1, 20), np.r_[rng.normal(0, 3, 19), 0.0]

    def f(p):
        return np.c_[v * np.cos(p[:, 2]), v * np.sin(p[:, 2]), w]

    np.testing.assert_allclose(bodies.arc(pose, v, w, 0.4), rk4(f, pose, 0.4, 2000), atol=1e-10)
    # wheel speeds: v = r (left + right) / 2, omega = r (right - left) / b; scaled together
    left, right = bodies.wheels(v, w, 0.1, 0.3, 1e9)
    np.testing.assert_allclose(0.1 * (left + right) / 2, v)
    np.testing.assert_allclose(0.1 * (right - left) / 0.3, w)
    sl, sr = bodies.wheels(v, w, 0.1, 0.3, 5.0)
    assert np.maximum(np.abs(sl), np.abs(sr)).max() <= 5.0 + 1e-12
    np.testing.assert_allclose(sl * right, sr * left, atol=1e-12)  # the same curvature
    # the heading controller turns toward u, and drives only when facing it within 90 deg
    vh, wh = bodies.heading(np.zeros(3), np.array([[1.0, 0.0], [0.0, 1.0], [-1.0, 0.1]]), 4.0)
    np.testing.assert_allclose(vh, [1.0, 0.0, 0.0], atol=1e-12)
    assert wh[0] == 0 and wh[1] == pytest.approx(2 * np.pi) and wh[2] > 0


def test_the_ideal_unicycle_reads_the_point_it_steers():
    s = scenario("static", **{"dynamics.backend": "ideal", "dynamics.robot": "unicycle"})
    team = Problem(s).team()
    x0 = np.array([[4.0, 4.0], [15.0, 5.0], [5.0, 15.0], [14.0, 16.0]])
    team.reset(x0)
    np.testing.assert_allclose(team.positions, x0 + [0.1, 0.0])  # l ahead, facing +x
    u = np.array([[0.0, 1.0], [-0.8, 0.6], [0.6, 0.8], [-1.0, 0.0]])
    for _ in range(20):
        before = team.positions
        team.step(u)
        np.testing.assert_allclose(team.positions, before + 0.1 * u, atol=1e-12)
    # it turned toward u: after 2 s at 1 m/s with l = 0.1 m the heading is u's ...
    np.testing.assert_allclose(team.headings[:3], np.arctan2(u[:3, 1], u[:3, 0]), atol=1e-6)
    # ... but straight behind it is an equilibrium of the map: it backs up, facing +x
    assert team.headings[3] == 0.0


def drive(s, left, right, seconds):
    """A MuJoCo unicycle team with its wheels held at (left, right) rad/s for `seconds`."""
    team = MujocoTeam(Problem(s))
    team.reset(np.array([[10.0, 10.0]]))
    m, d = team.model, team.data
    poses, wheel = [], []
    for _ in range(round(seconds / s.rates.physics_dt)):
        d.ctrl[team.act[0]] = [left, right]
        mujoco.mj_step(m, d)
        poses.append(team.poses[0].copy())
        wheel.append(d.qvel[[m.jnt_dofadr[m.joint(f"r0_{w}").id] for w in ("left", "right")]])
    return team, np.array(poses), np.array(wheel)


@pytest.mark.parametrize("left,right", [(8.0, 8.0), (4.0, 8.0)])
def test_the_mujoco_unicycle_drives_straight_and_in_circles(left, right):
    s = scenario("static", **{"team.n_robots": 1, **BODY["unicycle"]})
    c = s.dynamics.unicycle
    team, poses, wheel = drive(s, left, right, 4.0)
    h = s.rates.physics_dt
    late = slice(len(poses) // 2, None)  # after the wheels' lag
    speed = np.linalg.norm(np.diff(poses[:, :2], axis=0), axis=1) / h
    yaw_rate = bodies.wrap(np.diff(poses[:, 2])) / h
    v = c.wheel_radius * (left + right) / 2
    w = c.wheel_radius * (right - left) / c.track
    # within 2% of the rolling kinematics: what is left is the tyres' slip
    assert np.mean(speed[late]) == pytest.approx(v, rel=0.02)
    assert np.mean(yaw_rate[late]) == pytest.approx(w, rel=0.02, abs=1e-3)
    rolled = c.wheel_radius * wheel[late].mean(axis=0)  # the tyres' surface speed
    slip = 1 - np.mean(speed[late]) / rolled.mean()
    assert abs(slip) < 0.02
    assert np.abs(poses[late, :2] - poses[late][0, :2]).max() > 0.5  # it went somewhere
    assert not team.warnings()


def test_the_quadrotor_holds_its_altitude_and_lags_as_its_velocity_loop():
    s = scenario("static", **{"team.n_robots": 1, **BODY["quadrotor"]})
    c = s.dynamics.quadrotor
    team = MujocoTeam(Problem(s))
    team.reset(np.array([[5.0, 10.0]]))
    v, z = [], []
    for _ in range(30):  # 3 s: a 0.8 m/s step along x
        team.step(np.array([[0.8, 0.0]]))
        v.append(team.velocities[0].copy())
        z.append(team.poses[0, 2])
    v = np.array(v)
    t63 = 0.1 * (1 + np.argmax(v[:, 0] >= 0.632 * 0.8))
    # a first-order lag of tau_v, slowed by the attitude loop (about 2 / bandwidth)
    assert c.velocity_tau - 0.1 <= t63 <= c.velocity_tau + 3 / c.attitude_bandwidth + 0.1
    assert v[-5:, 0] == pytest.approx(0.8, abs=0.02) and np.abs(v[:, 1]).max() < 0.01
    assert np.abs(np.array(z) - c.altitude).max() < 0.03  # 3 cm while it accelerates
    assert not team.warnings()


@pytest.mark.parametrize("speed", [1.0, 3.0, 5.0])
def test_a_quadrotor_driven_into_a_wall_brakes_and_stops_short_of_it(speed):
    """Straight at the rim (its face 0.75 m beyond A) from 5 m away: with the brake the hull
    never enters the wall's contact margin and comes to rest near its reach; without it, the
    quadrotor presses into the wall (as it did before the brake)."""
    def push(brake: bool):
        s = scenario("static", duration=10.0, **{
            "team.n_robots": 1, "team.u_max": speed, "team.initial_positions": [[15.0, 10.0]],
            **BODY["quadrotor"], "dynamics.quadrotor.brake": brake})
        p = Problem(s)
        team = MujocoTeam(p)
        team.reset(np.array([[15.0, 10.0]]))
        xs = []
        for _ in range(p.n_ticks):
            team.step(np.array([[speed, 0.0]]))
            xs.append(team.positions[0, 0])
        return p, team, np.array(xs)

    p, team, xs = push(True)
    face = p.size[0] + p.scenario.dynamics.wall_margin + p.radius
    reach = team.driver.brake.reach
    assert team.totals.wall_contact_time == 0 and team.totals.wall_depth == 0
    assert xs.max() <= face - reach + 0.005  # critically damped: no overshoot
    assert xs[-1] >= face - reach - (0.05 if speed > 1 else 0.15)  # and it got there
    assert not team.crashes and not team.warnings()
    _, loose, _ = push(False)
    assert loose.totals.wall_contact_time > 0.05


def test_the_brake_cuts_only_the_speed_toward_a_wall():
    from mtg_mujoco.bodies.quadrotor import Brake

    # a wall x in [10, 11], y in [0, 20]; reach 0.3 m, lag 0.25 s: T = 1 s
    b = Brake(np.array([[10.5, 10.0]]), np.array([[0.5, 10.0]]), 0.3, 0.25, 2.0)
    x = np.array([[9.0, 5.0], [9.0, 5.0], [5.0, 5.0], [9.5, 5.0]])
    u = np.array([[2.0, 1.0], [-2.0, 1.0], [2.0, 0.0], [1.0, 0.0]])
    out = b(x, u)
    assert out[0] == pytest.approx([0.7, 1.0])  # gap 1 - 0.3: 0.7 / T toward it; y kept
    assert np.array_equal(out[1:3], u[1:3])  # going away, and too far to cut
    assert out[3] == pytest.approx([0.2, 0.0])
    assert b(np.array([[9.8, 5.0]]), np.array([[1.0, 0.0]]))[0] == pytest.approx([0.0, 0.0])


@pytest.mark.parametrize("robot", ["point", "unicycle", "quadrotor"])
def test_every_body_compiles_and_steps_random_commands_without_a_warning(robot):
    s = scenario("static", **{"dynamics.robot": robot, "team.n_robots": 8})
    team = MujocoTeam(Problem(s))
    team.reset(np.array([[2.5 + 5 * (i % 4), 5 + 10 * (i // 4)] for i in range(8)]))
    rng = np.random.default_rng(4)
    for _ in range(50):  # 5 s of commands that jump every tick
        u = rng.normal(0, 1, (8, 2))
        u *= np.minimum(1, 1 / np.linalg.norm(u, axis=1, keepdims=True))
        team.step(u)
    assert np.isfinite(team.poses).all() and not team.warnings()
    if robot == "quadrotor":  # still at its altitude, upright
        assert np.abs(team.poses[:, 2] - s.dynamics.quadrotor.altitude).max() < 0.05
        assert bodies.tilt(team.poses[:, 3:]).max() < np.radians(s.dynamics.quadrotor.tilt)


@pytest.mark.parametrize("robot", ["point", "unicycle", "quadrotor"])
@pytest.mark.parametrize("backend", ["ideal", "mujoco"])
@pytest.mark.parametrize("method", ["adaptive", "uniform", "gaps", "hedac", "voronoi",
                                    "lawnmower"])
def test_every_method_runs_on_every_body_with_the_filter(robot, backend, method):
    s = scenario("static", **{"dynamics.robot": robot, "dynamics.backend": backend,
                              "duration": 6.0, "safety.kind": "cbf", "domain.grid": 40})
    r = simulate(s, method)
    assert not r.warnings, r.warnings
    assert np.isfinite(r.positions).all() and r.tracking["path_length"] > 0.5
    if robot == "unicycle" or (robot == "quadrotor" and backend == "mujoco"):
        assert r.headings is not None and r.headings.shape == r.positions.shape[:2]
    else:  # a quadrotor's ideal is the point mass
        assert r.headings is None and r.poses is None


@pytest.mark.parametrize("robot", ["unicycle", "quadrotor"])
@pytest.mark.parametrize("backend", ["ideal", "mujoco"])
def test_bodies_stay_out_of_walls(robot, backend):
    s = scenario("static", **SERPENTINE, **{"dynamics.robot": robot,
                                            "dynamics.backend": backend, "duration": 30.0})
    r = simulate(s, "uniform")
    from mtg_mujoco.problem import Problem

    p = Problem(s)
    centres = r.positions if r.poses is None else r.poses[..., :2]
    assert p.domain.is_free(centres.reshape(-1, 2)).all()
    assert not r.warnings, r.warnings


def test_sixteen_unicycles_with_the_filter_never_touch():
    s = scenario("static", **{"dynamics.robot": "unicycle", "team.n_robots": 16,
                              "safety.kind": "cbf", "duration": 60.0, "domain.size": [12, 12],
                              "domain.grid": 48})
    r = simulate(s, "uniform")
    assert r.tracking["contact"] == 0.0 and not r.warnings
    c = r.poses[..., :2]  # the discs' centres
    d = np.linalg.norm(c[:, :, None] - c[:, None], axis=-1)
    d[:, np.arange(16), np.arange(16)] = np.inf
    assert d.min() >= 2 * s.dynamics.radius


@pytest.mark.parametrize("robot", ["unicycle", "quadrotor"])
def test_records_keep_the_poses(robot, tmp_path):
    s = scenario("static", **{"dynamics.robot": robot, "duration": 4.0})
    r = simulate(s, "uniform")
    save(tmp_path / "run.npz", r)
    back = load(tmp_path / "run.npz")
    np.testing.assert_array_equal(back.poses, r.poses)
    np.testing.assert_array_equal(back.headings, r.headings)
    assert r.poses.shape[-1] == {"unicycle": 3, "quadrotor": 7}[robot]
    if robot == "quadrotor":  # level flight at its altitude, tilts recorded
        assert np.abs(r.poses[..., 2] - s.dynamics.quadrotor.altitude).max() < 0.05
        assert bodies.tilt(r.poses[-1, :, 3:]).max() < np.radians(s.dynamics.quadrotor.tilt)


@pytest.mark.parametrize("sets,key", [
    (["dynamics.robot=tank"], "dynamics.robot"),
    (["dynamics.robot=unicycle", "dynamics.unicycle.projection=0"],
     "dynamics.unicycle.projection"),
    (["dynamics.unicycle.control=spin"], "dynamics.unicycle.control"),
    (["dynamics.unicycle.reads=nose"], "dynamics.unicycle.reads"),
    (["dynamics.unicycle.wheels=3"], "dynamics.unicycle.wheels"),
    (["dynamics.quadrotor.tilt=90"], "dynamics.quadrotor.tilt"),
    (["dynamics.quadrotor.attitude_bandwidth=-1"], "dynamics.quadrotor.attitude_bandwidth"),
    (["dynamics.quadrotor.thrust_to_weight=1"], "dynamics.quadrotor.thrust_to_weight"),
    # rates a body's controller cannot keep: not a whole number of physics steps (3.33), or
    # not a whole number of times a control period (250 Hz: 12.5 updates in 50 ms), or a
    # velocity loop faster than the attitude loop or between its updates
    (["dynamics.robot=unicycle", "dynamics.unicycle.rate=150"], "dynamics.unicycle.rate"),
    (["dynamics.robot=quadrotor", "rates.control_dt=0.05"], "dynamics.quadrotor.rate"),
    (["dynamics.robot=quadrotor", "dynamics.quadrotor.velocity_rate=500"],
     "dynamics.quadrotor.velocity_rate"),
    (["dynamics.robot=quadrotor", "dynamics.quadrotor.velocity_rate=60"],
     "dynamics.quadrotor.velocity_rate"),
])
def test_bad_body_keys_are_one_line_naming_the_key(sets, key, tmp_path, monkeypatch, capsys):
    monkeypatch.chdir(tmp_path)
    args = [x for s in sets for x in ("--set", s)]
    assert run_main(["static", "--no-video", *args, "--out", "o"]) == 2
    err = capsys.readouterr().err.strip()
    assert len(err.splitlines()) == 1 and key in err, err
    assert not (tmp_path / "o").exists()


def test_a_rate_is_checked_where_a_controller_keeps_it():
    """The ideal backend runs no controller at a rate (the exact map, x_dot = u) except the
    heading unicycle's; the refused rate stands where one does."""
    odd = {"rates.control_dt": 0.05, "duration": 2.0}  # 12.5 attitude updates a period
    s = scenario("static", **{"dynamics.backend": "ideal", "dynamics.robot": "quadrotor", **odd})
    assert s.dynamics.quadrotor.rate == 250.0
    with pytest.raises(ScenarioError, match="dynamics.quadrotor.rate"):
        replace(s, **{"dynamics.backend": "mujoco"})
    u = scenario("static", **{"dynamics.backend": "ideal", "dynamics.robot": "unicycle",
                              "dynamics.unicycle.rate": 150.0})
    with pytest.raises(ScenarioError, match="dynamics.unicycle.rate"):
        replace(u, **{"dynamics.unicycle.control": "heading"})


@needs_egl
@pytest.mark.parametrize("robot", ["unicycle", "quadrotor"])
def test_a_run_of_each_body_replays_and_reruns(robot, tmp_path):
    out = tmp_path / "run"
    small = ["--set", "duration=4", "--set", "video.speed=4", "--set", "video.fps=4",
             "--set", "video.width=160", "--set", "video.height=128", "--set",
             f"dynamics.robot={robot}", "--set", "methods=[uniform]"]
    assert run_main(["static", "--out", str(out), *small]) == 0
    first = load_run(out)["uniform"]
    assert first.poses is not None and (out / "video_uniform.mp4").stat().st_size > 0
    again = tmp_path / "again"
    assert replay_main([str(out), "--out", str(again), "--jobs", "1"]) == 0
    frames = iio.imread(again / "video_uniform.mp4")
    assert frames.shape[1:] == (128, 160, 3) and len(frames) >= 4
    rerun = tmp_path / "rerun"  # its scenario.yaml gives the same run
    assert run_main([str(out / "scenario.yaml"), "--out", str(rerun), "--no-video"]) == 0
    np.testing.assert_array_equal(load_run(rerun)["uniform"].poses, first.poses)


def rotations(q: np.ndarray) -> np.ndarray:
    """Rotation matrices (N, 3, 3), body to world, of quaternions (N, 4) [w, x, y, z]."""
    w, x, y, z = q.T
    return np.stack([
        np.stack([1 - 2 * (y * y + z * z), 2 * (x * y - w * z), 2 * (x * z + w * y)], -1),
        np.stack([2 * (x * y + w * z), 1 - 2 * (x * x + z * z), 2 * (y * z - w * x)], -1),
        np.stack([2 * (x * z - w * y), 2 * (y * z + w * x), 1 - 2 * (x * x + y * y)], -1),
    ], axis=1)


def test_the_cascade_aims_the_thrust_and_its_attitude_error_is_lees():
    c = bodies.Cascade(0.027, np.array([2.4e-5, 2.4e-5, 3.2e-5]), 1.0, 0.25, 30, 4, 0.6, 0.6)
    rng = np.random.default_rng(0)
    pos, vel, w = rng.random((6, 3)), rng.normal(size=(6, 3)), rng.normal(size=(6, 3))
    q = rng.normal(size=(6, 4))
    q /= np.linalg.norm(q, axis=1, keepdims=True)
    u = rng.normal(size=(6, 2))
    c.outer(pos, vel, q, u)
    qd = c._L[:, :, 0] * [1, -1, -1, -1]  # q_d^-1 is the first column of its matrix
    Rd = rotations(qd)
    a = (u - vel[:, :2]) / 0.25
    n = np.linalg.norm(a, axis=1, keepdims=True)
    a = np.where(n > c.a_max, a * c.a_max / n, a)
    f = np.c_[a, 16 * (1.0 - pos[:, 2]) - 8 * vel[:, 2] + bodies.G]
    np.testing.assert_allclose(Rd[:, :, 2], f / np.linalg.norm(f, axis=1, keepdims=True),
                               atol=1e-12)  # b_3 along the force
    assert np.abs(Rd[:, 1, 0]).max() < 1e-12  # zero yaw: b_1 in the x-z plane
    # e_R = vee(R_d^T R - R^T R_d) / 2 (Lee, Leok and McClamroch), from the quaternions
    P = Rd.transpose(0, 2, 1) @ rotations(q)
    e_R = 0.5 * np.c_[P[:, 2, 1] - P[:, 1, 2], P[:, 0, 2] - P[:, 2, 0], P[:, 1, 0] - P[:, 0, 1]]
    M = c.inner(q, w)
    J = np.array([2.4e-5, 2.4e-5, 3.2e-5])
    np.testing.assert_allclose(M, -J * (900 * e_R + 60 * w) + np.cross(w, J * w), atol=1e-15)
    # the thrust: the force's component along the body's z axis, within [0, T_max]
    b3 = rotations(q)[:, :, 2]
    np.testing.assert_allclose(c.thrust, np.clip(0.027 * (f * b3).sum(axis=1), 0, 0.6),
                               atol=1e-15)


def test_the_cascade_resolves_the_smallest_tilts_and_survives_free_fall():
    """Near hover the desired attitude tilts by angles of 1e-10 rad (sqrt(1 - cos) would
    round them to 0); a command of no force at all (free fall) stops nothing."""
    c = bodies.Cascade(0.027, np.array([2.4e-5, 2.4e-5, 3.2e-5]), 1.0, 0.25, 30, 4, 0.6, 0.6)
    level = np.array([[1.0, 0.0, 0.0, 0.0]])
    c.outer(np.array([[0.0, 0.0, 1.0]]), np.zeros((1, 3)), level, np.array([[1e-9, 2e-9]]))
    qd = c._L[:, :, 0] * [1, -1, -1, -1]
    f = np.array([4e-9, 8e-9, bodies.G])
    np.testing.assert_allclose(rotations(qd)[0, :, 2], f / np.linalg.norm(f), rtol=1e-9,
                               atol=1e-20)
    with numerics():  # floating-point errors raise here, as in every run
        c.outer(np.array([[0.0, 0.0, 1.0 + bodies.G / 16]]), np.zeros((1, 3)), level,
                np.zeros((1, 2)))  # a_z = -g: no force to aim along
        M = c.inner(level, np.zeros((1, 3)))
    assert c.thrust[0] == 0.0 and np.isfinite(M).all()


def test_loops_their_rates_cannot_keep_are_refused_and_an_unstable_run_fails(monkeypatch,
                                                                             tmp_path, capsys):
    """A critically damped loop held over its period is stable only for w h < 1: the quadrotor's
    loops are refused beyond half of that; one that gets through (the bound lifted here) turns
    the quadrotors over, and the run stops with one line naming the body and its keys."""
    from mtg_mujoco.bodies import quadrotor
    from mtg_mujoco.cli import run_main

    with pytest.raises(ScenarioError, match=r"attitude_bandwidth: expected at most 125 rad/s"):
        scenario("static", **BODY["quadrotor"], **{"dynamics.quadrotor.attitude_bandwidth":
                                                   1000.0})
    with pytest.raises(ScenarioError, match=r"velocity_tau: expected at least 0.04 s"):
        scenario("static", **BODY["quadrotor"], **{"dynamics.quadrotor.velocity_tau": 0.01})
    with pytest.raises(ScenarioError, match=r"friction: expected a number in \[0.05, 10\]"):
        scenario("static", **BODY["unicycle"], **{"dynamics.unicycle.friction": 0.0})
    monkeypatch.setattr(quadrotor, "SAMPLED", 100.0)
    out = tmp_path / "r"
    assert run_main(["static", "--no-video", "--set", "duration=10", "--set",
                     "dynamics.robot=quadrotor", "--set",
                     "dynamics.quadrotor.attitude_bandwidth=1000", "--out", str(out),
                     "--jobs", "1", "--quiet"]) == 1
    err = capsys.readouterr().err.strip()
    assert len(err.splitlines()) == 1 and "UnstableError: the quadrotor simulation went " \
        "unstable by t = " in err and "turned over" in err and "attitude_bandwidth" in err, err
    assert (tmp_path / "r.incomplete" / "INCOMPLETE").exists()


def test_a_quadrotor_that_comes_down_crashes_on_the_floor_and_lies_there():
    """The floor is physical: thrown at it (2 m/s down, 1 m up), a quadrotor's frame meets the
    ground instead of passing through; it crashes, its motors go off, it stays where it fell
    (no flying back up), and the run says so; its teammate flies on."""
    s = scenario("static", **{"team.n_robots": 2, **BODY["quadrotor"]})
    team = MujocoTeam(Problem(s))
    team.reset(np.array([[5.0, 10.0], [12.0, 10.0]]))
    _, v, _ = team.driver.views(team.data)
    v[0, 2] = -6.0  # robot 0 thrown at the floor
    z, x = [], []
    for _ in range(30):
        team.step(np.array([[0.5, 0.0], [0.5, 0.0]]))
        z.append(team.poses[:, 2].copy())
        x.append(team.positions[0].copy())
    z, x = np.array(z), np.array(x)
    assert z[:, 0].min() > -0.01  # never below the floor
    assert [c.robot for c in team.crashes] == [0] and team.crashes[0].how == "it hit the floor"
    assert team.crashes[0].speed > 1.0 and 0.0 < team.crashes[0].t < 1.0
    assert z[-10:, 0].max() < 0.03  # on its frame, 15 mm high
    assert np.abs(x[-10:] - x[-10]).max() < 1e-3  # and stays there, commanded or not
    assert np.all(team.data.ctrl[:4] == 0.0)
    assert np.abs(z[:, 1] - s.dynamics.quadrotor.altitude).max() < 0.03
    assert any("robot 0 crashed at t = " in w for w in team.warnings())


def test_a_run_counts_its_crashes_on_both_backends():
    for backend in ("ideal", "mujoco"):
        r = simulate(scenario("static", **{"duration": 2.0, "dynamics.backend": backend,
                                           **BODY["quadrotor"]}), "uniform")
        assert r.tracking["crashes"] == 0.0


def test_a_quadrotor_is_refused_below_the_altitude_its_rotors_clear_the_floor_at():
    """At its tilt limit a rotor reaches (0.141 + 0.08) sin(tilt) below the centre (its drawing,
    scaled to put its rotors' tips on the safety disc): 0.18 m for the defaults; below, every
    robot crashed within 0.2 s."""
    for altitude in (0.06, 0.15):
        with pytest.raises(ScenarioError, match=r"dynamics.quadrotor.altitude: expected at "
                                                r"least 0.177 m"):
            scenario("static", **{**BODY["quadrotor"], "dynamics.quadrotor.altitude": altitude})
    r = simulate(scenario("static", **{**BODY["quadrotor"], "duration": 3.0,
                                       "dynamics.backend": "mujoco",
                                       "dynamics.quadrotor.altitude": 0.2}), "uniform")
    assert r.tracking["crashes"] == 0 and r.crashed is None


def thrown(team) -> None:
    """Robot 0 of a quadrotor team thrown at the floor (6 m/s down)."""
    _, v, _ = team.driver.views(team.data)
    v[0, 2] = -6.0


def test_a_crashed_robot_senses_nothing_and_owes_nothing():
    """After a quadrotor hits the floor, its coverage stops (C_k grows by its teammate's
    f_k alone), the team owes only the robot-time of those that sense (robot_t = 2 t_c +
    (t - t_c)), its samples add nothing to the model, and a batch's world does the same
    arithmetic bit for bit."""
    from mtg_mujoco.batch import Batch
    from mtg_mujoco.episode import Episode

    s = scenario("static", **{"team.n_robots": 2, "duration": 3.0, **BODY["quadrotor"]})
    p = Problem(s)
    ep = Episode(p, "uniform").reset()
    thrown(ep.team)
    batch = Batch(p, "uniform", 2, threads=1)
    batch.reset([s.seed, s.seed + 1])
    thrown(batch.teams[0])
    prev = None
    while not ep.done:
        ep.step()
        batch.step()
        live = ep.team.sensing
        if prev is not None and live is not None:  # two ticks after the crash
            f = p.basis.values_sum(ep.x[1:])
            assert np.allclose(ep.smc.C_k - prev[0], 0.5 * ep.dt * (prev[1] + f), atol=1e-13)
        prev = None if live is None else (ep.smc.C_k.copy(), p.basis.values_sum(ep.x[1:]))
    assert [c.robot for c in ep.team.crashes] == [0] and list(ep.team.sensing) == [False, True]
    t_c = ep.team.crashes[0].t
    assert abs(ep.smc.robot_t - (2 * t_c + (ep.t - t_c))) <= 2 * ep.dt
    assert np.all(ep.sample.K[0] == 0) and ep.sample.phi[0] == 0 and ep.sample.r[0] == 0
    w = batch.world(0)
    for k, want in (("C_k", ep.smc.C_k), ("a_hat", ep.model.a_hat), ("x", ep.x)):
        assert np.array_equal(w[k], want), k
    assert batch.robot_t[0] == ep.smc.robot_t and np.isnan(batch.robot_t[1])
    assert batch.smcs[0].metric(ep.mu_k) == ep.smc.metric(ep.mu_k)


@pytest.mark.parametrize("radius", [0.1, 0.25, 0.6])
def test_a_quadrotors_arms_lie_within_its_safety_disc(radius):
    """The rotors' tips reach the hull's radius and no further: what keeps the disc off a wall
    or a teammate (contacts, barriers, the brake) keeps the arms off too."""
    p = Problem(scenario("static", **{**BODY["quadrotor"], "dynamics.radius": radius}))
    spec = p.body.spec()
    reach = [np.hypot(*g.pos[:2]) + g.size[0] for g in spec.body("robot").geoms
             if g.name.startswith("rotor")]
    assert max(reach) == pytest.approx(radius, rel=1e-6)  # the scene sizes the hull to it
