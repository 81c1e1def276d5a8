import math

import numpy as np
import pytest
from scipy.integrate import solve_ivp

from mtg_mujoco.core.basis import Grid, RBFBasis
from mtg_mujoco.core.model import EnvModel, backward_euler_step, exact_step


def random_problem(m=12, rank=8, seed=0):
    rng = np.random.default_rng(seed)
    Q = rng.normal(size=(m, rank))
    Gamma = Q @ Q.T  # PSD and rank deficient, like an under-excited Gamma
    return rng.normal(size=m), Gamma, rng.normal(size=m)


@pytest.mark.parametrize("alpha, dt", [(1.0, 0.5), (0.3, 2.0), (1.0, 1e-4)])
def test_exact_step_solves_the_adaptation_ode(alpha, dt):
    a0, Gamma, lam = random_problem()
    sol = solve_ivp(lambda t, a: -alpha * (Gamma @ a - lam), (0, dt), a0, method="DOP853",
                    rtol=1e-12, atol=1e-12)
    np.testing.assert_allclose(exact_step(a0, Gamma, lam, alpha, dt), sol.y[:, -1], atol=1e-8)


def test_exact_step_handles_stacks_and_zero_gamma():
    a0, Gamma, lam = random_problem()
    stack = exact_step(np.stack([a0, a0]), np.stack([Gamma, 0 * Gamma]), np.stack([lam, lam]),
                       1.0, 0.5)
    np.testing.assert_allclose(stack[0], exact_step(a0, Gamma, lam, 1.0, 0.5))
    np.testing.assert_allclose(stack[1], a0 + 0.5 * lam)  # Gamma = 0: a_dot = alpha lam


def test_backward_euler_converges_to_exact_and_is_stable_for_stiff_steps():
    a0, Gamma, lam = random_problem()
    exact = exact_step(a0, Gamma, lam, 1.0, 0.5)
    a = a0
    for _ in range(5000):
        a = backward_euler_step(a, Gamma, lam, 1.0, 0.5 / 5000)
    np.testing.assert_allclose(a, exact, atol=1e-3)
    big = 1e6 * Gamma  # forward Euler would blow up here
    out = backward_euler_step(a0, big, lam, 1.0, 0.5)
    assert np.all(np.isfinite(out)) and np.linalg.norm(out) < 10 * np.linalg.norm(a0) + 10


def model(**kw):
    rbf = RBFBasis(Grid(20.0, 20.0, 40), 5, 1.0)
    args = {"alpha": 1.0, "tau_forget": math.inf, "dts": 0.5} | kw
    return rbf, EnvModel(rbf, 3, **args)


def test_lambda_and_gamma_are_built_from_the_measured_samples():
    rbf, m = model()
    x = np.array([[1.0, 2.0], [10.0, 10.0], [18.0, 3.0]])
    phi = np.array([0.1, 0.7, -0.2])
    m.measure(x, phi)
    K = rbf.features(x)
    np.testing.assert_allclose(m.lam[0], 0.5 * (K.T @ phi))
    np.testing.assert_allclose(m.Gamma[0], 0.5 * (K.T @ K))


def test_forgetting_weights_older_samples_by_exp_of_their_age():
    tau = 20.0
    rbf, m = model(tau_forget=tau)
    x1, x2 = np.array([[1.0, 2.0]] * 3), np.array([[12.0, 5.0]] * 3)
    m.measure(x1, np.ones(3))
    m.measure(x2, 2 * np.ones(3))
    K1, K2 = rbf.features(x1), rbf.features(x2)
    rho = math.exp(-0.5 / tau)
    np.testing.assert_allclose(m.lam[0], 0.5 * (rho * K1.sum(0) + 2 * K2.sum(0)))


def test_per_robot_models_keep_their_own_samples():
    rbf, m = model(sharing="per_robot")
    x = np.array([[1.0, 2.0], [10.0, 10.0], [18.0, 3.0]])
    m.measure(x, np.array([1.0, 2.0, 3.0]))
    for i in range(3):
        K = rbf.features(x[i:i + 1])[0]
        np.testing.assert_allclose(m.Gamma[i], 0.5 * np.outer(K, K))
        np.testing.assert_allclose(m.lam[i], 0.5 * K * (i + 1))
    np.testing.assert_array_equal(m.owner, [0, 1, 2])


def test_parameter_error_decreases_and_the_model_converges_under_rich_sampling():
    """Theorem 1: V = |a_hat - a|^2 / 2 never grows, and phi_hat -> phi where sampled."""
    rbf, m = model()
    grid = rbf.grid
    X, Y = np.meshgrid(grid.xs[::2], grid.ys[::2], indexing="ij")
    pts = np.c_[X.ravel(), Y.ravel()]
    a_true = np.random.default_rng(4).normal(size=rbf.m)
    phi = rbf.features(pts) @ a_true  # Assumption 1: phi in the RBF span
    V = [0.5 * a_true @ a_true]
    for _ in range(200):
        m.measure(pts, phi)
        m.adapt(0.5)
        V.append(0.5 * np.sum((m.a_hat[0] - a_true) ** 2))
    assert np.all(np.diff(V) <= 1e-12)
    err = rbf.evaluate(m.a_hat[0]) - rbf.evaluate(a_true)
    assert np.linalg.norm(err) / np.linalg.norm(rbf.evaluate(a_true)) < 1e-3
