"""The Episode: the run as reset/step, the same numbers as simulate(), commands checked."""

import numpy as np
import pytest

from mtg_mujoco import simulate
from mtg_mujoco.episode import CommandError, Episode
from mtg_mujoco.problem import Problem
from mtg_mujoco.registry import METHODS
from mtg_mujoco.sim import Recorder

from .conftest import scenario

SHORT = {"duration": 10.0, "video.enabled": False}


def rollout(s, method, commands=None, seed=None):
    """Step an episode to its end with a Recorder, the method's own commands or `commands`."""
    p = Problem(s)
    ep = Episode(p, method)
    rec = Recorder(p)
    ep.observers.append(rec)
    ep.reset(seed)
    while not ep.done:
        ep.step(None if commands is None else commands(ep))
    return ep, rec.result(ep)


@pytest.mark.parametrize("backend", ["ideal", "mujoco"])
@pytest.mark.parametrize("changes", [{}, {"safety.kind": "cbf"},
                                     {"team.comm.kind": "disk", "team.comm.coverage": "exchanged",
                                      "team.comm.drop": 0.3}])
def test_commands_given_to_step_reproduce_simulate(backend, changes):
    s = scenario("moving", **SHORT, **{"dynamics.backend": backend}, **changes)
    want = simulate(s, "gaps")

    def method(ep):  # what the method would command, computed outside the episode
        return ep.method.command(ep.x, ep.mu, ep.mu_k, ep.coverage, ep.model.owner)

    _, got = rollout(s, "gaps", method)
    for key in ("positions", "velocities", "commands", "samples", "values", "a_hat"):
        np.testing.assert_array_equal(getattr(got, key), getattr(want, key), err_msg=key)
    for key in want.metrics:
        np.testing.assert_array_equal(got.metrics[key], want.metrics[key], err_msg=key)


def test_reset_starts_again_and_a_seed_changes_the_starts():
    s = scenario("static", **SHORT, **{"dynamics.backend": "ideal"})
    ep = Episode(Problem(s), "adaptive")
    first = ep.reset().x.copy()
    for _ in range(30):
        ep.step()
    assert ep.t == pytest.approx(3.0) and not ep.done
    np.testing.assert_array_equal(ep.reset().x, first)
    assert ep.t == 0.0
    assert not np.array_equal(ep.reset(seed=7).x, first)
    assert np.array_equal(ep.reset(seed=7).x, Problem(s).initial_positions(7))


def test_step_refuses_commands_of_the_wrong_shape_or_not_finite_and_clips_speed():
    s = scenario("static", **SHORT, **{"dynamics.backend": "ideal"})
    ep = Episode(Problem(s), "uniform")
    with pytest.raises(RuntimeError, match="reset"):
        ep.step()
    ep.reset()
    x0 = ep.x.copy()
    with pytest.raises(CommandError, match=r"shape \(4, 2\), got \(2, 2\)"):
        ep.step(np.zeros((2, 2)))
    with pytest.raises(CommandError, match="not finite for robot 1"):
        ep.step([[0, 0], [np.nan, 0], [0, 0], [0, 0]])
    with pytest.raises(CommandError, match="array of real numbers"):
        ep.step("fast")
    assert ep.j == 0  # a refused command does not advance the episode
    ep.step(np.array([[3.0, 4.0], [0.1, 0], [0, 0], [-10, 0]]))
    step = (ep.x - x0) / s.rates.control_dt
    np.testing.assert_allclose(step, [[0.6, 0.8], [0.1, 0], [0, 0], [-1, 0]], atol=1e-12)


def test_the_episode_ends_after_duration():
    s = scenario("static", **{"duration": 1.0, "dynamics.backend": "ideal"})
    ep = Episode(Problem(s), "uniform").reset()
    while not ep.done:
        ep.step()
    assert ep.j == 10 and ep.t == pytest.approx(1.0)
    with pytest.raises(RuntimeError, match="ended at t = 1 s"):
        ep.step()


@pytest.fixture
def runaway(registered):
    registered(METHODS, "runaway", "tests.plugins:Runaway")


@pytest.mark.parametrize("backend", ["ideal", "mujoco"])
def test_a_methods_overspeed_is_clipped_and_its_nan_refused(runaway, backend):
    s = scenario("static", **SHORT, **{"dynamics.backend": backend})
    ep = Episode(Problem(s), "runaway").reset()
    for _ in range(10):
        ep.step()
    assert ep.clipped == 10
    assert np.all(np.abs(np.diff(ep.x, axis=0)) < 20)  # 1 m/s for 1 s, not 70
    with pytest.raises(CommandError, match="method 'runaway': a command that is not finite for "
                                           "robot 0 at t = 1 s"):
        ep.step()


def test_observers_hear_every_reset_sample_and_tick():
    s = scenario("static", **{"duration": 2.0, "dynamics.backend": "ideal"})

    class Count:
        def __init__(self):
            self.events = []

        def on_reset(self, ep):
            self.events.append("reset")

        def on_sample(self, ep):
            self.events.append(f"sample {ep.k}")

        def on_tick(self, ep, u):
            self.events.append(f"tick {ep.j}" + (" end" if u is None else ""))

    ep = Episode(Problem(s), "uniform")
    seen = Count()
    ep.observers.append(seen)
    ep.reset()
    while not ep.done:
        ep.step()
    assert seen.events[:3] == ["reset", "sample 0", "tick 0"]
    assert seen.events.count("sample 4") == 1 and seen.events[-1] == "tick 20 end"
    assert sum(e.startswith("tick") for e in seen.events) == 21


def test_simulate_builds_its_problem_with_blas_on_one_thread(monkeypatch):
    from threadpoolctl import threadpool_info

    from mtg_mujoco import sim

    seen = []

    class Spy(Problem):
        def __init__(self, *args, **kwargs):
            seen.append({i["num_threads"] for i in threadpool_info() if i["user_api"] == "blas"})
            super().__init__(*args, **kwargs)

    monkeypatch.setattr(sim, "Problem", Spy)
    simulate(scenario("static", **{"duration": 1.0, "dynamics.backend": "ideal"}), "uniform")
    assert seen == [{1}]


def test_numerics_restores_the_blas_threads_and_nests():
    from threadpoolctl import threadpool_info

    from mtg_mujoco.episode import numerics

    def threads():
        return [i["num_threads"] for i in threadpool_info() if i["user_api"] == "blas"]

    before = threads()
    with numerics():
        assert set(threads()) == {1}
        with numerics():
            assert set(threads()) == {1}
        assert set(threads()) == {1}
        with pytest.raises(FloatingPointError):
            np.array([1.0]) / 0.0
    assert threads() == before


def test_features_innovations_and_the_truth_are_computed_once_per_sample(monkeypatch):
    """At a sample instant the RBF features at the robots, their innovations and phi there are
    computed once and shared by the model, the method and the recorder (residual forgetting
    in both the model and gaps, which each need the innovations)."""
    from mtg_mujoco.core import model as core_model
    from mtg_mujoco.core.basis import RBFBasis

    s = scenario("static", **{"duration": 10.0, "dynamics.backend": "ideal",
                              "model.cells": 5, "model.forget": "residual",
                              "gaps.forget": "residual", "methods": ["gaps"]})
    p = Problem(s)
    counts = {"features": 0, "innovations": 0, "truth": 0}
    features, innovations, truth = RBFBasis.features, core_model.innovations, type(p.truth).__call__

    def counted(name, fn):
        def call(*args, **kwargs):
            counts[name] += 1
            return fn(*args, **kwargs)
        return call

    monkeypatch.setattr(RBFBasis, "features", counted("features", features))
    monkeypatch.setattr(core_model, "innovations", counted("innovations", innovations))
    monkeypatch.setattr(type(p.truth), "__call__", counted("truth", truth))
    from mtg_mujoco import episode

    monkeypatch.setattr(episode, "innovations", core_model.innovations)
    r = simulate(p, "gaps")
    assert counts == dict.fromkeys(counts, len(r.t_s))
