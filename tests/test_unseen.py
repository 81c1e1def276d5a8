"""The candidates for fields nobody tuned for: gaps' settings (the reduction of the variance
over A, residual-driven forgetting of certainty, perturbed directions), the model's balanced
cells with residual forgetting, and the report that judges them."""

import re

import numpy as np
import pytest

from mtg_mujoco import simulate
from mtg_mujoco.cli import experiments_main
from mtg_mujoco.core.ergodic import SMC
from mtg_mujoco.core.model import EnvModel, innovations
from mtg_mujoco.core.sensor import Sample
from mtg_mujoco.problem import Problem
from mtg_mujoco.scenario import ScenarioError
from mtg_mujoco.studies import benchmark as bm

from .conftest import scenario

SMALL = {"domain.grid": 12, "model.n_basis": 4, "methods": ["gaps", "uniform"]}


def grid_features(p: Problem) -> np.ndarray:
    X, Y = np.meshgrid(p.grid.xs, p.grid.ys, indexing="ij")
    return p.rbf.features(np.stack([X.ravel(), Y.ravel()], axis=1))  # (G * G, m)


def test_the_reduction_uncertainty_equals_its_definition_at_every_cell():
    p = Problem(scenario("static", **SMALL, **{"gaps.uncertainty": "reduction",
                                                "gaps.prior": 0.7}))
    g = p.method("gaps")
    rng = np.random.default_rng(0)
    for _ in range(3):
        g.measure(Sample.at(p.rbf, rng.uniform(0, 20, (4, 2)), np.zeros(4)))
    K = grid_features(p)
    S = K.T @ K / len(K)  # the mean of K K^T over A
    P = np.linalg.inv(g.info[0] / 0.7 + np.eye(p.rbf.m))
    gain = np.einsum("pa,ab,pb->p", K, P @ S @ P, K) / (1 + np.einsum("pa,ab,pb->p", K, P, K))
    before = np.einsum("pa,ab,pb->p", K, S, K) / (1 + (K * K).sum(1))
    np.testing.assert_allclose(g.uncertainty()[0].ravel(), gain / before, rtol=1e-10)
    fresh = p.method("gaps")  # nothing sampled: 1 everywhere
    np.testing.assert_allclose(fresh.uncertainty(), 1.0, rtol=1e-12)


def test_an_informed_trust_weighs_phi_hat_by_the_share_of_a_known():
    p = Problem(scenario("static", **SMALL, **{"gaps.trust": "informed", "gaps.beta": 2.0}))
    g = p.method("gaps")
    plain = Problem(scenario("static", **SMALL, **{"gaps.beta": 2.0})).method("gaps")
    phi_hat = np.random.default_rng(3).uniform(0, 1, (1, 12, 12))
    fresh = g.density(phi_hat)  # nothing known: the gaps alone, which are 1 everywhere
    np.testing.assert_allclose(fresh, 1 / p.grid.integrate(np.ones((12, 12))), rtol=1e-12)
    rng = np.random.default_rng(4)
    for _ in range(6):
        x = rng.uniform(0, 20, (4, 2))
        g.measure(Sample.at(p.rbf, x, np.zeros(4), np.zeros(4)))
        plain.measure(Sample.at(p.rbf, x, np.zeros(4), np.zeros(4)))
    u = g.uncertainty()
    known = 1 - u.mean()
    assert 0 < known < 1
    v = known * phi_hat + 2.0 * phi_hat.max() * u
    want = np.maximum(v, 0.01 * v.max())
    np.testing.assert_allclose(g.density(phi_hat), want / p.grid.integrate(want[0]), rtol=1e-12)
    assert not np.allclose(g.density(phi_hat), plain.density(phi_hat))


def test_a_uniform_start_hands_over_once_the_features_variance_left_is_until():
    p = Problem(scenario("static", **SMALL, **{"gaps.start": "uniform", "gaps.until": 0.8}))
    g = p.method("gaps")
    phi_hat = np.random.default_rng(5).uniform(0, 1, (1, 12, 12))
    uniform = p.method("uniform").density(phi_hat)
    rng = np.random.default_rng(6)
    left = []
    while not g.started:
        np.testing.assert_array_equal(g.density(phi_hat), uniform)
        g.measure(Sample.at(p.rbf, rng.uniform(0, 20, (4, 2)), np.zeros(4)))
        P = np.linalg.inv(g.info[0] / g.delta + np.eye(p.rbf.m))
        left.append(np.diag(P) @ g._mass)
    assert len(left) > 1 and left[-1] <= 0.8 < left[-2]
    assert g._mass.sum() == pytest.approx(1.0) and g._mass.min() > 0
    gaps = Problem(scenario("static", **SMALL)).method("gaps")
    gaps.info = g.info.copy()
    np.testing.assert_allclose(g.density(phi_hat), gaps.density(phi_hat), rtol=1e-12)


def test_residual_forgetting_fades_certainty_only_along_a_refuting_sample():
    s = scenario("static", **SMALL, **{"gaps.forget": "residual", "gaps.scale": 0.1})
    p = Problem(s)
    g = p.method("gaps")
    rng = np.random.default_rng(1)
    for _ in range(5):
        g.measure(Sample.at(p.rbf, rng.uniform(0, 20, (4, 2)), np.zeros(4)))
    before = g.info.copy()
    x = np.array([[5.0, 5.0]])
    k = p.rbf.features(x)[0]
    g2 = p.method("gaps")
    g2.info, g2.owner = before.copy(), np.zeros(1, int)
    one = np.ones(1)  # the largest sample yet: 1, the innovations' scale
    g2.measure(Sample.at(p.rbf, x, one, np.zeros(1)))  # agrees: only its information is added
    assert g2.peak == 1.0
    np.testing.assert_allclose(g2.info[0], before[0] + g.dts * np.outer(k, k), atol=1e-12)
    g2.info = before.copy()
    g2.measure(Sample.at(p.rbf, x, one, np.array([10.0])))  # refutes it (100 scales): all
    # of it along K(x) goes
    info = before[0]
    gone = info - np.outer(info @ k, info @ k) / (k @ info @ k)
    np.testing.assert_allclose(g2.info[0], gone + g.dts * np.outer(k, k), atol=1e-10)
    assert k @ (g2.info[0] - g.dts * np.outer(k, k)) @ k == pytest.approx(0.0, abs=1e-9)
    w = np.linalg.eigvalsh(g2.info[0])
    assert w.min() > -1e-9  # still an information matrix
    # a direction v with v . I k = 0 keeps all its information
    z, Ik = rng.normal(size=p.rbf.m), info @ k
    v = z - (z @ Ik) / (Ik @ Ik) * Ik
    assert v @ gone @ v == pytest.approx(v @ info @ v, rel=1e-8)


def test_perturbed_directions_keep_the_speed_and_follow_the_seed():
    s = scenario("static", **SMALL, **{"gaps.noise": 0.5, "duration": 20.0,
                                        "dynamics.backend": "ideal"})
    p = Problem(s)
    smc = SMC(p.basis, 4, 1.0)
    x = np.random.default_rng(2).uniform(1, 19, (4, 2))
    mu_k = p.basis.project(np.full((1, 12, 12), 1 / 400))
    smc.accumulate(x, 0.0, mu_k)
    smc.accumulate(x + 0.1, 0.1, mu_k)
    owner = np.zeros(4, int)
    plain = p.method("gaps", seed=3)
    plain.rng = None
    a, b = p.method("gaps", seed=3), p.method("gaps", seed=3)
    ua, ub = a.command(x, None, mu_k, smc, owner), b.command(x, None, mu_k, smc, owner)
    np.testing.assert_array_equal(ua, ub)  # same seed, same draws
    np.testing.assert_allclose(np.linalg.norm(ua, axis=1), 1.0)
    assert not np.allclose(ua, plain.command(x, None, mu_k, smc, owner))
    uc = p.method("gaps", seed=4).command(x, None, mu_k, smc, owner)
    assert not np.allclose(ua, uc)
    r1, r2 = simulate(s, "gaps"), simulate(s, "gaps")  # a run is still deterministic
    np.testing.assert_array_equal(r1.positions, r2.positions)


def model(cells=None, forget="time", scale=0.1, n=4):
    p = Problem(scenario("static", **SMALL))
    return p, EnvModel(p.rbf, n, alpha=1.0, tau_forget=np.inf, dts=0.5, cells=cells,
                       forget=forget, scale=scale)


def test_balanced_cells_weigh_every_sampled_cell_the_same():
    p, plain = model()
    _, cells = model(cells=2)
    x = np.array([[3.0, 3.0], [13.0, 4.0], [6.0, 15.0], [16.0, 16.0]])  # one per quadrant
    phi = np.array([0.1, 0.5, 0.2, 0.9])
    for _ in range(3):  # equal time in every cell: the plain model's Gamma and lambda
        plain.measure(x, phi)
        cells.measure(x, phi)
    np.testing.assert_allclose(cells.Gamma, plain.Gamma, rtol=1e-12)
    np.testing.assert_allclose(cells.lam, plain.lam, rtol=1e-12)
    _, skew = model(cells=2, n=1)
    _, even = model(cells=2, n=1)
    for k in range(4):  # the first cell ten times as long as the others: the same fit
        for _ in range(10 if k == 0 else 1):
            skew.measure(x[k:k + 1], phi[k:k + 1])
        even.measure(x[k:k + 1], phi[k:k + 1])
    a_skew = np.linalg.lstsq(skew.Gamma[0], skew.lam[0], rcond=None)[0]
    a_even = np.linalg.lstsq(even.Gamma[0], even.lam[0], rcond=None)[0]
    np.testing.assert_allclose(a_skew, a_even, rtol=1e-9, atol=1e-12)
    # each cell's mean K K^T, weighed by the mean sampling time (6.5 s / 4 against 0.5 s)
    np.testing.assert_allclose(skew.Gamma, even.Gamma * 3.25, rtol=1e-12)
    np.testing.assert_allclose(skew.lam, even.lam * 3.25, rtol=1e-12)


def test_balanced_cells_keep_forgetting_old_samples_against_new_ones():
    p = Problem(scenario("static", **SMALL))
    m = EnvModel(p.rbf, 1, alpha=1.0, tau_forget=5.0, dts=0.5, cells=2)
    old, new = np.array([[3.0, 3.0]]), np.array([[16.0, 16.0]])
    m.measure(old, np.ones(1))  # one cell sampled once, then only the other, ten times
    for _ in range(10):
        m.measure(new, np.ones(1))
    rho = np.exp(-0.5 / 5.0)
    K = p.rbf.features(np.r_[old, new])
    nbar = (0.5 + 5.0) / 2
    want = nbar * 0.5 * (rho**10 * np.outer(K[0], K[0]) / 0.5  # dts K K^T per sample
                         + sum(rho**j for j in range(10)) * np.outer(K[1], K[1]) / 5.0)
    np.testing.assert_allclose(m.Gamma[0], want, rtol=1e-12)


def test_residual_forgetting_drops_a_cells_past_where_a_sample_refutes_it():
    p, m = model(cells=2, forget="residual", scale=0.1, n=2)
    x = np.array([[3.0, 3.0], [16.0, 16.0]])
    for _ in range(4):
        m.measure(x, np.array([1.0, 1.0]))
        m.adapt(0.5)
    r = innovations(p.rbf, m.a_hat, m.owner, x, np.array([1.0, 1.0]))
    kept, n_kept = m.Gc.copy(), m.nc.copy()
    m.measure(x, np.array([1.0 - r[0], 5.0]))  # the first agrees, the second refutes
    c0, c3 = 0, 3
    K = p.rbf.features(x)
    np.testing.assert_allclose(m.Gc[0, c0], kept[0, c0] + 0.5 * np.outer(K[0], K[0]), rtol=1e-12)
    np.testing.assert_allclose(m.Gc[0, c3], 0.5 * np.outer(K[1], K[1]), atol=1e-12)
    assert m.nc[0, c3] == pytest.approx(0.5) and m.nc[0, c0] == pytest.approx(n_kept[0, 0] + 0.5)


@pytest.mark.parametrize("changes,key", [
    ({"model.forget": "residual"}, "model.forget"),
    ({"model.cells": 0}, "model.cells"),
    ({"model.cells": 30, "model.n_basis": 30}, "model.cells"),  # 8 C^2 n_b^4 bytes: 5.3 GiB
    ({"model.cells": 4, "team.comm.kind": "all"}, "model.cells"),
    ({"model.scale": 0.0}, "model.scale"),
    ({"gaps.uncertainty": "entropy"}, "gaps.uncertainty"),
    ({"gaps.forget": "never"}, "gaps.forget"),
    ({"gaps.noise": -1.0}, "gaps.noise"),
    ({"gaps.scale": 0.0}, "gaps.scale"),
    ({"gaps.start": "lawnmower"}, "gaps.start"),
    ({"gaps.until": 1.5}, "gaps.until"),
    ({"gaps.trust": "never"}, "gaps.trust"),
])
def test_bad_candidate_keys_are_refused_naming_the_key(changes, key):
    with pytest.raises(ScenarioError, match=key.replace(".", r"\.")):
        scenario("static", **changes)


def test_the_unseen_report_counts_paired_wins_and_the_share(tmp_path):
    vals = {}
    rng = np.random.default_rng(0)
    pairs = [(f"test{i:02d}", k) for i in range(10) for k in range(3)]
    for m, level, share in (("uniform", 1.0, 0.1), ("lawnmower", 1.05, 0.1),
                            ("gaps", 0.9, 0.25), ("gaps+x", 1.2, 0.5)):
        vals[("test", "ideal", m, "nrmse")] = {p: level + 0.01 * rng.random() for p in pairs}
        vals[("test", "ideal", m, "efficiency")] = {p: share for p in pairs}
    plan = bm.make_plan([], 10, ["ideal"], 3, 20.0, ("uniform", "lawnmower", "gaps"),
                        family="test", variants={"x": {"gaps.beta": 1.0}}, only={"x": ("gaps",)})
    assert {r.label for r in plan.runs()} == {"uniform", "lawnmower", "gaps", "gaps+x"}
    text = "\n".join(bm.unseen_md(plan, vals))
    assert bm.UNSEEN_HEADING in text
    row = "30 of 30 (100%) | 30 of 30 (100%) | 0.250 (2.50x) |"
    assert "| gaps | 0.9" in text and row in text
    assert "| gaps+x |" in text and "0 of 30 (0%)" in text
    assert ("On ideal: most often below uniform, gaps (100% of the runs); most often below the "
            "lawnmower, gaps (100% of the runs); the highest share where phi is high, gaps+x "
            "(5.00x uniform's).") in text
    assert not re.search(r"\bgoal\b|\bmet\b", text)
    page = "# T\n\n## Verdicts\n\n- a\n\n## Figures\n\n![f](f.png)\n"
    once = bm.splice(page, bm.UNSEEN_HEADING, ["", bm.UNSEEN_HEADING, "", "body"])
    assert once.index(bm.UNSEEN_HEADING) < once.index("## Figures")
    twice = bm.splice(once, bm.UNSEEN_HEADING, ["", bm.UNSEEN_HEADING, "", "new"])
    assert twice.count(bm.UNSEEN_HEADING) == 1 and "new" in twice and "body" not in twice


def test_variants_of_some_methods_and_the_fields_own_seeds(tmp_path):
    out = tmp_path / "out"
    docs = tmp_path / "docs"
    docs.mkdir()
    (docs / "METHODS.md").write_text("# Methods\n\n## Verdicts\n\n- x\n\n## Figures\n")
    assert experiments_main(["methods", "--scenarios", "static", "--family", "test", "--fields",
                             "2", "--seeds", "2", "--field-seeds", "1", "--duration", "20",
                             "--methods", "uniform,lawnmower,gaps", "--variant",
                             "res@gaps:gaps.forget=residual", "--backends", "ideal", "--out",
                             str(out), "--report", "UNSEEN", "--docs", str(docs),
                             "--jobs", "1"]) == 0
    runs = sorted(p.relative_to(out / "runs").as_posix() for p in (out / "runs").rglob("*.npz"))
    assert len(runs) == 2 * 4 + 2 * 4  # static: 2 seeds, each field: 1 seed; res of gaps only
    assert not any("uniform+res" in r for r in runs)
    methods = (docs / "METHODS.md").read_text()
    assert bm.UNSEEN_HEADING in methods and "UNSEEN.md" in methods and "| gaps+res |" in methods
    assert methods.index(bm.UNSEEN_HEADING) < methods.index("## Figures")


@pytest.mark.parametrize("variant", ["res@voronoi:gaps.beta=1", "res@:gaps.beta=1"])
def test_a_variant_of_a_method_not_run_is_refused(variant, tmp_path, capsys):
    assert experiments_main(["methods", "--methods", "uniform,gaps", "--variant", variant,
                             "--out", str(tmp_path / "o")]) == 2
    err = capsys.readouterr().err.strip()
    assert len(err.splitlines()) == 1 and "--variant res" in err
