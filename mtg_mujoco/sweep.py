"""Sweeps: one base scenario, many settings, run in parallel, one row per setting.

A sweep file (YAML) names a base scenario and axes of overrides:

    study: tracking                  # marks the file as a sweep; the study's name
    base: static.yaml                # relative to the sweep file
    set: {methods: [adaptive]}       # dotted overrides applied to every setting
    seeds: [0, 1, 2]                 # each setting runs once per seed; rows hold the means
    mode: one_at_a_time              # each axis varied alone around the base | grid: all combos
    compare_ideal: true              # run each setting's high-level twin on the ideal backend
    axes:
      - {name: tau, key: dynamics.tau, values: [0.01, 0.05, 1.0]}
    trace: {robot: 0, window: [100, 110], settings: [tau=0.01, tau=1.0]}

Settings are named `axis=value` (grid: joined by commas); the base itself is `base`. A setting
that fails is reported in its row; the others are kept.
"""

from __future__ import annotations

import hashlib
import itertools
import json
import math
import os
from dataclasses import dataclass
from pathlib import Path
from typing import Any

import numpy as np
import yaml

from . import scenario as sc
from .parallel import Failure, report, run_jobs
from .scenario import Scenario, ScenarioError

# Dynamics fields the ideal backend ignores: twins that differ only here share one ideal run.
LOW_LEVEL = ("tau", "mass", "force_limit", "contact", "delay", "wall_margin")
TOP_KEYS = ("study", "base", "set", "seeds", "mode", "compare_ideal", "axes", "trace")


@dataclass(frozen=True)
class Axis:
    name: str
    key: str
    values: tuple


@dataclass(frozen=True)
class Setting:
    name: str
    overrides: tuple[tuple[str, Any], ...]
    scenario: Scenario


@dataclass(frozen=True)
class Trace:
    robot: int
    window: tuple[float, float]
    settings: tuple[str, ...]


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
        data = yaml.safe_load(Path(path).read_text())
    except (OSError, yaml.YAMLError):
        return False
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
    path = Path(path)
    src = str(path)
    data = sc.read_yaml(path)
    for key in data:
        if key not in TOP_KEYS:
            raise ScenarioError(src, key, "one of the keys " + ", ".join(TOP_KEYS))
    name = data.get("study")
    if not isinstance(name, str) or not name:
        raise ScenarioError(src, "study", "a name (string)", name)
    base_file = data.get("base")
    if not isinstance(base_file, str):
        raise ScenarioError(src, "base", "the base scenario's file name", base_file)
    base_path = (path.parent / base_file).resolve()
    if not base_path.is_file():
        raise ScenarioError(src, "base", "an existing scenario file", base_file)
    common = data.get("set") or {}
    if not isinstance(common, dict):
        raise ScenarioError(src, "set", "a mapping of dotted keys to values", common)
    mode = data.get("mode", "one_at_a_time")
    if mode not in ("one_at_a_time", "grid"):
        raise ScenarioError(src, "mode", "one of 'one_at_a_time', 'grid'", mode)
    seeds = data.get("seeds", [seed if seed is not None else 0])
    if seed is not None:  # --seed runs the study for that one seed
        seeds = [seed]
    if (not isinstance(seeds, list) or not seeds or len(set(seeds)) != len(seeds)
            or not all(isinstance(x, int) and not isinstance(x, bool) for x in seeds)):
        raise ScenarioError(src, "seeds", "a non-empty list of distinct integers", seeds)
    compare = data.get("compare_ideal", True)
    if not isinstance(compare, bool):
        raise ScenarioError(src, "compare_ideal", "true or false", compare)

    def build(extra: list[tuple[str, Any]], where: str) -> Scenario:
        try:
            pairs = [("name", name), *common.items(), *(overrides or []), *extra]
            return sc.load_scenario(base_path, pairs, seeds[0])
        except ScenarioError as e:
            raise ScenarioError(src, f"{where}: {e.key}", e.expected) from None

    base = build([], "set")
    axes = []
    raw_axes = data.get("axes")
    if not isinstance(raw_axes, list) or not raw_axes:
        raise ScenarioError(src, "axes", "a non-empty list of {name, key, values}", raw_axes)
    for i, a in enumerate(raw_axes):
        if not isinstance(a, dict) or set(a) != {"name", "key", "values"}:
            raise ScenarioError(src, f"axes[{i}]", "a mapping with name, key and values", a)
        if not isinstance(a["values"], list) or not a["values"]:
            raise ScenarioError(src, f"axes[{i}].values", "a non-empty list", a["values"])
        axes.append(Axis(str(a["name"]), str(a["key"]), tuple(a["values"])))

    settings: list[Setting] = [Setting("base", (), base)]
    if mode == "one_at_a_time":
        combos = [((ax, v),) for ax in axes for v in ax.values]
    else:
        combos = list(itertools.product(*[[(ax, v) for v in ax.values] for ax in axes]))
    for combo in combos:
        label = ",".join(f"{ax.name}={_label(v)}" for ax, v in combo)
        pairs = tuple((ax.key, v) for ax, v in combo)
        where = "axes." + ",".join(ax.name for ax, _ in combo)
        settings.append(Setting(label, pairs, build(list(pairs), where)))

    trace = None
    if (t := data.get("trace")) is not None:
        names = {s.name for s in settings}
        ok = (isinstance(t, dict) and set(t) == {"robot", "window", "settings"}
              and isinstance(t["robot"], int) and 0 <= t["robot"] < base.team.n_robots
              and isinstance(t["window"], list) and len(t["window"]) == 2
              and all(isinstance(w, int | float) for w in t["window"])
              and 0 <= t["window"][0] < t["window"][1]
              and isinstance(t["settings"], list) and set(t["settings"]) <= names)
        if not ok:
            raise ScenarioError(src, "trace", "{robot: index, window: [t0, t1] with 0 <= t0 < t1,"
                                " settings: [names of settings]}", t)
        t0, t1 = map(float, t["window"])
        if t1 > base.duration:  # a shorter run (e.g. --set duration=...): its last t1 - t0 s
            t0, t1 = max(0.0, base.duration - (t1 - t0)), base.duration
        trace = Trace(t["robot"], (t0, t1), tuple(t["settings"]))
    return Sweep(name, src, str(base_file), tuple(common.items()), base, tuple(seeds),
                 tuple(axes), tuple(settings), compare, trace)


def ideal_twin(s: Scenario, base: Scenario) -> Scenario:
    """The same high-level settings on the ideal backend (low-level values reset to the base)."""
    changes = {f"dynamics.{k}": getattr(base.dynamics, k) for k in LOW_LEVEL}
    return sc.replace(s, **{"dynamics.backend": "ideal", **changes})


def _key(s: Scenario, method: str) -> str:
    return json.dumps([s.to_dict(), method], sort_keys=True)


def sweep_job(s: Scenario, method: str, trace: Trace | None) -> dict:
    """One run of a sweep; returns its summary (and the traced robot's velocities)."""
    from .sim import simulate

    r = simulate(s, method, report, record_steps=trace is not None)
    out = {"summary": r.summary(), "trace": None}
    if trace is not None:
        h, dt = s.rates.physics_dt, s.rates.control_dt
        t0, t1 = trace.window
        a, b = round(t0 / h), round(t1 / h)
        j0, j1 = round(t0 / dt), round(t1 / dt)
        out["trace"] = {"t": (np.arange(a, b) + 1) * h,  # the state after each physics step
                        "v": r.step_velocities[a:b, trace.robot],
                        "t_cmd": r.t[j0:j1 + 1], "u": r.commands[j0:j1 + 1, trace.robot]}
    return out


ROW_TASK = ("erg_T", "nrmse_T", "nrmse_mean", "efficiency_T")


def _values(summary: dict) -> dict[str, float]:
    tr, fin, win = summary["tracking"], summary["final"], summary["window_mean"]
    return {"tracking_rms": tr["tracking_rms"], "tracking_ratio": tr["tracking_ratio"],
            "position_lag": tr["position_lag"], "ideal_dev_rms": tr["ideal_dev_rms"],
            "saturation": tr["saturation"], "contacts_per_min": tr["contacts_per_min"],
            "erg_T": fin["erg_true"], "nrmse_T": fin["nrmse"], "nrmse_mean": win["nrmse"],
            "efficiency_T": fin["efficiency"], "wall_s": summary["wall_time_s"]}


def _mean(results: list) -> dict[str, float]:
    vals = [_values(r["summary"]) for r in results]
    return {k: float(np.mean([v[k] for v in vals])) for k in vals[0]}


def _row(setting: Setting, method: str, axes: tuple[Axis, ...], res: list, twin: list | None
         ) -> dict:
    """Means over seeds; task ratios are ratios of the means (steadier than means of ratios)."""
    row: dict[str, Any] = {"setting": setting.name, "method": method, "seeds": len(res)}
    d = sc.plain(setting.scenario.to_dict())
    for ax in axes:
        node = d
        for part in ax.key.split("."):
            node = node[part]
        row[ax.name] = node
    failed = [r for r in res if isinstance(r, Failure)]
    if failed:
        row["status"] = f"failed: {failed[0].error}"
        return row
    row.update(status="ok", **_mean(res))
    if twin is not None:
        bad = [r for r in twin if isinstance(r, Failure)]
        if bad:
            row["status"] = f"ideal twin failed: {bad[0].error}"
            return row
        ideal = _mean(twin)
        for k in ROW_TASK:
            row[f"{k}_ratio"] = row[k] / ideal[k] if ideal[k] else math.nan
    return row


def _stored(store: Path, key: str) -> Path:
    return store / (hashlib.sha1(key.encode()).hexdigest()[:20] + ".json")


def _save(path: Path, result: dict) -> None:
    """One finished run, atomically (its trace arrays as lists)."""
    trace = result["trace"]
    data = {"summary": result["summary"],
            "trace": None if trace is None else {k: np.asarray(v).tolist()
                                                 for k, v in trace.items()}}
    path.parent.mkdir(parents=True, exist_ok=True)
    tmp = path.with_suffix(".part")
    tmp.write_text(json.dumps(sc.plain(data)))
    os.replace(tmp, path)


def _load(path: Path) -> dict:
    data = json.loads(path.read_text())
    if data["trace"] is not None:
        data["trace"] = {k: np.asarray(v) for k, v in data["trace"].items()}
    return data


def run_sweep(sw: Sweep, jobs: int | None = None, progress=None, scheduler=None,
              store: Path | None = None) -> tuple[list[dict], dict]:
    """Run every setting (and its ideal twin) once; returns (rows, traces by setting name).

    With `store`, each finished run is kept there as it finishes and runs already there are
    not run again (an interrupted sweep resumes).
    """
    runs: dict[str, tuple] = {}
    plan = []  # (setting, method, keys of its runs, keys of its twins or None), per seed
    for st in sw.settings:
        for method in st.scenario.methods:
            ks, tks = [], []
            for i, seed in enumerate(sw.seeds):
                s = sc.replace(st.scenario, seed=seed)
                first = sw.trace is not None and st.name in sw.trace.settings and i == 0
                traced = sw.trace if first else None
                k = _key(s, method) + ("/trace" if traced else "")
                runs.setdefault(k, (s, method, traced))
                ks.append(k)
                if sw.compare_ideal and s.dynamics.backend != "ideal":
                    twin = ideal_twin(s, sw.base)
                    tks.append(_key(twin, method))
                    runs.setdefault(tks[-1], (twin, method, None))
            plan.append((st, method, ks, tks or None))
    results = {}
    if store is not None:
        results = {k: _load(_stored(store, k)) for k in runs if _stored(store, k).exists()}
    keys = [k for k in runs if k not in results]
    if progress is not None:
        progress.labels = [f"run {i}" for i in range(len(keys))]

    def keep(i: int, res) -> None:
        if store is not None and not isinstance(res, Failure):
            _save(_stored(store, keys[i]), res)

    results.update(zip(keys, run_jobs(sweep_job, [runs[k] for k in keys], jobs, progress,
                                      capture=True, on_result=keep, scheduler=scheduler)))
    rows, traces = [], {}
    for st, method, ks, tks in plan:
        res = [results[k] for k in ks]
        rows.append(_row(st, method, sw.axes, res, [results[k] for k in tks] if tks else None))
        if not isinstance(res[0], Failure) and res[0]["trace"] is not None:
            traces[st.name] = res[0]["trace"]
    return rows, traces


# --- outputs -----------------------------------------------------------------------------

COLUMNS = ("tracking_rms", "tracking_ratio", "position_lag", "ideal_dev_rms", "saturation",
           "contacts_per_min", *ROW_TASK, *(f"{k}_ratio" for k in ROW_TASK), "wall_s")


def write_csv(path: Path, sw: Sweep, rows: list[dict]) -> None:
    import csv

    head = ["setting", "method", "seeds", *(a.name for a in sw.axes), "status", *COLUMNS]
    with open(path, "w", newline="") as f:
        w = csv.writer(f)
        w.writerow(head)
        for r in rows:
            w.writerow([_cell(r.get(h, "")) for h in head])


def _cell(v: Any) -> str:
    if isinstance(v, float):
        return "" if math.isnan(v) else f"{v:.6g}"
    return "" if v is None else str(v)


def table(sw: Sweep, rows: list[dict]) -> str:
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
    body = []
    for r in rows:
        cells = []
        for k in keys:
            v = r.get(k, "")
            cells.append(f"{v:.3g}" if isinstance(v, float) else str(v))
        body.append(cells)
    widths = [max(len(h), *(len(c[i]) for c in body)) for i, h in enumerate(head)]
    lines = [f"study {sw.name}: {len(sw.settings)} settings x {len(sw.seeds)} seeds, "
             f"base {sw.base_file}; means over seeds",
             "  ".join(h.rjust(w) for h, w in zip(head, widths))]
    lines.append("-" * len(lines[-1]))
    lines += ["  ".join(c.rjust(w) for c, w in zip(cells, widths)) for cells in body]
    lines.append("~ = mean over [0.1 T, 0.9 T]; /ideal = ratio to the same setting on x_dot = u;"
                 " erg = ergodic metric vs the true phi")
    return "\n".join(lines)


def figures(out: Path, sw: Sweep, rows: list[dict], traces: dict) -> list[str]:
    """sweep_<axis>.png for each axis with numeric values, velocity_trace.png."""
    import matplotlib

    matplotlib.use("Agg")
    import matplotlib.pyplot as plt

    names = []
    ok = [r for r in rows if r.get("status") == "ok"]
    base = next((r for r in ok if r["setting"] == "base"), None)
    for ax in sw.axes:
        pts = [r for r in ok if r["setting"].startswith(f"{ax.name}=")]
        if base is not None:
            pts.append(base)
        pts = [r for r in pts if isinstance(r[ax.name], int | float) and
               not isinstance(r[ax.name], bool)]
        if len(pts) < 2:
            continue
        pts.sort(key=lambda r: r[ax.name])
        x = np.array([r[ax.name] for r in pts], float)
        fig, (a1, a2) = plt.subplots(1, 2, figsize=(10, 3.6), layout="constrained")
        a1.plot(x, [r["tracking_ratio"] for r in pts], "o-", label="RMS |u - v| / u_max")
        a1.plot(x, [r["position_lag"] for r in pts], "s-", label="position lag [m]")
        a1.plot(x, [r["saturation"] for r in pts], "^-", label="time at force limit")
        a1.set_title(f"tracking vs {ax.name}", fontsize=9)
        if sw.compare_ideal:
            task = (("nrmse_mean_ratio", "NRMSE (window mean)"),
                    ("erg_T_ratio", "ergodic metric vs phi at T"),
                    ("efficiency_T_ratio", "sampling efficiency"))
            a2.axhline(1.0, color="k", lw=0.8, ls=":")
            a2.set_title(f"task, ratio to the ideal integrator, vs {ax.name}", fontsize=9)
        else:
            task = (("nrmse_mean", "NRMSE (window mean)"), ("nrmse_T", "NRMSE at T"),
                    ("efficiency_T", "sampling efficiency"))
            a2.set_title(f"task vs {ax.name}", fontsize=9)
        for k, lab in task:
            if all(k in r for r in pts):
                a2.plot(x, [r[k] for r in pts], "o-", label=lab)
        for a in (a1, a2):
            a.set_xlabel(ax.key)
            if np.all(x > 0) and x.max() / x.min() >= 10:
                a.set_xscale("log")
            a.legend(fontsize=8)
        fname = f"sweep_{ax.name}.png"
        fig.savefig(out / fname, dpi=100)
        plt.close(fig)
        names.append(fname)
    if traces:
        fig, axes = plt.subplots(len(traces), 1, figsize=(10, 2.6 * len(traces)), squeeze=False,
                                 layout="constrained")
        for a, (name, tr) in zip(axes[:, 0], traces.items()):
            for c, comp in enumerate("xy"):
                (line,) = a.step(tr["t_cmd"], tr["u"][:, c], where="post", lw=1.0,
                                 label=f"commanded u_{comp}")
                a.plot(tr["t"], tr["v"][:, c], color=line.get_color(), ls="--", lw=1.2,
                       label=f"actual v_{comp}")
            a.set_title(f"{name}: robot {sw.trace.robot}", fontsize=9)
            a.set_ylabel("m/s")
            a.legend(fontsize=7, ncol=4, loc="upper right")
        axes[-1, 0].set_xlabel("t [s]")
        fig.savefig(out / "velocity_trace.png", dpi=100)
        plt.close(fig)
        names.append("velocity_trace.png")
    return names


def write_outputs(out: Path, sw: Sweep, rows: list[dict], traces: dict, wall: float) -> None:
    from .report import versions

    write_csv(out / "sweep.csv", sw, rows)
    figures(out, sw, rows, traces)
    summary = {"study": sw.name, "source": sw.source, "seeds": list(sw.seeds), "rows": rows,
               "base": sw.base.to_dict(), "settings": {s.name: dict(s.overrides)
                                                       for s in sw.settings},
               "versions": versions(), "wall_time_s": wall}
    (out / "summary.json").write_text(json.dumps(sc.plain(summary), indent=2,
                                                 allow_nan=False) + "\n")
