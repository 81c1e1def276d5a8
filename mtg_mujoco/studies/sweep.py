"""Sweeps: one base scenario, many settings, run in parallel, one row per setting.

A sweep file (YAML) names a base scenario and axes of overrides:

    study: tracking                  # marks the file as a sweep; the study's name
    base: static.yaml                # relative to the sweep file, or a packaged scenario's name
    set: {methods: [adaptive]}       # dotted overrides applied to every setting
    seeds: [0, 1, 2]                 # each setting runs once per seed; rows hold the means
    mode: one_at_a_time              # each axis varied alone around the base | grid: all combos
    compare_ideal: true              # run each setting's high-level twin on the ideal backend
    axes:
      - {name: tau, key: dynamics.tau, values: [0.01, 0.05, 1.0]}
    trace: {robot: 0, window: [100, 110], settings: [tau=0.01, tau=1.0]}

Settings are named `axis=value` (grid: joined by commas); the base itself is `base`. A setting
that fails is reported in its row (and its traceback in failures.log); the others are kept.
"""

from __future__ import annotations

import hashlib
import itertools
import json
import math
import re
from dataclasses import dataclass
from pathlib import Path
from typing import Any, Literal

import numpy as np

from .. import loading
from .. import scenario as sc
from ..config import REQUIRED, option
from ..core.metrics import WINDOW
from ..result import Result
from ..scenario import Scenario, ScenarioError
from .jobs import Failure, run_jobs, simulate_job
from .store import Store, settled

TEXT = (lambda v: bool(v), "a non-empty string")
SOME = (lambda v: len(v) > 0, "a non-empty list")
DISTINCT = (lambda v: len(v) > 0 and len({repr(x) for x in v}) == len(v),
            "a non-empty list of distinct values")
AXES = (lambda v: len(v) > 0 and len({a.name for a in v}) == len(v)
        and len({a.key for a in v if a.key}) == len([a for a in v if a.key]),
        "a non-empty list of axes with distinct names and keys")
SEEDS = (lambda v: len(v) > 0 and len(set(v)) == len(v) and all(x >= 0 for x in v),
         "a non-empty list of distinct integers >= 0")
WINDOW_T = (lambda v: 0 <= v[0] < v[1], "[t0, t1] with 0 <= t0 < t1")


@dataclass(frozen=True)
class Axis:
    name: str = option(REQUIRED, TEXT, "the axis' name, used in setting names")
    values: tuple[Any, ...] = option(REQUIRED, DISTINCT, "the values it takes")
    key: str | None = option(None, (lambda v: v is None or TEXT[0](v), "a dotted key or "
                             "null"), "the dotted scenario key it varies; null: each value is "
                             "a mapping of dotted keys with its `label` (a body and its keys)")

    def pairs(self, value: Any) -> tuple[str, tuple[tuple[str, Any], ...]]:
        """A value's label and the (dotted key, value) pairs it sets."""
        if self.key is not None:
            return _label(value), ((self.key, value),)
        return str(value["label"]), tuple((k, v) for k, v in value.items() if k != "label")


LABEL = re.compile(r"[A-Za-z0-9_.+-]+")


def _check_presets(ax: Axis, src: str) -> None:
    """An axis without a key: every value a mapping with a plain `label` and a dotted key."""
    for i, v in enumerate(ax.values):
        if not (isinstance(v, dict) and isinstance(v.get("label"), str)
                and LABEL.fullmatch(v["label"]) and len(v) > 1):
            raise ScenarioError(src, f"axes.{ax.name}.values[{i}]", "a mapping with a `label` "
                                "(letters, digits, _.+-) and at least one dotted key (the "
                                "axis has no `key`)", v)


@dataclass(frozen=True)
class Trace:
    robot: int = option(REQUIRED, (lambda v: v >= 0, "a robot index >= 0"), "which robot")
    window: tuple[float, float] = option(REQUIRED, WINDOW_T, "[t0, t1] in s")
    settings: tuple[str, ...] = option(REQUIRED, SOME, "names of the settings to trace")


@dataclass(frozen=True)
class SweepFile:
    """The schema of a sweep file, validated like a scenario."""

    study: str = option(REQUIRED, TEXT, "the study's name")
    base: str = option(REQUIRED, TEXT, "the base scenario file")
    axes: tuple[Axis, ...] = option(REQUIRED, AXES, "the axes")
    set: dict[str, Any] | None = option(None, None, "overrides applied to every setting")
    seeds: tuple[int, ...] = option((0,), SEEDS, "seeds")
    mode: Literal["one_at_a_time", "grid"] = option("one_at_a_time")
    compare_ideal: bool = option(True, None, "ratios to the ideal twin")
    trace: Trace | None = option(None, None, "velocity trace of one robot")


@dataclass(frozen=True)
class Setting:
    name: str
    overrides: tuple[tuple[str, Any], ...]
    scenario: Scenario


@dataclass(frozen=True)
class Sweep:
    name: str
    source: str
    base_file: str
    common: tuple[tuple[str, Any], ...]  # the `set` overrides
    base: Scenario
    seeds: tuple[int, ...]
    axes: tuple[Axis, ...]
    settings: tuple[Setting, ...]
    compare_ideal: bool
    trace: Trace | None

    def setting(self, name: str) -> Setting:
        for st in self.settings:
            if st.name == name:
                return st
        raise ScenarioError("--setting", name, "one of " + ", ".join(s.name for s in self.settings))


def is_sweep(path: str | Path) -> bool:
    """True for a YAML file whose top level has a `study` key."""
    try:
        data = loading.parse_yaml(loading.read_text(loading.resolve_path(path)), str(path))
    except ScenarioError:
        return False  # not readable as YAML: loading it as a scenario says why
    return isinstance(data, dict) and "study" in data


def _label(value: Any) -> str:
    if value is None:
        return "none"
    if isinstance(value, bool):
        return str(value).lower()
    return f"{value:g}" if isinstance(value, float) else str(value)


def load_sweep(path: str | Path, overrides: list[tuple[str, Any]] | None = None,
               seed: int | None = None) -> Sweep:
    """Read and validate a sweep file; every setting's scenario is built (and checked) here."""
    path = loading.resolve_path(path)
    src = str(path)
    f: SweepFile = loading.build_section(SweepFile, loading.read_yaml(path), "", src)
    base_path = (path.parent / f.base)
    if not base_path.is_file():
        base_path = loading.resolve_path(f.base)
    if not base_path.is_file():
        raise ScenarioError(src, "base", "an existing scenario file", f.base)
    seeds = (seed,) if seed is not None else f.seeds  # --seed runs the study for one seed
    common = f.set or {}

    def here(pairs) -> list[tuple[str, Any]]:
        """A relative file the sweep file names (a setting's domain.file) is beside it, or else
        beside the base scenario; never the working directory's (the same sweep file runs
        the same from anywhere). A file in neither place is refused naming the first."""
        out = []
        for k, v in pairs:
            if k in loading.FILE_KEYS and isinstance(v, str) and not Path(v).is_absolute():
                near = [d / v for d in (path.parent, base_path.parent) if (d / v).is_file()]
                v = str(near[0] if near else path.parent / v)
            out.append((k, v))
        return out

    def build(extra: list[tuple[str, Any]], where: str) -> Scenario:
        try:
            pairs = [("name", f.study), *here(common.items()), *(overrides or []),
                     *here(extra)]
            return sc.load_scenario(base_path, pairs, seeds[0])
        except ScenarioError as e:
            raise ScenarioError(src, f"{where}: {e.key}", e.expected) from None

    base = build([], "set")
    if f.mode == "one_at_a_time":
        combos = [((ax, v),) for ax in f.axes for v in ax.values]
    else:
        combos = list(itertools.product(*[[(ax, v) for v in ax.values] for ax in f.axes]))
    settings = [Setting("base", (), base)]
    for ax in f.axes:
        if ax.key is None:
            _check_presets(ax, src)
    for combo in combos:
        label = ",".join(f"{ax.name}={ax.pairs(v)[0]}" for ax, v in combo)
        pairs = tuple(kv for ax, v in combo for kv in ax.pairs(v)[1])
        where = "axes." + ",".join(ax.name for ax, _ in combo)
        settings.append(Setting(label, pairs, build(list(pairs), where)))
    return Sweep(f.study, src, f.base, tuple(common.items()), base, tuple(seeds), f.axes,
                 tuple(settings), f.compare_ideal, _trace(f.trace, settings, base, src))


def _trace(t: Trace | None, settings: list[Setting], base: Scenario, src: str) -> Trace | None:
    """The trace, checked against the settings and moved inside a shorter run."""
    if t is None:
        return None
    names = {s.name for s in settings}
    if t.robot >= base.team.n_robots or not set(t.settings) <= names:
        raise ScenarioError(src, "trace", f"a robot index < {base.team.n_robots} and settings "
                            "among " + ", ".join(sorted(names)),
                            {"robot": t.robot, "settings": list(t.settings)})
    t0, t1 = t.window
    if t1 > base.duration:  # a shorter run (e.g. --set duration=...): its last t1 - t0 s
        t0, t1 = max(0.0, base.duration - (t1 - t0)), base.duration
    return Trace(t.robot, (t0, t1), t.settings)


def ideal_twin(s: Scenario, base: Scenario) -> Scenario:
    """The same high-level settings on the ideal integrator x_dot = u (the ideal backend of the
    point body: what the method assumes of any body; it has no low-level keys, so the twins of
    settings that differ only in those are one run)."""
    data = settled(s).data()  # the filter the body ran (a high-level setting), not the point's
    for sec, _ in s.dynamics.bodies:  # a body's own section: the point body reads none
        data["dynamics"].pop(sec, None)
    data["dynamics"]["robot"] = "point"
    return sc.replace(sc.from_dict(data, "<the ideal twin>"), "<the ideal twin>",
                      **{"dynamics.backend": "ideal"})


def run_key(s: Scenario, method: str, traced: bool = False) -> str:
    """A run's identity: its resolved scenario and method (and whether steps are kept)."""
    text = json.dumps([sc.plain(s.to_dict()), method, traced], sort_keys=True)
    return hashlib.sha1(text.encode()).hexdigest()[:20]


def trace_of(r: Result, trace: Trace) -> dict[str, np.ndarray]:
    """Commanded and actual velocity of the traced robot over the trace window."""
    s = r.scenario
    h, dt = s.rates.physics_dt, s.rates.control_dt
    t0, t1 = trace.window
    a, b = round(t0 / h), round(t1 / h)
    j0, j1 = round(t0 / dt), min(round(t1 / dt), len(r.commands) - 1)
    return {"t": (np.arange(a, b) + 1) * h,  # the state after each physics step
            "v": r.step_velocities[a:b, trace.robot],
            "t_cmd": r.t[j0:j1 + 1], "u": r.commands[j0:j1 + 1, trace.robot]}


ROW_TASK = ("erg_T", "nrmse_T", "nrmse_mean", "efficiency_T")
# a body's own statistics (NaN for the others), and contacts with walls
BODY = ("turn_rms", "reverse_time", "tilt_rms", "tilt_max", "altitude_rms", "wall_contact")


def _values(summary: dict) -> dict[str, float]:
    tr, fin, win = summary["tracking"], summary["final"], summary["window_mean"]
    return {"tracking_rms": tr["tracking_rms"], "tracking_ratio": tr["tracking_ratio"],
            "position_lag": tr["position_lag"], "ideal_dev_rms": tr["ideal_dev_rms"],
            "saturation": tr["saturation"], "contacts_per_min": tr["contacts_per_min"],
            **{k: tr.get(k, math.nan) for k in BODY},
            "erg_T": fin["erg_true"], "nrmse_T": fin["nrmse"], "nrmse_mean": win["nrmse"],
            "efficiency_T": fin["efficiency"], "wall_s": summary["wall_time_s"]}


def _stats(results: list[Result]) -> dict[str, float]:
    """Means over seeds, and each value's standard deviation as KEY_std."""
    vals = [_values(r.summary()) for r in results]
    out = {}
    for k in vals[0]:
        x = np.array([v[k] if v[k] is not None else math.nan for v in vals], float)
        if k in BODY and np.isnan(x).all():  # another body's statistic: left out
            continue
        out[k] = float(np.mean(x))
        out[f"{k}_std"] = float(np.std(x, ddof=1)) if len(x) > 1 else 0.0
    return out


def _row(setting: Setting, method: str, axes: tuple[Axis, ...], res: list, twin: list | None
         ) -> dict:
    """Means over seeds; task ratios are ratios of the means (steadier than means of ratios)."""
    row: dict[str, Any] = {"setting": setting.name, "method": method, "seeds": len(res)}
    d = setting.scenario.to_dict()
    named = dict(part.split("=", 1) for part in setting.name.split(",") if "=" in part)
    for ax in axes:
        if ax.key is None:  # a preset: its label (the first one's in the base)
            row[ax.name] = named.get(ax.name, ax.pairs(ax.values[0])[0])
            continue
        node = d
        for part in ax.key.split("."):
            node = node[part]
        row[ax.name] = node
    failed = [r for r in res if isinstance(r, Failure)]
    if failed:
        row["status"] = f"failed: {failed[0].error}"
        return row
    row.update(status="ok", **_stats(res))
    if twin is not None:
        bad = [r for r in twin if isinstance(r, Failure)]
        if bad:
            row["status"] = f"ideal twin failed: {bad[0].error}"
            return row
        ideal = _stats(twin)
        for k in ROW_TASK:
            row[f"{k}_ratio"] = row[k] / ideal[k] if ideal[k] else math.nan
    return row


def _plan(sw: Sweep) -> tuple[dict[str, tuple], list, dict[str, str]]:
    """Every distinct run of the sweep by key, per (setting, method) the keys it reads, and a
    label of each run for the failure log."""
    runs: dict[str, tuple] = {}
    labels: dict[str, str] = {}
    plan = []  # (setting, method, keys of its runs, keys of its twins or None)
    for st in sw.settings:
        for method in st.scenario.methods:
            ks, tks = [], []
            for i, seed in enumerate(sw.seeds):
                s = sc.replace(st.scenario, seed=seed)
                traced = sw.trace is not None and st.name in sw.trace.settings and i == 0
                ks.append(run_key(s, method, traced))
                runs.setdefault(ks[-1], (s, method, traced))
                labels.setdefault(ks[-1], f"{st.name} {method} seed {seed}")
                if sw.compare_ideal and s.dynamics.backend != "ideal":
                    twin = ideal_twin(s, sw.base)
                    tks.append(run_key(twin, method))
                    runs.setdefault(tks[-1], (twin, method, False))
                    labels.setdefault(tks[-1], f"{st.name} {method} seed {seed} (ideal twin)")
            plan.append((st, method, ks, tks or None))
    return runs, plan, labels


def run_sweep(sw: Sweep, jobs: int | None = None, progress=None, scheduler=None,
              store: Path | None = None) -> tuple[list[dict], dict, list]:
    """Run every setting (and its ideal twin) once.

    Returns (rows, traces by setting name, failures as (run label, Failure)). With `store`,
    each finished run is kept there as it finishes and runs already there are not run again.
    """
    runs, plan, labels = _plan(sw)
    kept = Store(store) if store is not None else None
    results: dict[str, Any] = {}
    if kept is not None:
        results = {k: r for k in runs if (r := kept.get(k, runs[k][0], runs[k][1])) is not None}
    keys = [k for k in runs if k not in results]
    if progress is not None:
        progress.labels = [f"run {i}" for i in range(len(keys))]

    def keep(i: int, res) -> None:
        if kept is not None and not isinstance(res, Failure):
            kept.put(keys[i], res)

    results.update(zip(keys, run_jobs(simulate_job, [runs[k] for k in keys], jobs, progress,
                                      capture=True, on_result=keep, scheduler=scheduler)))
    rows, traces = [], {}
    for st, method, ks, tks in plan:
        res = [results[k] for k in ks]
        rows.append(_row(st, method, sw.axes, res, [results[k] for k in tks] if tks else None))
        if not isinstance(res[0], Failure) and res[0].step_velocities is not None:
            traces[st.name] = trace_of(res[0], sw.trace)
    failures = [(labels[k], results[k]) for k in keys if isinstance(results[k], Failure)]
    return rows, traces, failures


# --- outputs -----------------------------------------------------------------------------

COLUMNS = ("tracking_rms", "tracking_ratio", "position_lag", "ideal_dev_rms", "saturation",
           "contacts_per_min", *BODY, *ROW_TASK, *(f"{k}_ratio" for k in ROW_TASK), "wall_s")


def write_csv(path: Path, sw: Sweep, rows: list[dict]) -> None:
    from ..outputs.files import write_csv as csv

    cols = [*COLUMNS, *(f"{k}_std" for k in COLUMNS if not k.endswith("_ratio"))]
    head = ["setting", "method", "seeds", *(a.name for a in sw.axes), "status", *cols]
    csv(path, head, [[r.get(h, "") for h in head] for r in rows])


def table(sw: Sweep, rows: list[dict]) -> str:
    from ..outputs.files import text_table

    if sw.compare_ideal:
        head = ("setting", "method", "track/umax", "lag m", "dev m", "sat", "cont/min",
                "nrmse~/ideal", "erg(T)/ideal", "effic/ideal", "status")
        keys = ("setting", "method", "tracking_ratio", "position_lag", "ideal_dev_rms",
                "saturation", "contacts_per_min", "nrmse_mean_ratio", "erg_T_ratio",
                "efficiency_T_ratio", "status")
    else:
        head = ("setting", "method", "nrmse~", "nrmse(T)", "effic(T)", "erg(T)", "track/umax",
                "status")
        keys = ("setting", "method", "nrmse_mean", "nrmse_T", "efficiency_T", "erg_T",
                "tracking_ratio", "status")
    body = [[f"{v:.3g}" if isinstance(v := r.get(k, ""), float) else str(v) for k in keys]
            for r in rows]
    lo, hi = WINDOW
    return text_table(head, body, f"study {sw.name}: {len(sw.settings)} settings x "
                      f"{len(sw.seeds)} seeds, base {sw.base_file}; means over seeds",
                      f"~ = mean over [{lo:g} T, {hi:g} T]; /ideal = ratio to the same setting "
                      "on x_dot = u; erg = ergodic metric vs the true phi")


MD = (("tracking_ratio", "RMS \\|u - v\\| / u_max"), ("position_lag", "position lag m"),
      ("ideal_dev_rms", "distance from x0 + int u dt m"), ("saturation", "time at a limit"),
      ("contacts_per_min", "contacts / min"), ("turn_rms", "turn rate RMS rad/s"),
      ("reverse_time", "reversing"), ("tilt_rms", "tilt RMS deg"),
      ("altitude_rms", "altitude error RMS m"), ("nrmse_mean", "NRMSE~"),
      ("efficiency_T", "efficiency"))


def table_md(sw: Sweep, rows: list[dict]) -> str:
    """The rows as markdown: each statistic as mean ± std over seeds (those no row has left
    out), and the coverage's ratios to the ideal twin (ratios of the means)."""
    keys = [(k, h) for k, h in MD if any(isinstance(r.get(k), float) for r in rows)]
    ratios = [("nrmse_mean_ratio", "NRMSE~ / ideal"), ("efficiency_T_ratio",
                                                        "efficiency / ideal")]
    ratios = ratios if sw.compare_ideal else []
    head = ["setting", "method", *(h for _, h in keys), *(h for _, h in ratios)]

    def cell(r, k, std=True):
        v = r.get(k)
        if not isinstance(v, float) or math.isnan(v):
            return "-"
        s = r.get(f"{k}_std") if std else None
        return f"{v:.3g} ± {s:.2g}" if isinstance(s, float) and len(sw.seeds) > 1 else f"{v:.3g}"

    lines = [f"Study `{sw.name}` ({sw.base_file}): {len(sw.settings)} settings x "
             f"{len(sw.seeds)} seeds, mean ± std over the seeds" + (
                 "; / ideal: the ratio of the means to the same setting on x_dot = u"
                 if ratios else "") + ".", "", "| " + " | ".join(head) + " |",
             "|" + " --- |" * len(head)]
    for r in rows:
        cells = [r["setting"], r["method"], *(cell(r, k) for k, _ in keys),
                 *(cell(r, k, False) for k, _ in ratios)]
        lines.append("| " + " | ".join(cells) + " |")
    return "\n".join(lines) + "\n"


def write_outputs(out: Path, sw: Sweep, rows: list[dict], traces: dict, failures: list,
                  wall: float, fmt: str = "png") -> list[str]:
    """sweep.csv, table.md, summary.json, figures and (if any run failed) failures.log."""
    from ..outputs.files import versions, write_json
    from ..record import atomic
    from .figures import sweep_figures

    write_csv(out / "sweep.csv", sw, rows)
    with atomic(out / "table.md") as tmp:
        tmp.write_text(table_md(sw, [r for r in rows if r.get("status") == "ok"]))
    names = sweep_figures(out, sw, rows, traces, fmt)
    if failures:
        (out / "failures.log").write_text("".join(f"== {label}\n{f.trace}\n"
                                                  for label, f in failures))
    write_json(out / "summary.json", {
        "study": sw.name, "source": sw.source, "seeds": list(sw.seeds), "rows": rows,
        "base": sw.base.to_dict(), "settings": {s.name: dict(s.overrides) for s in sw.settings},
        "failures": [label for label, _ in failures], "versions": versions(),
        "wall_time_s": wall})
    return names
