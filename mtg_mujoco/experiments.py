"""The paper's experiments across seeds (Figs. 3-5), aggregated into figures and tables.

    python -m mtg_mujoco.experiments paper [--seeds 10] [--out DIR] [--duration T]
        [--backends ideal,mujoco] [--jobs J] [--scheduler tcp://host:port] [--resume]
        [--sensitivity scenarios/sensitivity.yaml | --no-sensitivity] [--docs docs]

Runs the three scenarios (static, moving gamma = 0.2, moving gamma = 0.3) for both methods and
every seed, on the local cores or on a Dask cluster (`--scheduler`, needs mtg_mujoco[dask] and
mtg_mujoco installed on the workers). Each run is written to DIR/runs/... as soon as it
finishes (atomically), so an interrupted experiment keeps what it finished and `--resume`
skips it. Then: table.csv, table.md, fig3_*, fig4_*, fig5_*, results.md (and, with --docs, the
same into the repository's docs/RESULTS.md and docs/results/).
"""

from __future__ import annotations

import argparse
import json
import os
import sys
import time
from dataclasses import dataclass
from pathlib import Path

import numpy as np

from .parallel import Failure, report, run_jobs
from .scenario import Scenario, ScenarioError, load_scenario, replace
from .scenario import plain as sc_plain

ROOT = Path(__file__).resolve().parent.parent
SCENARIOS = ("static", "moving", "moving_fast")
METHODS = ("adaptive", "uniform")
TIMES = (30.0, 60.0, 120.0)  # then T and the window mean
METRICS = ("nrmse", "nrmse_hi", "erg_true", "efficiency")
HIGHER_IS_BETTER = {"nrmse": False, "nrmse_hi": False, "erg_true": False, "efficiency": True}


@dataclass(frozen=True)
class Run:
    scenario: str
    backend: str
    method: str
    seed: int

    @property
    def path(self) -> Path:
        name = f"seed{self.seed:03d}.npz"
        return Path("runs") / self.scenario / self.backend / self.method / name


def scenario_for(run: Run, duration: float | None) -> Scenario:
    s = load_scenario(ROOT / "scenarios" / f"{run.scenario}.yaml", seed=run.seed)
    changes = {"dynamics.backend": run.backend, "video.enabled": False}
    if duration is not None:
        changes["duration"] = duration
    return replace(s, **changes)


def run_job(s: Scenario, method: str) -> dict:
    """One run, reduced to what the aggregation and figures need (float32 trajectories)."""
    from .sim import simulate

    r = simulate(s, method, report)
    out = {f"m_{k}": v for k, v in r.metrics.items()}
    out.update(t_s=r.t_s, a_hat=r.a_hat[-1].mean(axis=0), positions=r.positions.astype(np.float32),
               samples=r.samples.astype(np.float32), summary=json.dumps(r.summary()))
    return out


def save_run(path: Path, data: dict) -> None:
    """Write atomically: a finished file is whole, an interrupted one does not exist."""
    path.parent.mkdir(parents=True, exist_ok=True)
    tmp = path.with_name(path.stem + ".part.npz")
    np.savez(tmp, **data)
    os.replace(tmp, path)


def load_run(path: Path) -> dict:
    with np.load(path) as z:
        return {k: z[k] for k in z.files}


# --- aggregation -------------------------------------------------------------------------


def value_at(t_s: np.ndarray, v: np.ndarray, when: float | str, T: float) -> float:
    """A metric at time `when` (the last sample at or before it), at T, or its window mean."""
    if when == "window":
        w = (t_s >= 0.1 * T) & (t_s <= 0.9 * T)
        return float(np.nanmean(v[w]))
    t = T if when == "T" else float(when)
    if t > T + 1e-9:
        return float("nan")
    return float(v[np.searchsorted(t_s, t + 1e-9) - 1])


def whens(T: float) -> list:
    return [t for t in TIMES if t < T] + ["T", "window"]


def aggregate(values: dict[tuple, dict[int, float]]) -> list[dict]:
    """Mean, std and paired wins over seeds.

    values[(scenario, backend, method, metric, when)] = {seed: value}. A method wins a seed when
    it is strictly better than every other method of the same (scenario, backend) on that seed.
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


def collect(out: Path, runs: list[Run]) -> tuple[dict, dict]:
    """Per-run data from the run files; returns (values for `aggregate`, data by run)."""
    values: dict[tuple, dict[int, float]] = {}
    data = {}
    for run in runs:
        d = load_run(out / run.path)
        data[run] = d
        T = float(d["t_s"][-1])
        for metric in METRICS:
            for when in whens(T):
                key = (run.scenario, run.backend, run.method, metric, when)
                values.setdefault(key, {})[run.seed] = value_at(d["t_s"], d[f"m_{metric}"],
                                                               when, T)
    return values, data


def write_table(out: Path, rows: list[dict]) -> str:
    """table.csv (long format) and table.md (one block per scenario and backend)."""
    import csv

    cols = ["scenario", "backend", "method", "metric", "when", "n", "mean", "std", "wins"]
    with open(out / "table.csv", "w", newline="") as f:
        w = csv.DictWriter(f, cols)
        w.writeheader()
        for r in rows:
            w.writerow({k: (f"{r[k]:.6g}" if isinstance(r[k], float) else r[k]) for k in cols})
    lines = []
    blocks = sorted({(r["scenario"], r["backend"]) for r in rows},
                    key=lambda b: (SCENARIOS.index(b[0]) if b[0] in SCENARIOS else 9, b[1]))
    for scen, backend in blocks:
        sub = [r for r in rows if (r["scenario"], r["backend"]) == (scen, backend)]
        ws = list(dict.fromkeys(r["when"] for r in sub))
        ws.sort(key=lambda w: (1, 0) if w == "T" else (2, 0) if w == "window" else (0, float(w)))
        n = sub[0]["n"]
        head = ["method", "metric", *(f"t = {w:g} s" if isinstance(w, float) else
                                     ("t = T" if w == "T" else "[0.1 T, 0.9 T]") for w in ws)]
        lines += [f"#### {scen}, {backend} ({n} seeds: mean ± std (wins))", "",
                  "| " + " | ".join(head) + " |", "|" + " --- |" * len(head)]
        for method in METHODS:
            for metric in METRICS:
                cells = []
                for w in ws:
                    r = next((r for r in sub if (r["method"], r["metric"], r["when"]) ==
                              (method, metric, w)), None)
                    cells.append("" if r is None else
                                 f"{_fmt(r['mean'])} ± {_fmt(r['std'])} ({r['wins']})")
                lines.append(f"| {method} | {metric} | " + " | ".join(cells) + " |")
        lines.append("")
    text = "\n".join(lines)
    (out / "table.md").write_text(text)
    return text


def _fmt(x: float) -> str:
    return f"{x:.3g}" if abs(x) < 1e-2 and x != 0 else f"{x:.3f}"  # 3 decimals, or 3 digits


# --- claims ------------------------------------------------------------------------------


def verdict(expected_wins: int, other_wins: int, n: int, expected_better: bool,
            share: float = 0.7) -> str:
    """supported / contradicted / inconclusive, from paired wins and the means."""
    if expected_better and expected_wins >= share * n:
        return "supported"
    if not expected_better and other_wins >= share * n:
        return "contradicted"
    return "inconclusive"


def claims(rows: list[dict]) -> list[tuple[str, str, str]]:
    """The paper's claims, judged per backend from the aggregated rows: (claim, verdict, why).

    A comparative claim is supported when the method it favours has the better mean and wins
    at least 70% of the paired seeds, contradicted when the other method does, else
    inconclusive.
    """
    def get(scen, backend, method, metric, when):
        return next((r for r in rows if (r["scenario"], r["backend"], r["method"], r["metric"],
                                         r["when"]) == (scen, backend, method, metric, when)),
                    None)

    out = []
    for backend in sorted({r["backend"] for r in rows}):
        a = get("static", backend, "adaptive", "nrmse", "T")
        first = next((get("static", backend, "adaptive", "nrmse", w) for w in TIMES
                      if get("static", backend, "adaptive", "nrmse", w)), None)
        if a and first:
            ok = a["mean"] < 0.15 and a["mean"] < first["mean"]
            out.append((f"[{backend}] static: the adaptive model converges to the field",
                        "supported" if ok else "contradicted",
                        f"adaptive NRMSE {_fmt(first['mean'])} at t = {first['when']:g} s, "
                        f"{_fmt(a['mean'])} ± {_fmt(a['std'])} at T (RBF oracle 0.011)"))
        for scen in SCENARIOS:
            e = get(scen, backend, "adaptive", "efficiency", "T")
            u = get(scen, backend, "uniform", "efficiency", "T")
            if e and u:
                out.append((f"[{backend}] {scen}: the adaptive team samples more where phi "
                            "is high", verdict(e["wins"], u["wins"], e["n"], e["mean"] > u["mean"]),
                            f"share of samples at phi >= 0.5 max phi: {_fmt(e['mean'])} adaptive"
                            f" vs {_fmt(u['mean'])} uniform; higher in {e['wins']} / "
                            f"{u['wins']} of {e['n']} seeds"))
        for scen, label, favours in (
                ("moving", "gamma = 0.2: the adaptive method works well (a model at least as "
                 "good as uniform sampling's)", "adaptive"),
                ("moving_fast", "gamma = 0.3: the adaptive method breaks down and uniform "
                 "sampling gives better models", "uniform")):
            a = get(scen, backend, "adaptive", "nrmse", "window")
            u = get(scen, backend, "uniform", "nrmse", "window")
            if a and u:
                fav, other = (a, u) if favours == "adaptive" else (u, a)
                out.append((f"[{backend}] {label}",
                            verdict(fav["wins"], other["wins"], a["n"],
                                    fav["mean"] <= other["mean"]),
                            f"NRMSE over [0.1 T, 0.9 T]: {_fmt(a['mean'])} ± {_fmt(a['std'])} "
                            f"adaptive vs {_fmt(u['mean'])} ± {_fmt(u['std'])} uniform; lower "
                            f"in {a['wins']} / {u['wins']} of {a['n']} seeds"))
    return out


# --- figures -----------------------------------------------------------------------------


def _band(ax, t, curves, label, color=None):
    c = np.array(curves)
    mean, std = c.mean(0), c.std(0)
    (line,) = ax.plot(t, mean, label=label, color=color)
    ax.fill_between(t, mean - std, mean + std, color=line.get_color(), alpha=0.25, lw=0)


def figures(out: Path, runs: list[Run], data: dict, duration: float | None, dpi: int = 100
            ) -> list[str]:
    import matplotlib

    matplotlib.use("Agg")
    import matplotlib.pyplot as plt

    from .basis import Grid, RBFBasis
    from .field import Truth
    from .scene import robot_color

    names = []
    backends = sorted({r.backend for r in runs})
    seeds = sorted({r.seed for r in runs})
    for backend in backends:
        sel = {(r.scenario, r.method, r.seed): data[r] for r in runs if r.backend == backend}
        if all(("static", m, seeds[0]) in sel for m in METHODS):
            s = scenario_for(Run("static", backend, "adaptive", seeds[0]), duration)
            grid = Grid(*s.domain.size, s.domain.grid)
            rbf = RBFBasis(grid, s.model.n_basis, s.model.width)
            phi = Truth(s.field, s.duration).on_grid(grid, 0.0)
            fig, axes = plt.subplots(1, 4, figsize=(15, 3.5), layout="constrained")
            panels = [("true phi", phi)] + [
                (f"{m} target: final model (seed {seeds[0]})",
                 rbf.evaluate(sel[("static", m, seeds[0])]["a_hat"])) for m in ("uniform",
                                                                                 "adaptive")]
            for ax, (title, img) in zip(axes[:3], panels):
                im = ax.imshow(np.clip(img, 0, None).T, origin="lower", cmap="viridis", vmin=0,
                               vmax=phi.max(), extent=(0, grid.Lx, 0, grid.Ly))
                ax.set_title(title, fontsize=9)
            fig.colorbar(im, ax=axes[:3].tolist(), shrink=0.85)
            for m in METHODS:
                d = [sel[("static", m, k)] for k in seeds if ("static", m, k) in sel]
                _band(axes[3], d[0]["t_s"], [x["m_nrmse"] for x in d], m)
            axes[3].plot(d[0]["t_s"], d[0]["m_oracle"], "k:", label="oracle")
            axes[3].set(xlabel="t [s]", ylabel="NRMSE", ylim=(0, 1.05))
            axes[3].set_title(f"NRMSE, mean ± std over {len(seeds)} seeds", fontsize=9)
            axes[3].legend(fontsize=8)
            name = f"fig3_static_{backend}.png"
            fig.savefig(out / name, dpi=dpi)
            plt.close(fig)
            names.append(name)

            fig, axes = plt.subplots(1, 2, figsize=(9, 4.4), layout="constrained")
            for ax, m in zip(axes, ("uniform", "adaptive")):
                d = sel[("static", m, seeds[0])]
                ax.contour(grid.xs, grid.ys, phi.T, levels=5, colors="0.6", linewidths=0.6)
                for i in range(d["positions"].shape[1]):
                    ax.plot(d["positions"][:, i, 0], d["positions"][:, i, 1], lw=0.6,
                            color=robot_color(i))
                ax.plot(d["samples"][..., 0].ravel(), d["samples"][..., 1].ravel(), ".",
                        color="red", ms=1.2)
                ax.set(xlim=(0, grid.Lx), ylim=(0, grid.Ly), aspect="equal")
                ax.set_title(f"{m} target: trajectories, samples in red (seed {seeds[0]})",
                             fontsize=9)
            name = f"fig4_trajectories_{backend}.png"
            fig.savefig(out / name, dpi=dpi)
            plt.close(fig)
            names.append(name)
        moving = [sc for sc in ("moving", "moving_fast")
                  if all((sc, m, seeds[0]) in sel for m in METHODS)]
        if moving:
            fig, axes = plt.subplots(1, len(moving), figsize=(6 * len(moving), 3.6),
                                     squeeze=False, layout="constrained")
            for ax, sc in zip(axes[0], moving):
                gamma = scenario_for(Run(sc, backend, "adaptive", seeds[0]), duration).field.gamma
                for m in METHODS:
                    d = [sel[(sc, m, k)] for k in seeds if (sc, m, k) in sel]
                    _band(ax, d[0]["t_s"], [x["m_nrmse"] for x in d], m)
                ax.set(xlabel="t [s]", ylabel="NRMSE", ylim=(0, 1.5))
                ax.set_title(f"moving field, gamma = {gamma:g}: mean ± std, {len(seeds)} seeds",
                             fontsize=9)
                ax.legend(fontsize=8)
            name = f"fig5_moving_{backend}.png"
            fig.savefig(out / name, dpi=dpi)
            plt.close(fig)
            names.append(name)
    return names


# --- the command -------------------------------------------------------------------------


def results_md(args, runs, table_md, verdicts, fig_names, img_prefix, sens_text, wall,
               reused: int = 0) -> str:
    from .report import versions

    v = versions()
    cmd = "python -m mtg_mujoco.experiments " + " ".join(a for a in args.argv if a != "--resume")
    took = f"in {wall / 60:.1f} min" + (f" ({reused} of {len(runs)} runs kept from an earlier, "
                                       "identical invocation with --resume)" if reused else "")
    seeds = sorted({r.seed for r in runs})
    lines = ["# Results: the paper's experiments across seeds", "",
             f"Made by `{cmd}` on {time.strftime('%Y-%m-%d')} {took} "
             f"(mtg_mujoco {v['mtg_mujoco']}, MuJoCo {v['mujoco']}, numpy {v['numpy']}, "
             f"Python {v['python']}).", "",
             f"Scenarios `static`, `moving` (gamma = 0.2), `moving_fast` (gamma = 0.3) with their "
             f"defaults (T = {args.duration or 300:g} s, N = 4, u_max = 1 m/s, f_s = 2 Hz, "
             f"target floor eps = 0.01, tau_f = inf static / 20 s moving), both methods, "
             f"seeds {seeds[0]}..{seeds[-1]}, dynamics: {', '.join(args.backends)}. "
             "`ideal` is the paper's x_dot = u; `mujoco` the velocity-servo robots with contacts.",
             "", "## Claims", "", "| claim | verdict | evidence |", "| --- | --- | --- |"]
    lines += [f"| {c} | **{v_}** | {why} |" for c, v_, why in verdicts]
    lines += ["", "## Figures", ""]
    lines += [f"![{n}]({img_prefix}{n})" for n in fig_names]
    lines += ["", "## Table", "",
              "NRMSE over all of A, NRMSE where phi >= 0.1 max phi (nrmse_hi), ergodic metric vs "
              "the true normalised phi (erg_true), share of samples where phi >= 0.5 max phi "
              "(efficiency). wins = seeds in which the method is strictly better than the "
              "other. On the moving fields the value at T only measures the s-curve's final "
              "jump (both bumps cross the domain's ends at once): read the window mean.", "",
              table_md]
    if sens_text:
        lines += ["## Sensitivity to the choices the paper leaves open", "", sens_text]
    return "\n".join(lines) + "\n"


def _shown(path: str | Path) -> str:
    p = Path(path).resolve()
    return str(p.relative_to(ROOT)) if p.is_relative_to(ROOT) else str(path)


def sensitivity_text(rows: list[dict], sw) -> str:
    ok = [r for r in rows if r.get("status") == "ok"]
    base = next((r for r in ok if r["setting"] == "base"), None)
    common = ", ".join(f"{k} = {sc_plain(v)}" for k, v in sw.common)
    out = [f"`{_shown(sw.source)}`: base `{sw.base_file}` with {common or 'no overrides'}; "
           f"{len(sw.seeds)} seeds, one knob at a time; means over seeds."]
    if base is not None:
        out += ["", "Best value of each knob by NRMSE over [0.1 T, 0.9 T] (the default's "
                f"is {base['nrmse_mean']:.3f}):", ""]
        for ax in sw.axes:
            pts = [r for r in ok if r["setting"].startswith(f"{ax.name}=")]
            if pts:
                b = min(pts, key=lambda r: r["nrmse_mean"])
                out.append(f"- `{ax.key}`: {b['setting']} ({b['nrmse_mean']:.3f}, sampling "
                           f"efficiency {b['efficiency_T']:.3f})")
    head = "| setting | NRMSE window | NRMSE(T) | efficiency(T) | erg vs phi (T) | status |"
    out += ["", head, "| --- | --- | --- | --- | --- | --- |"]
    for r in rows:
        if r.get("status") == "ok":
            out.append(f"| {r['setting']} | {r['nrmse_mean']:.3f} | {r['nrmse_T']:.3f} | "
                       f"{r['efficiency_T']:.3f} | {r['erg_T']:.3g} | ok |")
        else:
            out.append(f"| {r['setting']} | | | | | {r['status']} |")
    return "\n".join(out) + "\n"


def parse_args(argv):
    p = argparse.ArgumentParser(prog="python -m mtg_mujoco.experiments",
                                description=__doc__.split("\n\n")[0])
    sub = p.add_subparsers(dest="command", required=True)
    q = sub.add_parser("paper", help="the paper's three scenarios, both methods, many seeds")
    q.add_argument("--seeds", type=int, default=10, help="seeds 0..N-1 (default 10)")
    q.add_argument("--out", type=Path, default=None, help="results folder (default results/paper)")
    q.add_argument("--duration", type=float, default=None,
                   help="override T [s] (tests, quick looks)")
    q.add_argument("--backends", default="ideal,mujoco", help="comma list of ideal, mujoco")
    q.add_argument("--scenarios", default=",".join(SCENARIOS), help="comma list")
    q.add_argument("--jobs", type=int, default=None, help="local worker processes")
    q.add_argument("--scheduler", default=None, help="Dask scheduler address, e.g. tcp://host:8786")
    q.add_argument("--resume", action="store_true", help="keep finished runs in DIR, run the rest")
    q.add_argument("--sensitivity", type=Path, default=ROOT / "scenarios" / "sensitivity.yaml",
                   help="sweep file of the sensitivity study")
    q.add_argument("--no-sensitivity", action="store_true", help="skip the sensitivity study")
    q.add_argument("--docs", type=Path, default=None,
                   help="also write DOCS/RESULTS.md and DOCS/results/*.png")
    args = p.parse_args(argv)
    args.argv = list(argv) if argv is not None else sys.argv[1:]
    args.backends = [b.strip() for b in args.backends.split(",") if b.strip()]
    args.scenarios = [x.strip() for x in args.scenarios.split(",") if x.strip()]
    return args


def main(argv: list[str] | None = None) -> int:
    from .run import Progress

    args = parse_args(argv)
    bad = ([b for b in args.backends if b not in ("ideal", "mujoco")] or
           [x for x in args.scenarios if x not in SCENARIOS])
    if bad or args.seeds < 1 or (args.duration is not None and args.duration <= 0):
        print(f"error: expected --backends from ideal, mujoco, --scenarios from "
              f"{', '.join(SCENARIOS)}, --seeds >= 1 and --duration > 0; got {bad or ''}",
              file=sys.stderr)
        return 2
    out = args.out or Path("results") / "paper"
    if out.exists() and not args.resume and any(out.iterdir()):
        print(f"error: --out: expected a new folder (or --resume), got '{out}'", file=sys.stderr)
        return 2
    runs = [Run(sc, b, m, k) for sc in args.scenarios for b in args.backends for m in METHODS
            for k in range(args.seeds)]
    try:
        scen = {r: scenario_for(r, args.duration) for r in runs}
        sw = None
        if not args.no_sensitivity:
            from .sweep import load_sweep

            sw = load_sweep(args.sensitivity)
    except ScenarioError as e:
        print(f"error: {e}", file=sys.stderr)
        return 2
    out.mkdir(parents=True, exist_ok=True)
    todo = [r for r in runs if not (args.resume and (out / r.path).exists())]
    print(f"{len(runs)} runs, {len(runs) - len(todo)} already done", file=sys.stderr)
    wall = time.perf_counter()

    def keep(i: int, res) -> None:
        if not isinstance(res, Failure):
            save_run(out / todo[i].path, res)

    progress = Progress([f"{r.scenario}/{r.backend}/{r.method}/{r.seed}" for r in todo])
    results = run_jobs(run_job, [(scen[r], r.method) for r in todo], args.jobs, progress,
                       capture=True, on_result=keep, scheduler=args.scheduler)
    progress.end()
    failed = [(r, res) for r, res in zip(todo, results) if isinstance(res, Failure)]
    for r, res in failed:
        print(f"failed: {r}: {res.error}", file=sys.stderr)
    done = [r for r in runs if (out / r.path).exists()]
    values, data = collect(out, done)
    rows = aggregate(values)
    table_md = write_table(out, rows)
    fig_names = figures(out, done, data, args.duration)
    verdicts = claims(rows)
    sens = ""
    if sw is not None:
        from .sweep import run_sweep, write_outputs

        progress = Progress([])
        srows, traces = run_sweep(sw, args.jobs, progress, scheduler=args.scheduler,
                                  store=out / "sensitivity" / "runs")
        progress.end()
        (out / "sensitivity").mkdir(exist_ok=True)
        write_outputs(out / "sensitivity", sw, srows, traces, 0.0)
        sens = sensitivity_text(srows, sw)
    wall = time.perf_counter() - wall
    reused = len(runs) - len(todo)
    text = results_md(args, runs, table_md, verdicts, fig_names, "", sens, wall, reused)
    (out / "results.md").write_text(text)
    if args.docs is not None:  # the same figures, lighter, beside the repository's RESULTS.md
        img = args.docs / "results"
        img.mkdir(parents=True, exist_ok=True)
        figures(img, done, data, args.duration, dpi=72)
        (args.docs / "RESULTS.md").write_text(
            results_md(args, runs, table_md, verdicts, fig_names, "results/", sens, wall, reused))
    for c, v, why in verdicts:
        print(f"{v:>14}  {c}: {why}")
    print(f"results folder: {out}")
    return 1 if failed else 0


if __name__ == "__main__":
    sys.exit(main())
