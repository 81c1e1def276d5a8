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
    obs, _ = env.reset()  # the first reset without a seed: the scenario's own episode
    ep = env.unwrapped.episode
    positions = [ep.x.copy()]
    truncated = False
    while not truncated:
        obs, r, terminated, truncated, info = env.step(policy(obs))
        positions.append(ep.x.copy())
    want = simulate(scenario("static", **kw), method)
    np.testing.assert_array_equal(np.array(positions), want.positions)
    np.testing.assert_array_equal(obs["positions"], (ep.x / 20.0).astype(np.float32))
    np.testing.assert_array_equal(ep.x, want.positions[-1])
    np.testing.assert_array_equal(ep.model.a_hat, want.a_hat[-1])


def test_another_methods_policy_drives_the_environment():
    env = CoverageEnv("static", method="adaptive", **SMALL)
    policy = MethodPolicy("lawnmower", env)
    obs, _ = env.reset()
    for _ in range(20):
        obs, *_ = env.step(policy(obs))
    lanes = simulate(scenario("static", **SMALL), "lawnmower").positions[20]
    np.testing.assert_allclose(env.episode.x, lanes, atol=1e-12)  # it sweeps as lawnmower


@pytest.mark.parametrize("scale", ["initial", "none"])
@pytest.mark.parametrize("reward", ["nrmse", "information", "ergodic", "coverage"])
def test_rewards_add_up_to_the_decrease_over_the_episode(reward, scale):
    env = CoverageEnv("static", method="uniform", reward=reward, scale=scale, **SMALL)
    env.reset()
    v, ep = env.views, env.episode
    first = env.reward.value(ep)
    total = 0.0
    policy = MethodPolicy("uniform", env)
    while not ep.done:
        total += env.step(policy())[1]
    # uniform's target never changes, so the ergodic rewards telescope too
    unit = first if scale == "initial" else 1.0
    assert total == pytest.approx((first - env.reward.value(ep)) / unit, rel=1e-9, abs=1e-12)
    if reward == "nrmse":
        assert first == pytest.approx(1.0) and total > 0  # a_hat(0) = 0, then it learns
        assert env.reward.value(ep) == pytest.approx(v.nrmse(ep))


def test_the_coverage_return_is_the_decrease_of_the_metric_against_the_moving_truth():
    """`coverage` telescopes against phi(t) / int(phi(t)) as the field moves, whatever the
    target did: its return is exactly (E(0) - E(T)) / E(0), E the ergodic metric of the
    coverage against the truth's density, computed here from the basis."""
    env = CoverageEnv("moving", method="adaptive", reward="coverage",
                      **{**SMALL, "duration": 60.0})
    env.reset(seed=4)
    ep, p = env.episode, env.p

    def metric():
        phi = p.phi(ep.t)
        mu_k = p.basis.project(phi / (phi.sum() * p.grid.dA))
        c_k = ep.smc.C_k / (ep.N * ep.t) if ep.t > 0 else p.basis.values_sum(ep.x) / ep.N
        return float((p.basis.Lambda_k * (c_k - mu_k) ** 2).sum())

    first, total, policy = metric(), 0.0, MethodPolicy("adaptive", env)
    while not ep.done:
        total += env.step(policy())[1]
    assert total == pytest.approx((first - metric()) / first, rel=1e-9)
    assert 0.05 < total <= 1.0  # of order one (0.17 on this seed): the team covers


def test_deficit_is_the_target_less_the_coverage():
    env = CoverageEnv("static", method="uniform", **SMALL)
    obs, _ = env.reset()
    ep = env.episode
    f = ep.p.basis.values(env.views.points)  # (P, K, K)
    c_0 = ep.p.basis.values_sum(ep.x) / ep.N  # the coverage's limit at t = 0
    first = 400.0 * (f * (ep.mu_k[0] - c_0)).sum(axis=(1, 2)).reshape(16, 16)
    scale = np.abs(first).max()  # the deficit's unit: its largest magnitude at the reset
    np.testing.assert_allclose(obs["deficit"], first / scale, rtol=1e-5, atol=1e-6)
    assert np.abs(obs["deficit"]).max() == pytest.approx(1.0)
    for _ in range(30):
        obs, *_ = env.step(MethodPolicy("uniform", env)())
    c_k = ep.smc.C_k / (ep.N * ep.t)
    want = 400.0 * (f * (ep.mu_k[0] - c_k)).sum(axis=(1, 2)).reshape(16, 16)
    np.testing.assert_allclose(obs["deficit"], want / scale, rtol=1e-5, atol=1e-6)


def test_parallel_observations_hold_own_samples_neighbours_and_model():
    env = parallel_env(scenario="moving", **SMALL, **{"team.comm.kind": "disk",
                                                      "team.comm.radius": 6.0}, history=3)
    obs, _ = env.reset(seed=1)
    ep = env.episode
    for _ in range(25):  # 2.5 s: samples at 0, 0.5, ..., 2.5
        obs, *_ = env.step({a: np.array([0.3, 0.0]) for a in env.agents})
    o = obs["robot_1"]
    np.testing.assert_allclose(o["position"], ep.x[1] / 20.0, rtol=1e-6)  # over L
    np.testing.assert_allclose(o["samples"][:, 3], np.array([0.0, 0.5, 1.0]) / 5.0,
                               atol=1e-7)  # ages over T
    phi = env.views.phi_hat(ep)[ep.model.owner[1]]
    scale = max(np.abs(phi).max(), np.abs(env.samples.buf[1, :, 2]).max())
    np.testing.assert_allclose(o["samples"][0, 2], ep.values[1] / scale, rtol=1e-6)
    d = np.linalg.norm(ep.x - ep.x[1], axis=1)
    others = [0, 2, 3]
    np.testing.assert_array_equal(o["neighbours"][:, 2], d[others] <= 6.0)
    heard = d[others] <= 6.0
    np.testing.assert_allclose(o["neighbours"][heard, :2], ((ep.x[others] - ep.x[1]) / 20.0)[
        heard], rtol=1e-6)
    np.testing.assert_allclose(o["phi_hat"], phi / scale, rtol=1e-5, atol=1e-7)


@pytest.mark.parametrize("kwargs, key", [
    ({"reward": "fun"}, "reward"), ({"grid": 0}, "grid"), ({"render_mode": "human"},
                                                          "render_mode"),
    ({"team.n_robots": 0}, "team.n_robots"), ({"nosuch": 1}, "nosuch"),
    ({"scale": "max"}, "scale"),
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


def test_a_reset_without_a_seed_draws_a_new_episode_and_a_seeded_one_is_exact():
    """Gymnasium's convention, which a learner relies on (stable-baselines3 seeds only its
    first reset): the first unseeded reset is the scenario's episode, each later one new, drawn
    from the environment's generator; the same seed gives the same sequence."""
    env = gymnasium.make("mtg_mujoco/Coverage-v0", scenario="moving", **SMALL)
    seeds = [env.reset()[1]["seed"] for _ in range(4)]
    assert seeds[0] == 0 and len(set(seeds)) == 4  # the scenario's seed, then three new ones
    first, info = env.reset(seed=7)
    after = [env.reset()[1]["seed"] for _ in range(3)]
    again, info2 = env.reset(seed=7)
    assert info["seed"] == info2["seed"] == 7 and after[0] not in seeds
    assert [env.reset()[1]["seed"] for _ in range(3)] == after
    for k in first:
        np.testing.assert_array_equal(first[k], again[k])
    x = env.unwrapped.episode.x.copy()
    env.reset()
    assert not np.array_equal(env.unwrapped.episode.x, x)  # new starts, not only a new number
    penv = parallel_env(scenario="moving", **SMALL)
    pseeds = [penv.reset()[1]["robot_0"]["seed"] for _ in range(3)]
    assert pseeds[0] == 0 and len(set(pseeds)) == 3
    penv.reset(seed=7)
    assert [penv.reset()[1]["robot_0"]["seed"] for _ in range(3)] == after  # the same draws


def test_the_spec_has_the_episode_s_steps():
    env = gymnasium.make("mtg_mujoco/Coverage-v0", scenario="static", ticks=3, **SMALL)
    assert env.spec.max_episode_steps == 17  # 50 ticks, 3 a step: the last step has 2
    env.reset(seed=0)
    steps, done = 0, False
    while not done:
        done = env.step(env.action_space.sample())[3]
        steps += 1
    assert steps == 17


@pytest.mark.parametrize("scenario_name", ["moving", "office"])
def test_observations_are_of_order_one_within_the_bounds_they_reach(scenario_name):
    """Positions over L, velocities over u_max, time over T, the model over its peak and the
    deficit over its value at the reset: a whole 60 s run of adaptive and of random actions
    stays within the declared bounds, nothing clipped."""
    kw = {"duration": 60.0, "dynamics.backend": "ideal"}
    env = CoverageEnv(scenario_name, method="adaptive", **kw)
    for policy in (MethodPolicy("adaptive", env), lambda: env.action_space.sample()):
        obs, _ = env.reset(seed=1)
        env.action_space.seed(1)
        seen = {k: [v] for k, v in obs.items()}
        done = False
        while not done:
            obs, r, _, done, _ = env.step(policy())
            for k, v in obs.items():
                seen[k].append(v)
        for k, v in seen.items():
            v = np.array(v)
            space = env.observation_space[k]
            assert space.contains(v[-1]), k
            top = {"positions": 1.03, "deficit": 2.0}.get(k, 1.0)
            assert np.abs(v).max() <= top + 1e-6, (k, np.abs(v).max())
        pos = np.array(seen["positions"])
        assert pos.min() > -0.03 and pos.max() < 1.03  # within the backstop of A
        assert np.abs(np.array(seen["phi_hat"])).max() == pytest.approx(1.0)


@pytest.mark.parametrize("layout", ["flat", "egocentric"])
def test_the_flat_and_egocentric_layouts_pass_the_checker_and_hold_the_same_views(layout):
    kw = dict(scenario="moving", **SMALL)
    env = gymnasium.make("mtg_mujoco/Coverage-v0", layout=layout, window=3, **kw)
    with warnings.catch_warnings():
        warnings.simplefilter("error")
        check_env(env.unwrapped)
    ref = CoverageEnv(**kw)
    obs, _ = env.reset(seed=2)
    want, _ = ref.reset(seed=2)
    for _ in range(12):
        a = env.action_space.sample()
        obs, *_ = env.step(a)
        want, *_ = ref.step(a)
    if layout == "flat":
        np.testing.assert_array_equal(obs, gymnasium.spaces.flatten(ref.observation_space, want))
        return
    x = want["positions"]
    assert obs.shape == (4, 5 + 6 + 18)
    np.testing.assert_array_equal(obs[:, :2], x)
    np.testing.assert_array_equal(obs[2, 5:11], (x[[0, 1, 3]] - x[2]).ravel())
    cx, cy = (np.floor(x[1] * 16)).astype(int)  # robot 1's cell: the centre of its patch
    assert obs[1, 11 + 4] == want["phi_hat"][cx, cy]
    assert obs[1, 20 + 4] == want["deficit"][cx, cy]


def test_actions_are_velocities_over_u_max_clipped_to_the_unit_disc():
    env = CoverageEnv("static", **SMALL, **{"team.u_max": 2.0})
    env.reset(seed=0)
    x = env.episode.x.copy()
    a = np.array([[0.5, 0.0], [3.0, 4.0], [1e300, 1e300], [0.0, -1.0]])
    env.step(a)
    v = (env.episode.x - x) / 0.1
    np.testing.assert_allclose(v, [[1.0, 0.0], [1.2, 1.6], [np.sqrt(2), np.sqrt(2)],
                                   [0.0, -2.0]], atol=1e-9)


def test_a_refused_or_numpy_seed_and_a_touched_generator_leave_resets_as_they_were():
    want = [CoverageEnv("static", **SMALL) for _ in range(2)]
    env = want[0]
    env.np_random  # noqa: B018 - a user looking at the generator before the first reset
    assert env.reset()[1]["seed"] == 0  # still the scenario's episode
    ref = want[1]
    ref.reset()
    with pytest.raises(ValueError, match="seed"):
        env.reset(seed=2**63)
    assert env.reset()[1]["seed"] == ref.reset()[1]["seed"]  # the refusal changed nothing
    assert env.reset(seed=np.int64(3))[1]["seed"] == 3


def test_the_largest_finite_action_is_full_speed_in_its_direction():
    env = CoverageEnv("static", **SMALL)
    env.reset(seed=0)
    x = env.episode.x.copy()
    env.step(np.full((4, 2), np.finfo(float).max))
    np.testing.assert_allclose((env.episode.x - x) / 0.1, np.sqrt(0.5), rtol=1e-12)
    penv = parallel_env(scenario="static", **SMALL)
    penv.reset(seed=0)
    penv.step({"robot_0": np.full(2, np.finfo(float).max)})
    from mtg_mujoco.episode import CommandError

    with pytest.raises(CommandError, match="step: robot_2: a command that is not finite"):
        penv.step({"robot_2": np.array([np.nan, 0.0])})
    with pytest.raises(CommandError, match=r"step\(action\): a command that is not finite"):
        env.step(np.where(np.eye(4, 2) > 0, np.nan, 0.0))


def test_a_crash_is_in_the_environments_info():
    kw = {"duration": 1.0, "dynamics.backend": "mujoco", "dynamics.robot": "quadrotor",
          "team.n_robots": 2}
    env = CoverageEnv("static", **kw)
    env.reset(seed=0)
    _, v, _ = env.episode.team.driver.views(env.episode.team.data)
    v[1, 2] = -6.0  # robot 1 thrown at the floor
    info = env.step(np.zeros((2, 2)))[4]
    for _ in range(4):
        info = env.step(np.zeros((2, 2)))[4]
    assert info["crashes"] == 1
    assert env.reset(seed=0)[1]["crashes"] == 0
    penv = parallel_env(scenario="static", **kw)
    penv.reset(seed=0)
    _, v, _ = penv.episode.team.driver.views(penv.episode.team.data)
    v[1, 2] = -6.0
    for _ in range(5):
        infos = penv.step({a: np.zeros(2) for a in penv.agents})[4]
    assert [infos[a]["crashed"] for a in ("robot_0", "robot_1")] == [False, True]
