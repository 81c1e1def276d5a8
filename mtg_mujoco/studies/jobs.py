"""Runs independent jobs on the local cores or a Dask cluster, with progress and failure capture.

Each job is a picklable call `fn(*args)`; inside a worker, `report(fraction)` updates that job's
entry in a shared progress array, and what the submitting process registered (methods, fields,
backends of the user's) is registered there first. Workers are spawned fresh (no GL or BLAS
state crosses a fork) with one BLAS thread each, and llvmpipe's render threads split among them.
"""

from __future__ import annotations

import multiprocessing as mp
import os
import signal
import sys
import traceback
from collections.abc import Callable, Sequence
from concurrent.futures import FIRST_COMPLETED, ProcessPoolExecutor, wait
from contextlib import contextmanager
from dataclasses import dataclass
from typing import Any

from .. import registry

_STATE: Any = None  # this process's handle on the shared progress array
_INDEX = 0  # the job running in this process
_NOTIFY: Callable | None = None  # jobs run in this process: who is told of their progress


@dataclass
class Failure:
    """A job that raised: what and where, so the others can still be reported."""

    error: str
    trace: str

    def __str__(self) -> str:
        return self.error


def simulate_job(s, method: str, record_steps: bool = False):
    """One simulation as a job: its progress goes to this job's entry."""
    from ..sim import simulate

    return simulate(s, method, report, record_steps=record_steps)


def report(fraction: float) -> None:
    """Progress of the current job in [0, 1] (a no-op outside `run_jobs`)."""
    if _STATE is not None:
        _STATE[_INDEX] = fraction
        if _NOTIFY is not None:  # a job in this process: nobody else polls
            _NOTIFY(_STATE)


def _init(state, notify: Callable | None = None) -> None:
    global _STATE, _NOTIFY
    _STATE, _NOTIFY = state, notify


def _worker_init(state, parent: int | None = None) -> None:
    """In each worker: its progress entry, and death with its parent (Linux: the kernel sends
    SIGKILL when the parent dies, however it dies). A parent that died before the request was
    made shows as another parent (pid 1, or a subreaper): then the worker leaves at once."""
    _init(state)
    if sys.platform.startswith("linux"):
        import ctypes

        ctypes.CDLL(None).prctl(1, signal.SIGKILL)  # PR_SET_PDEATHSIG
        if os.getppid() != (parent or os.getppid()) or os.getppid() == 1:
            os._exit(1)


def _call(index: int, fn: Callable, args: tuple, capture: bool, extra: dict | None = None):
    """Job `index` here; `extra`: the registrations of the process that submitted it."""
    global _INDEX
    _INDEX = index
    if extra:
        registry.restore(extra)
    if not capture:
        return fn(*args)
    try:
        return fn(*args)
    except Exception as e:  # noqa: BLE001 - reported as this job's result
        return Failure(f"{type(e).__name__}: {e}", traceback.format_exc())


@contextmanager
def _thread_limits(workers: int):
    cores = os.cpu_count() or 1
    limits = {"OPENBLAS_NUM_THREADS": "1", "OMP_NUM_THREADS": "1", "MKL_NUM_THREADS": "1",
              "LP_NUM_THREADS": str(max(1, cores // workers))}
    saved = {k: os.environ.get(k) for k in limits}
    os.environ.update({k: v for k, v in limits.items() if saved[k] is None})
    try:
        yield
    finally:
        for k, v in saved.items():
            if v is None:
                os.environ.pop(k, None)


def default_workers(n_jobs: int) -> int:
    return max(1, min(n_jobs, os.cpu_count() or 1))


def run_jobs(fn: Callable, jobs: Sequence[tuple], workers: int | None = None,
             progress: Callable[[Sequence[float]], None] | None = None,
             capture: bool = False, on_result: Callable[[int, Any], None] | None = None,
             scheduler: Any = None) -> list:
    """[fn(*args) for args in jobs], over `workers` local processes (this one if workers <= 1),
    or on a Dask cluster: `scheduler` is its address (tcp://host:port) or a distributed.Client.

    With `capture`, a job that raises yields a `Failure` instead of stopping the others.
    `on_result(index, result)` runs here as each job finishes (in completion order), so callers
    can keep what is done if the rest is interrupted. `progress(fractions)` is called a few
    times a second with every job's progress (on Dask: 0 or 1 per job).
    """
    if scheduler is not None:
        return _run_dask(fn, jobs, scheduler, progress, capture, on_result)
    workers = default_workers(len(jobs)) if workers is None else workers
    out: list = [None] * len(jobs)
    if workers <= 1 or len(jobs) <= 1:
        state = [0.0] * len(jobs)
        _init(state, progress)
        try:
            for i, args in enumerate(jobs):
                out[i] = _call(i, fn, args, capture)
                state[i] = 1.0
                if on_result:
                    on_result(i, out[i])
                if progress:
                    progress(state)
        finally:
            _init(None)
        return out
    ctx = mp.get_context("spawn")
    state = ctx.Array("d", len(jobs), lock=False)
    pool = ProcessPoolExecutor(workers, mp_context=ctx, initializer=_worker_init,
                               initargs=(state, os.getpid()))
    try:
        with _thread_limits(workers):  # the workers start at the first submit, with these
            extra = registry.added()
            futures = {pool.submit(_call, i, fn, args, capture, extra): i
                       for i, args in enumerate(jobs)}
        pending = set(futures)
        while pending:
            done, pending = wait(pending, timeout=0.2, return_when=FIRST_COMPLETED)
            for f in done:
                i = futures[f]
                out[i] = f.result()
                state[i] = 1.0
                if on_result:
                    on_result(i, out[i])
            if progress:
                progress(state)
    except BaseException:  # interrupted, terminated or failed: stop the workers now
        for p in list(getattr(pool, "_processes", {}).values()):
            p.terminate()
        pool.shutdown(wait=False, cancel_futures=True)
        raise
    pool.shutdown()
    return out


def _run_dask(fn, jobs, scheduler, progress, capture, on_result) -> list:
    try:
        from distributed import Client, as_completed
    except ImportError:
        raise RuntimeError("--scheduler needs dask.distributed: pip install 'mtg_mujoco[dask]'") \
            from None
    client = scheduler if isinstance(scheduler, Client) else Client(scheduler)
    try:
        n = len(jobs)
        futures = client.map(_call, range(n), [fn] * n, list(jobs), [capture] * n,
                             [registry.added()] * n, pure=False)
        index = {f.key: i for i, f in enumerate(futures)}
        out: list = [None] * len(jobs)
        state = [0.0] * len(jobs)
        for f, result in as_completed(futures, with_results=True, raise_errors=not capture):
            i = index[f.key]
            out[i] = result
            state[i] = 1.0
            if on_result:
                on_result(i, result)
            if progress:
                progress(state)
        return out
    finally:
        if client is not scheduler:
            client.close()
