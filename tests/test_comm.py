"""Limited communication: the network model against today's pooled and per-robot models, the
weights of late samples, seeded drops and delays, and the keys' validation."""

import math

import numpy as np
import pytest

from mtg_mujoco import simulate
from mtg_mujoco.core.basis import Grid, RBFBasis
from mtg_mujoco.core.comm import Network
from mtg_mujoco.scenario import ScenarioError

from .conftest import scenario

BASE = {"duration": 40.0, "dynamics.backend": "ideal"}


def same(a, b):
    return np.array_equal(a.positions, b.positions) and \
        np.array_equal(a.metrics["nrmse"], b.metrics["nrmse"])


@pytest.mark.parametrize("method", ["adaptive", "uniform", "gaps"])
def test_a_disk_wider_than_the_domain_is_exactly_the_pooled_model(method):
    pooled = simulate(scenario("moving", **BASE), method)
    for comm in ({"team.comm.kind": "all"},
                 {"team.comm.kind": "disk", "team.comm.radius": 28.3}):  # diagonal 28.28 m
        assert same(simulate(scenario("moving", **BASE, **comm), method), pooled), comm


@pytest.mark.parametrize("method", ["adaptive", "uniform", "gaps"])
def test_a_disk_of_radius_zero_is_exactly_the_per_robot_model(method):
    alone = simulate(scenario("moving", **BASE, **{"model.sharing": "per_robot"}), method)
    for comm in ({"team.comm.kind": "none"},
                 {"team.comm.kind": "disk", "team.comm.radius": 0.0}):
        assert same(simulate(scenario("moving", **BASE, **comm), method), alone), comm


def test_a_late_sample_counts_with_the_weight_of_its_age():
    rbf = RBFBasis(Grid(20.0, 20.0, 20), 4, 1.0)
    tau, dts = 3.0, 0.5
    net = Network(rbf, 2, alpha=1.0, tau_forget=tau, dts=dts, integrator="exact", kind="disk",
                  radius=1.0, period=1, delay=2, drop=0.0, seed=0, complete=False)
    xs = [np.array([[2.0, 2.0], [2.5, 2.0]]), np.array([[3.0, 2.0], [12.0, 2.0]]),
          np.array([[4.0, 2.0], [13.0, 2.0]]), np.array([[5.0, 2.0], [14.0, 2.0]])]
    for x in xs:
        net.measure(x, np.array([1.0, 2.0]))
    rho = math.exp(-dts / tau)
    # robot 0 holds its own 4 samples, and robot 1's first (sent at k = 0, heard at k = 2)
    want = sum(rho ** (3 - k) * dts * np.outer(f, f) for k, f in
               enumerate(rbf.features(np.array([x[0] for x in xs]))))
    f1 = rbf.features(xs[0][1:])[0]
    want = want + rho**3 * dts * np.outer(f1, f1)
    np.testing.assert_allclose(net.Gamma[0], want, rtol=1e-12)
    assert net.known[0].tolist() == [3, 0] and net.known[1].tolist() == [0, 3]


def test_drops_and_delays_are_seeded_and_deterministic():
    comm = {"team.comm.kind": "disk", "team.comm.radius": 8.0, "team.comm.drop": 0.4,
            "team.comm.delay": 1.0}
    a = simulate(scenario("moving", **BASE, **comm), "adaptive")
    b = simulate(scenario("moving", **BASE, **comm), "adaptive")
    c = simulate(scenario("moving", **BASE, **comm, seed=1), "adaptive")
    assert same(a, b) and a.tracking["comm_lost"] == b.tracking["comm_lost"]
    assert not np.array_equal(a.positions, c.positions)
    sent = a.tracking["comm_messages"] + a.tracking["comm_lost"]
    assert sent > 100 and a.tracking["comm_lost"] / sent == pytest.approx(0.4, abs=0.1)


@pytest.mark.parametrize("changes, key, expected", [
    ({"team.comm.kind": "disk", "team.comm.period": 0.7}, "team.comm.period", "a whole number"),
    ({"team.comm.kind": "disk", "team.comm.delay": 0.3}, "team.comm.delay", "0 or a whole"),
    ({"team.comm.kind": "none", "model.sharing": "per_robot"}, "model.sharing", "pooled"),
    ({"team.comm.kind": "disk", "team.comm.drop": 1.0}, "team.comm.drop", "a number in"),
    ({"team.comm.kind": "mesh"}, "team.comm.kind", "one of 'all', 'none', 'disk'"),
    ({"team.comm.kind": "disk", "team.comm.zeta": -0.1}, "team.comm.zeta", "a number in 1/s"),
    ({"team.comm.kind": "disk", "team.comm.zeta": "fast"}, "team.comm.zeta", "a number"),
    ({"team.comm.kind": "disk", "team.comm.zeta": 1e4}, "team.comm.zeta", "a number in 1/s"),
    ({"team.comm.zeta": 1.0}, "team.comm.zeta", "0 unless team.comm.kind is set"),
])
def test_bad_comm_keys_are_one_line(changes, key, expected):
    with pytest.raises(ScenarioError, match=f"{key}: expected {expected}"):
        scenario("moving", **changes)


class Spy:
    """Wraps a method and keeps what each robot believes the team has covered, at every tick."""

    seen: list = []

    def __init__(self, ctx, cfg):
        from mtg_mujoco.core.methods import Uniform

        self.inner, self.adaptive = Uniform(ctx, cfg), False
        self.density, self.measure = self.inner.density, self.inner.measure

    def command(self, x, mu, mu_k, smc, owner):
        Spy.seen.append((smc.t, smc.estimates.copy(), smc.C_k.copy(), smc.own.copy()))
        return self.inner.command(x, mu, mu_k, smc, owner)


@pytest.fixture
def spy(registered):
    from mtg_mujoco.registry import METHODS

    registered(METHODS, "spy", Spy)
    Spy.seen = []
    return Spy


@pytest.mark.parametrize("kind", ["all", "none"])
def test_exchanged_coverage_is_the_teams_after_each_exchange_or_ones_own_alone(spy, kind):
    s = scenario("moving", **{**BASE, "duration": 5.0, "methods": ["spy"],
                              "team.comm.kind": kind, "team.comm.coverage": "exchanged"})
    simulate(s, "spy")
    every = s.ticks_per_sample
    for j, (t, est, C, own) in enumerate(spy.seen):
        np.testing.assert_allclose(own.sum(axis=0), C, atol=1e-12)  # the own parts add up
        if kind == "none":
            np.testing.assert_array_equal(est, own)
        elif j % every == 0:  # just after an exchange every robot knows the team's
            np.testing.assert_allclose(est, np.broadcast_to(C, est.shape), atol=1e-12)
        else:  # between exchanges the others' parts are as of the last one
            assert np.all(np.abs(est - C).max(axis=(1, 2)) > 0) or t == 0


def test_exchanged_coverage_needs_a_comm_kind():
    with pytest.raises(ScenarioError, match="team.comm.coverage: expected shared unless"):
        scenario("moving", **{"team.comm.coverage": "exchanged"})


def quiet_pair(zeta, dts, delay=0):
    """Two robots that hear each other and whose models differ (the callers zero Gamma and
    lambda after each sample, so that the own law a_dot = 0 leaves consensus alone)."""
    rbf = RBFBasis(Grid(20.0, 20.0, 20), 2, 1.0)
    net = Network(rbf, 2, alpha=1.0, tau_forget=math.inf, dts=dts, integrator="exact",
                  kind="all", radius=0.0, period=1, delay=delay, drop=0.0, seed=0,
                  complete=False, zeta=zeta)
    net._a = np.array([[1.0, 0.0, 0.0, 2.0], [0.0, 0.0, 0.0, 0.0]])
    return net


def test_consensus_pulls_two_models_together_as_the_closed_form():
    """a_0' = -zeta (a_0 - a_1), a_1' = -zeta (a_1 - a_0): the difference decays as
    e^{-2 zeta t}, the mean stays; the held-neighbour split is first order in dt."""
    zeta, T, x = 0.8, 2.0, np.array([[2.0, 2.0], [3.0, 2.0]])
    errors = []
    for dts in (0.1, 0.05, 0.025):
        net = quiet_pair(zeta, dts)
        start = net._a.copy()
        for _ in range(round(T / dts)):
            net.measure(x, np.zeros(2))
            net.Gamma[:], net.lam[:] = 0.0, 0.0  # own law: a_dot = 0
            net.adapt(dts)
        np.testing.assert_allclose(net._a.mean(axis=0), start.mean(axis=0), atol=1e-12)
        want = (start[0] - start[1]) * math.exp(-2 * zeta * T)
        errors.append(np.abs(net._a[0] - net._a[1] - want).max())
    assert errors[0] < 0.05 and errors[1] / errors[0] == pytest.approx(0.5, abs=0.05)
    assert errors[2] / errors[1] == pytest.approx(0.5, abs=0.05)


def test_one_consensus_step_is_exact_with_the_neighbour_held():
    zeta, dts = 0.8, 0.5
    net = quiet_pair(zeta, dts)
    a0, a1 = net._a.copy()
    net.measure(np.array([[2.0, 2.0], [3.0, 2.0]]), np.zeros(2))
    net.Gamma[:], net.lam[:] = 0.0, 0.0
    net.adapt(dts)
    g = 1 - math.exp(-zeta * dts)
    np.testing.assert_allclose(net._a, [a0 + g * (a1 - a0), a1 + g * (a0 - a1)], rtol=1e-15)


def test_consensus_leaves_the_pooled_model_exact_and_draws_robots_together():
    pooled = simulate(scenario("moving", **BASE), "adaptive")
    agree = simulate(scenario("moving", **BASE, **{"team.comm.kind": "all",
                                                   "team.comm.zeta": 2.0}), "adaptive")
    assert same(agree, pooled)  # neighbours that agree leave the model bit for bit
    # Everyone in range, half the messages lost: the robots' models differ by what they missed.
    lossy = {"team.comm.kind": "disk", "team.comm.radius": 100.0, "team.comm.drop": 0.5}
    spread = []
    for zeta in (0.0, 5.0):
        r = simulate(scenario("moving", **BASE, **lossy, **{"team.comm.zeta": zeta}),
                     "adaptive")
        again = simulate(scenario("moving", **BASE, **lossy, **{"team.comm.zeta": zeta}),
                         "adaptive")
        assert same(r, again)
        a = r.a_hat  # (samples, N, m): every robot's model at every sample
        spread.append(np.abs(a - a.mean(axis=1, keepdims=True)).mean())
    assert spread[1] < 0.7 * spread[0]  # 0.50 measured (0.45-0.56 over three seeds)
