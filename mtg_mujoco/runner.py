"""What the commands run, without their arguments or exit codes: every method of a scenario into
a run folder (simulate, record, video, files, figures, a Rerun recording), a sweep, a replay.
The command line (cli.py) parses, validates and reports; this module does the work.
"""

from __future__ import annotations

import sys
import time
from collections.abc import Callable, Sequence
from pathlib import Path

from .record import load, record_name, save
from .schema import Scenario
from .studies.jobs import report, run_jobs


def method_job(s: Scenario, method: str, out: Path, live: tuple[str, str] | None = None):
    """One method, start to finish: simulate, store its record, render its own video.
    `live`: (a Rerun viewer's address, the recording's id) to stream the run to as it goes."""
    from .problem import Problem
    from .sim import simulate

    video = s.video.enabled and s.video.layout == "separate"
    share = 0.3 if video else 1.0
    p = Problem(s)
    observers = []
    if live is not None:
        from .outputs.rerun import Live

        observers.append(Live(live[0], p, method, live[1]))
    try:
        result = simulate(p, method, lambda f: report(share * f), observers=observers)
    finally:
        for o in observers:
            o.close()
    save(out / record_name(method), result)
    if video:
        from .outputs.video import write_video

        write_video(p, [result], out / f"video_{method}.mp4",
                    progress=lambda f: report(share + (1 - share) * f))
    return result


def write_outputs(out: Path, p, results: list, fmt: str, wall: float) -> dict:
    """Everything of a run folder that is drawn from its results."""
    from .outputs import files
    from .outputs.figures import figures

    s = p.scenario
    files.write_scenario(out / "scenario.yaml", s)
    files.write_metrics(out / "metrics.csv", results)
    figures(out, p, results, fmt)
    summary = files.summary(s, results, wall, out)
    files.write_json(out / "summary.json", summary)
    return summary


Progress = Callable[[Sequence[float]], None]  # called with every job's fraction done


def run(s: Scenario, out: Path, jobs: int | None = None, progress: Progress | None = None,
        fmt: str = "png", rerun: str | None = None) -> dict:
    """Every method of `s` (in parallel over `jobs` processes), then files, figures, videos;
    `rerun`: a viewer's address to stream every method to live, or a .rrd file to write.

    Methods are independent and deterministic, so the numbers do not depend on `jobs`. A field
    file is copied into `out` first and run from there (record.keep).
    """
    from .problem import Problem
    from .record import keep

    wall = time.perf_counter()
    s = keep(s, out)  # the run folder holds the field file it runs on
    live = None
    if rerun is not None and "://" in rerun:
        import uuid

        live = (rerun, str(uuid.uuid4()))
    results = run_jobs(method_job, [(s, m, out, live) for m in s.methods], jobs, progress)
    if progress and hasattr(progress, "end"):
        progress.end()
    p = Problem(s)
    if s.video.enabled and s.video.layout == "side_by_side":
        from .outputs.video import write_video

        write_video(p, results, out / "video_side_by_side.mp4")
    if rerun is not None and live is None:
        write_rerun(Path(rerun), p, results)
    return write_outputs(out, p, results, fmt, time.perf_counter() - wall)


def write_rerun(path: Path, p, results: list) -> None:
    """The results as a Rerun recording at `path`, whole or not at all."""
    from .outputs.rerun import log_results
    from .record import atomic

    with atomic(path) as tmp:
        log_results(tmp, p, results)


def run_study(sw, out: Path, jobs: int | None, progress: Progress | None = None,
              fmt: str = "png") -> str:
    """A sweep (e.g. scenarios/tracking.yaml): every setting, its table and figures."""
    from .studies.sweep import run_sweep, table, write_outputs

    wall = time.perf_counter()
    rows, traces, failures = run_sweep(sw, jobs, progress, store=out / "runs")
    if progress and hasattr(progress, "end"):
        progress.end()
    write_outputs(out, sw, rows, traces, failures, time.perf_counter() - wall, fmt)
    bad = sum(r["status"] != "ok" for r in rows)
    if bad:
        print(f"{bad} of {len(rows)} settings failed ({len(failures)} runs; tracebacks in "
              "failures.log)", file=sys.stderr)
    if bad == len(rows):
        raise RuntimeError("every setting of the sweep failed; see failures.log")
    return table(sw, rows)


def video_job(record: Path, out: Path, heatmap: str | None) -> str:
    """One run record's video, as a job."""
    from .outputs.video import write_video
    from .problem import Problem

    r = load(record)
    path = out / f"video_{r.method}.mp4"
    write_video(Problem(r.scenario), [r], path, heatmap, progress=report)
    return path.name


def replay(folder: Path, results: dict, out: Path, *, figures: bool, layout: str | None,
           rerun: str | None, fmt: str, heatmap: str | None, jobs: int | None,
           progress: Progress | None = None, p=None) -> list[str]:
    """Figures, videos and a Rerun recording of a run folder again, from its records; returns
    what was written, a line each. `p`: the records' Problem, if built already."""
    from .problem import Problem

    rs = list(results.values())
    p = p or Problem(rs[0].scenario)
    said = []
    if figures:
        from .outputs.figures import figures as draw

        said.append("figures: " + ", ".join(draw(out, p, rs, fmt)))
    if layout == "side_by_side":
        from .outputs.video import write_video

        n = write_video(p, rs, out / "video_side_by_side.mp4", heatmap)
        said.append(f"video: video_side_by_side.mp4 ({n} frames)")
    elif layout == "separate":
        todo = [(folder / record_name(m), out, heatmap) for m in results]
        said.append("videos: " + ", ".join(run_jobs(video_job, todo, jobs, progress)))
    if rerun is not None:
        write_rerun(Path(rerun), p, rs)
        said.append(f"rerun recording: {rerun}")
    return said
