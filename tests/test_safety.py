"""The safety filter: the QP against the closed form, head-on robots on both backends, the
statistics every run reports, and its keys' validation."""

import numpy as np
import pytest

from mtg_mujoco import simulate
from mtg_mujoco.core.methods import Uniform
from mtg_mujoco.core.safety import CBF, MARGIN, FilterContext, pair_distances
from mtg_mujoco.problem import Problem
from mtg_mujoco.registry import METHODS
from mtg_mujoco.scenario import ScenarioError

from .conftest import scenario


def closed_form(x, u_nom, d, gamma):
    """Two robots, one pair barrier: u* = u_nom + max(0, b - a.u_nom) a / |a|^2."""
    dx = x[0] - x[1]
    a = np.concatenate([2 * dx, -2 * dx])
    b = -gamma * (dx @ dx - d * d) + MARGIN
    u = u_nom.ravel()
    return (u + max(0.0, b - a @ u) * a / (a @ a)).reshape(2, 2)


def cbf(N: int, d: float = 0.6, gamma: float = 5.0) -> CBF:
    """The filter of N robots at up to 1 m/s on a 20 m square, d apart."""
    return CBF(FilterContext(N, 1.0, 0.1, (20.0, 20.0), d, 0.25), CBF.Config(gamma=gamma))


@pytest.mark.parametrize("x, u_nom", [
    ([[9.0, 10.0], [10.0, 10.05]], [[1.0, 0.0], [-1.0, 0.0]]),   # head-on, slightly offset
    ([[5.0, 5.0], [5.5, 5.8]], [[0.3, 0.6], [-0.2, -0.1]]),       # converging, slow
    ([[5.0, 5.0], [8.0, 5.0]], [[-0.5, 0.5], [0.5, 0.0]]),        # diverging: nothing to do
])
def test_the_qp_equals_the_closed_form_two_robot_solution(x, u_nom):
    x, u_nom = np.array(x), np.array(u_nom)
    f = cbf(2)
    np.testing.assert_allclose(f.filter(x, u_nom), closed_form(x, u_nom, 0.6, 5.0), atol=1e-11)


def test_walls_and_the_speed_limit_hold():
    f = cbf(3)
    x = np.array([[0.05, 10.0], [19.95, 19.99], [10.0, 10.0]])
    u = f.filter(x, np.array([[-1.0, 0.0], [0.7, 0.7], [2.0, 0.0]]))
    assert u[0, 0] >= -5.0 * 0.05 - 1e-9 and u[1, 0] <= 5.0 * 0.05 + 1e-9
    assert u[1, 1] <= 5.0 * 0.01 + 1e-9
    assert np.linalg.norm(u, axis=1).max() <= 1.0 + 1e-12


def crowd(ticks=30, N=16, seed=0):
    """Positions and commands of a crowd of N robots 0.75 m apart that the filter keeps apart."""
    rng = np.random.default_rng(seed)
    x = 8.0 + 0.75 * np.stack(np.meshgrid(np.arange(4), np.arange(N // 4)), -1).reshape(-1, 2)
    f = cbf(N)
    for _ in range(ticks):
        u_nom = rng.normal(size=(N, 2))
        u_nom /= np.linalg.norm(u_nom, axis=1, keepdims=True)  # at u_max, as SMC commands
        yield x.copy(), u_nom
        x += 0.1 * f.filter(x, u_nom)


def test_a_warm_start_from_the_last_ticks_active_set_gives_the_cold_answer():
    warm = cbf(16)
    used = 0
    for x, u_nom in crowd():
        used += len(warm._active) > 0
        cold = cbf(16)  # nothing active before
        np.testing.assert_allclose(warm.filter(x, u_nom), cold.filter(x, u_nom), atol=1e-10)
    assert used > 20 and warm.stats.failures == 0


def test_a_warm_set_that_does_not_fit_still_gives_the_cold_answer(monkeypatch):
    x, u_nom = list(crowd(ticks=10))[-1]
    cold = cbf(16).filter(x, u_nom)
    every = np.arange(16 * 16 + 4 * 16 + 16 * 16)  # every constraint active: overdetermined
    f = cbf(16)
    f._active = every
    np.testing.assert_allclose(f.filter(x, u_nom), cold, atol=1e-10)
    # and a solver that refuses a working set is asked again from a cold start
    import daqp

    solve = daqp.solve
    monkeypatch.setattr(daqp, "solve", lambda H, f_, A, bu, bl, sense, **kw:
                        (None, None, -6, {}) if sense.any() else solve(H, f_, A, bu, bl, sense,
                                                                       **kw))
    f = cbf(16)
    f._active = every
    np.testing.assert_allclose(f.filter(x, u_nom), cold, atol=1e-10)
    assert f.stats.failures == 0 and f.stats.qps == 4  # two passes, each warm then cold


class HeadOn(Uniform):
    """Robot i drives at u_max toward where robot 1 - i started: a head-on collision course."""

    def __init__(self, ctx, cfg):
        super().__init__(ctx, cfg)
        self.u_max, self.goal = ctx.u_max, None

    def command(self, x, mu, mu_k, smc, owner):
        if self.goal is None:
            self.goal = x[::-1].copy()
        gap = self.goal - x
        n = np.linalg.norm(gap, axis=1, keepdims=True)
        return self.u_max * gap / np.maximum(n, 1e-9) * (n > 0.05)


@pytest.fixture
def head_on(registered):
    registered(METHODS, "head_on", HeadOn)


@pytest.mark.parametrize("backend", ["ideal", "mujoco"])
def test_robots_driven_head_on_keep_their_distance(head_on, backend):
    changes = {"duration": 20.0, "team.n_robots": 2, "methods": ["head_on"],
               "team.initial_positions": [[4.0, 10.0], [16.0, 10.02]],
               "dynamics.backend": backend}
    free = simulate(scenario("static", **changes), "head_on")
    safe = simulate(scenario("static", **changes, **{"safety.kind": "cbf"}), "head_on")
    d = Problem(safe.scenario).safe_distance
    if backend == "ideal":
        assert free.tracking["min_distance"] < 0.1  # they would pass through each other
        assert safe.tracking["min_distance"] >= d and safe.tracking["below_time"] == 0
    else:
        assert free.tracking["contact"] > 0
        assert safe.tracking["contact"] == 0 and safe.tracking["min_distance"] > 0.95 * d
    # and they still get past each other (CBFs slow a symmetric crossing down a great deal)
    assert safe.positions[-1, 0, 0] > safe.positions[-1, 1, 0] + d
    assert safe.tracking["filter_du"] > 0 and safe.tracking["qp_failures"] == 0


def test_every_run_reports_its_closest_approach():
    r = simulate(scenario("static", **{"duration": 10.0, "dynamics.backend": "ideal"}),
                 "adaptive")
    assert r.tracking["min_distance"] == pytest.approx(pair_distances(r.positions).min())
    assert "qp_time_mean" not in r.tracking  # no filter, no filter statistics


@pytest.mark.parametrize("key, value, expected", [
    ("safety.kind", "qp", "one of 'auto', 'none', 'cbf'"),
    ("safety.gamma", 20.0, "at most 1 / rates.control_dt"),
    ("safety.gamma", 0.0, "a number in"),
    ("safety.distance", -1.0, "a number of metres"),
])
def test_bad_safety_keys_are_one_line(key, value, expected):
    with pytest.raises(ScenarioError, match=f"{key}: expected {expected}"):
        scenario("static", **{"safety.kind": "cbf", key: value})


@pytest.mark.parametrize("backend", ["ideal", "mujoco"])
def test_a_team_of_64_starts_apart_and_the_filter_keeps_it_apart(backend):
    from mtg_mujoco.colors import robot_color
    from mtg_mujoco.problem import Problem

    s = scenario("moving", **{"duration": 10.0, "team.n_robots": 64, "safety.kind": "cbf",
                              "dynamics.backend": backend})
    x0 = Problem(s).initial_positions()
    assert pair_distances(x0[None])[0] >= 1.05 * Problem(s).safe_distance
    r = simulate(s, "adaptive")
    assert r.positions.shape == (101, 64, 2) and r.warnings == []
    assert r.tracking["contact"] == 0 and r.tracking["qp_failures"] == 0
    if backend == "ideal":
        assert r.tracking["min_distance"] >= Problem(s).safe_distance
    colors = {tuple(np.round(robot_color(i), 3)) for i in range(64)}
    assert len(colors) == 64


# -- the filter a body needs ------------------------------------------------------------------

@pytest.mark.parametrize("changes, kind", [
    ({"dynamics.robot": "unicycle"}, "cbf"),
    ({"dynamics.robot": "unicycle", "dynamics.unicycle.reads": "centre"}, "none"),
    ({"dynamics.robot": "unicycle", "safety.kind": "none"}, "none"),
    ({"dynamics.robot": "point"}, "none"),
    ({"dynamics.robot": "quadrotor"}, "cbf"),
    ({"dynamics.robot": "quadrotor", "safety.kind": "none"}, "none"),
    ({"dynamics.robot": "point", "safety.kind": "cbf"}, "cbf"),
])
def test_auto_runs_the_filter_the_body_needs(changes, kind):
    """safety.kind auto (the default): the barriers for a unicycle, which cannot slide past a
    teammate or along a wall, and a quadrotor, for which a touch is a crash; nothing for the
    point mass; an explicit kind as written."""
    s = scenario(**changes)
    assert s.filter_kind == kind and s.filtered == (kind != "none")
    ep_filter = Problem(s).filter()
    assert (ep_filter is None) == (kind == "none")
    if kind == "cbf":
        assert ep_filter.gamma == CBF.Config().gamma  # its defaults, as auto chose it


def test_auto_with_a_filters_key_is_refused_in_one_line():
    """A key of the cbf filter needs its kind named: auto has no keys of its own."""
    with pytest.raises(ScenarioError, match="safety.gamma: expected to be left out unless "
                       r"safety.kind is cbf \(auto runs a filter with its defaults: name the "
                       r"kind to set its keys\)"):
        scenario(**{"dynamics.robot": "unicycle", "safety.gamma": 2.0})


def test_on_a_walled_domain_the_disc_stays_inside_as_edges():
    """Where A's edges are walls (a walled domain) the rim barrier keeps the read point's disc
    in A, as the boxes keep it out of the obstacles; on the open rectangle only the centre."""
    boxes = np.array([[9.0, 11.0, 9.0, 11.0]])
    walled = CBF(FilterContext(1, 1.0, 0.1, (20.0, 20.0), 0.6, 0.35, boxes, rim=0.35))
    open_ = CBF(FilterContext(1, 1.0, 0.1, (20.0, 20.0), 0.6, 0.35))
    for f, edge in ((walled, 0.35), (open_, 0.0)):
        x = np.array([[2.0, 5.0]])
        for _ in range(200):  # 20 s driven into the edge x = 0, at 45 degrees
            x = x + 0.1 * f.filter(x, np.array([[-0.8, -0.6]]))
        assert edge - 1e-9 <= x[0, 0] < edge + 1e-3, x
        assert edge <= x[0, 1] < 8.0  # it slides along the edge, as the point mass does


@pytest.mark.parametrize("backend", ["ideal", "mujoco"])
def test_a_unicycle_passes_a_door_of_one_and_a_half_footprints(backend):
    """A wall across a 6 m square with a door 1.5 hull diameters wide (0.75 m); one unicycle
    commanded straight at a point beyond it from below the door: the barriers slide its disc
    along the wall and through, with no contact (without them it stays against the wall)."""
    door = 1.5 * 2 * 0.25
    lo, hi = 3.0 - door / 2, 3.0 + door / 2
    s = scenario(**{
        "domain.kind": "polygon", "domain.size": [6.0, 6.0],
        "domain.outline": [[0, 0], [6, 0], [6, 6], [0, 6]],
        "domain.holes": [[[2.8, 0], [3.2, 0], [3.2, lo], [2.8, lo]],
                         [[2.8, hi], [3.2, hi], [3.2, 6], [2.8, 6]]],
        "dynamics.robot": "unicycle", "dynamics.backend": backend, "team.n_robots": 1,
        "team.initial_positions": [[1.0, 0.5]], "duration": 12.0, "methods": ["uniform"],
        "field.bumps": [{"center": [4.5, 3.0], "sigma": 1.0, "amplitude": 1.0}]})
    from mtg_mujoco.episode import Episode

    def drive(s):
        ep = Episode(Problem(s), "uniform").reset()
        goal, through = np.array([5.0, 3.0]), None
        while not ep.done:
            d = goal - ep.x
            ep.step(d / np.linalg.norm(d, axis=1, keepdims=True))
            if through is None and ep.team.poses[0, 0] > 3.5:
                through = ep.t
        return through, ep.team.totals
    through, totals = drive(s)
    assert through is not None and through < 10.0, through
    assert totals.wall_contact_time == 0.0
    if backend == "mujoco":
        from mtg_mujoco.scenario import replace
        stuck, totals = drive(replace(s, **{"safety.kind": "none"}))
        assert stuck is None and totals.wall_contact_time > 5.0


def test_a_run_says_what_its_filter_did_not_keep_off():
    """The barriers hold for x_dot = u; a body that lags its commands overshoots them, and a
    run whose hulls touched each other behind the filter says so, with the closest pair against
    the filter's distance; one whose hulls did not touch says nothing."""
    from mtg_mujoco.sim import unheld

    said = unheld({"contacts_per_min": 2.5, "wall_contact": 0.0123, "min_distance": 0.61}, 0.8)
    assert said == ["safety filter: hulls touched 2.5 times a minute; the closest pair 0.61 m "
                    "apart against its 0.8 m (the body lags its commands and overshoots the "
                    "barriers)"]
    assert unheld({"contacts_per_min": 0.0, "wall_contact": 0.1, "min_distance": 0.7}, 0.8) == []
    r = simulate(scenario(**{"duration": 20.0, "safety.kind": "cbf"}), "adaptive")
    assert r.tracking["contacts_per_min"] == 0.0
    assert not [w for w in r.warnings if w.startswith("safety filter:")]


@pytest.mark.parametrize("choice, holonomic, says", [
    (None, True, "names 'none' or a registered filter (safety.kind auto asks it), not None"),
    ("auto", True, "not 'auto'"),
    ("bogus", True, "not 'bogus'"),
    ("cbf", False, "a body whose default_filter is none when the point it reads cannot move "
                   "sideways (it chose 'cbf')"),
])
def test_a_bodys_choice_of_filter_is_checked(registered, choice, holonomic, says):
    """A body of one's own that answers auto with something that is not a filter, or with a
    filter its read point cannot follow, is refused naming dynamics.robot, the body's key."""
    from mtg_mujoco.registry import BODIES

    from .omni import Omni

    class Chooser(Omni):
        @staticmethod
        def default_filter(cfg):
            return choice

        holonomic = property(lambda self: holonomic)

    registered(BODIES, "chooser", Chooser)
    with pytest.raises(ScenarioError, match="dynamics.robot") as e:
        Problem(scenario(**{"dynamics.robot": "chooser", "dynamics.backend": "ideal"}))
    assert says in str(e.value)


def test_starts_inside_each_other_are_refused_and_the_filters_distance_names_auto():
    with pytest.raises(ScenarioError, match=r"team.initial_positions: expected starts whose "
                       r"discs do not overlap, at least 2 dynamics.radius = 0.5 m apart \(robots "
                       r"0 and 1 are 0.1 m apart\)"):
        scenario(**{"safety.kind": "none", "team.n_robots": 2,
                    "team.initial_positions": [[5.0, 5.0], [5.1, 5.0]]})
    with pytest.raises(ScenarioError, match="safety.kind auto runs the filter for this body, "
                       "none turns it off"):
        scenario(**{"dynamics.robot": "quadrotor", "team.n_robots": 2,
                    "team.initial_positions": [[5.0, 5.0], [5.4, 5.0]]})
