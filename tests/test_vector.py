"""The native vector environment: B worlds in one process, equal step for step to Gymnasium's
SyncVectorEnv of B environments with the same seeds, in every autoreset mode."""

import gymnasium
import numpy as np
import pytest
from gymnasium.utils.env_checker import data_equivalence
from gymnasium.vector import AutoresetMode

import mtg_mujoco  # noqa: F401 - registers mtg_mujoco/Coverage-v0
from mtg_mujoco import simulate
from mtg_mujoco.envs import CoverageVectorEnv, MethodPolicy
from mtg_mujoco.episode import CommandError
from mtg_mujoco.scenario import ScenarioError

ID = "mtg_mujoco/Coverage-v0"
SMALL = {"scenario": "moving", "duration": 2.0, "dynamics.backend": "ideal"}


def pair(B: int, mode=AutoresetMode.NEXT_STEP, **kw):
    kw = {**SMALL, **kw}
    native = gymnasium.make_vec(ID, num_envs=B, vectorization_mode="vector_entry_point",
                                autoreset_mode=mode, **kw)
    sync = gymnasium.make_vec(ID, num_envs=B, vectorization_mode="sync",
                              vector_kwargs={"autoreset_mode": mode}, **kw)
    return native, sync


def same(a, b) -> bool:
    return data_equivalence(a, b, exact=True)


@pytest.mark.parametrize("mode", [AutoresetMode.NEXT_STEP, AutoresetMode.SAME_STEP])
@pytest.mark.parametrize("extra", [{}, {"layout": "flat", "ticks": 3},
                                   {"dynamics.backend": "mujoco", "reward": "coverage"}])
def test_the_native_vector_env_is_sync_vector_env_step_for_step(mode, extra):
    """45 steps of 20-step episodes (or 7 of 3 ticks): every world ends and is reset twice;
    observations, rewards, flags and infos (final_obs included) are the same bits."""
    native, sync = pair(3, mode, **extra)
    assert isinstance(native.unwrapped, CoverageVectorEnv)
    assert native.metadata["autoreset_mode"] == mode
    assert native.observation_space == sync.observation_space
    assert native.action_space == sync.action_space
    assert same(native.reset(seed=11), sync.reset(seed=11))
    native.action_space.seed(0)
    ends = 0
    for _ in range(45):
        a = native.action_space.sample()
        got, want = native.step(a), sync.step(a)
        assert same(got, want)
        ends += int(got[3].sum())
    assert ends >= 6
    assert same(native.reset(), sync.reset())  # unseeded: each world's generator draws
    a = native.action_space.sample()
    assert same(native.step(a), sync.step(a))


def test_disabled_autoreset_resets_the_masked_worlds_as_sync_does():
    native, sync = pair(2, AutoresetMode.DISABLED)
    assert same(native.reset(seed=3), sync.reset(seed=3))
    for _ in range(20):
        a = native.action_space.sample()
        got, want = native.step(a), sync.step(a)
        assert same(got, want)
    assert got[3].all()
    with pytest.raises(RuntimeError, match="world 0 has ended"):
        native.step(native.action_space.sample())
    mask = np.array([True, False])
    assert same(native.reset(options={"reset_mask": mask}),
                sync.reset(options={"reset_mask": mask}))


def test_an_unseeded_first_reset_gives_distinct_worlds_the_same_on_every_run():
    envs = CoverageVectorEnv(num_envs=3, **SMALL)
    obs, info = envs.reset()
    assert list(info["seed"]) == [0, 1, 2]  # the scenario's seed + i
    assert len({tuple(p.ravel()) for p in obs["positions"]}) == 3
    again, _ = CoverageVectorEnv(num_envs=3, **SMALL).reset()
    assert same(obs, again)
    assert envs.envs[1].p is envs.envs[0].p  # one Problem for every world


def test_make_vec_s_spec_has_the_episode_s_steps():
    envs = gymnasium.make_vec(ID, num_envs=2, vectorization_mode="vector_entry_point",
                              ticks=5, **SMALL)
    assert envs.spec.max_episode_steps == 4


@pytest.mark.parametrize("kwargs, key", [({"num_envs": 0}, "num_envs"),
                                         ({"num_envs": 2.5}, "num_envs"),
                                         ({"autoreset_mode": "later"}, "autoreset_mode"),
                                         ({"layout": "grid"}, "layout")])
def test_bad_keywords_are_one_line_naming_the_key(kwargs, key):
    with pytest.raises(ScenarioError, match=f"{key}: expected"):
        CoverageVectorEnv(**{"num_envs": 2, **SMALL, **kwargs})


def test_a_list_of_seeds_has_one_per_world():
    envs = CoverageVectorEnv(num_envs=2, **SMALL)
    with pytest.raises(ValueError, match="a list of 2 seeds"):
        envs.reset(seed=[1, 2, 3])
    assert list(envs.reset(seed=[9, 4])[1]["seed"]) == [9, 4]


def test_a_method_policy_drives_every_world_as_its_own_run():
    """MethodPolicy over the vector environment: each world's rollout is simulate() of its
    seed, bit for bit, and the actions stack to (B, N, 2)."""
    from .conftest import scenario

    envs = CoverageVectorEnv(num_envs=3, method="gaps", **SMALL)
    policy = MethodPolicy("gaps", envs)
    obs, _ = envs.reset(seed=4)
    for _ in range(20):
        a = policy(obs)
        assert a.shape == (3, 4, 2)
        obs, *_ = envs.step(a)
    for i, env in enumerate(envs.envs):
        want = simulate(scenario("moving", **{"duration": 2.0, "dynamics.backend": "ideal",
                                              "seed": 4 + i}), "gaps")
        np.testing.assert_array_equal(env.episode.x, want.positions[-1])


def test_a_step_limit_truncates_as_gymnasium_s_time_limit_does():
    native, sync = pair(2, max_episode_steps=3)
    assert same(native.reset(seed=1), sync.reset(seed=1))
    for _ in range(8):
        a = native.action_space.sample()
        got, want = native.step(a), sync.step(a)
        assert same(got, want)
    assert native.spec.max_episode_steps == 3


def test_bad_actions_and_seeds_are_refused_before_any_world_steps():
    from mtg_mujoco.episode import CommandError

    envs = CoverageVectorEnv(num_envs=3, autoreset_mode="same_step", **SMALL)
    assert envs.autoreset_mode == AutoresetMode.SAME_STEP
    envs.reset(seed=0)
    with pytest.raises(CommandError, match=r"a row per world\), got \(2, 4, 2\)"):
        envs.step(np.zeros((2, 4, 2)))
    a = np.zeros((3, 4, 2))
    a[2, 1, 0] = np.nan
    with pytest.raises(CommandError, match="world 2's action is not finite"):
        envs.step(a)
    assert [e.episode.t for e in envs.envs] == [0.0, 0.0, 0.0]  # no world stepped
    for bad in (True, 2.5, "3"):
        with pytest.raises(ValueError, match="expected a seed"):
            envs.reset(seed=bad)
    with pytest.raises(ValueError, match="world 2's seed"):
        envs.reset(seed=2**63 - 2)
    assert list(envs.reset(seed=np.array([5, 6, 7]))[1]["seed"]) == [5, 6, 7]


def test_the_batch_threads_change_no_bit_and_bad_counts_are_refused():
    kw = dict(num_envs=20, vectorization_mode="vector_entry_point", **SMALL)
    one, two = gymnasium.make_vec(ID, threads=1, **kw), gymnasium.make_vec(ID, threads=2, **kw)
    assert one.unwrapped.batch.threads == 1 and two.unwrapped.batch.threads == 2
    assert same(one.reset(seed=3), two.reset(seed=3))
    a = np.random.default_rng(0).uniform(-1, 1, one.action_space.shape)
    for _ in range(12):  # across two sample instants: the threads share the model's update
        assert same(one.step(a), two.step(a))
    one.close(), two.close()
    assert two.unwrapped.batch._pool is None
    for bad in (0, -1, 1.5, True):
        with pytest.raises(ScenarioError, match="threads"):
            gymnasium.make_vec(ID, threads=bad, **kw)


def test_an_ended_worlds_action_is_ignored_whatever_it_holds_and_complex_is_refused():
    native, sync = pair(2, duration=1.0)  # 10 steps an episode
    a = np.zeros(native.action_space.shape, np.float32)
    assert same(native.reset(seed=0), sync.reset(seed=0))
    for _ in range(10):
        assert same(native.step(a), sync.step(a))
    nan = a.copy()
    nan[0] = np.nan  # world 0 ended: this step resets it and ignores its action
    assert same(native.step(nan), sync.step(nan))
    with pytest.raises(CommandError, match="world 0's action is not finite"):
        native.step(nan)  # now it steps
    with pytest.raises(CommandError, match="real numbers"):
        native.step(np.zeros(native.action_space.shape, complex))
