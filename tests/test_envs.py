"""The environments: Gymnasium's and PettingZoo's own checkers are the contract; the methods as
policies reproduce simulate(); the rewards are the decreases they claim to be."""

import warnings

import gymnasium
import numpy as np
import pytest
from gymnasium.utils.env_checker import check_env
from pettingzoo.test import parallel_api_test, parallel_seed_test

import mtg_mujoco  # noqa: F401 - registers mtg_mujoco/Coverage-v0
from mtg_mujoco import simulate
from mtg_mujoco.envs import CoverageEnv, MethodPolicy, parallel_env
from mtg_mujoco.scenario import ScenarioError

from .conftest import needs_egl, scenario

SMALL = {"duration": 5.0, "dynamics.backend": "ideal"}


def test_gymnasium_check_env_passes_without_a_warning():
    env = gymnasium.make("mtg_mujoco/Coverage-v0", scenario="moving", **SMALL)
    with warnings.catch_warnings():
        warnings.simplefilter("error")
        check_env(env.unwrapped)
    obs, info = env.reset(seed=3)
    assert env.observation_space.contains(obs)
    assert obs["phi_hat"].shape == (16, 16) and obs["positions"].shape == (4, 2)


@pytest.mark.parametrize("reward", ["ergodic", "nrmse", "information"])
def test_pettingzoo_api_and_seed_tests_pass(reward):
    kw = dict(scenario="moving", reward=reward, **SMALL, **{"team.comm.kind": "disk"})
    with warnings.catch_warnings():
        warnings.simplefilter("error")
        parallel_api_test(parallel_env(**kw), num_cycles=60)
        parallel_seed_test(lambda: parallel_env(**kw), num_cycles=60)


@pytest.mark.parametrize("backend", ["ideal", "mujoco"])
@pytest.mark.parametrize("method", ["adaptive", "gaps", "lawnmower"])
def test_a_method_policy_rollout_through_gymnasium_is_simulate_bit_for_bit(backend, method):
    kw = {"duration": 10.0, "dynamics.backend": backend}
    env = gymnasium.make("mtg_mujoco/Coverage-v0", scenario="static", method=method, **kw)
    policy = MethodPolicy(method, env)
    obs, _ = env.reset()
    positions = [obs["positions"]]
    truncated = False
    while not truncated:
        obs, r, terminated, truncated, info = env.step(policy(obs))
        positions.append(obs["positions"])
    want = simulate(scenario("static", **kw), method)
    np.testing.assert_array_equal(np.array(positions), want.positions.astype(np.float32))
    ep = env.unwrapped.episode
    np.testing.assert_array_equal(ep.x, want.positions[-1])
    np.testing.assert_array_equal(ep.model.a_hat, want.a_hat[-1])


def test_another_methods_policy_drives_the_environment():
    env = CoverageEnv("static", method="adaptive", **SMALL)
    policy = MethodPolicy("lawnmower", env)
    obs, _ = env.reset()
    for _ in range(20):
        obs, *_ = env.step(policy(obs))
    lanes = simulate(scenario("static", **SMALL), "lawnmower").positions[20]
    np.testing.assert_allclose(obs["positions"], lanes, atol=1e-5)  # it sweeps as lawnmower


@pytest.mark.parametrize("reward", ["nrmse", "information", "ergodic"])
def test_rewards_add_up_to_the_decrease_over_the_episode(reward):
    env = CoverageEnv("static", method="uniform", reward=reward, **SMALL)
    env.reset()
    v, ep = env.views, env.episode
    first = env.reward.value(ep)
    total = 0.0
    policy = MethodPolicy("uniform", env)
    while not ep.done:
        total += env.step(policy())[1]
    # uniform's target never changes, so the ergodic rewards telescope too
    assert total == pytest.approx(first - env.reward.value(ep), rel=1e-9, abs=1e-12)
    if reward == "nrmse":
        assert first == pytest.approx(1.0) and total > 0  # a_hat(0) = 0, then it learns
        assert env.reward.value(ep) == pytest.approx(v.nrmse(ep))


def test_deficit_is_the_target_less_the_coverage():
    env = CoverageEnv("static", method="uniform", **SMALL)
    obs, _ = env.reset()
    ep = env.episode
    for _ in range(30):
        obs, *_ = env.step(MethodPolicy("uniform", env)())
    c_k = ep.smc.C_k / (ep.N * ep.t)
    f = ep.p.basis.values(env.views.points)  # (P, K, K)
    want = 400.0 * (f * (ep.mu_k[0] - c_k)).sum(axis=(1, 2)).reshape(16, 16)
    np.testing.assert_allclose(obs["deficit"], want, rtol=1e-5, atol=1e-5)


def test_parallel_observations_hold_own_samples_neighbours_and_model():
    env = parallel_env(scenario="moving", **SMALL, **{"team.comm.kind": "disk",
                                                      "team.comm.radius": 6.0}, history=3)
    obs, _ = env.reset(seed=1)
    ep = env.episode
    for _ in range(25):  # 2.5 s: samples at 0, 0.5, ..., 2.5
        obs, *_ = env.step({a: np.array([0.3, 0.0]) for a in env.agents})
    o = obs["robot_1"]
    np.testing.assert_allclose(o["position"], ep.x[1], rtol=1e-6)
    np.testing.assert_allclose(o["samples"][:, 3], [0.0, 0.5, 1.0], atol=1e-6)  # ages
    np.testing.assert_allclose(o["samples"][0, 2], ep.values[1], rtol=1e-6)
    d = np.linalg.norm(ep.x - ep.x[1], axis=1)
    others = [0, 2, 3]
    np.testing.assert_array_equal(o["neighbours"][:, 2], d[others] <= 6.0)
    phi = env.views.phi_hat(ep)[ep.model.owner[1]]
    np.testing.assert_allclose(o["phi_hat"], phi, rtol=1e-5, atol=1e-7)


@pytest.mark.parametrize("kwargs, key", [
    ({"reward": "fun"}, "reward"), ({"grid": 0}, "grid"), ({"render_mode": "human"},
                                                          "render_mode"),
    ({"team.n_robots": 0}, "team.n_robots"), ({"nosuch": 1}, "nosuch"),
])
def test_bad_keyword_arguments_are_one_line_naming_the_key(kwargs, key):
    for make in (lambda: CoverageEnv("static", **kwargs), lambda: parallel_env(**kwargs)):
        with pytest.raises(ScenarioError, match=f"{key}: expected"):
            make()


@needs_egl
def test_rgb_array_frames_come_from_the_video_renderer():
    env = CoverageEnv("static", render_mode="rgb_array", **SMALL, **{"video.width": 160,
                                                                     "video.height": 128})
    env.reset()
    first = env.render()
    for _ in range(10):
        env.step(np.ones((4, 2)))
    frame = env.render()
    env.close()
    assert frame.shape == (128, 160, 3) and frame.dtype == np.uint8
    assert not np.array_equal(frame, first)  # the robots moved


def test_a_step_of_several_ticks_holds_the_action_and_adds_their_rewards():
    one, five = CoverageEnv("static", **SMALL), CoverageEnv("static", ticks=5, **SMALL)
    one.reset(seed=2)
    five.reset(seed=2)
    rng = np.random.default_rng(0)
    total_one = total_five = 0.0
    steps = 0
    done = False
    while not done:
        u = rng.uniform(-1, 1, (4, 2))
        obs5, r5, _, done, _ = five.step(u)
        total_five += r5
        for _ in range(5):
            obs1, r1, *_ = one.step(u)
            total_one += r1
        steps += 1
    assert steps == 10  # 5 s of 0.1 s ticks, five a step
    np.testing.assert_array_equal(obs5["positions"], obs1["positions"])
    assert total_five == pytest.approx(total_one, rel=1e-12, abs=1e-15)
    with pytest.raises(ScenarioError, match="ticks: expected an integer in"):
        CoverageEnv("static", ticks=0, **SMALL)
    penv = parallel_env(scenario="static", ticks=5, **SMALL)
    penv.reset(seed=0)
    n = 0
    while penv.agents:
        penv.step({a: np.zeros(2) for a in penv.agents})
        n += 1
    assert n == 10


def test_bad_actions_are_refused_naming_the_step():
    from mtg_mujoco.episode import CommandError

    env = CoverageEnv("static", **SMALL)
    env.reset()
    with pytest.raises(CommandError, match=r"step\(action\): expected a \(4, 2\) array"):
        env.step([["a", "b"]] * 4)
    with pytest.raises(CommandError, match="not finite for robot 2"):
        env.step(np.where(np.arange(8).reshape(4, 2) == 4, np.inf, 0.0))
    penv = parallel_env(scenario="static", **SMALL)
    penv.reset()
    with pytest.raises(CommandError, match=r"step: robot_1: expected commands of shape \(2,\)"):
        penv.step({"robot_1": np.zeros(3)})


def test_both_environments_pass_their_checkers_on_a_domain_with_walls():
    """The office (a map): the Laplacian basis' deficit has its own bound, and robots slide
    along walls; Gymnasium's and PettingZoo's own checkers are the contract."""
    env = gymnasium.make("mtg_mujoco/Coverage-v0", scenario="office", **SMALL)
    with warnings.catch_warnings():
        warnings.simplefilter("error")
        check_env(env.unwrapped)
    obs, _ = env.reset(seed=1)
    for _ in range(20):
        obs, *_ = env.step(env.action_space.sample())
        assert env.observation_space.contains(obs)
    parallel_api_test(parallel_env(scenario="office", **SMALL), num_cycles=20)


@pytest.mark.parametrize("robot", ["unicycle", "quadrotor"])
def test_both_environments_pass_their_checkers_with_every_body(robot):
    kw = {"duration": 3.0, "dynamics.backend": "mujoco", "dynamics.robot": robot}
    env = gymnasium.make("mtg_mujoco/Coverage-v0", scenario="moving", **kw)
    with warnings.catch_warnings():
        warnings.simplefilter("error")
        check_env(env.unwrapped)
        parallel_api_test(parallel_env(scenario="moving", **kw), num_cycles=10)
        parallel_seed_test(lambda: parallel_env(scenario="moving", **kw), num_cycles=10)
