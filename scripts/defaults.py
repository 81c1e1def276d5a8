"""The table of README's "What the default runs show": the packaged scenarios at seed 0, both
methods, on the ideal integrators and on the MuJoCo robots, and beside each MuJoCo row the same
run with one start coordinate moved by one unit in the last place (1 ulp).

That last column says how far a row's digits can be trusted off this machine: the MuJoCo runs
with contacts are chaotic, so a last-bit difference (the C library's sin, cos, exp and pow, which
MuJoCo calls, are picked by CPU and glibc version) grows to the size of that change.

    python scripts/defaults.py                    # prints the table (3-4 min on 2 cores)
    python scripts/defaults.py --write README.md  # and puts it between README's markers
"""

from __future__ import annotations

import argparse
import datetime
import os
import platform
import re
import sys
import time
from pathlib import Path

import numpy as np

from mtg_mujoco.problem import Problem
from mtg_mujoco.scenario import load_scenario, replace
from mtg_mujoco.studies.jobs import run_jobs, simulate_job

ROWS = (("static", "ideal"), ("static", "mujoco"), ("moving", "ideal"), ("moving", "mujoco"),
        ("moving_fast", "mujoco"))
METHODS = ("adaptive", "uniform")
BEGIN, END = "<!-- defaults:begin -->", "<!-- defaults:end -->"
HEAD = ("scenario", "dynamics", "method", "NRMSE(T)", "NRMSE window", "NRMSE_hi window",
        "efficiency", "track RMS m/s", "contact time", "1 ulp: NRMSE(T), contact")


def nudged(s):
    """`s` with robot 0's first start coordinate one ulp larger."""
    x = Problem(s).initial_positions()
    x[0, 0] = np.nextafter(x[0, 0], np.inf)
    return replace(s, "nudged", **{"team.initial_positions": x.tolist()})


def jobs(duration: float | None) -> list[tuple]:
    out = []
    for name, backend in ROWS:
        changes = [("dynamics.backend", backend), ("video.enabled", False)]
        if duration is not None:
            changes.append(("duration", duration))
        s = load_scenario(name, changes, seed=0)
        for m in METHODS:
            out.append((s, m))
            if backend == "mujoco":
                out.append((nudged(s), m))
    return out


def machine() -> str:
    libc = " ".join(platform.libc_ver())
    cpu = next((line.split(":", 1)[1].strip() for line in
                Path("/proc/cpuinfo").read_text().splitlines() if line.startswith("model name")),
               platform.processor()) if Path("/proc/cpuinfo").exists() else platform.processor()
    flags = Path("/proc/cpuinfo").read_text() if Path("/proc/cpuinfo").exists() else ""
    fma = "FMA" if re.search(r"\bfma\b", flags) else "no FMA"
    return f"{cpu}, {fma}, {libc}"


def table(runs: list[tuple], results: list) -> str:
    import mujoco

    got = {(s.name, s.dynamics.backend, m, s.team.initial_positions is not None): r
           for (s, m), r in zip(runs, results, strict=True)}
    lines = ["| " + " | ".join(HEAD) + " |", "|" + " --- |" * len(HEAD)]
    for name, backend in ROWS:
        for m in METHODS:
            r = got[(name, backend, m, False)]
            f, w, tr = r.summary()["final"], r.summary()["window_mean"], r.tracking
            ulp = "-"
            if backend == "mujoco":
                n = got[(name, backend, m, True)]
                ulp = f"{n.metrics['nrmse'][-1]:#.3g}, {n.tracking['contact']:.2g}"
            cells = (name, backend, m, f"{f['nrmse']:#.3g}", f"{w['nrmse']:#.3g}",
                     f"{w['nrmse_hi']:#.3g}", f"{f['efficiency']:.2f}",
                     f"{tr['tracking_rms']:.2g}", f"{tr['contact']:.2g}", ulp)
            lines.append("| " + " | ".join(cells) + " |")
    oracle = {n: got[(n, "ideal", "adaptive", False)].metrics["oracle"][-1]
              for n in ("static", "moving")}
    made = (f"Made by `python scripts/defaults.py --write README.md` on "
            f"{datetime.date.today()} (MuJoCo {mujoco.__version__}, numpy {np.__version__}, "
            f"Python {platform.python_version()}; {machine()}). Oracle NRMSE (best fit in the "
            f"RBF span): {oracle['static']:.2g} static, {oracle['moving']:.2g} moving.")
    return made + "\n\n" + "\n".join(lines)


def write(path: Path, text: str) -> None:
    doc = path.read_text()
    if doc.count(BEGIN) != 1 or doc.count(END) != 1:
        sys.exit(f"{path}: expected one {BEGIN} and one {END}")
    head, rest = doc.split(BEGIN)
    _, tail = rest.split(END)
    path.write_text(f"{head}{BEGIN}\n{text}\n{END}{tail}")


def main(argv: list[str] | None = None) -> int:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--write", type=Path, metavar="README.md",
                    help="replace the text between its defaults markers with the table")
    ap.add_argument("--duration", type=float, help="shorter runs (a check of this script)")
    ap.add_argument("--jobs", type=int, default=os.cpu_count())
    args = ap.parse_args(argv)
    runs = jobs(args.duration)
    wall = time.perf_counter()
    results = run_jobs(simulate_job, runs, args.jobs)
    text = table(runs, results)
    print(text)
    print(f"({len(runs)} runs in {time.perf_counter() - wall:.0f} s)", file=sys.stderr)
    if args.write is not None:
        write(args.write, text)
    return 0


if __name__ == "__main__":
    sys.exit(main())
