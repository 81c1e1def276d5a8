"""experiments learn: a stock PPO trained on the vector environment, as a study that resumes."""

import csv
import json

import numpy as np
import pytest

from mtg_mujoco import simulate
from mtg_mujoco.cli import experiments_main
from mtg_mujoco.learned import Policy

from .conftest import scenario

pytest.importorskip("skrl")  # the learn extra (make test installs it)

TINY = ["learn", "--steps", "512", "--worlds", "8", "--rollouts", "16", "--every", "128",
        "--grid", "6", "--layers", "16,16", "--seeds", "1", "--set", "duration=10",
        "--set", "dynamics.backend=ideal", "--quiet"]


def rows(path):
    with open(path) as f:
        return list(csv.DictReader(f))


def test_a_study_killed_midway_resumes_and_its_policy_runs_as_a_method(tmp_path, monkeypatch,
                                                                       capsys):
    from mtg_mujoco.studies import learn

    out = tmp_path / "learn"
    real, calls = learn._checkpoint, []

    def killed(*a, **k):  # the second checkpoint is never written: a kill before it
        calls.append(1)
        if len(calls) == 2:
            raise KeyboardInterrupt
        real(*a, **k)

    monkeypatch.setattr(learn, "_checkpoint", killed)
    assert experiments_main([*TINY, "--out", str(out)]) != 0
    state = json.loads((out / "seed0" / "state.json").read_text())
    assert state["steps"] == 128 and not state["finished"]
    monkeypatch.setattr(learn, "_checkpoint", real)
    assert experiments_main([*TINY, "--out", str(out)]) != 0  # a used folder, no --resume
    assert "--resume" in capsys.readouterr().err
    assert experiments_main([*TINY, "--out", str(out), "--resume"]) == 0
    state = json.loads((out / "seed0" / "state.json").read_text())
    assert state["steps"] == 512 and state["finished"]
    steps = [int(r["steps"]) for r in rows(out / "seed0" / "curve.csv")]
    assert steps == list(range(128, 513, 128))  # one row an update, none twice
    assert sum(int(r["episodes"]) for r in rows(out / "seed0" / "curve.csv")) > 0
    # the exported network is the agent's mean action
    pol = Policy.load(out / "seed0" / "policy.npz")
    s = scenario("moving", **{"duration": 10.0, "dynamics.backend": "ideal"})
    st = learn.Settings(steps=512, worlds=8, rollouts=16, every=128, grid=6, layers=(16, 16))
    import gymnasium
    import jax.numpy as jnp
    from skrl.envs.wrappers.jax import wrap_env

    envs = gymnasium.make_vec("mtg_mujoco/Coverage-v0", num_envs=8,
                              vectorization_mode="vector_entry_point", **st.env(s))
    env = wrap_env(envs, wrapper="gymnasium")
    agent = learn.agent(env, st, tmp_path / "skrl")
    agent.init()
    agent.load(str(out / "seed0" / "agent.pkl"))
    obs, _ = envs.reset(seed=3)
    _, o = agent.policy.act({"observations": jnp.asarray(obs)}, role="policy")
    mean = np.clip(np.asarray(o["mean_actions"]), -1, 1)
    assert np.allclose(pol.act(obs), mean, atol=1e-5)
    envs.close()
    assert pol.trained["steps"] == 512 and pol.team == 4 and pol.env["ticks"] == 5
    # and it runs as a method
    r = simulate(scenario("moving", **{"duration": 5.0, "dynamics.backend": "ideal",
                                       "methods": ["learned"],
                                       "learned.policy": str(out / "seed0" / "policy.npz")}),
                 "learned")
    assert r.positions.shape == (51, 4, 2) and np.isfinite(r.metrics["nrmse"]).all()


@pytest.mark.parametrize("args,said", [
    (["--steps", "8"], "--steps: expected at least --worlds x --rollouts"),
    (["--target", "gaps"], "--target: expected one of adaptive, uniform"),
    (["--layers", "16,x"], "--layers: expected widths"),
    (["--reward", "fun"], "--reward: expected one of"),
    (["--grid", "300"], "--grid: expected an integer in [1, 256]"),
    (["--members", "3"], "--members: expected to be left out without --family"),
    (["--set", "team.n_robots=0"], "team.n_robots"),
])
def test_a_study_that_cannot_run_is_refused_in_one_line(tmp_path, capsys, args, said):
    out = tmp_path / "learn"
    assert experiments_main([*TINY, *args, "--out", str(out)]) == 2
    err = capsys.readouterr().err.strip().splitlines()
    assert len(err) == 1 and said in err[0], err
    assert not out.exists()


def test_resume_with_other_settings_and_no_learner_are_refused(tmp_path, capsys, monkeypatch):
    from mtg_mujoco.studies import learn

    out = tmp_path / "learn"
    out.mkdir()
    s = scenario("moving", **{"duration": 10.0, "dynamics.backend": "ideal"})
    st = learn.Settings(steps=512, worlds=8, rollouts=16, every=128, grid=8, layers=(16, 16))
    learn.write_config(out, st, s, 1, "a study with grid 8")
    assert experiments_main([*TINY, "--out", str(out), "--resume"]) == 2
    err = capsys.readouterr().err.strip().splitlines()
    assert len(err) == 1 and "--resume: expected the settings" in err[0], err
    assert "settings grid: 8 there, 6 here" in err[0]
    import importlib.util

    real = importlib.util.find_spec
    monkeypatch.setattr(importlib.util, "find_spec",
                        lambda name, *a: None if name == "skrl" else real(name, *a))
    assert experiments_main([*TINY, "--out", str(tmp_path / "other")]) == 2
    assert "pip install -e '.[learn]'" in capsys.readouterr().err


def test_a_study_on_a_family_trains_across_its_members(tmp_path):
    out = tmp_path / "fam"
    args = [a for a in TINY if a not in ("--quiet",)] + ["--quiet"]
    assert experiments_main([*args, "--scenario", "random", "--family", "train", "--members",
                             "3", "--worlds", "4", "--steps", "256", "--out", str(out)]) == 0
    pol = Policy.load(out / "seed0" / "policy.npz")
    assert pol.trained["family"] == "train" and pol.trained["members"] == 3
    assert int(rows(out / "seed0" / "curve.csv")[-1]["steps"]) == 256
    assert experiments_main([*args, "--family", "other", "--out", str(tmp_path / "x")]) == 2


def test_a_few_thousand_steps_of_training_beat_random_on_the_reward_trained_for(tmp_path):
    # One robot on the static field, 20 s, the coverage reward (the ergodic metric's decrease
    # against the truth's density): 8192 env-steps (about a minute here), then the policy's
    # mean action and uniform random actions from the same 8 seeds training never drew.
    # Measured when written: returns 0.615 against -0.026, higher in 8 of 8 seeds.
    import gymnasium

    from mtg_mujoco.studies import learn

    s = scenario("static", **{"duration": 20.0, "dynamics.backend": "ideal",
                              "team.n_robots": 1})
    st = learn.Settings(steps=8192, worlds=8, rollouts=32, every=8192, grid=6,
                        layers=(32, 32), ticks=5, reward="coverage")
    learn.train(st, s, 0, tmp_path / "seed0", False)
    pol = Policy.load(tmp_path / "seed0" / "policy.npz")
    rng = np.random.default_rng(0)

    def episode(act, seed: int) -> float:
        env = gymnasium.make("mtg_mujoco/Coverage-v0", **st.env(s))
        obs, _ = env.reset(seed=seed)
        total, done = 0.0, False
        while not done:
            obs, r, terminated, truncated, _ = env.step(act(obs))
            total, done = total + r, terminated or truncated
        return total

    trained = np.array([episode(lambda o: pol.act(o).reshape(1, 2), 10_000 + k)
                        for k in range(8)])
    random = np.array([episode(lambda o: rng.uniform(-1, 1, (1, 2)), 10_000 + k)
                       for k in range(8)])
    assert trained.mean() > random.mean() + 0.2 and (trained > random).sum() >= 6, \
        (trained, random)


def test_resume_refuses_a_folder_that_is_not_a_study_or_a_checkpoint_that_is_gone(tmp_path,
                                                                                  capsys):
    from mtg_mujoco.studies import learn

    other = tmp_path / "other"
    other.mkdir()
    (other / "notes.txt").write_text("not a study")
    assert experiments_main([*TINY, "--out", str(other), "--resume"]) == 2
    assert "--resume: expected a study's folder" in capsys.readouterr().err
    out = tmp_path / "learn"
    (out / "seed0").mkdir(parents=True)
    s = scenario("moving", **{"duration": 10.0, "dynamics.backend": "ideal"})
    st = learn.Settings(steps=512, worlds=8, rollouts=16, every=128, grid=6, layers=(16, 16))
    learn.write_config(out, st, s, 1, "a study")
    (out / "seed0" / "state.json").write_text(json.dumps({"timestep": 16, "steps": 128}))
    assert experiments_main([*TINY, "--out", str(out), "--resume"]) == 2
    err = capsys.readouterr().err.strip().splitlines()
    assert len(err) == 1 and "agent.pkl" in err[0] and "policy.npz" in err[0], err
