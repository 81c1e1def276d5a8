import numpy as np

from mtg_mujoco import simulate
from mtg_mujoco.problem import Problem

from .conftest import scenario


def test_static_model_error_falls_below_the_paper_levels(static_ideal_runs):
    uni, ada = static_ideal_runs["uniform"], static_ideal_runs["adaptive"]
    for r in (uni, ada):
        assert np.all(np.isfinite(r.metrics["nrmse"]))
        assert r.metrics["nrmse"][0] == 1.0  # a_hat(0) = 0
    assert uni.metrics["nrmse"][-1] < 0.05
    assert ada.metrics["nrmse"][-1] < 0.15
    assert np.all(uni.metrics["oracle"] <= uni.metrics["nrmse"] + 1e-12)  # nothing beats it


def test_adaptive_target_samples_more_where_phi_is_high(static_ideal_runs):
    uni, ada = static_ideal_runs["uniform"], static_ideal_runs["adaptive"]
    assert ada.metrics["efficiency"][-1] > 2 * uni.metrics["efficiency"][-1]


def test_forgetting_follows_the_moving_field():
    base = {"dynamics.backend": "ideal", "methods": ["uniform"]}
    with_f = simulate(scenario("moving", **base, **{"model.tau_forget": 20.0}), "uniform")
    without = simulate(scenario("moving", **base, **{"model.tau_forget": float("inf")}),
                       "uniform")
    t = with_f.t_s
    mid = (t >= 0.4 * 300) & (t <= 0.6 * 300)
    a, b = with_f.metrics["nrmse"][mid].mean(), without.metrics["nrmse"][mid].mean()
    assert a < 0.6 * b, (a, b)


def test_same_seed_gives_identical_trajectories():
    s = scenario("moving", duration=20.0)
    r1, r2 = simulate(s, "adaptive"), simulate(s, "adaptive")
    np.testing.assert_array_equal(r1.positions, r2.positions)
    np.testing.assert_array_equal(r1.a_hat, r2.a_hat)
    other = simulate(scenario("moving", duration=20.0, seed=1), "adaptive")
    assert not np.array_equal(r1.positions, other.positions)


def test_initial_positions_are_seeded_and_avoid_symmetry_lines():
    for seed in range(20):
        s = scenario("static", seed=seed)
        x = Problem(s).initial_positions()
        np.testing.assert_array_equal(x, Problem(s).initial_positions())
        u = x / 20.0
        gap = s.team.clearance
        assert np.all((u > 0) & (u < 1))
        assert np.all(np.abs(u - 0.5) >= gap)
        assert np.all(np.abs(u[:, 0] - u[:, 1]) / np.sqrt(2) >= gap)
        assert np.all(np.abs(u[:, 0] + u[:, 1] - 1) / np.sqrt(2) >= gap)


def test_methods_start_from_the_same_positions():
    s = scenario("static", duration=1.0)
    a, b = simulate(s, "adaptive"), simulate(s, "uniform")
    np.testing.assert_array_equal(a.positions[0], b.positions[0])
    np.testing.assert_array_equal(a.values[0], b.values[0])


def test_explicit_positions_are_used():
    pos = [[1.0, 2.0], [3.0, 4.0], [15.0, 2.0], [6.0, 17.0]]
    s = scenario("static", duration=1.0, **{"team.initial_positions": pos})
    np.testing.assert_array_equal(simulate(s, "uniform").positions[0], pos)


def test_per_robot_models_run_and_learn():
    s = scenario("static", duration=60.0, **{"model.sharing": "per_robot",
                                             "dynamics.backend": "ideal"})
    r = simulate(s, "adaptive")
    assert r.a_hat.shape[1] == 4
    assert np.all(np.isfinite(r.metrics["nrmse"])) and r.metrics["nrmse"][-1] < 0.9


def test_summary_reports_final_and_window_means(static_ideal_runs):
    r = static_ideal_runs["uniform"]
    summ = r.summary()
    assert summ["final"]["nrmse"] == r.metrics["nrmse"][-1]
    w = (r.t_s >= 30) & (r.t_s <= 270)
    assert summ["window_mean"]["nrmse"] == np.mean(r.metrics["nrmse"][w])


def test_measurement_noise_is_additive_gaussian_and_seeded():
    from mtg_mujoco.fields import bumps

    s = scenario("static", duration=60.0, **{"field.noise_std": 0.1,
                                             "dynamics.backend": "ideal"})
    r = simulate(s, "uniform")
    truth = bumps(s.field, s.duration)
    err = np.array([r.values[k] - truth(r.samples[k], t) for k, t in enumerate(r.t_s)])
    assert abs(err.std() - 0.1) < 0.015 and abs(err.mean()) < 0.015
    np.testing.assert_array_equal(r.values, simulate(s, "uniform").values)


def test_integral_s_k_equals_the_papers_for_a_fixed_target():
    """With mu_k constant, N int_0^t mu_k = N t mu_k: both options steer identically."""
    base = {"duration": 30.0, "dynamics.backend": "ideal"}
    a = simulate(scenario("static", **base), "uniform")
    b = simulate(scenario("static", **base, **{"ergodic.s_k": "integral"}), "uniform")
    np.testing.assert_allclose(a.positions, b.positions, atol=1e-9)
    c = simulate(scenario("static", **base, **{"ergodic.s_k": "integral"}), "adaptive")
    assert not np.allclose(c.positions, simulate(scenario("static", **base), "adaptive").positions)


def test_simulate_runs_blas_on_one_thread_and_restores_it():
    from threadpoolctl import threadpool_info

    def blas_threads():
        return {i["num_threads"] for i in threadpool_info() if i["user_api"] == "blas"}

    before = blas_threads()
    seen = []
    simulate(scenario("static", duration=1.0), "uniform", lambda f: seen.append(blas_threads()))
    assert seen and all(t == {1} for t in seen)
    assert blas_threads() == before
