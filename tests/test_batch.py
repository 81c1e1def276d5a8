"""The batched episode: B worlds stepped together, each the same bits as its own Episode with
the same seed, for every method, body and backend, and with worlds reset at other ticks."""

import numpy as np
import pytest

from mtg_mujoco import Problem, load_scenario
from mtg_mujoco.batch import Batch, simulate
from mtg_mujoco.config import ConfigError
from mtg_mujoco.episode import CommandError, Episode
from mtg_mujoco.scenario import replace


def problem(name: str = "moving", T: float = 20.0, **over) -> Problem:
    return Problem(replace(load_scenario(name), duration=T, **over))


def state(ep: Episode) -> dict:
    return dict(x=ep.x, phi_hat=ep.phi_hat, mu=ep.mu, mu_k=ep.mu_k, C_k=ep.smc.C_k,
                a_hat=ep.model.a_hat, values=ep.sample.phi, r=ep.sample.r)


def world(b: Batch, i: int) -> dict:
    w = b.world(i)
    return dict(x=w["x"], phi_hat=w["phi_hat"], mu=w["mu"], mu_k=w["mu_k"], C_k=w["C_k"],
                a_hat=w["a_hat"], values=w["sample"].phi, r=w["sample"].r)


def assert_same(ep: Episode, b: Batch, i: int) -> None:
    want, got = state(ep), world(b, i)
    for k in want:
        assert np.array_equal(want[k], got[k]), (k, float(np.abs(want[k] - got[k]).max()))


def episodes(p: Problem, method: str, seeds) -> list[Episode]:
    eps = [Episode(p, method).reset(s) for s in seeds]
    for ep in eps:
        while not ep.done:
            ep.step()
    return eps


CASES = [  # (scenario, method, backend, overrides): each batched path and each per-world one
    ("moving", "adaptive", "ideal", {}),
    ("moving", "uniform", "ideal", {}),
    ("moving", "gaps", "ideal", {}),
    ("moving", "sweepgaps", "ideal", {}),
    ("moving", "hedac", "ideal", {}),
    ("moving", "voronoi", "ideal", {}),
    ("moving", "lawnmower", "ideal", {}),
    ("moving", "adaptive", "ideal", {"model.sharing": "per_robot"}),
    ("moving", "gaps", "ideal", {"model.cells": 4, "model.forget": "residual"}),
    ("moving", "adaptive", "ideal", {"team.comm.kind": "disk", "team.comm.radius": 5.0}),
    ("moving", "adaptive", "ideal", {"ergodic.s_k": "integral", "model.integrator":
                                     "backward_euler"}),
    ("moving", "adaptive", "ideal", {"safety.kind": "cbf", "team.n_robots": 6}),
    ("static", "adaptive", "ideal", {"dynamics.robot": "unicycle"}),
    ("office", "adaptive", "ideal", {}),
    ("moving", "adaptive", "mujoco", {}),
    ("moving", "gaps", "mujoco", {"dynamics.force_limit": 2.0}),
    ("moving", "adaptive", "mujoco", {"dynamics.robot": "unicycle"}),
    ("moving", "uniform", "mujoco", {"dynamics.robot": "quadrotor"}),
]


@pytest.mark.parametrize("name,method,backend,over", CASES,
                         ids=[f"{c[0]}-{c[1]}-{c[2]}-{'-'.join(c[3]) or 'defaults'}"
                              for c in CASES])
def test_each_world_is_its_own_episode_bit_for_bit(name, method, backend, over):
    T = 20.0 if backend == "ideal" else 6.0
    p = problem(name, T, **{"dynamics.backend": backend}, **over)
    seeds = [3, 0, 11]
    b = simulate(p, method, seeds)
    for i, ep in enumerate(episodes(p, method, seeds)):
        assert_same(ep, b, i)
        assert b.clipped[i] == ep.clipped
        if b.teams is not None:  # the team's own totals: tracking, contacts, walls
            assert b.teams[i].totals == ep.team.totals


def test_worlds_reset_at_other_ticks_keep_their_own_cycle():
    """World 1 is reset at tick 7 (between sampling instants) and world 2 at tick 13, with
    other seeds: each still equals an Episode of its seed stepped as many ticks."""
    p = problem(T=6.0, **{"dynamics.backend": "ideal"})
    b = Batch(p, "adaptive", 3).reset([0, 1, 2])
    for j in range(40):
        if j == 7:
            b.reset([None, 5, None], mask=np.array([False, True, False]))
        if j == 13:
            b.reset([None, None, 9], mask=np.array([False, False, True]))
        if not b.done.all():
            b.step()
    ticks = {0: (0, 40), 1: (5, 33), 2: (9, 27)}  # seed, ticks stepped since the reset
    for i, (seed, n) in ticks.items():
        ep = Episode(p, "adaptive").reset(seed)
        for _ in range(min(n, p.n_ticks)):
            ep.step()
        assert b.j[i] == ep.j
        assert_same(ep, b, i)


def test_given_commands_are_clipped_as_an_episode_clips_them():
    p = problem(T=3.0, **{"dynamics.backend": "ideal"})
    rng = np.random.default_rng(0)
    u = rng.normal(0.0, 2.0, (p.n_ticks, 2, p.n_robots, 2))
    u[5, 1, 0] = [1e300, -1e300]  # finite, beyond what |u|^2 can hold
    b = Batch(p, "adaptive", 2).reset([0, 1])
    for j in range(p.n_ticks):
        b.step(u[j])
    for i in range(2):
        ep = Episode(p, "adaptive").reset(i)
        for j in range(p.n_ticks):
            ep.step(u[j, i])
        assert_same(ep, b, i)
        assert b.clipped[i] == ep.clipped > 0


def test_threads_share_the_model_update_and_change_no_bit():
    p = problem(T=5.0, **{"dynamics.backend": "ideal"})
    one = simulate_threads(p, 1)
    two = simulate_threads(p, 2)
    assert two._pool is None and one._pool is None  # closed
    for k in ("x", "a_hat", "phi_hat", "mu_k", "C_k"):
        assert np.array_equal(getattr(one, k), getattr(two, k))


def simulate_threads(p: Problem, threads: int) -> Batch:
    b = Batch(p, "adaptive", 24, threads=threads).reset()
    assert (b._pool is not None) == (threads > 1)
    while not b.done.all():
        b.step()
    b.close()
    return b


def test_mujoco_worlds_are_stepped_in_c_and_a_world_that_goes_bad_is_named():
    """A world MuJoCo cannot integrate is named, and no world moves: the others, with the bad
    one reset, go on as their Episodes."""
    import threading

    from mtg_mujoco.robots import MujocoWorlds, UnstableError

    p = problem(T=3.0)
    before = threading.active_count()
    b = Batch(p, "adaptive", 3, threads=2).reset()
    assert isinstance(b.worlds, MujocoWorlds)
    b.step()
    x, state, totals = b.x.copy(), b.worlds.state.copy(), [t.totals for t in b.teams]
    b.worlds.state[1, b.worlds._qvel] = 1e11  # beyond what MuJoCo integrates: it resets
    with pytest.raises(UnstableError, match="unstable in world 1 by t = 0.2 s.*no world moved"):
        b.step()
    assert np.array_equal(b.x, x) and np.array_equal(b.worlds.state[[0, 2]], state[[0, 2]])
    assert [t.totals for t in b.teams] == totals and list(b.j) == [1, 1, 1]
    b.reset([None, 1, None], mask=np.array([False, True, False]))
    while not b.done.all():
        b.step()
    b.close()
    for i in (0, 2):
        ep = episodes(p, "adaptive", [i])[0]
        assert_same(ep, b, i)
        assert b.teams[i].totals == ep.team.totals
    assert threading.active_count() <= before + 1  # the rollout's threads are not Python's


def test_bad_input_is_refused_naming_what_and_where():
    p = problem(T=2.0, **{"dynamics.backend": "ideal"})
    for B in (0, -1, 5000, 2.0, True):
        with pytest.raises(ValueError, match="number of worlds"):
            Batch(p, "adaptive", B)
    with pytest.raises(ValueError, match="unknown method"):
        Batch(p, "nope", 2)
    for threads in (0, 10**6, 1.5, True):
        with pytest.raises(ValueError, match=r"threads in \[1, 256\]"):
            Batch(p, "adaptive", 2, threads=threads)
    b = Batch(p, "adaptive", 2)
    with pytest.raises(RuntimeError, match="reset"):
        b.step()
    with pytest.raises(RuntimeError, match="world 0 has no episode"):
        b.world(0)
    with pytest.raises(ValueError, match="2 seeds"):
        b.reset([1])
    with pytest.raises(ValueError, match="world 1's seed: expected a seed, an integer"):
        b.reset([1, -3])
    for mask in ([0, 1], np.array([1, 0]), np.array([0.5, 0.0]), np.array([True])):
        with pytest.raises(ValueError, match=r"a boolean array of shape \(2,\)"):
            b.reset([1, 2], mask=mask)
    assert b.reset(7).seeds == [7, 8]  # an integer s: world i gets s + i
    assert b.reset([None, None]).seeds == [0, 1]  # None: the scenario's seed + i
    assert b.reset().seeds == [0, 1]
    for bad in (5, "ab"):
        with pytest.raises(ValueError):
            simulate(p, "adaptive", bad) if bad == 5 else b.reset(bad)
    for i in (2, -1, "a"):
        with pytest.raises(ValueError, match=r"expected a world, an integer in \[0, 2\)"):
            b.view(i)
    assert b.view(1).model.a_hat is not None  # a world reset by the batch shows its model
    with pytest.raises(RuntimeError, match="the mask selects no world"):
        b.step(mask=np.zeros(2, bool))
    with pytest.raises(CommandError, match=r"shape \(2, 4, 2\)"):
        b.step(np.zeros((4, 2)))
    u = np.zeros((2, 4, 2))
    u[1, 2, 0] = np.nan
    with pytest.raises(CommandError, match="robot 2 of world 1"):
        b.step(u)
    with pytest.raises(CommandError, match="real numbers"):
        b.step(np.full((2, 4, 2), "a"))
    while not b.done.all():
        b.step()
    with pytest.raises(RuntimeError, match="every world has ended"):
        b.step()
    ex = problem(T=2.0, **{"dynamics.backend": "ideal", "team.comm.kind": "disk",
                           "team.comm.radius": 5.0, "team.comm.coverage": "exchanged"})
    with pytest.raises(ConfigError, match="team.comm.coverage"):
        Batch(ex, "adaptive", 2)
