"""Jobs: worker processes get one BLAS thread, and never outlive the command that started them."""

import os
import signal
import subprocess
import sys
import time
from pathlib import Path

from mtg_mujoco.studies.jobs import run_jobs

from .conftest import ROOT


def env(_):
    return os.environ.get("OPENBLAS_NUM_THREADS"), os.environ.get("LP_NUM_THREADS")


def test_workers_start_with_the_thread_limits():
    assert run_jobs(env, [(1,), (2,)], 2) == [("1", str(max(1, (os.cpu_count() or 1) // 2)))] * 2


def children(pid: int) -> set[int]:
    out = set()
    for task in Path(f"/proc/{pid}/task").iterdir():
        out |= {int(c) for c in (task / "children").read_text().split()}
    return out


def alive(pid: int) -> bool:
    try:
        state = Path(f"/proc/{pid}/stat").read_text().rsplit(")", 1)[1].split()[0]
    except (FileNotFoundError, ProcessLookupError):
        return False
    return state != "Z"


def start_long_run(tmp_path) -> tuple[subprocess.Popen, set[int]]:
    """A two-worker run long enough to be interrupted; returns it and its workers' pids."""
    # Long enough never to finish first, and with SIGINT at its default (a test runner's
    # worker may ignore it, and an ignored signal is inherited).
    p = subprocess.Popen([sys.executable, "-m", "mtg_mujoco.run", "static", "--no-video",
                          "--set", "duration=30000", "--jobs", "2", "--out",
                          str(tmp_path / "out")], cwd=ROOT, stdout=subprocess.PIPE,
                         stderr=subprocess.PIPE, text=True,
                         preexec_fn=lambda: signal.signal(signal.SIGINT, signal.SIG_DFL))
    deadline = time.time() + 60
    while time.time() < deadline:
        workers = {c for c in children(p.pid) if "spawn" in Path(f"/proc/{c}/cmdline")
                   .read_text(errors="ignore")}
        if len(workers) >= 2:
            return p, workers
        time.sleep(0.2)
    p.kill()
    raise AssertionError("the workers did not start")


def gone(pids: set[int], seconds: float = 30.0) -> bool:
    """Have the processes ended within `seconds` (a loaded machine takes its time)?"""
    deadline = time.time() + seconds
    while time.time() < deadline:
        if not any(alive(q) for q in pids):
            return True
        time.sleep(0.1)
    return False


def test_sigkill_of_the_parent_takes_the_workers_with_it(tmp_path):
    p, workers = start_long_run(tmp_path)
    time.sleep(1.0)
    p.kill()
    p.wait()
    assert gone(workers), [q for q in workers if alive(q)]


def test_sigterm_is_recorded_and_stops_the_workers(tmp_path):
    p, workers = start_long_run(tmp_path)
    time.sleep(1.0)
    p.send_signal(signal.SIGTERM)
    code = p.wait(timeout=30)
    assert code == 143, p.stderr.read()
    assert gone(workers)
    assert "SIGTERM" in (tmp_path / "out.incomplete" / "INCOMPLETE").read_text()


def test_sigint_to_the_parent_alone_cancels_the_workers_at_once(tmp_path):
    p, workers = start_long_run(tmp_path)
    time.sleep(1.0)
    t = time.time()
    p.send_signal(signal.SIGINT)
    assert p.wait(timeout=30) == 130
    assert time.time() - t < 5 and gone(workers)
