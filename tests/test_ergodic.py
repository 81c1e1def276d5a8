import numpy as np
import pytest

from mtg_mujoco import simulate
from mtg_mujoco.core.basis import CosineBasis, Grid
from mtg_mujoco.core.ergodic import SMC
from mtg_mujoco.core.target import uniform_density

from .conftest import scenario


def loglog_slope(t, y, t0, t1):
    w = (t >= t0) & (t <= t1)
    return np.polyfit(np.log(t[w]), np.log(y[w]), 1)[0]


def test_metric_falls_at_least_like_one_over_t_with_a_uniform_target(static_ideal_runs):
    r = static_ideal_runs["uniform"]
    slope = loglog_slope(r.t_s, r.metrics["erg_target"], 10.0, 300.0)
    assert slope <= -1.0, slope


def test_feedback_law_has_unit_speed_and_descends_the_coverage_potential():
    """u_i = -u_max B_i / |B_i| with B_i = grad of V(x) = sum_k Lambda_k S_k f_k(x)."""
    grid = Grid(20.0, 20.0, 50)
    basis = CosineBasis(grid, 8)
    smc = SMC(basis, 3, u_max=0.7)
    mu_k = basis.project(uniform_density(grid))[None]
    rng = np.random.default_rng(0)
    for j in range(20):  # some history so that S_k != 0
        smc.accumulate(rng.uniform(2, 18, (3, 2)), 0.1 * j, mu_k)
    x = rng.uniform(2, 18, (3, 2))
    u = smc.command(x, mu_k, np.zeros(3, int))
    np.testing.assert_allclose(np.linalg.norm(u, axis=1), 0.7)
    S = smc.S_k(mu_k)[0]

    def V(p):
        return (basis.Lambda_k * S * basis.values(p)).sum(axis=(1, 2))

    step = 1e-4
    assert np.all(V(x + step * u) < V(x))


def test_coverage_is_the_trapezoid_integral_of_f_k():
    grid = Grid(20.0, 20.0, 20)
    basis = CosineBasis(grid, 5)
    smc = SMC(basis, 1, 1.0)
    mu_k = np.zeros((1, 5, 5))
    path = [np.array([[1.0 + 0.1 * j, 2.0]]) for j in range(11)]
    for j, x in enumerate(path):
        smc.accumulate(x, 0.1 * j, mu_k)
    f = np.array([basis.values(x)[0] for x in path])
    np.testing.assert_allclose(smc.C_k, 0.1 * (f[1:-1].sum(0) + 0.5 * (f[0] + f[-1])))


def wall_stats(r, L=20.0):
    x = r.positions
    dwall = np.minimum(x, L - x).min(-1)  # (ticks, N): distance to the nearest wall
    corner = (np.minimum(x, L - x) < 1.0).all(-1)
    longest_corner = 0
    for i in range(x.shape[1]):
        run = 0
        for c in corner[:, i]:
            run = run + 1 if c else 0
            longest_corner = max(longest_corner, run)
    return -dwall.min(), (dwall < 0.5).mean(), longest_corner * r.scenario.rates.control_dt


def test_robots_never_stick_to_the_walls(static_ideal_runs):
    for r in static_ideal_runs.values():
        outside, near, corner_s = wall_stats(r)
        assert outside <= r.scenario.team.u_max * r.scenario.rates.control_dt + 1e-9
        assert near < 2 * (1 - (19 / 20) ** 2)  # at most twice the 0.5 m strip's area share
        assert corner_s < 5.0


@pytest.mark.parametrize("boundary, leaves", [("reflect", False), ("none", True)])
def test_without_reflection_robots_leave_the_domain(boundary, leaves):
    """The law is equivariant under the even extension: nothing but `reflect` keeps robots in A;
    without it they go to the backstop (dynamics.wall_margin beyond A), and the run says so."""
    s = scenario("static", **{"dynamics.backend": "ideal", "ergodic.boundary": boundary,
                              "duration": 200.0, "methods": ["uniform"]})
    r = simulate(s, "uniform")
    outside, _, _ = wall_stats(r)
    assert (outside == pytest.approx(s.dynamics.wall_margin)) == leaves
    assert any(w.startswith("dynamics.wall_margin: robots were driven to the backstop")
               for w in r.warnings) == leaves
