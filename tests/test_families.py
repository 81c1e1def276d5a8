"""The field families: drawn from seeds alone, disjoint, every member a sound field over the run;
`experiments methods --family` ranks a family's members together."""

import numpy as np
import pytest

from mtg_mujoco.cli import experiments_main
from mtg_mujoco.core.basis import Grid
from mtg_mujoco.core.families import FAMILY_SIZE, KINDS, Shapes, member, shape
from mtg_mujoco.problem import Problem
from mtg_mujoco.scenario import ScenarioError
from mtg_mujoco.studies import benchmark as bm

from .conftest import scenario


def signature(f) -> bytes:
    return f.on_grid(Grid(20.0, 20.0, 32), 0.0).tobytes()


def test_each_family_has_its_own_members_drawn_from_seeds_alone():
    assert FAMILY_SIZE >= 50
    train = [member("train", i, 300.0, (20.0, 20.0)) for i in range(FAMILY_SIZE)]
    test = [member("test", i, 300.0, (20.0, 20.0)) for i in range(FAMILY_SIZE)]
    again = [member("test", i, 300.0, (20.0, 20.0)) for i in range(FAMILY_SIZE)]
    assert [signature(f) for f in test] == [signature(f) for f in again]  # deterministic
    sigs = {signature(f) for f in train}
    assert len(sigs) == FAMILY_SIZE and not sigs & {signature(f) for f in test}  # disjoint
    for fam in (train, test):  # both kinds, static and moving, every shape kind
        assert sum(isinstance(f, Shapes) for f in fam) == FAMILY_SIZE // 2
        assert 5 <= sum(f.moving for f in fam) <= FAMILY_SIZE - 5
        assert set(KINDS) <= {k for f in fam if isinstance(f, Shapes) for k in f.kinds}
    with pytest.raises(ValueError):
        member("train", FAMILY_SIZE, 300.0, (20.0, 20.0))


@pytest.mark.parametrize("family", ["train", "test"])
def test_every_member_is_a_sound_field_over_the_run(family):
    grid = Grid(20.0, 20.0, 50)
    for i in range(FAMILY_SIZE):
        s = scenario("random", **{"field.kind": "family", "field.family": family,
                                  "field.index": i})  # the scenario's checks over [0, T]
        f = Problem(s).truth
        for t in (0.0, 150.0, 300.0):
            phi = f.on_grid(grid, t)
            assert np.isfinite(phi).all() and phi.min() >= 0 and 0.05 < phi.max() < 10
        x = np.random.default_rng(i).uniform(0, 20, (40, 2))  # pointwise = on the grid
        X, Y = np.meshgrid(grid.xs[:5], grid.ys[:4], indexing="ij")
        pts = np.stack([X.ravel(), Y.ravel()], 1)
        np.testing.assert_allclose(f(pts, 100.0), f.on_grid(grid, 100.0, grid.xs[:5],
                                                             grid.ys[:4]).ravel(), rtol=1e-12)
        assert f(x, 0.0).shape == (40,)


def test_the_shapes_are_what_they_say():
    u = np.linspace(-6, 6, 121)
    v = np.zeros_like(u)
    ring = shape("ring", u, v, 0.5, 4.0)
    assert u[np.argmax(ring)] == pytest.approx(-4.0, abs=0.11) and ring[60] < 1e-10
    front = shape("front", u, v, 0.5, 0.0)
    assert front[0] < 1e-5 and front[-1] > 1 - 1e-5 and front[60] == pytest.approx(0.5)
    patch = shape("patch", u, v, 4.0, 2.0)  # sharp: within 0.5 m of its edge it is 1 or 0
    assert (patch[np.abs(u) < 1.5] > 0.99).all() and (patch[np.abs(u) > 2.5] < 0.01).all()
    plume = shape("plume", u, v, 1.0, 3.0)  # a tail downstream (+u) fading over 3 m; upstream
    assert plume[60 + 30] == pytest.approx(np.exp(-1.0))  # only the source's Gaussian
    assert plume[60 - 30] == pytest.approx(np.exp(-4.5))
    ridge = shape("ridge", np.zeros(5), np.array([0, 0.5, 1, 2, 3.0]), 0.5, 5.0)
    np.testing.assert_allclose(ridge, np.exp(-0.5 * (np.array([0, 0.5, 1, 2, 3.0]) / 0.5) ** 2))


def test_experiments_rank_a_familys_members_together(tmp_path, capsys):
    plan = bm.make_plan([], 3, ["ideal"], 1, 20.0, ("uniform",), "random", family="train")
    assert list(plan.base) == ["train00", "train01", "train02"]
    assert plan.base["train02"].field.kind == "family" and plan.base["train02"].field.index == 2
    assert {bm.group(n) for n in plan.base} == {"train"}
    out = tmp_path / "out"
    assert experiments_main(["methods", "--scenarios", "", "--family", "test", "--fields", "2",
                             "--seeds", "1", "--duration", "20", "--methods", "uniform,gaps",
                             "--backends", "ideal", "--out", str(out), "--report", "FAM",
                             "--jobs", "1"]) == 0
    text = (out / "FAM.md").read_text()
    assert "the `test` family's members 0..1" in text and "**test, ideal**" in text


@pytest.mark.parametrize("args,key", [(["--family", "dev"], "--family"),
                                      (["--family", "test", "--fields", "61"], "--fields")])
def test_bad_family_arguments_are_one_line(args, key, tmp_path, capsys):
    assert experiments_main(["methods", *args, "--out", str(tmp_path / "o")]) == 2
    err = capsys.readouterr().err.strip()
    assert len(err.splitlines()) == 1 and key in err
    with pytest.raises(ScenarioError, match="field.index"):
        scenario("random", **{"field.kind": "family", "field.index": FAMILY_SIZE})
