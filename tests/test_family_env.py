"""The family environment: each episode on a member of a family of fields."""

import gymnasium
import numpy as np
import pytest
from gymnasium.utils.env_checker import check_env

import mtg_mujoco  # noqa: F401 - registers the environments
from mtg_mujoco.config import ScenarioError

KW = {"family": "train", "members": 5, "layout": "flat", "grid": 6, "duration": 6.0,
      "dynamics.backend": "ideal"}


def test_the_family_environment_passes_gymnasiums_checker():
    env = gymnasium.make("mtg_mujoco/CoverageFamily-v0", **KW)
    check_env(env.unwrapped, skip_render_check=True)


def test_a_seeded_reset_fixes_the_member_and_the_episode_and_members_differ():
    a = gymnasium.make("mtg_mujoco/CoverageFamily-v0", **KW)
    b = gymnasium.make("mtg_mujoco/CoverageFamily-v0", **KW)
    seen = set()
    for seed in range(8):
        (oa, ia), (ob, ib) = a.reset(seed=seed), b.reset(seed=seed)
        assert ia["member"] == ib["member"] and np.array_equal(oa, ob)
        seen.add(ia["member"])
        act = np.full((4, 2), 0.3, np.float32)
        assert np.array_equal(a.step(act)[0], b.step(act)[0])
    assert len(seen) > 1  # the members are drawn
    fields = []
    for k in (0, 1):
        a.reset(seed=0, options={"member": k})
        fields.append(a.unwrapped.episode.p.phi(0.0))
        assert a.unwrapped.episode.p.scenario.field.index == k
    assert not np.allclose(*fields)
    with pytest.raises(ScenarioError, match="family"):
        gymnasium.make("mtg_mujoco/CoverageFamily-v0", **{**KW, "family": "other"})
    with pytest.raises(ScenarioError, match="reward"):
        gymnasium.make("mtg_mujoco/CoverageFamily-v0", **KW, reward="fun")


def test_a_vector_of_family_environments_steps_worlds_on_different_members():
    envs = gymnasium.vector.SyncVectorEnv(
        [lambda: gymnasium.make("mtg_mujoco/CoverageFamily-v0", **KW)] * 4)
    obs, info = envs.reset(seed=0)
    assert obs.shape[0] == 4 and len(set(info["member"])) > 1
    obs, r, term, trunc, info = envs.step(np.zeros((4, 4, 2), np.float32))
    assert np.isfinite(r).all()
