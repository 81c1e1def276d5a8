"""The paper's experiments across seeds (Figs. 3-5), on any scenario files, aggregated.

Every scenario runs for each method it lists, each backend and each seed, on the local cores or a
Dask cluster. Each run is stored (a run record) as soon as it finishes, so an interrupted
experiment keeps what it finished and `resume` reuses it. Then: table.csv, table.md, figures,
results.md with what was measured of each of the paper's claims that the scenarios can test.
"""

from __future__ import annotations

import time
from dataclasses import dataclass, field
from pathlib import Path
from typing import Any

import numpy as np

from ..core.metrics import HIGH, SUPPORT, WINDOW, window
from ..problem import Problem
from ..result import Result
from ..scenario import Scenario, load_scenario, replace
from . import figures
from .jobs import Failure, run_jobs, simulate_job
from .store import Store

PAPER = ("static", "moving", "moving_fast")  # the packaged scenarios of the paper's Sec. IV
TIMES = (30.0, 60.0, 120.0)  # then T and the window mean
METRICS = ("nrmse", "nrmse_hi", "erg_true", "efficiency")
HIGHER_IS_BETTER = {"nrmse": False, "nrmse_hi": False, "erg_true": False, "efficiency": True}


@dataclass(frozen=True)
class Run:
    scenario: str
    backend: str
    method: str
    seed: int
    variant: str = ""  # a named set of changes (Plan.variants), "" for none

    @property
    def label(self) -> str:
        """The method as tables show it: 'adaptive', or 'adaptive+cbf' for a variant."""
        return f"{self.method}+{self.variant}" if self.variant else self.method

    @property
    def name(self) -> str:
        return f"{self.scenario}/{self.backend}/{self.label}/seed{self.seed:03d}"


@dataclass
class Plan:
    """What an experiment runs: scenario files by name, backends, seeds, an optional T; every
    scenario runs its own `methods` unless `methods` names them, and `changes` holds dotted
    changes per name (a random field's seed, say)."""

    sources: dict[str, Path]
    backends: list[str]
    seeds: int
    duration: float | None = None
    methods: tuple[str, ...] | None = None
    changes: dict[str, dict] = field(default_factory=dict)
    variants: dict[str, dict] = field(default_factory=dict)  # name -> changes, for every method
    only: dict[str, tuple[str, ...]] = field(default_factory=dict)  # variant -> its methods
    seeds_of: dict[str, int] = field(default_factory=dict)  # name -> its seeds (else `seeds`)
    common: dict[str, Any] = field(default_factory=dict)  # changes of every run (--set)
    base: dict[str, Scenario] = field(init=False)  # the scenario of each source, read once
    _moving: dict[str, bool] = field(init=False, default_factory=dict)

    def __post_init__(self):
        self.base = {}
        for n, p in self.sources.items():
            changes = {**self.common, **self.changes.get(n, {})}
            if self.methods is not None:
                changes["methods"] = list(self.methods)
            s = load_scenario(p)
            given = [f for f, on in (("--methods", self.methods), ("--set", self.common)) if on]
            source = f"{p} with {' and '.join(given)}" if given else str(p)
            self.base[n] = replace(s, source, **changes) if changes else s

    def moving(self, name: str) -> bool:
        """Does the field of scenario `name` move?"""
        if name not in self._moving:
            self._moving[name] = Problem(self.base[name]).truth.moving
        return self._moving[name]

    def scenario(self, run: Run) -> Scenario:
        changes = {"dynamics.backend": run.backend, "video.enabled": False, "seed": run.seed}
        if self.duration is not None:
            changes["duration"] = self.duration
        changes.update(self.variants.get(run.variant, {}))
        flags = ["--duration"] * (self.duration is not None) + \
            [f"--variant {run.variant}"] * bool(run.variant)
        source = f"{self.sources[run.scenario]}" + (f" with {' '.join(flags)}" if flags else "")
        return replace(self.base[run.scenario], source, **changes)

    def runs(self) -> list[Run]:
        return [Run(n, b, m, k, v) for n, s in self.base.items() for b in self.backends
                for v in ["", *self.variants] for m in s.methods
                if not v or m in self.only.get(v, (m,))
                for k in range(self.seeds_of.get(n, self.seeds))]


def execute(plan: Plan, out: Path, jobs: int | None = None, scheduler=None, progress=None,
            resume: bool = False) -> tuple[dict[Run, Result], list[tuple[Run, Failure]], int]:
    """Run what is not stored yet; returns (every finished run, failures, runs reused)."""
    store = Store(out / "runs")
    runs = plan.runs()
    scen = {r: plan.scenario(r) for r in runs}
    done = {}
    if resume:
        done = {r: x for r in runs if (x := store.get(r.name, scen[r], r.method)) is not None}
    todo = [r for r in runs if r not in done]
    if progress is not None:
        progress.labels = [r.name for r in todo]

    def keep(i: int, res) -> None:
        if not isinstance(res, Failure):
            store.put(todo[i].name, res)

    results = run_jobs(simulate_job, [(scen[r], r.method) for r in todo], jobs, progress,
                       capture=True, on_result=keep, scheduler=scheduler)
    failed = [(r, x) for r, x in zip(todo, results) if isinstance(x, Failure)]
    done.update((r, x) for r, x in zip(todo, results) if not isinstance(x, Failure))
    return {r: done[r] for r in runs if r in done}, failed, len(runs) - len(todo)


# --- aggregation -------------------------------------------------------------------------


def value_at(t_s: np.ndarray, v: np.ndarray, when: float | str, T: float) -> float:
    """A metric at time `when` (the last sample at or before it), at T, or its window mean."""
    if when == "window":
        return float(np.nanmean(v[window(t_s, T)]))
    t = T if when == "T" else float(when)
    if t > T + 1e-9:
        return float("nan")
    return float(v[np.searchsorted(t_s, t + 1e-9) - 1])


def whens(T: float) -> list:
    return [t for t in TIMES if t < T] + ["T", "window"]


def collect(done: dict[Run, Result]) -> dict[tuple, dict[int, float]]:
    """values[(scenario, backend, method, metric, when)] = {seed: value}."""
    values: dict[tuple, dict[int, float]] = {}
    for run, r in done.items():
        T = r.scenario.duration
        for metric in METRICS:
            for when in whens(T):
                key = (run.scenario, run.backend, run.method, metric, when)
                values.setdefault(key, {})[run.seed] = value_at(r.t_s, r.metrics[metric],
                                                               when, T)
    return values


def aggregate(values: dict[tuple, dict[int, float]]) -> list[dict]:
    """Mean, std and paired wins over seeds.

    A method wins a seed when it is strictly better than every other method of the same
    (scenario, backend) on that seed.
    """
    rows = []
    for key, by_seed in sorted(values.items(), key=lambda kv: str(kv[0])):
        scen, backend, method, metric, when = key
        v = np.array(list(by_seed.values()), float)
        others = [vals for (s2, b2, m2, k2, w2), vals in values.items()
                  if (s2, b2, k2, w2) == (scen, backend, metric, when) and m2 != method]
        wins = 0
        for seed, x in by_seed.items():
            rivals = [o[seed] for o in others if seed in o]
            if rivals and not np.isnan(x):
                better = (x > max(rivals)) if HIGHER_IS_BETTER[metric] else (x < min(rivals))
                wins += bool(better)
        rows.append({"scenario": scen, "backend": backend, "method": method, "metric": metric,
                     "when": when, "n": len(v), "mean": float(np.mean(v)),
                     "std": float(np.std(v, ddof=1)) if len(v) > 1 else 0.0, "wins": wins})
    return rows


def _when_label(w) -> str:
    lo, hi = WINDOW
    return f"t = {w:g} s" if isinstance(w, float) else ("t = T" if w == "T" else
                                                         f"[{lo:g} T, {hi:g} T]")


def write_table(out: Path, rows: list[dict], order: list[str]) -> str:
    """table.csv (long format) and table.md (one block per scenario and backend)."""
    from ..outputs.files import write_csv

    cols = ["scenario", "backend", "method", "metric", "when", "n", "mean", "std", "wins"]
    write_csv(out / "table.csv", cols, [[r[k] for k in cols] for r in rows])
    lines = []
    blocks = sorted({(r["scenario"], r["backend"]) for r in rows},
                    key=lambda b: (order.index(b[0]) if b[0] in order else len(order), b))
    for scen, backend in blocks:
        sub = [r for r in rows if (r["scenario"], r["backend"]) == (scen, backend)]
        ws = list(dict.fromkeys(r["when"] for r in sub))
        ws.sort(key=lambda w: (1, 0) if w == "T" else (2, 0) if w == "window" else (0, float(w)))
        cell = {(r["method"], r["metric"], r["when"]): r for r in sub}
        head = ["method", "metric", *map(_when_label, ws)]
        lines += [f"#### {scen}, {backend} ({sub[0]['n']} seeds: mean ± std (wins))", "",
                  "| " + " | ".join(head) + " |", "|" + " --- |" * len(head)]
        for method in dict.fromkeys(r["method"] for r in sub):
            for metric in METRICS:
                cells = [f"{fmt(c['mean'])} ± {fmt(c['std'])} ({c['wins']})"
                         if (c := cell.get((method, metric, w))) else "" for w in ws]
                lines.append(f"| {method} | {metric} | " + " | ".join(cells) + " |")
        lines.append("")
    text = "\n".join(lines)
    (out / "table.md").write_text(text)
    return text


def fmt(x: float) -> str:
    return f"{x:.3g}" if abs(x) < 1e-2 and x != 0 else f"{x:.3f}"  # 3 decimals, or 3 digits


# --- claims ------------------------------------------------------------------------------


def _get(rows, scen, backend, method, metric, when):
    return next((r for r in rows if (r["scenario"], r["backend"], r["method"], r["metric"],
                                     r["when"]) == (scen, backend, method, metric, when)), None)


def _converges(rows, backend: str, oracle: float | None):
    a = _get(rows, "static", backend, "adaptive", "nrmse", "T")
    first = next((x for w in TIMES if (x := _get(rows, "static", backend, "adaptive", "nrmse", w))),
                 None)
    if not (a and first):
        return None
    best = f" (the RBF oracle's {fmt(oracle)})" if oracle is not None else ""
    return (f"[{backend}] static: the adaptive model converges to the field",
            f"adaptive NRMSE {fmt(first['mean'])} at t = {first['when']:g} s, "
            f"{fmt(a['mean'])} ± {fmt(a['std'])} at T{best}")


def _samples_more(rows, backend: str, scen: str):
    e = _get(rows, scen, backend, "adaptive", "efficiency", "T")
    u = _get(rows, scen, backend, "uniform", "efficiency", "T")
    if not (e and u):
        return None
    return (f"[{backend}] {scen}: the adaptive team samples more where phi is high",
            f"share of samples at phi >= {HIGH:g} max phi: {fmt(e['mean'])} adaptive vs "
            f"{fmt(u['mean'])} uniform; adaptive's higher in {e['wins']} of {e['n']} seeds, "
            f"uniform's in {u['wins']}")


MOVING_CLAIMS = (
    ("moving", "gamma = 0.2: the adaptive method works well (a model at least as good as "
     "uniform sampling's)", "adaptive"),
    ("moving_fast", "gamma = 0.3: the adaptive method breaks down and uniform sampling gives "
     "better models", "uniform"))


def _moving(rows, backend: str, scen: str, label: str, favours: str):
    a = _get(rows, scen, backend, "adaptive", "nrmse", "window")
    u = _get(rows, scen, backend, "uniform", "nrmse", "window")
    if not (a and u):
        return None
    fav, other = (a, u) if favours == "adaptive" else (u, a)
    lo, hi = WINDOW
    return (f"[{backend}] {label}",
            f"NRMSE over [{lo:g} T, {hi:g} T]: {fmt(a['mean'])} ± {fmt(a['std'])} adaptive vs "
            f"{fmt(u['mean'])} ± {fmt(u['std'])} uniform; adaptive's lower in {a['wins']} of "
            f"{a['n']} seeds, uniform's in {u['wins']}")


def claims(rows: list[dict], oracle: dict[str, float] | None = None
           ) -> list[tuple[str, str, str]]:
    """The paper's claims that the paper's scenarios (by name) test, each with what was
    measured of it: (claim, measured), the means and the paired wins of both methods (no
    threshold of ours decides; the reader weighs them). `oracle`: the static field's RBF oracle
    per backend, what no method's model can beat.
    """
    out = []
    for backend in sorted({r["backend"] for r in rows}):
        found = [_converges(rows, backend, (oracle or {}).get(backend))]
        found += [_samples_more(rows, backend, scen) for scen in PAPER]
        found += [_moving(rows, backend, *c) for c in MOVING_CLAIMS]
        out += [c for c in found if c is not None]
    return out


# --- figures -----------------------------------------------------------------------------


def experiment_figures(out: Path, plan: Plan, done: dict[Run, Result], fmt_: str = "png"
                       ) -> list[str]:
    """fig3 for static scenarios, fig4 (trajectories) for each, fig5 for the moving ones."""
    names = []
    for backend in plan.backends:
        moving = []
        for scen, base in plan.base.items():
            by_method = {m: [done[r] for r in sorted(done, key=lambda r: r.seed)
                             if (r.scenario, r.backend, r.method) == (scen, backend, m)]
                         for m in base.methods}
            by_method = {m: rs for m, rs in by_method.items() if rs}
            if not by_method:
                continue
            p = Problem(next(iter(by_method.values()))[0].scenario)
            if p.truth.moving:
                moving.append((f"{scen} (gamma = {p.scenario.field.gamma:g})", by_method))
            else:
                names.append(figures.fig3(out, p, by_method, f"{scen}_{backend}", fmt_))
            names.append(figures.fig4(out, p, by_method, f"trajectories_{scen}_{backend}", fmt_))
        if moving:
            names.append(figures.fig5(out, moving, f"moving_{backend}", fmt_))
    return names


def oracles(done: dict[Run, Result]) -> dict[str, float]:
    """The static field's oracle NRMSE per backend (the same on every run of one field)."""
    return {r.backend: float(x.metrics["oracle"][-1]) for r, x in done.items()
            if r.scenario == "static"}


def results_md(cmd: str, plan: Plan, done: dict[Run, Result], table_md: str, measured: list,
               fig_names: list[str], img_prefix: str, sens_text: str, wall: float,
               reused: int) -> str:
    from ..outputs.files import versions

    v = versions()
    n = len(plan.runs())
    took = f"in {wall / 60:.1f} min" + (f" ({reused} of {n} runs kept from earlier "
                                       "invocations with --resume, each of the same "
                                       "configuration)" if reused else "")
    descr = []
    for name, s in plan.base.items():
        s = replace(s, duration=plan.duration) if plan.duration else s
        descr.append(f"`{name}` (T = {s.duration:g} s, N = {s.team.n_robots}, u_max = "
                     f"{s.team.u_max:g} m/s, f_s = {s.rates.sample_rate:g} Hz, target floor eps "
                     f"= {s.target.floor:g}, tau_f = {s.model.tau_forget:g} s"
                     + (f", gamma = {s.field.gamma:g}" if plan.moving(name) else "") + ")")
    lines = ["# Results: the paper's experiments across seeds", "",
             f"Made by `{cmd}` on {time.strftime('%Y-%m-%d')} {took} "
             f"(mtg_mujoco {v['mtg_mujoco']}, MuJoCo {v['mujoco']}, numpy {v['numpy']}, "
             f"Python {v['python']}).", "",
             "Scenarios " + "; ".join(descr) + f"; seeds 0..{plan.seeds - 1}; dynamics: "
             f"{', '.join(plan.backends)}. `ideal` is the paper's x_dot = u; `mujoco` the "
             "velocity-servo robots with contacts.",
             "", "## The paper's claims, and what was measured", "",
             "| the paper's claim | measured here |", "| --- | --- |"]
    lines += [f"| {c} | {why} |" for c, why in measured]
    lines += ["", "## Figures", ""]
    lines += [f"![{n}]({img_prefix}{n})" for n in fig_names]
    lo, hi = WINDOW
    lines += ["", "## Table", "",
              f"NRMSE over all of A, NRMSE where phi >= {SUPPORT:g} max phi (nrmse_hi), ergodic "
              f"metric vs the true normalised phi (erg_true), share of samples where phi >= "
              f"{HIGH:g} max phi (efficiency). wins = seeds in which the method is strictly "
              "better than every other. On the moving fields the value at T only measures the "
              "s-curve's final jump (both bumps cross the domain's ends at once): read the mean "
              "over "
              f"[{lo:g} T, {hi:g} T].", "", table_md]
    if sens_text:
        lines += ["## Sensitivity to the choices the paper leaves open", "", sens_text]
    return "\n".join(lines) + "\n"


def sensitivity_text(rows: list[dict], sw, shown: str) -> str:
    from ..scenario import plain

    ok = [r for r in rows if r.get("status") == "ok"]
    base = next((r for r in ok if r["setting"] == "base"), None)
    common = ", ".join(f"{k} = {plain(v)}" for k, v in sw.common)
    out = [f"`{shown}`: base `{sw.base_file}` with {common or 'no overrides'}; "
           f"{len(sw.seeds)} seeds, one knob at a time; means over seeds."]
    if base is not None:
        out += ["", "Best value of each knob by NRMSE over the window (the default's "
                f"is {base['nrmse_mean']:.3f}):", ""]
        for ax in sw.axes:
            pts = [r for r in ok if r["setting"].startswith(f"{ax.name}=")]
            if pts:
                b = min(pts, key=lambda r: r["nrmse_mean"])
                out.append(f"- `{ax.key}`: {b['setting']} ({b['nrmse_mean']:.3f}, sampling "
                           f"efficiency {b['efficiency_T']:.3f})")
    out += ["", "| setting | NRMSE window | NRMSE(T) | efficiency(T) | erg vs phi (T) | status |",
            "| --- | --- | --- | --- | --- | --- |"]
    for r in rows:
        if r.get("status") == "ok":
            out.append(f"| {r['setting']} | {r['nrmse_mean']:.3f} ± {r['nrmse_mean_std']:.3f} "
                       f"| {r['nrmse_T']:.3f} | {r['efficiency_T']:.3f} | {r['erg_T']:.3g} | ok |")
        else:
            out.append(f"| {r['setting']} | | | | | {r['status']} |")
    return "\n".join(out) + "\n"
