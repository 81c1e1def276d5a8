import numpy as np
import pytest

from mtg_mujoco.core.basis import CosineBasis, Grid, RBFBasis
from mtg_mujoco.core.target import uniform_density


@pytest.mark.parametrize("Lx, Ly", [(20.0, 20.0), (20.0, 10.0), (1.0, 1.0)])
def test_cosine_basis_is_orthonormal_on_the_cell_centred_grid(Lx, Ly):
    grid = Grid(Lx, Ly, 100)
    basis = CosineBasis(grid, 10)
    X, Y = np.meshgrid(grid.xs, grid.ys, indexing="ij")
    F = basis.values(np.c_[X.ravel(), Y.ravel()]).reshape(100, 100, 100)  # (cells, k)
    gram = np.einsum("ak,al->kl", F.reshape(-1, 100), F.reshape(-1, 100)) * grid.dA
    np.testing.assert_allclose(gram, np.eye(100), atol=1e-12)


def test_cosine_gradient_matches_finite_differences():
    basis = CosineBasis(Grid(20.0, 14.0, 50), 10)
    x = np.random.default_rng(0).uniform([0, 0], [20, 14], (7, 2))
    g = basis.gradients(x)
    eps = 1e-6
    for axis in range(2):
        dx = np.zeros(2)
        dx[axis] = eps
        fd = (basis.values(x + dx) - basis.values(x - dx)) / (2 * eps)
        np.testing.assert_allclose(g[..., axis], fd, atol=1e-8)


def test_feedback_equals_the_explicit_sum_over_k():
    basis = CosineBasis(Grid(20.0, 20.0, 50), 6)
    rng = np.random.default_rng(1)
    x = rng.uniform(0, 20, (4, 2))
    W = rng.normal(size=(4, 6, 6))
    explicit = np.einsum("ikl,iklc->ic", W, basis.gradients(x))
    np.testing.assert_allclose(basis.feedback(x, W), explicit, atol=1e-12)


def test_lambda_k_is_the_sobolev_weight():
    basis = CosineBasis(Grid(20.0, 20.0, 10), 10)
    assert basis.Lambda_k[0, 0] == 1.0
    assert basis.Lambda_k[1, 0] == pytest.approx(2**-1.5)
    assert basis.Lambda_k[2, 3] == pytest.approx(14**-1.5)
    np.testing.assert_array_equal(basis.Lambda_k, basis.Lambda_k.T)


def test_normalizer_h_k_is_analytic():
    basis = CosineBasis(Grid(20.0, 10.0, 10), 3)
    assert basis.h_k[0, 0] == pytest.approx(np.sqrt(200.0))
    assert basis.h_k[1, 0] == pytest.approx(np.sqrt(10.0 * 10.0))
    assert basis.h_k[2, 2] == pytest.approx(np.sqrt(10.0 * 5.0))


@pytest.mark.parametrize("L", [1.0, 20.0])
def test_uniform_target_coefficients_are_the_first_unit_vector(L):
    grid = Grid(L, L, 100)
    mu_k = CosineBasis(grid, 10).project(uniform_density(grid))
    expected = np.zeros((10, 10))
    expected[0, 0] = 1.0 / L  # 1 / sqrt(Lx Ly): (1, 0, 0, ...) on the unit square
    np.testing.assert_allclose(mu_k, expected, atol=1e-14)


def test_rbf_features_peak_at_their_centres_and_match_evaluate():
    grid = Grid(20.0, 20.0, 40)
    rbf = RBFBasis(grid, 10, 1.0)
    assert rbf.sx == pytest.approx(20 / 9)
    K = rbf.features(np.array([[rbf.cx[3], rbf.cy[7]]]))[0]
    assert K[3 * 10 + 7] == pytest.approx(1.0)
    assert K.max() == pytest.approx(1.0)
    a = np.random.default_rng(2).normal(size=rbf.m)
    X, Y = np.meshgrid(grid.xs, grid.ys, indexing="ij")
    direct = rbf.features(np.c_[X.ravel(), Y.ravel()]) @ a
    np.testing.assert_allclose(rbf.evaluate(a).ravel(), direct, atol=1e-12)


def test_best_fit_recovers_a_function_in_the_rbf_span():
    rbf = RBFBasis(Grid(20.0, 20.0, 100), 10, 1.0)
    a = np.random.default_rng(3).normal(size=rbf.m)
    np.testing.assert_allclose(rbf.best_fit(rbf.evaluate(a)), a, atol=1e-6)


def test_shared_weights_give_the_same_feedback_as_per_robot_copies():
    basis = CosineBasis(Grid(20.0, 16.0, 50), 7)
    rng = np.random.default_rng(5)
    x = rng.uniform(0, 16, (5, 2))
    W = rng.normal(size=(7, 7))
    np.testing.assert_allclose(basis.feedback(x, W), basis.feedback(x, np.repeat(W[None], 5, 0)))
    np.testing.assert_allclose(basis.values_sum(x), basis.values(x).sum(0))
