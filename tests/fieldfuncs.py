"""Field functions for the `python` field kind's tests (imported by name, as a user's would be)."""

import numpy as np

calls: list[tuple[tuple, type]] = []


def ridge(x, t):
    """A ridge along x = 5 + t / 10, recording what it was called with."""
    calls.append((x.shape, type(t)))
    return np.exp(-0.5 * (x[:, 0] - 5.0 - t / 10.0) ** 2)


def negative(x, t):
    return -np.ones(len(x))


def wrong_shape(x, t):
    return np.ones((len(x), 2))
