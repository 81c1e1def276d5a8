"""The bodies in a methods study: for each variant that changes `dynamics.robot`, how its team
fared beside the point mass on the same fields, seeds and methods: how much of the free space it
covered, how long it was stuck, on a wall and how deep into one, how often teammates touched,
crashes, and how well its model did (window NRMSE). Rows are means over the seeds (the deepest
and the crashes over all of them) with the seeds' range."""

from __future__ import annotations

import math
from collections.abc import Callable

import numpy as np

from ..core.metrics import REACH, STUCK, WINDOW
from ..result import Result
from .experiments import Plan, Run, fmt, value_at

# (tracking key, column, how the seeds combine)
COLUMNS = (("coverage_1m", f"coverage_{REACH:g}m", "mean"),
           ("stuck_time", "stuck", "mean"),
           ("wall_contact", "on a wall", "mean"),
           ("wall_depth", "deepest [mm]", "max"),
           ("contacts_per_min", "robot contacts / min", "mean"),
           ("crashes", "crashes", "sum"),
           ("sensing", "sensing", "min"))


def body_variants(plan: Plan, taken: set[str] | frozenset = frozenset(("point",))
                  ) -> dict[str, str]:
    """variant -> how the Bodies section names it, for the variants that set dynamics.robot:
    the body, or the body and the variant's name where it changes more than the body or
    another variant, or the runs without one (`taken`: their bodies), runs the same body."""
    bodies = {v: c["dynamics.robot"] for v, c in plan.variants.items() if "dynamics.robot" in c}
    seen = set(taken)
    out = {}
    for v, body in bodies.items():
        alone = set(plan.variants[v]) == {"dynamics.robot"} and body not in seen
        out[v] = body if alone else f"{body} ({v})"
        seen.add(body)
    return out


def rows(plan: Plan, done: dict[Run, Result], group: Callable[[str], str]
         ) -> dict[tuple, dict[str, list[float]]]:
    """(scenario group, backend, body, method) -> {column key: the seeds' values}; the point
    mass's from the runs without a variant; `group`: a scenario's group."""
    bodies = body_variants(plan, {r.scenario.dynamics.robot for run, r in done.items()
                                  if not run.variant})
    out: dict[tuple, dict[str, list[float]]] = {}
    for run, r in done.items():
        if run.variant and run.variant not in bodies:
            continue
        body = bodies.get(run.variant, r.scenario.dynamics.robot)  # the base's own body
        key = (group(run.scenario), run.backend, body, run.method)
        cell = out.setdefault(key, {})
        for k, _, _ in COLUMNS:
            v = r.tracking.get(k, 1.0 if k == "sensing" else math.nan)
            cell.setdefault(k, []).append(1e3 * v if k == "wall_depth" else v)
        cell.setdefault("nrmse", []).append(value_at(r.t_s, r.metrics["nrmse"], "window",
                                                     r.scenario.duration))
        cell.setdefault("filter", []).append(r.scenario.filter_kind)
    return out


def _cell(values: list[float], how: str) -> str:
    a = np.array(values, float)
    if how == "sum":
        return f"{int(np.nansum(a))}"
    v = {"max": np.nanmax, "min": np.nanmin}.get(how, np.nanmean)(a) if np.isfinite(a).any() \
        else math.nan
    if how == "mean" and len(a) > 1 and np.isfinite(a).all():
        return f"{fmt(v)} ({fmt(a.min())}-{fmt(a.max())})"
    return fmt(v)


def bodies_md(plan: Plan, done: dict[Run, Result], group: Callable[[str], str]) -> list[str]:
    """The section: one row per field group, backend, body and method (none without a body
    variant)."""
    if not body_variants(plan):
        return []
    table = rows(plan, done, group)
    lo, hi = WINDOW
    head = ["group", "backend", "body", "filter", "method", "NRMSE~"] + [c for _, c, _ in
                                                                         COLUMNS]
    out = ["", "## Bodies", "",
           "Each body beside the point mass on the same fields, seeds and methods (MuJoCo: its "
           "own MJCF and controller; ideal: its ideal twin). Means over the seeds with their "
           f"range; NRMSE~ over [{lo:g} T, {hi:g} T]; coverage: the share of free cells "
           f"within {REACH:g} m of a path at T; stuck: the share of robot-time below "
           f"{STUCK:g} u_max; on a wall: the share of time a hull was in a wall's contact "
           "margin; deepest: the deepest a hull went into it over every seed (on the ideal "
           "backend, from the centres at the control ticks); robot contacts: onsets a minute; "
           "crashes: over every seed; sensing: the least share of robot-time the robots "
           "sensed in a seed (a crashed robot does not). The filter is what "
           "`safety.kind: auto` ran for the body.", "",
           "| " + " | ".join(head) + " |", "| --- " * len(head) + "|"]
    for (g, b, body, m), cell in sorted(table.items()):
        filters = "/".join(sorted(set(cell["filter"])))
        out.append(f"| {g} | {b} | {body} | {filters} | {m} | {_cell(cell['nrmse'], 'mean')} | "
                   + " | ".join(_cell(cell[k], how) for k, _, how in COLUMNS) + " |")
    return out
