"""A trained policy as a method: it sees what the environment showed it and acts as it did."""

import gymnasium
import numpy as np
import pytest

from mtg_mujoco import simulate
from mtg_mujoco.cli import run_main
from mtg_mujoco.learned import Policy
from mtg_mujoco.scenario import load_scenario

from .conftest import scenario

SHORT = {"duration": 12.0, "dynamics.backend": "ideal"}


def policy(env, layout: str, ticks: int, grid: int, seed: int = 0, team: int = 4) -> Policy:
    """A random network of the environment's shapes (what training would start from)."""
    rng = np.random.default_rng(seed)
    obs = env.observation_space.shape
    sizes = [obs[-1], 16, 16, 2 if layout == "egocentric" else 2 * team]
    W = [rng.normal(0, 1 / np.sqrt(a), (a, b)).astype(np.float32)
         for a, b in zip(sizes, sizes[1:])]
    b = [rng.normal(0, 0.1, n).astype(np.float32) for n in sizes[1:]]
    return Policy(W, b, {"layout": layout, "grid": grid, "window": 3, "ticks": ticks,
                         "method": "adaptive", "reward": "ergodic"}, team, (20.0, 20.0),
                  tuple(obs), {"library": "none: random weights (a test)"})


@pytest.mark.parametrize("layout,ticks", [("flat", 1), ("flat", 3), ("egocentric", 2)])
def test_a_learned_run_is_the_environment_stepped_by_its_policy_bit_for_bit(tmp_path, layout,
                                                                           ticks):
    kw = {"layout": layout, "ticks": ticks, "grid": 6, "window": 3, "method": "adaptive"}
    env = gymnasium.make("mtg_mujoco/Coverage-v0", scenario="moving", **kw, **SHORT)
    pol = policy(env, layout, ticks, 6)
    pol.save(tmp_path / "p.npz")
    obs, _ = env.reset()
    xs, done = [env.unwrapped.episode.x.copy()], False
    while not done:
        a = pol.act(obs).reshape(4, 2)
        obs, _, _, done, _ = env.step(a)
        xs.append(env.unwrapped.episode.x.copy())
    s = scenario("moving", **SHORT, **{"methods": ["learned"],
                                       "learned.policy": str(tmp_path / "p.npz")})
    r = simulate(s, "learned")
    # the environment steps `ticks` control ticks at a time: compare at its steps
    assert np.array_equal(r.positions[::ticks], np.array(xs))
    env.close()


def test_a_policy_for_another_team_or_domain_or_observation_is_refused_in_one_line(tmp_path,
                                                                                   capsys):
    env = gymnasium.make("mtg_mujoco/Coverage-v0", scenario="moving", layout="flat", grid=6,
                         **SHORT)
    policy(env, "flat", 1, 6).save(tmp_path / "p.npz")
    base = ["moving", "--no-video", "--quiet", "--set", "duration=2", "--set", "methods=[learned]",
            "--set", f"learned.policy={tmp_path / 'p.npz'}", "--out", str(tmp_path / "run")]
    for extra, said in ((["team.n_robots=8"], "a policy for 8 robots (team.n_robots; it was "
                         "trained for 4)"),
                        (["domain.size=[30,20]"], "a policy for A of 30 x 20 m"),
                        ([], None)):
        args = base + [x for k in extra for x in ("--set", k)]
        rc = run_main(args)
        err = capsys.readouterr().err.strip().splitlines()
        if said is None:
            assert rc == 0, err
            continue
        assert rc != 0 and len(err) == 1 and "learned.policy" in err[0] and said in err[0], err
        assert not (tmp_path / "run").exists()
    # the method's section without the method
    args = [a for a in base if a != "methods=[learned]"]
    del args[args.index("--set", args.index("duration=2"))]
    assert run_main(args) != 0
    err = capsys.readouterr().err.strip().splitlines()
    assert len(err) == 1 and "learned: expected to be left out unless methods names learned" \
        in err[0], err
    for bad, said in (("nothing.npz", "a policy file written by"), (None, "the policy file")):
        args = [a for a in base]
        i = args.index(f"learned.policy={tmp_path / 'p.npz'}")
        if bad is None:
            del args[i - 1:i + 1]
        else:
            args[i] = f"learned.policy={tmp_path / bad}"
        assert run_main(args) != 0
        err = capsys.readouterr().err.strip().splitlines()
        assert len(err) == 1 and "learned.policy" in err[0] and said in err[0], err


def test_a_learned_run_folder_keeps_its_policy_and_reruns_from_it(tmp_path):
    env = gymnasium.make("mtg_mujoco/Coverage-v0", scenario="moving", layout="flat", grid=6,
                         **SHORT)
    policy(env, "flat", 1, 6).save(tmp_path / "p.npz")
    out = tmp_path / "run"
    assert run_main(["moving", "--no-video", "--quiet", "--set", "duration=3", "--set",
                     "dynamics.backend=ideal", "--set", "methods=[learned]", "--set",
                     f"learned.policy={tmp_path / 'p.npz'}", "--out", str(out)]) == 0
    kept = sorted(out.glob("learned-*.npz"))
    assert len(kept) == 1  # the run folder holds the policy it ran
    (tmp_path / "p.npz").unlink()  # the original gone: the folder re-runs on its copy
    again = tmp_path / "again"
    assert run_main([str(out / "scenario.yaml"), "--no-video", "--quiet", "--out",
                     str(again)]) == 0
    a, b = (np.load(d / "run_learned.npz")["positions"] for d in (out, again))
    assert np.array_equal(a, b)
    assert list(load_scenario(again / "scenario.yaml").methods) == ["learned"]


def test_a_learned_policy_in_a_batch_of_worlds_is_each_world_own_episode(tmp_path):
    from mtg_mujoco.batch import Batch
    from mtg_mujoco.episode import Episode
    from mtg_mujoco.problem import Problem

    env = gymnasium.make("mtg_mujoco/Coverage-v0", scenario="moving", layout="egocentric",
                         grid=6, window=3, **SHORT)
    policy(env, "egocentric", 2, 6).save(tmp_path / "p.npz")
    p = Problem(scenario("moving", **{**SHORT, "duration": 4.0, "methods": ["learned"],
                                      "learned.policy": str(tmp_path / "p.npz")}))
    b = Batch(p, "learned", 3).reset(0)
    while not b.done.all():
        b.step()
    for w in range(3):
        ep = Episode(p, "learned").reset(w)
        while not ep.done:
            ep.step()
        assert np.array_equal(b.x[w], ep.x)


def test_a_learned_policy_runs_in_the_methods_study_given_with_set(tmp_path):
    from mtg_mujoco.cli import experiments_main

    env = gymnasium.make("mtg_mujoco/Coverage-v0", scenario="moving", layout="flat", grid=6,
                         **SHORT)
    policy(env, "flat", 1, 6).save(tmp_path / "p.npz")
    out = tmp_path / "study"
    # --set in any order: the policy's key is given before the method is named
    assert experiments_main(["methods", "--scenarios", "moving", "--fields", "0", "--seeds",
                             "1", "--backends", "ideal", "--duration", "3", "--set",
                             f"learned.policy={tmp_path / 'p.npz'}", "--methods",
                             "uniform,learned", "--out", str(out), "--quiet"]) == 0
    ranked = (out / "ranking.csv").read_text()
    assert "learned" in ranked and "uniform" in ranked


def test_a_per_robot_policy_of_the_pettingzoo_environment_runs_as_it_stepped_it(tmp_path):
    # one network shared by the agents, each its own observation (what team.comm lets it hear)
    from gymnasium import spaces

    from mtg_mujoco.envs import parallel_env

    kw = {"duration": 12.0, "dynamics.backend": "ideal", "team.comm.kind": "disk",
          "team.comm.radius": 6.0}
    env = parallel_env(scenario="moving", method="adaptive", grid=6, history=4, ticks=2, **kw)
    space = env.observation_space("robot_0")
    d = spaces.flatten_space(space).shape[0]
    rng = np.random.default_rng(1)
    pol = Policy([rng.normal(0, 0.3, (d, 16)).astype(np.float32),
                  rng.normal(0, 0.3, (16, 2)).astype(np.float32)],
                 [np.zeros(16, np.float32), np.full(2, 0.1, np.float32)],
                 {"layout": "parallel", "grid": 6, "history": 4, "ticks": 2,
                  "method": "adaptive", "reward": "ergodic"}, 4, (20.0, 20.0), (d,))
    pol.save(tmp_path / "p.npz")
    obs, _ = env.reset()
    xs = [env.episode.x.copy()]
    while env.agents:  # the agents' rows through the network at once, as the method does
        acts = pol.act(np.stack([spaces.flatten(space, obs[a]) for a in env.agents]))
        obs, *_ = env.step(dict(zip(env.agents, acts)))
        xs.append(env.episode.x.copy())
    s = scenario("moving", **kw, **{"methods": ["learned"],
                                    "learned.policy": str(tmp_path / "p.npz")})
    r = simulate(s, "learned")
    assert np.array_equal(r.positions[::2], np.array(xs))
    from mtg_mujoco.batch import Batch
    from mtg_mujoco.config import ConfigError
    from mtg_mujoco.problem import Problem

    with pytest.raises(ConfigError, match="a flat or egocentric policy in a batch"):
        Batch(Problem(s), "learned", 2).reset(0)


def test_a_broken_or_mislabelled_policy_file_is_refused_before_anything_runs(tmp_path, capsys):
    import json

    env = gymnasium.make("mtg_mujoco/Coverage-v0", scenario="moving", layout="flat", grid=6,
                         **SHORT)
    good = tmp_path / "good.npz"
    policy(env, "flat", 1, 6).save(good)
    z = dict(np.load(good))
    meta = json.loads(str(z["meta"]))

    def variant(name, change=None, arrays=None):
        m = json.loads(json.dumps(meta))
        if change:
            change(m)
        np.savez(tmp_path / name, **{**z, **(arrays or {}), "meta": np.array(json.dumps(m))})
        return tmp_path / name

    (tmp_path / "trunc.npz").write_bytes(good.read_bytes()[: good.stat().st_size // 2])
    cases = {
        tmp_path / "trunc.npz": "a policy file written by",
        variant("noenv.npz", lambda m: m.pop("env")): "whose env says how",
        variant("envstr.npz", lambda m: m.update(env="x")): "whose env says how",
        variant("team.npz", lambda m: m.update(team="abc")): "whose team is",
        variant("ticks.npz", lambda m: m["env"].update(ticks=0)): "env.ticks is",
        variant("grid.npz", lambda m: m["env"].update(grid=-1)): "env.grid is",
        variant("nogrid.npz", lambda m: m["env"].pop("grid")): "env.grid is",
        variant("size.npz", lambda m: m.update(size=[20.0])): "whose size is",
        variant("reward.npz", lambda m: m["env"].update(reward="foo")): "env.reward is",
        variant("complex.npz", arrays={"W0": z["W0"].astype(np.complex64)}): "real weights",
    }
    for path, said in cases.items():
        out = tmp_path / f"run_{path.stem}"
        rc = run_main(["moving", "--no-video", "--quiet", "--set", "duration=2", "--set",
                       "methods=[learned]", "--set", f"learned.policy={path}", "--out",
                       str(out)])
        err = capsys.readouterr().err.strip().splitlines()
        assert rc == 2 and len(err) == 1 and "learned.policy" in err[0] and said in err[0], \
            (path.name, err)
        assert not out.exists() and not out.with_name(out.name + ".incomplete").exists()
