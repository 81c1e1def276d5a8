"""The arithmetic of a run, whoever drives it: BLAS on one thread, and floating-point errors
raised (`numerics()`); and BLAS on one thread for anything heavy built outside a run
(`one_thread()`: the Laplacian basis's eigensolve), which on two shared cores only fights its
own threads."""

from __future__ import annotations

from collections.abc import Iterator
from contextlib import contextmanager

import numpy as np
from threadpoolctl import ThreadpoolController

_BLAS: list | None = None  # this process's BLAS libraries (threadpoolctl's controllers)
# a run's floating-point errors (underflow to zero is the Gaussians' normal tails)
ERRORS = dict(over="raise", divide="raise", invalid="raise", under="ignore")
_depth = 0  # numerics() scopes open: an inner one changes nothing and costs nothing


@contextmanager
def one_thread() -> Iterator[None]:
    """BLAS on one thread inside (the count is set and restored directly: about 2 us where it
    is on more, 1 us where it is on one already)."""
    global _BLAS
    if _BLAS is None:  # inspecting the loaded libraries takes ms, once
        _BLAS = [c for c in ThreadpoolController().lib_controllers if c.user_api == "blas"]
    changed = [(c, n) for c in _BLAS if (n := c.num_threads) != 1]
    for c, _ in changed:
        c.set_num_threads(1)
    try:
        yield
    finally:
        for c, n in changed:
            c.set_num_threads(n)


@contextmanager
def numerics() -> Iterator[None]:
    """The arithmetic of a run, whoever drives it: BLAS on one thread (the loop's matrices are
    small, threads only contend, and a thread count changes round-off), and a floating-point
    overflow, division by zero or invalid operation an error (a run never ends with NaN);
    underflow to zero is the Gaussians' normal tails."""
    global _depth
    if _depth:
        yield
        return
    with one_thread():
        _depth += 1
        try:
            with np.errstate(**ERRORS):
                yield
        finally:
            _depth -= 1


def active() -> bool:
    """Is a numerics() scope open?"""
    return _depth > 0
