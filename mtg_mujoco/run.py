"""Command line: run every method of a scenario and write one complete run folder.

    python -m mtg_mujoco.run SCENARIO.yaml [--out DIR] [--seed N] [--no-video] [--set key=value ...]

Exit codes: 0 done; 1 the run failed (the folder is left as DIR.incomplete); 2 bad input;
3 off-screen rendering is unavailable (use --no-video).
"""

from __future__ import annotations

import argparse
import shutil
import sys
import time
import traceback
from pathlib import Path

import yaml

from .scenario import Scenario, ScenarioError, load_scenario

EXIT_FAILED, EXIT_INPUT, EXIT_NO_RENDER = 1, 2, 3


class Progress:
    """A one-line progress bar on stderr; plain lines where stderr is not a terminal."""

    def __init__(self, stream=sys.stderr, width: int = 28):
        self.stream, self.width = stream, width
        self.tty = stream.isatty()
        self.label, self.start, self.last = "", 0.0, 0.0

    def begin(self, label: str) -> None:
        self.label, self.start, self.last = label, time.perf_counter(), 0.0

    def __call__(self, fraction: float) -> None:
        now = time.perf_counter()
        if self.tty and (now - self.last > 0.1 or fraction >= 1):
            self.last = now
            n = int(self.width * fraction)
            self.stream.write(f"\r{self.label:<22} |{'#' * n}{'.' * (self.width - n)}| "
                              f"{100 * fraction:5.1f}% {now - self.start:6.1f}s")
            self.stream.flush()

    def end(self) -> None:
        elapsed = time.perf_counter() - self.start
        if self.tty:
            self(1.0)
            self.stream.write("\n")
        else:
            self.stream.write(f"{self.label:<22} done in {elapsed:.1f}s\n")
        self.stream.flush()


def parse_args(argv: list[str] | None) -> argparse.Namespace:
    p = argparse.ArgumentParser(prog="mtg-run", description=__doc__.split("\n\n")[0])
    p.add_argument("scenario", help="scenario YAML file, e.g. scenarios/moving.yaml")
    p.add_argument("--out", type=Path, help="run folder to create (default runs/NAME-seedN-TIME)")
    p.add_argument("--seed", type=int, help="override the scenario's seed")
    p.add_argument("--no-video", action="store_true", help="skip the videos (no EGL needed)")
    p.add_argument("--set", dest="overrides", action="append", default=[], metavar="KEY=VALUE",
                   help="override a scenario key, e.g. --set field.gamma=0.3 (repeatable)")
    return p.parse_args(argv)


def run(s: Scenario, out: Path, progress: Progress) -> dict:
    """Simulate every method, then write metrics, summary, figures and videos into `out`."""
    from . import report
    from .sim import simulate

    wall = time.perf_counter()
    results = []
    for method in s.methods:
        progress.begin(f"{method}: simulate")
        results.append(simulate(s, method, progress))
        progress.end()
    (out / "scenario.yaml").write_text(yaml.safe_dump(s.to_dict(), sort_keys=False))
    report.write_metrics(out / "metrics.csv", results)
    progress.begin("figures")
    report.figures(out, s, results)
    progress.end()
    if s.video.enabled:
        from .render import write_video

        for r in results:
            progress.begin(f"{r.method}: video")
            write_video(r, out / f"video_{r.method}.mp4", progress)
            progress.end()
    return report.write_summary(out / "summary.json", s, results, time.perf_counter() - wall)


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
    progress = Progress()
    try:
        summary = run(s, tmp, progress)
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
