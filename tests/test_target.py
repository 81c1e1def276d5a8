import numpy as np

from mtg_mujoco.core.basis import Grid
from mtg_mujoco.core.target import target_density


def test_target_integrates_to_one_and_respects_the_floor():
    grid = Grid(20.0, 20.0, 50)
    phi_hat = np.random.default_rng(0).normal(size=(50, 50))
    mu = target_density(phi_hat, grid, 0.05)
    assert abs(grid.integrate(mu) - 1) < 1e-12
    ratio = mu.min() / mu.max()
    assert abs(ratio - 0.05) < 1e-12  # negative model values are lifted to eps * max


def test_target_is_proportional_to_a_positive_model():
    grid = Grid(20.0, 20.0, 50)
    phi_hat = 1.0 + np.random.default_rng(1).uniform(size=(50, 50))
    mu = target_density(phi_hat, grid, 0.01)
    np.testing.assert_allclose(mu / phi_hat, (mu / phi_hat).mean(), rtol=1e-12)


def test_target_is_uniform_without_a_positive_model():
    grid = Grid(20.0, 10.0, 20)
    for phi_hat in (np.zeros((20, 20)), -np.ones((20, 20))):
        np.testing.assert_allclose(target_density(phi_hat, grid, 0.01), 1 / 200.0)


def test_stacked_models_are_normalised_separately():
    grid = Grid(20.0, 20.0, 10)
    stack = np.stack([np.ones((10, 10)), 5 * np.ones((10, 10))])
    mu = target_density(stack, grid, 0.01)
    np.testing.assert_allclose(mu.sum(axis=(1, 2)) * grid.dA, [1.0, 1.0])
