"""Command line: run every method of a scenario and write one complete run folder.

    python -m mtg_mujoco.run SCENARIO.yaml [--out DIR] [--seed N] [--no-video] [--set key=value ...]
                                           [--jobs J] [--setting NAME]

A sweep file (a `study` key, e.g. scenarios/tracking.yaml) runs all its settings instead and
writes a table and figures; `--setting NAME` runs one of them as a normal run.

Exit codes: 0 done; 1 the run failed (the folder is left as DIR.incomplete); 2 bad input;
3 off-screen rendering is unavailable (use --no-video).
"""

from __future__ import annotations

import argparse
import shutil
import sys
import time
import traceback
from collections.abc import Sequence
from pathlib import Path

import yaml

from .parallel import report, run_jobs
from .scenario import Scenario, ScenarioError, load_scenario, replace

EXIT_FAILED, EXIT_INPUT, EXIT_NO_RENDER = 1, 2, 3


class Progress:
    """Progress of parallel jobs on stderr: one redrawn line on a terminal, else a line per job."""

    def __init__(self, labels: Sequence[str], stream=sys.stderr):
        self.labels, self.stream = list(labels), stream
        self.tty = stream.isatty()
        self.start = time.perf_counter()
        self.done: set[int] = set()

    def __call__(self, fractions: Sequence[float]) -> None:
        elapsed = time.perf_counter() - self.start
        if self.tty:
            parts = [f"{lab} {100 * f:3.0f}%" for lab, f in zip(self.labels, fractions)]
            if len(parts) > 4:  # a sweep: one overall bar
                n = sum(f >= 1 for f in fractions)
                parts = [f"{n}/{len(parts)} done, {100 * sum(fractions) / len(parts):3.0f}%"]
            self.stream.write("\r" + " | ".join(parts) + f"  {elapsed:6.1f}s")
        elif len(fractions) > 4:  # a sweep: a line at every tenth of the runs
            n = sum(f >= 1 for f in fractions)
            step = 10 * n // len(fractions)
            if n and step not in self.done:
                self.done.add(step)
                self.stream.write(f"{n}/{len(fractions)} runs done ({elapsed:.1f}s)\n")
        else:
            for i, f in enumerate(fractions):
                if f >= 1 and i not in self.done:
                    self.done.add(i)
                    self.stream.write(f"{self.labels[i]}: done ({elapsed:.1f}s)\n")
        self.stream.flush()

    def end(self) -> None:
        if self.tty:
            self.stream.write("\n")
            self.stream.flush()


def method_job(s: Scenario, method: str, out: Path | None):
    """One method, start to finish: simulate, then render its video into `out`."""
    from .sim import simulate

    share = 0.3 if s.video.enabled and out is not None else 1.0
    result = simulate(s, method, lambda f: report(share * f))
    if share < 1:
        from .render import write_video

        write_video(result, out / f"video_{method}.mp4", lambda f: report(share + (1 - share) * f))
    return result


def run(s: Scenario, out: Path, jobs: int | None = None, progress: Progress | None = None) -> dict:
    """Every method of `s` (in parallel over `jobs` processes), then metrics, summary, figures.

    Methods are independent and deterministic, so the numbers do not depend on `jobs`.
    """
    from . import report as rep

    wall = time.perf_counter()
    results = run_jobs(method_job, [(s, m, out) for m in s.methods], jobs, progress)
    if progress:
        progress.end()
    (out / "scenario.yaml").write_text(yaml.safe_dump(s.to_dict(), sort_keys=False))
    rep.write_metrics(out / "metrics.csv", results)
    rep.figures(out, s, results)
    return rep.write_summary(out / "summary.json", s, results, time.perf_counter() - wall)


def run_study(sw, out: Path, jobs: int | None, progress: Progress | None = None) -> str:
    """A sweep (e.g. scenarios/tracking.yaml): every setting, its table and figures."""
    from .sweep import run_sweep, table, write_outputs

    wall = time.perf_counter()
    rows, traces = run_sweep(sw, jobs, progress)
    if progress:
        progress.end()
    write_outputs(out, sw, rows, traces, time.perf_counter() - wall)
    return table(sw, rows)


def parse_args(argv: list[str] | None) -> argparse.Namespace:
    p = argparse.ArgumentParser(prog="mtg-run", description=__doc__.split("\n\n")[0])
    p.add_argument("scenario", help="scenario or sweep YAML file, e.g. scenarios/moving.yaml")
    p.add_argument("--out", type=Path, help="run folder to create (default runs/NAME-seedN-TIME)")
    p.add_argument("--seed", type=int, help="override the scenario's seed")
    p.add_argument("--no-video", action="store_true", help="skip the videos (no EGL needed)")
    p.add_argument("--set", dest="overrides", action="append", default=[], metavar="KEY=VALUE",
                   help="override a scenario key, e.g. --set field.gamma=0.3 (repeatable)")
    p.add_argument("--jobs", type=int, default=None,
                   help="worker processes (default: one per method or run, at most the cores)")
    p.add_argument("--setting", help="with a sweep file: run this one setting as a normal run "
                   "(videos, figures), e.g. --setting tau=1")
    return p.parse_args(argv)


def _load(args) -> tuple[Scenario | None, object | None]:
    """(scenario, None) for a normal run, (None, sweep) for a study; raises ScenarioError."""
    from .scenario import parse_overrides
    from .sweep import is_sweep, load_sweep

    overrides = parse_overrides(args.overrides)
    if is_sweep(args.scenario):
        sw = load_sweep(args.scenario, overrides, seed=args.seed)
        if args.setting is None:
            return None, sw
        s = sw.setting(args.setting).scenario
        if args.no_video:
            s = replace(s, **{"video.enabled": False})
        return s, None
    if args.setting is not None:
        raise ScenarioError("--setting", args.setting, "a sweep file (with a `study` key)")
    if args.no_video:
        overrides.append(("video.enabled", False))
    return load_scenario(args.scenario, overrides, seed=args.seed), None


def main(argv: list[str] | None = None) -> int:
    args = parse_args(argv)
    try:
        s, sw = _load(args)
    except ScenarioError as e:
        print(f"error: {e}", file=sys.stderr)
        return EXIT_INPUT

    stamp = time.strftime("%Y%m%d-%H%M%S")
    default = f"{sw.name}-{stamp}" if sw else f"{s.name}-seed{s.seed}-{stamp}"
    out = args.out or Path("runs") / default
    if out.exists():
        print(f"error: --out: expected a folder that does not exist yet, got '{out}'",
              file=sys.stderr)
        return EXIT_INPUT
    if s is not None and s.video.enabled:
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
    try:
        if sw is not None:
            text = run_study(sw, tmp, args.jobs, Progress([]))
        else:
            from .report import table

            text = table(run(s, tmp, args.jobs, Progress(s.methods)))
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
    print(text)
    print(f"run folder: {out}")
    return 0


if __name__ == "__main__":
    sys.exit(main())
