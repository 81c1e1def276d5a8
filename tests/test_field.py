import numpy as np
import pytest
from scipy.integrate import quad

from mtg_mujoco.core.basis import Grid
from mtg_mujoco.core.field import scurve
from mtg_mujoco.fields import Bump, BumpsConfig
from mtg_mujoco.fields import bumps as make_bumps
from mtg_mujoco.scenario import Field


@pytest.mark.parametrize("gamma", [0.2, 0.3, 1.0])
def test_scurve_is_symmetric_with_speed_gamma_at_mid_run(gamma):
    s = np.linspace(0, 1, 101)
    p = scurve(s, gamma)
    assert p[0] == 0 and p[-1] == 1
    np.testing.assert_allclose(p + p[::-1], 1.0, atol=1e-12)
    h = 1e-6
    slope = (scurve(0.5 + h, gamma) - scurve(0.5 - h, gamma)) / (2 * h)
    assert slope == pytest.approx(gamma, rel=1e-6)  # mid-run speed gamma L / T


def test_higher_gamma_moves_faster_at_mid_run():
    def mid_speed(g):
        return scurve(0.55, g) - scurve(0.45, g)

    assert mid_speed(0.2) < mid_speed(0.3)


def moving(profile="scurve", gamma=0.2):
    bumps = (Bump((15.0, 0.0), 2.0, 1.0, (15.0, 20.0)), Bump((8.0, 20.0), 2.2, 1.0, (8.0, 0.0)))
    return make_bumps(Field(own=BumpsConfig(bumps=bumps, profile=profile, gamma=gamma)), 300.0)


def test_moving_bumps_cross_in_opposite_directions():
    f = moving()
    np.testing.assert_allclose(f.centers(0.0), [[15, 0], [8, 20]])
    np.testing.assert_allclose(f.centers(150.0), [[15, 10], [8, 10]])
    np.testing.assert_allclose(f.centers(300.0), [[15, 20], [8, 0]])


def test_speed_reading_integrates_the_curve():
    f = moving("speed", 0.3)
    assert f.fraction(0.0) == 0.0
    assert f.fraction(300.0) == pytest.approx(1.0)
    half, _ = quad(lambda s: scurve(s, 0.3), 0.0, 0.5)
    assert f.fraction(150.0) == pytest.approx(2 * half, abs=1e-6)
    h = 1.0  # dp/ds = 2 v_g(s)
    dp = (f.fraction(90.0 + h) - f.fraction(90.0 - h)) / (2 * h / 300.0)
    assert dp == pytest.approx(2 * scurve(0.3, 0.3), rel=1e-3)


def test_phi_on_grid_matches_pointwise_values():
    f = moving()
    grid = Grid(20.0, 20.0, 30)
    X, Y = np.meshgrid(grid.xs, grid.ys, indexing="ij")
    pts = np.c_[X.ravel(), Y.ravel()]
    np.testing.assert_allclose(f.on_grid(grid, 100.0).ravel(), f(pts, 100.0), atol=1e-12)
    assert f(np.array([[15.0, 0.0]]), 0.0)[0] == pytest.approx(1.0, abs=1e-6)
