"""Which method should a team run? Every coverage method on the paper's fields and on seeded
random fields, on both robot backends, over seeds: a ranking, Pareto plots and NRMSE(t).

Runs go through the experiments' plan, store and workers (resumable, Dask or local). Random
fields are the scenario `random` with `field.seed` 0..F-1 (names random00, random01, ...) and are
ranked as one group: a pair is one (field, seed), so the paired wins count over F x seeds.
"""

from __future__ import annotations

import math
import time
from pathlib import Path
from typing import NamedTuple

import numpy as np

from ..core.metrics import BLOCKS, HIGH, REACH, STUCK, SUPPORT, WINDOW, window
from ..core.safety import pair_distances
from ..outputs import style
from ..outputs.files import versions, write_csv
from ..problem import Problem
from ..registry import METHODS
from ..result import Result
from ..scenario import resolve
from .bodies import bodies_md
from .experiments import PAPER, Plan, Run, fmt, value_at

SCENARIOS = PAPER  # the methods are benchmarked on the paper's fields (and random ones)
RANDOM = "random"  # the packaged scenario the random fields are drawn from
GOOD = 0.1  # time until the model is this good: NRMSE <= GOOD
# metric -> (label, higher is better; None: a cost or a fact, not ranked by wins)
METRICS = {
    "nrmse": ("NRMSE, window mean", False),
    "nrmse_hi": (f"NRMSE where phi >= {SUPPORT:g} max, window mean", False),
    "efficiency": (f"share of samples at phi >= {HIGH:g} max (at T)", True),
    "t_good": (f"time until NRMSE <= {GOOD:g} [s]", False),
    "erg_true": ("ergodic metric vs phi, window mean", False),
    "distance": ("distance per robot [m]", None),
    "contact": ("share of time in contact", False),
    "min_distance": ("closest centres [m]", None),
    "coverage_1m": (f"share of free cells within {REACH:g} m of a path (at T)", True),
    "block_tv": (f"TV of time share vs target mass, {BLOCKS}x{BLOCKS} blocks", False),
    "stuck_time": (f"share of robot-time below {STUCK:g} u_max", False),
    "wall_contact": ("share of time on a wall", False),
}
SPREAD = ("coverage_1m", "block_tv", "stuck_time", "wall_contact")  # NaN in older records


def make_plan(scenarios: list[str], fields: int, backends: list[str], seeds: int,
              duration: float | None, methods: tuple[str, ...],
              random_file: str = RANDOM, variants: dict[str, dict] | None = None,
              family: str | None = None, only: dict[str, tuple[str, ...]] | None = None,
              field_seeds: int | None = None, common: dict | None = None) -> Plan:
    """The scenarios, then `fields` fields: random ones (field seeds 0..fields-1 of
    `random_file`), or with `family` its members 0..fields-1 on `random_file`'s settings; the
    fields run `field_seeds` seeds each (None: `seeds`), variants only of their `only` methods;
    `common`: changes of every run (--set)."""
    sources = {resolve(n).stem: resolve(n) for n in scenarios}
    changes = {}
    for k in range(fields):
        name = f"{family or 'random'}{k:02d}"
        sources[name] = resolve(random_file)
        changes[name] = {"field.seed": k} if family is None else \
            {"field.kind": "family", "field.family": family, "field.index": k}
    seeds_of = {n: field_seeds for n in changes} if field_seeds is not None else {}
    return Plan(sources, backends, seeds, duration, methods, changes, variants or {}, only or {},
                seeds_of, common or {})


FIELD_GROUPS = ("random", "train", "test")  # fields that rank together, by the name's stem


def group(scenario: str) -> str:
    """The random fields rank together, and so do a family's members; every other scenario by
    itself."""
    for stem in FIELD_GROUPS:
        tail = scenario.removeprefix(stem)
        if scenario != tail and tail.isdigit():
            return stem
    return scenario


def run_values(r: Result) -> dict[str, float]:
    T = r.scenario.duration
    good = np.nonzero(r.metrics["nrmse"] <= GOOD)[0]
    return {
        "nrmse": value_at(r.t_s, r.metrics["nrmse"], "window", T),
        "nrmse_hi": value_at(r.t_s, r.metrics["nrmse_hi"], "window", T),
        "efficiency": float(r.metrics["efficiency"][-1]),
        "erg_true": value_at(r.t_s, r.metrics["erg_true"], "window", T),
        "t_good": float(r.t_s[good[0]]) if len(good) else math.inf,
        "distance": r.tracking["path_length"],
        "contact": r.tracking["contact"],
        "min_distance": r.tracking["min_distance"] if "min_distance" in r.tracking
        else float(pair_distances(r.positions).min()),  # one robot, or a record made before
        **{k: r.tracking.get(k, math.nan) for k in SPREAD},
    }


def collect(done: dict[Run, Result]) -> dict[tuple, dict[tuple, float]]:
    """values[(group, backend, method, metric)] = {(scenario, seed): value}."""
    values: dict[tuple, dict[tuple, float]] = {}
    for run, r in done.items():
        for metric, v in run_values(r).items():
            key = (group(run.scenario), run.backend, run.label, metric)
            values.setdefault(key, {})[(run.scenario, run.seed)] = v
    return values


def _wins(values, key, pairs) -> int:
    g, b, m, metric = key
    higher = METRICS[metric][1]
    if higher is None:
        return 0
    rivals = [v for (g2, b2, m2, k2), v in values.items()
              if (g2, b2, k2) == (g, b, metric) and m2 != m]
    wins = 0
    for pair, x in pairs.items():
        others = [o[pair] for o in rivals if pair in o]
        if others and not math.isnan(x):
            wins += bool(x > max(others) if higher else x < min(others))
    return wins


def aggregate(values: dict[tuple, dict[tuple, float]]) -> list[dict]:
    """Per (group, backend, method, metric): n, mean, std, median, the share of finite values
    (t_good is inf where NRMSE never reached GOOD) and the paired wins (strictly best)."""
    rows = []
    for key, pairs in sorted(values.items()):
        v = np.array(list(pairs.values()), float)
        fin = v[np.isfinite(v)]
        rows.append({"group": key[0], "backend": key[1], "method": key[2], "metric": key[3],
                     "n": len(v), "mean": float(fin.mean()) if len(fin) else math.inf,
                     "std": float(fin.std(ddof=1)) if len(fin) > 1 else 0.0,
                     "median": float(np.median(v)), "reached": len(fin) / len(v),
                     "wins": _wins(values, key, pairs)})
    return rows


COLS = ["group", "backend", "method", "metric", "n", "mean", "std", "median", "reached", "wins"]


def blocks(rows: list[dict], order: list[str]) -> list[tuple[str, str]]:
    keys = {(r["group"], r["backend"]) for r in rows}
    return sorted(keys, key=lambda b: (order.index(b[0]) if b[0] in order else len(order), b))


def ranking(rows: list[dict], g: str, b: str) -> list[str]:
    """Methods of (group, backend) from the lowest window NRMSE up."""
    sub = [r for r in rows if (r["group"], r["backend"], r["metric"]) == (g, b, "nrmse")]
    return [r["method"] for r in sorted(sub, key=lambda r: r["mean"])]


def _cell(r: dict) -> str:
    wins = f" ({r['wins']})" if METRICS[r["metric"]][1] is not None else ""
    if r["metric"] == "t_good":
        if r["reached"] < 0.5:
            return f"never in {r['n'] - round(r['reached'] * r['n'])} of {r['n']}{wins}"
        return f"{r['median']:.0f} s median{wins}"
    return f"{fmt(r['mean'])} ± {fmt(r['std'])}{wins}"


def write_ranking(out: Path, rows: list[dict], order: list[str]) -> str:
    """ranking.csv (long format) and ranking.md (one table per group and backend)."""
    write_csv(out / "ranking.csv", COLS, [[r[k] for k in COLS] for r in rows])
    lines = []
    for g, b in blocks(rows, order):
        cell = {(r["method"], r["metric"]): r for r in rows if (r["group"], r["backend"]) == (g, b)}
        n = cell[(ranking(rows, g, b)[0], "nrmse")]["n"]
        lines += [f"#### {g}, {b} ({n} runs per method: mean ± std (paired wins; distance "
                  "and closest approach are not ranked))", "",
                  "| rank | method | " + " | ".join(v[0] for v in METRICS.values()) + " |",
                  "| --- " * (len(METRICS) + 2) + "|"]
        for i, m in enumerate(ranking(rows, g, b), 1):
            lines.append(f"| {i} | {m} | " + " | ".join(_cell(cell[(m, k)]) for k in METRICS)
                         + " |")
        lines.append("")
    text = "\n".join(lines)
    (out / "ranking.md").write_text(text)
    return text


def pareto(points: dict[str, tuple[float, float]]) -> list[str]:
    """Methods no other beats on both lower NRMSE and higher efficiency."""
    return [m for m, (e, n) in points.items()
            if not any(e2 >= e and n2 <= n and (e2, n2) != (e, n)
                       for m2, (e2, n2) in points.items() if m2 != m)]


def _mean(rows, g, b, m, metric) -> float:
    return next(r["mean"] for r in rows
                if (r["group"], r["backend"], r["method"], r["metric"]) == (g, b, m, metric))


def findings(rows: list[dict], order: list[str]) -> list[str]:
    """Plain sentences from the data: who is best where, and the Pareto set."""
    out = []
    for g, b in blocks(rows, order):
        rank = ranking(rows, g, b)
        r0 = next(r for r in rows if (r["group"], r["backend"], r["method"], r["metric"])
                  == (g, b, rank[0], "nrmse"))
        eff = max(rank, key=lambda m: _mean(rows, g, b, m, "efficiency"))
        front = pareto({m: (_mean(rows, g, b, m, "efficiency"), _mean(rows, g, b, m, "nrmse"))
                        for m in rank})
        out.append(f"**{g}, {b}**: lowest window NRMSE **{rank[0]}** ({fmt(r0['mean'])}, "
                   f"strictly best in {r0['wins']} of {r0['n']} paired runs), then "
                   f"{', '.join(rank[1:])}; most samples where phi is high: {eff} "
                   f"({fmt(_mean(rows, g, b, eff, 'efficiency'))}); Pareto set (NRMSE vs "
                   f"efficiency): {', '.join(front)}.")
    return out


def gaps_against_uniform(values: dict, backend: str) -> list[str]:
    """gaps against uniform on static and moving: paired NRMSE wins and the efficiency ratio."""
    out = []
    for g in ("static", "moving"):
        gp = values.get((g, backend, "gaps", "nrmse"))
        up = values.get((g, backend, "uniform", "nrmse"))
        ge = values.get((g, backend, "gaps", "efficiency"))
        ue = values.get((g, backend, "uniform", "efficiency"))
        if not (gp and up and ge and ue):
            continue
        pairs = [k for k in gp if k in up]
        below = sum(gp[k] < up[k] for k in pairs)
        ratio = np.mean(list(ge.values())) / np.mean(list(ue.values()))
        out.append(f"{g}, {backend}: gaps' window NRMSE below uniform's in {below} of "
                   f"{len(pairs)} seeds, sampling where phi >= {HIGH:g} max phi {ratio:.2f}x as "
                   "often as uniform.")
    return out


RIVALS = ("uniform", "lawnmower")  # what every candidate on unseen fields is held against
UNSEEN_HEADING = "## On fields it has never seen"


def _below(a: dict, b: dict) -> tuple[int, int]:
    """(pairs on which a < b, pairs both have)."""
    pairs = [k for k in a if k in b]
    return sum(a[k] < b[k] for k in pairs), len(pairs)


def _unseen_row(values: dict, g: str, b: str, m: str, paper: list[str]
                ) -> tuple[list[str], dict[str, float]]:
    """One candidate's cells in the unseen-fields table, and its shares: below each rival and
    at high phi against uniform's."""
    u = RIVALS[0]
    n = np.array(list(values[(g, b, m, "nrmse")].values()))
    share = np.mean(list(values[(g, b, m, "efficiency")].values()))
    ratio = share / np.mean(list(values[(g, b, u, "efficiency")].values()))
    cells = [f"{fmt(n.mean())} ± {fmt(n.std(ddof=1) if len(n) > 1 else 0.0)}"]
    shares = {"share": ratio}
    for rival in RIVALS:
        if m == rival:
            cells.append("")
            continue
        k, t = _below(values[(g, b, m, "nrmse")], values[(g, b, rival, "nrmse")])
        shares[rival] = k / t
        cells.append(f"{k} of {t} ({k / t:.0%})")
    cells.append(f"{fmt(share)} ({ratio:.2f}x)")
    for f in paper:
        k, t = _below(values[(f, b, m, "nrmse")], values[(f, b, u, "nrmse")]) \
            if m != u else (0, 0)
        cells.append(f"{k} of {t}" if m != u else "")
    return cells, shares


def unseen_md(plan: Plan, values: dict) -> list[str]:
    """Every candidate (each method and variant but the rivals) on a family's fields, per
    backend: window NRMSE, paired (field, seed) wins against uniform and the lawnmower, the
    share of samples where phi >= HIGH max against uniform's, and, where the plan ran them, the
    candidate against uniform on the paper's static and moving fields."""
    fam = [g for g in ("test", "train") if any(group(n) == g for n in plan.base)]
    if not fam:
        return []
    g = fam[0]
    base = list(RIVALS)
    head = UNSEEN_HEADING if g == "test" else "## On the training fields"
    u, lm = RIVALS
    lines = ["", head, "",
             f"On the `{g}` family, each candidate against {u} and the {lm}: its window NRMSE "
             "(mean ± std over the paired (field, seed) runs), the runs in which it is below "
             f"each, its share of samples where phi >= {HIGH:g} max (and that against {u}'s), "
             f"and, where they were run, the seeds in which it is below {u} on the paper's "
             "static and moving fields, on each backend. Each row is one candidate (a method, "
             "or a method with the settings after its +); the trade-off curve is the Pareto "
             "figure's family panel.", ""]
    for b in plan.backends:
        labels = sorted({m for (g2, b2, m, k) in values if (g2, b2, k) == (g, b, "nrmse")},
                        key=lambda m: np.mean(list(values[(g, b, m, "nrmse")].values())))
        if not all((g, b, m, "nrmse") in values for m in base):
            continue
        paper = [f for f in ("static", "moving")
                 if all((f, b, m, "nrmse") in values for m in labels if m not in base)
                 and (f, b, u, "nrmse") in values]
        lines += [f"#### {g}, {b}", "",
                  "| candidate | window NRMSE | below uniform | below lawnmower | share at "
                  f"phi >= {HIGH:g} max (x uniform) |"
                  + "".join(f" {f}: below uniform |" for f in paper),
                  "| --- " * (5 + len(paper)) + "|"]
        rows = [(m, *_unseen_row(values, g, b, m, paper)) for m in labels]
        lines += [f"| {m} | " + " | ".join(cells) + " |" for m, cells, _ in rows]
        lines += ["", f"On {b}: " + _leaders([(m, s) for m, _, s in rows if m not in base])
                  + ("" if paper else " (The paper's fields were not run here.)"), ""]
    return lines[:-1]


def _leaders(rows: list[tuple[str, dict[str, float]]]) -> str:
    """Which candidate is below each rival most often, and samples most where phi is high."""
    if not rows:
        return "no candidate beside the rivals."
    parts = []
    for key, what in ((RIVALS[0], f"below {RIVALS[0]}"), (RIVALS[1], f"below the {RIVALS[1]}")):
        m, s = max(rows, key=lambda r: r[1].get(key, -1.0))
        parts.append(f"most often {what}, {m} ({s[key]:.0%} of the runs)")
    m, s = max(rows, key=lambda r: r[1]["share"])
    parts.append(f"the highest share where phi is high, {m} ({s['share']:.2f}x uniform's)")
    return "; ".join(parts) + "."


SPLIT = 0.3  # early [WINDOW[0] T, SPLIT T] against late [SPLIT T, WINDOW[1] T]


def unseen_why(plan: Plan, done: dict[Run, Result]) -> list[str]:
    """Where each candidate's paired wins over uniform come from, on a family's fields: static
    members against moving ones, the early window against the late one, and NRMSE at T (the
    model each design ends with)."""
    from ..core.families import member

    fam = [g for g in ("test", "train") if any(group(n) == g for n in plan.base)]
    if not fam:
        return []
    g, lo, hi = fam[0], *WINDOW
    parts: dict[tuple, dict[tuple, tuple]] = {}  # (backend, label) -> {(field, seed): ...}
    moving = {}
    for run, r in done.items():
        if group(run.scenario) != g:
            continue
        if run.scenario not in moving:
            f = r.scenario.field
            moving[run.scenario] = member(g, f.index, r.scenario.duration,
                                          r.scenario.domain.size).moving
        T, t, n = r.scenario.duration, r.t_s, r.metrics["nrmse"]
        early = n[(t >= lo * T) & (t <= SPLIT * T)].mean()
        late = n[(t >= SPLIT * T) & (t <= hi * T)].mean()
        whole = n[window(t, T)].mean()
        parts.setdefault((run.backend, run.label), {})[(run.scenario, run.seed)] = (
            whole, early, late, n[-1])
    lines = []
    for b in plan.backends:
        base = parts.get((b, "uniform"))
        labels = [m for (b2, m) in parts if b2 == b and m not in ("uniform", "lawnmower")]
        if base is None or not labels:
            continue
        lines += ["", f"Where the wins over uniform come from ({g}, {b}): paired runs below "
                  f"uniform on the static and the moving members (window NRMSE), in the early "
                  f"window [{lo:g} T, {SPLIT:g} T] and the late one [{SPLIT:g} T, {hi:g} T], and "
                  "at T (the model each run ends with).", "",
                  "| candidate | static members | moving members | early window | late window "
                  "| at T |", "| --- " * 6 + "|"]
        for m in labels:
            mine = parts[(b, m)]
            pairs = [k for k in mine if k in base]
            cells = []
            for sel in (False, True):
                ks = [k for k in pairs if moving[k[0]] == sel]
                w = sum(mine[k][0] < base[k][0] for k in ks)
                cells.append(f"{w} of {len(ks)}")
            for j in (1, 2, 3):
                w = sum(mine[k][j] < base[k][j] for k in pairs)
                cells.append(f"{w} of {len(pairs)}")
            lines.append(f"| {m} | " + " | ".join(cells) + " |")
    return lines


def _span(lines: list[str], heading: str) -> tuple[int, int] | None:
    """Where `heading`'s section lies in `lines`: [i, j), up to the next heading of its level."""
    if heading not in lines:
        return None
    i = lines.index(heading)
    level = heading.split(" ")[0] + " "
    return i, next((k for k in range(i + 1, len(lines)) if lines[k].startswith(level)),
                   len(lines))


def section(text: str, heading: str) -> list[str]:
    """`heading`'s section of `text` (its lines, the heading first), or [] if it has none."""
    lines = text.split("\n")
    span = _span(lines, heading)
    return lines[span[0]:span[1]] if span else []


def splice(text: str, heading: str, section: list[str]) -> str:
    """`text` with its `heading` section (up to the next heading of that level) replaced by
    `section`, or with `section` put before its "## Figures" (or at its end); one blank line
    on either side."""
    lines = text.split("\n")
    body = list(section)
    while body and body[-1] == "":
        body.pop()
    span = _span(lines, heading)
    if span is None:
        span = (lines.index("## Figures"),) * 2 if "## Figures" in lines else (len(lines),) * 2
    i, j = span
    while i > 0 and lines[i - 1] == "":
        i -= 1
    while body and body[0] == "":
        body.pop(0)
    return "\n".join(lines[:i] + [""] + body + [""] + lines[j:])


# --- figures -----------------------------------------------------------------------------


def palette(rows: list[dict]) -> dict[str, str]:
    """One colour per method (and variant) in every panel and figure."""
    return {m: f"C{k % 10}" for k, m in enumerate(dict.fromkeys(r["method"] for r in rows))}


def pareto_figure(out: Path, rows: list[dict], values: dict, backend: str, order: list[str],
                  fmt_: str) -> str:
    """NRMSE (window mean) against efficiency per group: each run faint, the means with +-1 std."""
    groups = [g for g, b in blocks(rows, order) if b == backend]
    colors = palette(rows)
    fig, axes = style.figure(len(groups), width=4.0, height=3.6)
    for ax, g in zip(axes[0], groups):
        for m in ranking(rows, g, backend):
            n, e = values[(g, backend, m, "nrmse")], values[(g, backend, m, "efficiency")]
            pairs = list(n)
            color = colors[m]
            ax.scatter([e[k] for k in pairs], [n[k] for k in pairs], s=6, alpha=0.25,
                       color=color, lw=0)
            row = {r["metric"]: r for r in rows
                   if (r["group"], r["backend"], r["method"]) == (g, backend, m)}
            ax.errorbar(row["efficiency"]["mean"], row["nrmse"]["mean"],
                        xerr=row["efficiency"]["std"], yerr=row["nrmse"]["std"], fmt="o",
                        color=color, capsize=3, label=m)
        ax.set(title=f"{g} ({len(pairs)} runs per method)", xlabel=METRICS["efficiency"][0],
               ylabel=METRICS["nrmse"][0] + " [-]", yscale="log")
        style.plain_log(ax.yaxis)
    style.legend(axes[0, -1])
    fig.suptitle(f"{backend}: lower left is worse sampling, lower right better on both "
                 "(a good model from samples where phi is high)")
    return style.save(fig, out, f"pareto_{backend}", fmt_)


def nrmse_figure(out: Path, done: dict[Run, Result], rows: list[dict], backend: str,
                 order: list[str], fmt_: str) -> str:
    groups = [g for g, b in blocks(rows, order) if b == backend]
    colors = palette(rows)
    fig, axes = style.figure(len(groups), width=4.0, height=3.4)
    for ax, g in zip(axes[0], groups):
        for m in ranking(rows, g, backend):
            rs = [r for run, r in sorted(done.items(), key=lambda kv: kv[0].name)
                  if (group(run.scenario), run.backend, run.label) == (g, backend, m)]
            style.band(ax, rs[0].t_s, [r.metrics["nrmse"] for r in rs], m, color=colors[m],
                       counted=False)
        style.metric_axes(ax, "nrmse")
        ax.set_title(f"{g}: mean ± std of {len(rs)} runs per method")
    style.legend(axes[0, -1])
    return style.save(fig, out, f"nrmse_{backend}", fmt_)


def figures(out: Path, plan: Plan, done, rows, values, fmt_: str = "png") -> list[str]:
    order = group_order(plan)
    names = []
    for b in plan.backends:
        if any(r["backend"] == b for r in rows):
            names.append(pareto_figure(out, rows, values, b, order, fmt_))
            names.append(nrmse_figure(out, done, rows, b, order, fmt_))
    return names


def group_order(plan: Plan) -> list[str]:
    return list(dict.fromkeys(group(n) for n in plan.base))


def methods_md(cmd: str, plan: Plan, rows: list[dict], values: dict, table: str,
               fig_names: list[str], img_prefix: str, wall: float, reused: int,
               done: dict[Run, Result], title: str = "Methods: which one should a team run?",
               everything: dict[Run, Result] | None = None) -> str:
    """The report's text from the runs `done` (`everything`: with the bodies' runs, which
    have their own section)."""
    v = versions()
    order = group_order(plan)
    n_runs = len(plan.runs())
    took = f"in {wall / 60:.1f} min" + (f" ({reused} of {n_runs} runs kept from earlier "
                                       "invocations with --resume, each of the same "
                                       "configuration)" if reused else "")
    fields = sum(group(n) == "random" for n in plan.base)
    members = {g: sum(group(n) == g for n in plan.base) for g in ("train", "test")}
    on = [", ".join(g for g in order if g not in FIELD_GROUPS)] * any(
        g not in FIELD_GROUPS for g in order)
    on += [f"{fields} random fields (`scenarios/random.yaml`, field seeds 0..{fields - 1}, "
           "ranked together)"] * bool(fields)
    on += [f"the `{g}` family's members 0..{k - 1} (`field.kind: family`, ranked together)"
           for g, k in members.items() if k]
    lo, hi = WINDOW
    lines = [f"# {title}", "",
             f"Made by `{cmd}` on {time.strftime('%Y-%m-%d')} {took} (mtg_mujoco "
             f"{v['mtg_mujoco']}, MuJoCo {v['mujoco']}, numpy {v['numpy']}, Python "
             f"{v['python']}): {n_runs} runs.", "",
             f"Methods {', '.join(next(iter(plan.base.values())).methods)}"
             + "".join(f", {'each' if v not in plan.only else ' and '.join(plan.only[v])} "
                       f"also as METHOD+{v} ("
                       + ", ".join(f"{k} = {x}" for k, x in c.items()) + ")"
                       for v, c in plan.variants.items())
             + " on " + " and ".join(on)
             + f"; seeds 0..{plan.seeds - 1}"
             + "".join(f" (the fields' 0..{k - 1})" for k in set(plan.seeds_of.values()))
             + f"; backends {', '.join(plan.backends)}. Window means "
             f"are over [{lo:g} T, {hi:g} T]; a paired win is a (field, seed) on which the method "
             "is strictly better than every other.", "", "## Who does best where", ""]
    lines += [f"- {s}" for s in findings(rows, order)]
    against = [s for b in plan.backends for s in gaps_against_uniform(values, b)]
    if against and not plan.variants:  # of the methods as they are
        lines += ["", "## `gaps` against uniform", ""] + [f"- {s}" for s in against]
    lines += filtered_md(plan, values, done)
    lines += walls_md(plan, values, done)
    lines += bodies_md(plan, done if everything is None else everything, group)
    lines += unseen_md(plan, values)
    lines += unseen_why(plan, done)
    lines += ["", "## Figures", ""] + [f"![{n}]({img_prefix}{n})" for n in fig_names]
    lines += ["", "## Ranking", "", table]
    return "\n".join(lines) + "\n"


def filtered(plan: Plan, values: dict, done: dict[Run, Result]) -> list[dict]:
    """Each variant that turns the safety filter on against the same runs without it (the base,
    or the variant with the same other changes): closest approach, contact, and the ratio of
    the coverage metrics' means (filtered / unfiltered)."""
    rows = []
    d = {}  # a filter's distance (the same for every run of a label)
    for run, r in done.items():
        if run.label not in d:
            d[run.label] = Problem(r.scenario).safe_distance
    for v, changes in plan.variants.items():
        if changes.get("safety.kind") != "cbf":
            continue
        rest = {k: x for k, x in changes.items() if k != "safety.kind"}
        ref = "" if not rest else next((w for w, c in plan.variants.items() if c == rest), None)
        if ref is None:  # no unfiltered twin to compare with
            continue
        for g, b, label, metric in values:
            method, _, var = label.partition("+")
            if var != v or metric != "nrmse":
                continue
            ref_label = f"{method}+{ref}" if ref else method
            closest = values[(g, b, label, "min_distance")].values()
            rows.append({"group": g, "backend": b, "method": label, "reference": ref_label,
                         "d": d[label], "closest": min(closest), "contact_max": max(
                             values[(g, b, label, "contact")].values()),
                         **{f"{k}_ratio": _finite_mean(values[(g, b, label, k)])
                            / _finite_mean(values[(g, b, ref_label, k)])
                            for k in ("nrmse", "efficiency", "erg_true")}})
    return rows


def _finite_mean(pairs: dict) -> float:
    x = np.array(list(pairs.values()), float)
    return float(np.mean(x[np.isfinite(x)])) if np.isfinite(x).any() else math.nan


def filtered_md(plan: Plan, values: dict, done) -> list[str]:
    rows = filtered(plan, values, done)
    if not rows:
        return []
    ok = [r for r in rows if (r["closest"] >= r["d"] - 1e-9 if r["backend"] == "ideal"
                              else r["contact_max"] == 0)]
    out = ["", "## The safety filter", "",
           "Filtered runs against the same runs without the filter: the closest approach of any "
           "two centres over every run (d the filter's distance), the largest share of time in "
           "contact, and the ratios of the means (filtered / unfiltered).", "",
           "| group | backend | method | closest / d | contact | NRMSE ratio | efficiency ratio "
           "| ergodic metric ratio |", "| --- " * 8 + "|"]
    for r in rows:
        out.append(f"| {r['group']} | {r['backend']} | {r['method']} vs {r['reference']} | "
                   f"{r['closest']:.3f} / {r['d']:.2f} m | {r['contact_max']:.3f} | "
                   f"{r['nrmse_ratio']:.3f} | {r['efficiency_ratio']:.3f} | "
                   f"{r['erg_true_ratio']:.3f} |")
    out += ["", f"{len(ok)} of {len(rows)} rows keep the distance (ideal) or avoid all contact "
            "(MuJoCo)."]
    return out


COVERED = 0.95  # a seed "covers" when its coverage_1m at T is at least this


class Claim(NamedTuple):
    """A wall-aware method's runs in one (field, backend, target); the best is the greatest
    (most seeds covered, then coverage)."""

    covered: int  # seeds with coverage_1m >= COVERED
    coverage: float  # coverage_1m, mean over seeds
    method: str
    seeds: int
    lower: int  # seeds with block_tv below the cosine basis's
    pairs: int  # seeds held against the cosine basis
    inside: int  # robot centres found in a wall
    deep: float  # the deepest a disc went into the walls' contact margin [m]
    margin: float  # the walls' contact margin [m]
    tv: float  # block_tv, mean over the pairs
    tv_cosine: float  # the cosine basis's, mean over the pairs


def wall_runs(done: dict[Run, Result]) -> dict[tuple, tuple[int, float, float]]:
    """(group, backend, label) -> (robot centres ever in a wall over its runs, the deepest a disc
    went into the walls' contact margin [m], that margin [m]) for runs on domains with walls,
    from each run's `wall_depth`: on MuJoCo over every physics step (a hull that stays within
    the margin never reaches the wall); on the ideal backend, which keeps centres out, from the
    same distance at the control ticks (beyond the margin, its disc overlaps the wall)."""
    from ..bodies.base import contact_margin

    out: dict[tuple, tuple[int, float, float]] = {}
    problems: dict[str, Problem] = {}  # one per field (the free space is the same for all)
    for run, r in done.items():
        s = r.scenario
        if not s.walls:
            continue
        if run.scenario not in problems:
            problems[run.scenario] = Problem(s)
        p = problems[run.scenario]
        x = r.positions.reshape(-1, 2)
        depth = r.tracking.get("wall_depth", math.nan)
        margin = contact_margin(p.u_max, p.radius)
        key = (group(run.scenario), run.backend, run.label)
        inside, deep, _ = out.get(key, (0, 0.0, margin))
        out[key] = (inside + int(np.count_nonzero(~p.domain.is_free(x))),
                    max(deep, depth) if np.isfinite(deep) and np.isfinite(depth)
                    else math.nan, margin)  # a run without the depth leaves it unknown
    return out


def _cosine_reference(values: dict, g: str, b: str, m: str, cosine: list[str]):
    """What method m (not itself a variant) is held against: its own run on the cosine basis,
    or, for a method that has no basis (its cosine runs are its own runs), the best of the
    cosine-basis runs of the others seed by seed. (label, {(scenario, seed): block_tv}) or
    None."""
    if "+" in m or not cosine:
        return None
    tv = values[(g, b, m, "block_tv")]
    own = values.get((g, b, f"{m}+{cosine[0]}", "block_tv"))
    if own is not None and own != tv:
        return f"{m}+{cosine[0]}", own
    others = [v for (g2, b2, m2, k), v in values.items() if (g2, b2, k) == (g, b, "block_tv")
              and m2.endswith(f"+{cosine[0]}") and m2 != f"{m}+{cosine[0]}"
              and v != values.get((g, b, m2.split("+")[0], "block_tv"))]
    if not others:
        return None
    keys = set.intersection(*(set(v) for v in others))
    return "the best cosine-basis method", {k: min(v[k] for v in others) for k in keys}


def walls_md(plan: Plan, values: dict, done: dict[Run, Result]) -> list[str]:
    """Domains with walls: per method, the seeds whose paths came within 1 m of at least
    COVERED of the free cells, block_tv against the same method on the cosine basis (a variant
    that sets ergodic.basis = cosine), centres in walls and the deepest penetration; the
    best-covering method per field (`walls_best`)."""
    walled = wall_runs(done)
    if not walled:
        return []
    cosine = [v for v, c in plan.variants.items() if c.get("ergodic.basis") == "cosine"]
    out = ["", "## Walls", "",
           f"Covered: seeds whose robots came within {REACH:g} m of at least {COVERED:g} of the "
           "free cells by T; block_tv against the same method on the cosine basis (paired: "
           "seeds where it is lower; a method without a basis, as hedac, against the best "
           "cosine-basis method in each seed); centres found in a wall over all ticks of all "
           "runs; the deepest a robot's disc went into a wall: on MuJoCo, whose contacts are "
           "soft, into the walls' contact margin (margin - distance, at every physics step: "
           "below the margin the disc never reached the wall itself); on the ideal backend, "
           "which keeps only centres out, from the same distance at the control ticks (beyond "
           "the margin its disc overlaps the wall, by up to a radius).",
           "", "| group | backend | method | covered | coverage_1m | block_tv | vs cosine | "
           "centres in walls | deepest [mm] |", "| --- " * 9 + "|"]
    best: dict[tuple, list] = {}
    for (g, b, m), (inside, deep, margin) in sorted(walled.items()):
        cov, tv = values[(g, b, m, "coverage_1m")], values[(g, b, m, "block_tv")]
        n_cov = sum(v >= COVERED for v in cov.values())
        ref, vs = _cosine_reference(values, g, b, m, cosine), "-"
        if ref is not None:
            pairs = [k for k in tv if k in ref[1]]
            lower = sum(tv[k] < ref[1][k] for k in pairs)
            theirs = float(np.mean([ref[1][k] for k in pairs]))
            vs = f"lower in {lower} of {len(pairs)} than {ref[0]} ({fmt(theirs)})"
            target = "the model's" if getattr(METHODS.get(m), "adaptive", True) else "uniform"
            best.setdefault((g, b, target), []).append(Claim(
                n_cov, float(np.mean(list(cov.values()))), m, len(cov), lower, len(pairs),
                inside, deep, margin, float(np.mean([tv[k] for k in pairs])), theirs))
        depth = f"{1e3 * max(deep, 0.0):.1f} of {1e3 * margin:g}"
        out.append(f"| {g} | {b} | {m} | {n_cov} of {len(cov)} | "
                   f"{fmt(np.mean(list(cov.values())))} | {fmt(np.mean(list(tv.values())))} | "
                   f"{vs} | {inside} | {depth} |")
    return out + walls_best(best)


def walls_best(best: dict[tuple, list[Claim]]) -> list[str]:
    """Per field, backend and kind of target, the wall-aware method that covers most (most
    seeds covered, then coverage): in how many seeds it covers, in how many its block_tv is
    below the cosine basis's (and both means), and how close it came to the walls."""
    if not best:
        return []
    out = ["", f"The best-covering wall-aware method per field, backend and kind of target "
           f"(uniform or the model's; covers: coverage_1m >= {COVERED:g} at T):", ""]
    for (g, b, target), cands in sorted(best.items()):
        c = max(cands)
        if np.isfinite(c.deep):
            walls = f"{1e3 * c.deep:.1f} mm deep into the {1e3 * c.margin:g} mm contact margin" \
                if c.deep <= c.margin else f"a disc {1e3 * (c.deep - c.margin):.1f} mm into a " \
                f"wall (beyond its {1e3 * c.margin:g} mm contact margin)"
        else:
            walls = "depth into the walls not recorded"
        walls = f"{c.inside} centres in walls, {walls}"
        out.append(f"- {g}, {b}, {target} target: {c.method} covers in {c.covered} of "
                   f"{c.seeds} seeds, block_tv below the cosine basis's in {c.lower} of "
                   f"{c.pairs} (means {fmt(c.tv)} against {fmt(c.tv_cosine)}), {walls}.")
    return out
