"""The coverage methods: gaps, lawnmower and Voronoi against closed forms and brute force, and
every method on both robot backends."""

import warnings

import numpy as np
import pytest

from mtg_mujoco import simulate
from mtg_mujoco.core.sensor import Sample
from mtg_mujoco.problem import Problem
from mtg_mujoco.registry import METHODS

from .conftest import scenario


def test_gaps_with_beta_zero_is_adaptive():
    s = scenario("moving", **{"duration": 30.0, "dynamics.backend": "ideal", "gaps.beta": 0.0,
                              "methods": ["adaptive", "gaps"]})
    a, g = simulate(s, "adaptive"), simulate(s, "gaps")
    np.testing.assert_array_equal(a.positions, g.positions)
    np.testing.assert_array_equal(a.metrics["nrmse"], g.metrics["nrmse"])


@pytest.mark.parametrize("sharing", ["pooled", "per_robot"])
def test_gaps_uncertainty_equals_its_definition_at_every_cell(sharing):
    s = scenario("static", **{"domain.grid": 12, "model.n_basis": 4, "model.sharing": sharing,
                              "gaps.prior": 0.7, "gaps.tau": 5.0, "methods": ["gaps"]})
    p = Problem(s)
    g = p.method("gaps")
    rng = np.random.default_rng(0)
    for _ in range(3):
        g.measure(Sample.at(p.rbf, rng.uniform(0, 20, (4, 2)), np.zeros(4)))
    X, Y = np.meshgrid(p.grid.xs, p.grid.ys, indexing="ij")
    K = p.rbf.features(np.stack([X.ravel(), Y.ravel()], axis=1))  # (G * G, m)
    for M, info in enumerate(g.info):
        P = np.linalg.inv(info / 0.7 + np.eye(p.rbf.m))
        want = np.einsum("pa,ab,pb->p", K, P, K) / (K * K).sum(1)
        np.testing.assert_allclose(g.uncertainty()[M].ravel(), want, rtol=1e-10)
    # three samples, forgotten with tau = 5 s at 2 Hz, of the robot's own points (or all)
    rho = np.exp(-0.5 / 5.0)
    assert g.rho == pytest.approx(rho)
    assert np.all((g.uncertainty() > 0) & (g.uncertainty() <= 1 + 1e-12))


def test_gaps_raises_the_target_where_nothing_was_sampled():
    p = Problem(scenario("static", **{"gaps.beta": 1.0, "methods": ["gaps", "adaptive"]}))
    g = p.method("gaps")
    g.measure(Sample.at(p.rbf, np.array([[2.0, 2.0]] * 4), np.zeros(4), np.zeros(4)))
    phi_hat = np.zeros((1, 100, 100))
    phi_hat[0, 10, 10] = 1.0
    mu = g.density(phi_hat)[0]
    assert mu[90, 90] > 4 * mu[12, 12]  # far from the samples vs beside them
    adaptive = p.method("adaptive").density(phi_hat)[0]
    assert adaptive[90, 90] == adaptive[12, 12]  # both at adaptive's floor
    assert p.grid.integrate(mu) == pytest.approx(1.0)


def test_the_lawnmower_sweeps_every_lane_of_every_strip_to_its_ends():
    s = scenario("static", **{"duration": 90.0, "dynamics.backend": "ideal"})
    p = Problem(s)
    r = simulate(s, "lawnmower")
    m = p.method("lawnmower")
    assert len(m.routes) == 4 and all(len(x) == 3 for x in m.lanes)  # 5 m strips, 1.67 m apart
    for route in m.routes:
        for end in route:  # some robot passed within one control step of every lane end
            d = np.linalg.norm(r.positions - end, axis=-1).min()
            assert d <= s.team.u_max * s.rates.control_dt + 1e-9, (end, d)
    speed = np.linalg.norm(r.commands, axis=-1)
    assert speed.max() <= s.team.u_max + 1e-12 and np.median(speed) == pytest.approx(1.0)


def test_voronoi_centroids_equal_a_brute_force_computation():
    s = scenario("static", **{"domain.grid": 30, "model.sharing": "per_robot"})
    p = Problem(s)
    v = p.method("voronoi")
    rng = np.random.default_rng(1)
    x = rng.uniform(0, 20, (4, 2))
    mu = rng.uniform(0.1, 1.0, (4, 30, 30))
    owner = np.arange(4)
    want = np.zeros((4, 2))
    mass = np.zeros(4)
    for ix, cx in enumerate(p.grid.xs):
        for iy, cy in enumerate(p.grid.ys):
            i = int(np.argmin([np.hypot(cx - a, cy - b) for a, b in x]))
            want[i] += mu[i, ix, iy] * np.array([cx, cy])
            mass[i] += mu[i, ix, iy]
    np.testing.assert_allclose(v.centroids(x, mu, owner), want / mass[:, None], rtol=1e-12)
    u = v.command(x, mu, None, None, owner)
    assert np.all(np.linalg.norm(u, axis=1) <= s.team.u_max + 1e-12)


@pytest.mark.parametrize("backend", ["ideal", "mujoco"])
@pytest.mark.parametrize("method", METHODS.names())
def test_every_method_runs_on_both_backends_without_warnings(method, backend):
    s = scenario("moving", **{"duration": 10.0, "dynamics.backend": backend})
    with warnings.catch_warnings():
        warnings.simplefilter("error")
        r = simulate(s, method)
    assert r.warnings == [] and np.all(np.isfinite(r.metrics["nrmse"]))
    assert np.linalg.norm(r.commands, axis=-1).max() <= s.team.u_max + 1e-9


@pytest.mark.parametrize("changes", [
    {},  # and the candidates for unseen fields, whose information depends on the innovations
    {"gaps.forget": "residual", "model.cells": 3, "model.forget": "residual"},
    {"gaps.uncertainty": "reduction", "gaps.noise": 0.3},
    {"gaps.start": "uniform", "gaps.until": 0.9, "gaps.trust": "informed"}])
def test_the_videos_target_heatmap_of_gaps_replays_its_information_in_any_order(changes):
    from mtg_mujoco.outputs.video import Heatmap

    s = scenario("static", **{"duration": 10.0, "dynamics.backend": "ideal",
                              "video.texture": 32, "methods": ["gaps"], **changes})
    p = Problem(s)
    r = simulate(p, "gaps")
    heat = Heatmap(p, r, "target")

    def fresh(k):
        rule = p.method("gaps", (heat.texels, heat.rbf))
        for q in range(k + 1):
            rule.measure(Sample.at(p.rbf, r.samples[q], r.values[q],
                                   r.values[q] - p.rbf.features(r.samples[q]) @ r.a_hat[q][0]))
        mu = rule.density(heat.rbf.evaluate(r.a_hat[k]).mean(axis=0)[None])[0]
        return mu / mu.max()

    for k in (5, 12, 3):  # forward, then back in time
        np.testing.assert_allclose(heat.heat(k, r.t_s[k]), fresh(k), rtol=1e-12)


def test_sweepgaps_sweeps_each_route_once_then_covers_the_gaps_target():
    s = scenario("static", **{"dynamics.backend": "ideal", "duration": 150.0})
    first, mower = (simulate(s, m) for m in ("sweepgaps", "lawnmower"))
    same = np.all(np.isclose(first.commands, mower.commands, atol=1e-12), axis=2)  # (n, N)
    switch = np.argmin(same, axis=0)  # each robot's first tick off its route
    assert np.all(switch > 100) and np.all(same.any(axis=0))  # a whole pass first (> 10 s)
    for i, k in enumerate(switch):  # on its route until then, never after
        assert same[:k, i].all() and not same[k + 5:, i].any()
    # afterwards it steers by SMC, at u_max (the lawnmower slows at lane ends)
    speed = np.linalg.norm(first.commands[switch.max() + 1:], axis=-1)
    np.testing.assert_allclose(speed, s.team.u_max, rtol=1e-9)
    p = Problem(s)  # its target is gaps', with gaps' own settings
    phi_hat = p.phi(0.0)[None]
    np.testing.assert_array_equal(p.method("sweepgaps").density(phi_hat),
                                  p.method("gaps").density(phi_hat))
    assert first.metrics["efficiency"][-1] > mower.metrics["efficiency"][-1]
