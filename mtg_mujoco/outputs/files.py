"""Run files: metrics.csv, summary.json, scenario.yaml, and the printed text tables.

One CSV writer, one JSON writer and one text-table writer serve runs, sweeps and experiments.
"""

from __future__ import annotations

import csv
import json
import math
import platform
from collections.abc import Iterable, Sequence
from pathlib import Path
from typing import Any

import numpy as np
import yaml

from ..core import metrics
from ..record import atomic, portable
from ..result import Result
from ..schema import Scenario, plain
from ..version import __version__


def cell(v: Any) -> str:
    """A CSV cell: 6 significant digits, empty where undefined."""
    if isinstance(v, float | np.floating):
        return "" if math.isnan(v) else f"{v:.6g}"
    return "" if v is None else str(v)


def write_csv(path: Path, header: Sequence[str], rows: Iterable[Sequence[Any]]) -> None:
    with atomic(path) as tmp, open(tmp, "w", newline="") as f:
        w = csv.writer(f)
        w.writerow(header)
        w.writerows([cell(v) for v in row] for row in rows)


def write_json(path: Path, data: Any) -> None:
    text = json.dumps(plain(data), indent=2, allow_nan=False, default=_json_default) + "\n"
    with atomic(path) as tmp:
        tmp.write_text(text)


def _json_default(x):
    if isinstance(x, np.generic):
        return plain(x.item())
    raise TypeError(type(x))


def text_table(head: Sequence[str], rows: Sequence[Sequence[str]], title: str = "",
               foot: str = "") -> str:
    """Right-aligned columns under a header and a rule, with an optional title and footnote."""
    widths = [max(len(h), *(len(r[i]) for r in rows)) if rows else len(h)
              for i, h in enumerate(head)]
    line = "  ".join(h.rjust(w) for h, w in zip(head, widths))
    out = ([title] if title else []) + [line, "-" * len(line)]
    out += ["  ".join(c.rjust(w) for c, w in zip(r, widths)) for r in rows]
    return "\n".join(out + ([foot] if foot else []))


def versions() -> dict:
    from ..gl import mujoco

    return {"mtg_mujoco": __version__, "mujoco": mujoco().__version__, "numpy": np.__version__,
            "python": platform.python_version(), "platform": platform.platform()}


def write_metrics(path: Path, results: Sequence[Result]) -> None:
    """One row per method and sample instant; empty cells where a metric is undefined (t = 0)."""
    cols = list(metrics.COLUMNS)
    rows = ([r.method, f"{t:.3f}", *(r.metrics[c][k] for c in cols)]
            for r in results for k, t in enumerate(r.t_s))
    write_csv(path, ["method", "t", *cols], rows)


def write_scenario(path: Path, s: Scenario) -> None:
    """`s` as YAML; a field file in the same folder named relative to it."""
    with atomic(path) as tmp:
        tmp.write_text(yaml.safe_dump(portable(s, path.parent), sort_keys=False))


def summary(s: Scenario, results: Sequence[Result], wall_time: float,
            folder: Path | None = None) -> dict:
    """summary.json's content; `folder`: where it is written (a field file in it is named
    relative to it)."""
    methods = {r.method: r.summary() for r in results}
    first = methods[results[0].method]
    return {
        "scenario": s.name,
        "seed": s.seed,
        "target_floor": s.target.floor,
        "robot": s.dynamics.robot,
        "backend": s.dynamics.backend,
        "filter": s.filter_kind,
        # robot-robot contact: a MuJoCo backend's setting (None where there is none)
        "contact": getattr(s.dynamics.own, "contact", None),
        "methods": methods,
        "oracle": {"final": first["final"]["oracle"],
                         "window_mean": first["window_mean"]["oracle"]},
        "metrics": metrics.COLUMNS,
        "config": s.to_dict() if folder is None else portable(s, folder),
        "versions": versions(),
        "wall_time_s": wall_time,
    }


def run_table(summary: dict) -> str:
    """The one-screen summary of a run: final and window-mean values per method."""
    head = ("method", "nrmse(T)", "nrmse~", "nrmse_hi~", "erg_true~", "effic.(T)", "track rms",
            "contact", "min d", "run s")
    rows = []
    for name, m in summary["methods"].items():
        f, w, tr = m["final"], m["window_mean"], m["tracking"]
        rows.append((name, _g(f["nrmse"], ".4f"), _g(w["nrmse"], ".4f"),
                     _g(w["nrmse_hi"], ".4f"), _g(w["erg_true"], ".3g"),
                     _g(f["efficiency"], ".3f"), _g(tr["tracking_rms"], ".3f"),
                     _g(tr["contact"], ".3f") if summary.get("contact") is not False
                     else "off",
                     _g(tr.get("min_distance"), ".2f"),
                     _g(m["wall_time_s"], ".1f")))
    oracle = summary["oracle"]["final"]
    title = (f"scenario {summary['scenario']}  seed {summary['seed']}  target floor "
             f"{summary['target_floor']}  oracle nrmse {_g(oracle, '.4f')}")
    if "robot" in summary:  # what ran: the body, its backend, the filter between them
        title += (f"\n{summary['robot']} robots on {summary['backend']}, safety filter "
                  f"{summary['filter']}")
    lo, hi = metrics.WINDOW
    return text_table(head, rows, title, f"~ = mean over [{lo:g} T, {hi:g} T]; track rms = "
                      "RMS of |u - v| over the run; contact = fraction of time in robot-robot "
                      "contact (off: contacts switched off); min d = closest centres [m]; "
                      "run s = the method's compute time")


def _g(v: float | None, spec: str) -> str:
    """A number for a text table; '-' where undefined."""
    return "-" if v is None or (isinstance(v, float) and math.isnan(v)) else format(v, spec)
