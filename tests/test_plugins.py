"""Plug-ins written outside the package run end to end without a line of it changed: a fourth
robot body (tests/omni.py, an omnidirectional base with a second-order velocity loop) and a
user's safety filter (tests/plugins.py's geofence), on both backends, through the Episode, both
environments, `run` with two workers, a record and `replay`."""

import subprocess
import sys
import warnings

import gymnasium
import numpy as np
import pytest
from gymnasium.utils.env_checker import check_env
from pettingzoo.test import parallel_api_test

from mtg_mujoco import Problem, simulate
from mtg_mujoco.cli import replay_main, run_main
from mtg_mujoco.envs import parallel_env
from mtg_mujoco.episode import Episode
from mtg_mujoco.record import load_run
from mtg_mujoco.registry import BODIES, FILTERS
from mtg_mujoco.scenario import ScenarioError

from .conftest import ROOT, needs_egl, scenario
from .omni import Omni
from .plugins import Geofence

OMNI = {"duration": 10.0, "dynamics.robot": "omni"}


@pytest.fixture
def omni(registered):
    registered(BODIES, "omni", Omni)


@pytest.fixture
def geofence(registered):
    registered(FILTERS, "geofence", Geofence)


@pytest.mark.parametrize("backend", ["ideal", "mujoco"])
def test_a_body_of_ones_own_runs_through_the_episode_and_simulate(omni, backend):
    s = scenario("static", **OMNI, **{"dynamics.backend": backend, "dynamics.omni.bandwidth": 6.0})
    assert s.dynamics.omni.bandwidth == 6.0 and s.dynamics.robot == "omni"
    p = Problem(s)
    assert isinstance(p.body, Omni)
    ep = Episode(p, "adaptive").reset()
    while not ep.done:
        ep.step()
    r = simulate(p, "adaptive")
    np.testing.assert_array_equal(r.positions[-1], ep.x)  # simulate is the episode's loop
    assert r.poses.shape == (101, 4, 3)  # its own pose (x, y, theta), kept
    assert {"yaw_rms", "speed_max"} <= set(r.tracking)  # and its own measures
    assert np.isfinite(r.positions).all() and r.tracking["path_length"] > 5.0
    if backend == "mujoco":
        assert r.warnings == [] and r.tracking["tracking_rms"] > 0
        assert r.tracking["yaw_rms"] < 5.0  # its heading held near 0 (contacts turn it)


def test_its_mujoco_velocity_loop_follows_its_ideal_twin():
    """A velocity step on MuJoCo (the PI loop at every physics step, on the simulated mass)
    against the same loop integrated exactly without limits: the second-order response of the
    loop's theory, to within the discrete loop's lag (w h = 1.6%)."""
    BODIES.register("omni", Omni)
    try:
        s = scenario("static", **OMNI, **{"team.n_robots": 1, "dynamics.omni.force": 1000.0,
                                          "dynamics.omni.rate": 500.0})
        real, twin = Problem(s).team(), Problem(s).body.ideal()
    finally:
        BODIES.unregister("omni")
    u = np.array([[0.8, -0.3]])
    for team in (real, twin):
        team.reset(np.array([[10.0, 10.0]]))
    v = []
    for _ in range(15):
        real.step(u)
        twin.step(u)
        v.append((real.velocities[0].copy(), twin.velocities[0].copy()))
    v = np.array(v)  # (ticks, real / twin, 2)
    np.testing.assert_allclose(v[:, 0], v[:, 1], atol=0.01)
    overshoot = v[:, 1, 0].max() / 0.8 - 1  # zeta 0.8, with the zero of the PI loop
    assert 0.0 < overshoot < 0.2 and abs(v[-1, 0, 0] - 0.8) < 0.01


def test_its_settings_are_checked_where_they_are_given(omni):
    with pytest.raises(ScenarioError, match=r"dynamics\.omni\.rate: expected a rate whose"):
        scenario("static", **OMNI, **{"dynamics.omni.rate": 30.0})
    with pytest.raises(ScenarioError, match=r"dynamics\.omni\.force: expected at least half"):
        scenario("static", **OMNI, **{"dynamics.omni.force": 1.0})
    with pytest.raises(ScenarioError, match=r"dynamics\.omni\.bandwidth: expected a number"):
        scenario("static", **OMNI, **{"dynamics.omni.bandwidth": 0.0})


@needs_egl
def test_it_runs_in_two_workers_and_its_records_replay(omni, tmp_path):
    out = tmp_path / "run"
    assert run_main(["static", "--out", str(out), "--jobs", "2", "--set", "duration=10",
                     "--set", "dynamics.robot=omni", "--set", "video.speed=20"]) == 0
    runs = load_run(out)
    assert runs["adaptive"].poses.shape[-1] == 3 and "yaw_rms" in runs["uniform"].tracking
    here = simulate(runs["adaptive"].scenario, "adaptive")  # the workers ran what runs here
    np.testing.assert_array_equal(here.positions, runs["adaptive"].positions)
    assert replay_main([str(out), "--out", str(tmp_path / "again")]) == 0
    assert (tmp_path / "again" / "video_adaptive.mp4").stat().st_size > 1000
    assert (tmp_path / "again" / "trajectories.png").is_file()


def test_it_runs_from_its_entry_point_without_registration(tmp_path):
    """No registration at all: a scenario names it as "tests.omni:Omni" (its keys under its
    section, `dynamics.omni`), through the command line in a process of its own."""
    f = tmp_path / "omni.yaml"
    f.write_text("duration: 5.0\nmethods: [uniform]\nvideo: {enabled: false}\n"
                 "dynamics: {robot: 'tests.omni:Omni', omni: {bandwidth: 5.0}}\n")
    out = tmp_path / "run"
    done = subprocess.run([sys.executable, "-m", "mtg_mujoco.run", str(f), "--out", str(out)],
                          cwd=ROOT, capture_output=True, text=True)
    assert done.returncode == 0, done.stderr
    r = load_run(out)["uniform"]
    assert r.scenario.dynamics.omni.bandwidth == 5.0 and r.poses.shape[-1] == 3


def test_both_environments_take_it(omni):
    kw = {"scenario": "moving", "duration": 5.0, "dynamics.robot": "omni"}
    with warnings.catch_warnings():
        warnings.simplefilter("error")
        check_env(gymnasium.make("mtg_mujoco/Coverage-v0", **kw).unwrapped)
        parallel_api_test(parallel_env(**kw, **{"dynamics.backend": "ideal"}), num_cycles=30)


@pytest.mark.parametrize("backend", ["ideal", "mujoco"])
def test_a_filter_of_ones_own_keeps_the_robots_inside(geofence, backend):
    s = scenario("static", **{"duration": 60.0, "dynamics.backend": backend,
                              "safety.kind": "geofence", "safety.margin": 1.5})
    assert s.safety.margin == 1.5
    r = simulate(s, "uniform")
    free = simulate(scenario("static", **{"duration": 60.0, "dynamics.backend": backend}),
                    "uniform")
    assert r.tracking["geofence_scaled"] > 0 and "geofence_scaled" not in free.tracking
    # SMC's reflect rule lets robots past the edge; the fence stops them at it
    reach = lambda x: max(-x.min(), (x - 20.0).max())  # noqa: E731 - how far out
    assert reach(r.positions) < min(reach(free.positions), 0.05)


def test_a_filter_of_ones_own_runs_in_two_workers_with_its_key_checked(geofence, tmp_path):
    out = tmp_path / "run"
    fast = ["--no-video", "--set", "duration=10", "--jobs", "2"]
    assert run_main(["static", "--out", str(out), *fast, "--set", "safety.kind=geofence",
                     "--set", "safety.margin=2"]) == 0
    runs = load_run(out)
    assert runs["adaptive"].scenario.safety.margin == 2.0
    assert all("geofence_scaled" in r.tracking for r in runs.values())
    assert replay_main([str(out), "--figures"]) == 0
    with pytest.raises(ScenarioError, match=r"safety\.margin: expected less than half"):
        scenario("static", **{"safety.kind": "geofence", "safety.margin": 12.0})
    with pytest.raises(ScenarioError, match=r"safety\.margin: expected a number of metres"):
        scenario("static", **{"safety.kind": "geofence", "safety.margin": -1.0})
    with pytest.raises(ScenarioError, match=r"safety\.gamma: expected to be left out unless "
                                            r"safety\.kind is cbf"):
        scenario("static", **{"safety.kind": "geofence", "safety.gamma": 1.0})


@pytest.mark.parametrize("backend", ["ideal", "mujoco"])
def test_the_fourth_body_and_the_users_filter_run_in_a_batch_each_world_its_episode(
        omni, geofence, backend):
    from mtg_mujoco.batch import simulate as batched

    s = scenario("static", **{**OMNI, "dynamics.backend": backend, "duration": 4.0,
                              "safety.kind": "geofence"})
    p = Problem(s)
    b = batched(p, "adaptive", [0, 3])
    assert b.worlds is None  # a body with a loop of its own: each world its own team
    for i, seed in enumerate([0, 3]):
        ep = Episode(p, "adaptive").reset(seed)
        while not ep.done:
            ep.step()
        assert np.array_equal(b.x[i], ep.x) and np.array_equal(b.a_hat[i], ep.model.a_hat)
        assert b.teams[i].totals == ep.team.totals
