"""The table of README's "What the default runs show": the packaged paper scenarios, both
methods, on the ideal integrators at seed 0 (exact: the same digits on any machine to
round-off) beside the MuJoCo robots as a band over ten seeds (mean ± standard deviation).

A MuJoCo run with contacts is chaotic: one unit in the last place of one start (or of the C
library's sin, cos, exp and pow, which MuJoCo calls and which glibc picks by CPU) moves its
NRMSE at T by tens of percent, so one seed's MuJoCo digits say nothing off this machine; the
band over seeds does.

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

from mtg_mujoco.scenario import load_scenario
from mtg_mujoco.studies.jobs import run_jobs, simulate_job

SCENARIOS = ("static", "moving", "moving_fast")
METHODS = ("adaptive", "uniform")
SEEDS = 10  # of each MuJoCo band
BEGIN, END = "<!-- defaults:begin -->", "<!-- defaults:end -->"
HEAD = ("scenario", "method", "ideal: NRMSE(T)", "NRMSE~", "efficiency", "MuJoCo: NRMSE(T)",
        "NRMSE~", "efficiency", "track RMS m/s", "contact")


def jobs(duration: float | None, seeds: int = SEEDS) -> list[tuple]:
    """(scenario, method) of every run: the ideal one at seed 0, MuJoCo's at seeds 0.."""
    out = []
    for name in SCENARIOS:
        for backend, n in (("ideal", 1), ("mujoco", seeds)):
            changes = [("dynamics.backend", backend), ("video.enabled", False)]
            if duration is not None:
                changes.append(("duration", duration))
            for seed in range(n):
                s = load_scenario(name, changes, seed=seed)
                out += [(s, m) for m in METHODS]
    return out


def machine() -> str:
    libc = " ".join(platform.libc_ver())
    cpu = next((line.split(":", 1)[1].strip() for line in
                Path("/proc/cpuinfo").read_text().splitlines() if line.startswith("model name")),
               platform.processor()) if Path("/proc/cpuinfo").exists() else platform.processor()
    flags = Path("/proc/cpuinfo").read_text() if Path("/proc/cpuinfo").exists() else ""
    fma = "FMA" if re.search(r"\bfma\b", flags) else "no FMA"
    return f"{cpu}, {fma}, {libc}"


def _values(r) -> dict[str, float]:
    f, w, tr = r.summary()["final"], r.summary()["window_mean"], r.tracking
    return {"nrmse_T": f["nrmse"], "nrmse_w": w["nrmse"], "efficiency": f["efficiency"],
            "track": tr["tracking_rms"], "contact": tr["contact"]}


def band(xs: list[float], spec: str) -> str:
    """mean ± std over seeds."""
    return f"{np.mean(xs):{spec}} ± {np.std(xs, ddof=1) if len(xs) > 1 else 0.0:{spec}}"


def table(runs: list[tuple], results: list) -> str:
    import mujoco

    got: dict[tuple, list[dict]] = {}
    for (s, m), r in zip(runs, results, strict=True):
        got.setdefault((s.name, s.dynamics.backend, m), []).append(_values(r))
    seeds = len(got[(SCENARIOS[0], "mujoco", METHODS[0])])
    lines = ["| " + " | ".join(HEAD) + " |", "|" + " --- |" * len(HEAD)]
    for name in SCENARIOS:
        for m in METHODS:
            ideal, bands = got[(name, "ideal", m)][0], got[(name, "mujoco", m)]
            each = {k: [v[k] for v in bands] for k in bands[0]}
            cells = (name, m, f"{ideal['nrmse_T']:#.3g}", f"{ideal['nrmse_w']:#.3g}",
                     f"{ideal['efficiency']:.2f}", band(each["nrmse_T"], ".3g"),
                     band(each["nrmse_w"], ".3f"), band(each["efficiency"], ".2f"),
                     band(each["track"], ".2f"), band(each["contact"], ".2f"))
            lines.append("| " + " | ".join(cells) + " |")
    made = (f"Made by `python scripts/defaults.py --write README.md` on "
            f"{datetime.date.today()} (MuJoCo {mujoco.__version__}, numpy {np.__version__}, "
            f"Python {platform.python_version()}; {machine()}): ideal at seed 0, MuJoCo mean ± "
            f"std over seeds 0-{seeds - 1}; ~ = window mean over [0.1 T, 0.9 T].")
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
    ap.add_argument("--seeds", type=int, default=SEEDS, help="MuJoCo seeds per band")
    ap.add_argument("--jobs", type=int, default=os.cpu_count())
    args = ap.parse_args(argv)
    runs = jobs(args.duration, args.seeds)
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
