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


def complex_values(x, t):
    return np.ones(len(x)) * (1 + 1j)


def exits(x, t):
    import sys

    sys.exit(3)


def smooth(x, t):
    """A bump at the centre of the 20 m square."""
    return np.exp(-0.5 * ((x - 10.0) ** 2).sum(axis=1) / 9.0)


def glitch(x, t):
    """`smooth`, but it raises when the robots sample it after t = 1 s (validation looks at it
    on grids only): a setting that fails when it runs."""
    if len(x) < 50 and t > 1.0:
        raise RuntimeError("a sensor glitch at the robots")
    return smooth(x, t)


def spill(x, t):
    """`smooth`, with a spill at (5, 5) during t in [6, 9] s only."""
    out = smooth(x, t)
    if 6.0 <= t <= 9.0:
        out = out + 2.0 * np.exp(-0.5 * ((x - 5.0) ** 2).sum(axis=1))
    return out


def zero_late(x, t):
    return np.ones(len(x)) * (t < 7.0)


def huge(x, t):
    return np.full(len(x), 1e308)


def tiny(x, t):
    return np.full(len(x), 1e-320)
