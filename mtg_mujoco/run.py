"""Command line: run every method of a scenario and write one complete run folder.

    python -m mtg_mujoco.run SCENARIO.yaml [--out DIR] [--seed N] [--no-video] [--set key=value ...]
                                           [--jobs J]

Exit codes: 0 done; 1 the run failed (the folder is left as DIR.incomplete); 2 bad input;
3 off-screen rendering is unavailable (use --no-video).
"""

from __future__ import annotations

import argparse
import multiprocessing as mp
import os
import shutil
import sys
import time
import traceback
from concurrent.futures import ProcessPoolExecutor
from contextlib import contextmanager
from pathlib import Path

import yaml

from .scenario import Scenario, ScenarioError, load_scenario

EXIT_FAILED, EXIT_INPUT, EXIT_NO_RENDER = 1, 2, 3


class Progress:
    """Progress of the methods on stderr: one redrawn line on a terminal, else stage lines."""

    STAGES = ("simulate", "video", "done")

    def __init__(self, methods: tuple[str, ...], stream=sys.stderr):
        self.methods, self.stream = methods, stream
        self.tty = stream.isatty()
        self.start = time.perf_counter()
        self.seen: set[str] = set()

    def show(self, state) -> None:
        """state: flat [stage, fraction] per method (a shared array from the workers)."""
        parts = []
        elapsed = time.perf_counter() - self.start
        for i, m in enumerate(self.methods):
            stage, frac = int(state[2 * i]), state[2 * i + 1]
            parts.append(f"{m} {self.STAGES[stage]} {100 * frac:3.0f}%")
            if not self.tty and stage == 2 and m not in self.seen:
                self.seen.add(m)
                self.stream.write(f"{m}: done ({elapsed:.1f}s)\n")
        if self.tty:
            self.stream.write("\r" + " | ".join(parts) + f"  {elapsed:6.1f}s")
        self.stream.flush()

    def end(self) -> None:
        if self.tty:
            self.stream.write("\n")
        self.stream.flush()


_STATE = None  # per-process handle on the shared progress array


def _init_worker(state) -> None:
    global _STATE
    _STATE = state


def _method_job(s: Scenario, index: int, method: str, out: Path):
    """One method, start to finish: simulate, then render its video. Runs in a worker."""
    from .sim import simulate

    def report(stage: int):
        def f(frac: float) -> None:
            if _STATE is not None:
                _STATE[2 * index], _STATE[2 * index + 1] = stage, frac
        return f

    result = simulate(s, method, report(0))
    if s.video.enabled:
        from .render import write_video

        write_video(result, out / f"video_{method}.mp4", report(1))
    report(2)(1.0)
    return result


@contextmanager
def _worker_threads(jobs: int):
    """Share the cores between worker processes: one BLAS thread each, and llvmpipe's
    render threads split among them (oversubscribed spinning threads cost more than they give)."""
    cores = os.cpu_count() or 1
    limits = {"OPENBLAS_NUM_THREADS": "1", "OMP_NUM_THREADS": "1", "MKL_NUM_THREADS": "1",
              "LP_NUM_THREADS": str(max(1, cores // jobs))}
    saved = {k: os.environ.get(k) for k in limits}
    os.environ.update({k: v for k, v in limits.items() if saved[k] is None})
    try:
        yield
    finally:
        for k, v in saved.items():
            if v is None:
                os.environ.pop(k, None)


def run(s: Scenario, out: Path, jobs: int, progress: Progress | None = None) -> dict:
    """Every method of `s` (in parallel over `jobs` processes), then metrics, summary, figures.

    Methods are independent and deterministic, so the numbers do not depend on `jobs`.
    """
    from . import report

    wall = time.perf_counter()
    n = len(s.methods)
    if jobs <= 1:
        state = [0.0] * (2 * n)
        _init_worker(state)
        results = []
        for i, m in enumerate(s.methods):
            results.append(_method_job(s, i, m, out))
            if progress:
                progress.show(state)
    else:
        ctx = mp.get_context("spawn")  # fresh processes: no GL or BLAS state crosses a fork
        state = ctx.Array("d", 2 * n, lock=False)
        with _worker_threads(jobs), ProcessPoolExecutor(
                jobs, mp_context=ctx, initializer=_init_worker, initargs=(state,)) as pool:
            futures = [pool.submit(_method_job, s, i, m, out) for i, m in enumerate(s.methods)]
            while not all(f.done() for f in futures):
                if progress:
                    progress.show(state)
                time.sleep(0.2)
            results = [f.result() for f in futures]
    if progress:
        progress.show(state)
        progress.end()
    (out / "scenario.yaml").write_text(yaml.safe_dump(s.to_dict(), sort_keys=False))
    report.write_metrics(out / "metrics.csv", results)
    report.figures(out, s, results)
    return report.write_summary(out / "summary.json", s, results, time.perf_counter() - wall,
                                {"jobs": jobs})


def parse_args(argv: list[str] | None) -> argparse.Namespace:
    p = argparse.ArgumentParser(prog="mtg-run", description=__doc__.split("\n\n")[0])
    p.add_argument("scenario", help="scenario YAML file, e.g. scenarios/moving.yaml")
    p.add_argument("--out", type=Path, help="run folder to create (default runs/NAME-seedN-TIME)")
    p.add_argument("--seed", type=int, help="override the scenario's seed")
    p.add_argument("--no-video", action="store_true", help="skip the videos (no EGL needed)")
    p.add_argument("--set", dest="overrides", action="append", default=[], metavar="KEY=VALUE",
                   help="override a scenario key, e.g. --set field.gamma=0.3 (repeatable)")
    p.add_argument("--jobs", type=int, default=None,
                   help="processes for the methods (default: one per method, at most the cores)")
    return p.parse_args(argv)


def main(argv: list[str] | None = None) -> int:
    args = parse_args(argv)
    try:
        from .scenario import parse_overrides

        overrides = parse_overrides(args.overrides)
        if args.no_video:
            overrides.append(("video.enabled", False))
        s = load_scenario(args.scenario, overrides, seed=args.seed)
    except ScenarioError as e:
        print(f"error: {e}", file=sys.stderr)
        return EXIT_INPUT

    out = args.out or Path("runs") / f"{s.name}-seed{s.seed}-{time.strftime('%Y%m%d-%H%M%S')}"
    if out.exists():
        print(f"error: --out: expected a folder that does not exist yet, got '{out}'",
              file=sys.stderr)
        return EXIT_INPUT
    if s.video.enabled:
        from .render import EGL_HINT, probe

        why = probe()
        if why is not None:
            print(f"error: {EGL_HINT} [{why}]", file=sys.stderr)
            return EXIT_NO_RENDER

    # Write into DIR.incomplete and rename when everything is there.
    tmp = out.with_name(out.name + ".incomplete")
    if tmp.exists():
        shutil.rmtree(tmp)
    tmp.mkdir(parents=True)
    marker = tmp / "INCOMPLETE"
    marker.write_text("this run has not finished\n")
    jobs = args.jobs or min(len(s.methods), os.cpu_count() or 1)
    try:
        summary = run(s, tmp, jobs, Progress(s.methods))
    except BaseException as e:
        marker.write_text("this run failed:\n" + "".join(traceback.format_exception(e)))
        if isinstance(e, KeyboardInterrupt):
            print(f"\ninterrupted; partial output in {tmp}", file=sys.stderr)
            return 130
        print(f"\nerror: the run failed ({type(e).__name__}: {e}); partial output in {tmp}",
              file=sys.stderr)
        return EXIT_FAILED
    marker.unlink()
    tmp.rename(out)

    from .report import table

    print(table(summary))
    print(f"run folder: {out}")
    return 0


if __name__ == "__main__":
    sys.exit(main())
