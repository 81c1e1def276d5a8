"""Figures of studies: sweeps (one panel per quantity, error bars over seeds), velocity traces,
and the paper's experiments (Figs. 3-5 with seed bands). All in the one style of outputs.style."""

from __future__ import annotations

from collections.abc import Sequence
from pathlib import Path

import numpy as np

from ..outputs import style
from ..problem import Problem
from ..result import Result

TRACKING = (("tracking_ratio", "RMS |u - v| / u_max [-]"),
            ("position_lag", "position lag u_max (tau + d) [m]"),
            ("saturation", "share of time at the force limit [-]"))


def _points(sw, rows: list[dict], name: str) -> list[dict]:
    ok = [r for r in rows if r.get("status") == "ok"]
    pts = [r for r in ok if r["setting"].startswith(f"{name}=") or r["setting"] == "base"]
    pts = [r for r in pts if isinstance(r[name], int | float) and not isinstance(r[name], bool)]
    return sorted(pts, key=lambda r: r[name])


def _panel(ax, x, pts, key, label, xkey, logx):
    y = np.array([r[key] for r in pts], float)
    err = np.array([r.get(f"{key}_std", 0.0) for r in pts], float)
    ax.errorbar(x, y, yerr=err if np.any(err > 0) else None, fmt="o-", capsize=3, label=label)
    ax.set(xlabel=xkey, xscale="log" if logx else "linear")


COVERAGE = (("nrmse_mean", "NRMSE, window mean [-]"),
            ("efficiency_T", style.LABELS["efficiency"]),
            ("erg_T", "ergodic metric vs phi at T [-]"))


def coverage_axis_figure(out: Path, sw, rows: list[dict], axis, fmt: str) -> str | None:
    """A study of the method (not the robots): NRMSE, efficiency and the ergodic metric against
    the axis, one line per method, error bars over seeds."""
    pts = _points(sw, rows, axis.name)
    if len({r[axis.name] for r in pts}) < 2:
        return None
    values = [r[axis.name] for r in pts]
    logx = bool(min(values) > 0 and max(values) / min(values) >= 10)
    fig, axes = style.figure(3, width=3.6, height=3.1)
    for m in dict.fromkeys(r["method"] for r in pts):
        mine = [r for r in pts if r["method"] == m]
        x = np.array([r[axis.name] for r in mine], float)
        for ax, (key, label) in zip(axes[0], COVERAGE):
            _panel(ax, x, mine, key, m, axis.key, logx)
            ax.set(ylabel=label)
    for ax in axes[0, :2]:
        ax.set_ylim(bottom=0)
    style.legend(axes[0, -1])
    n = len(sw.seeds)
    fig.suptitle(f"{sw.name}: {axis.key} ({n} seed{'s' * (n > 1)}"
                 f"{', error bars = ±1 std' if n > 1 else ''})")
    return style.save(fig, out, f"sweep_{axis.name}", fmt)


def preset_axis_figure(out: Path, sw, rows: list[dict], axis, fmt: str) -> str | None:
    """An axis of presets (e.g. robot bodies): bars of tracking, lag, distance from the
    integrator's path, time at a limit and the coverage metrics' ratio to the ideal
    integrator, one group per preset, error bars over seeds."""
    ok = [r for r in rows if r.get("status") == "ok"]
    pts = [r for r in ok if r["setting"].startswith(f"{axis.name}=")]
    if len(pts) < 2:
        return None
    labels = [r[axis.name] for r in pts]
    x = np.arange(len(pts))
    panels = [*TRACKING[:2], ("ideal_dev_rms", "distance from x0 + int u dt, RMS [m]"),
              ("saturation", "share of time at a limit [-]")]
    fig, axes = style.figure(len(panels) + 1, width=3.4, height=3.4)
    for ax, (key, label) in zip(axes[0], panels):
        y = np.array([r[key] for r in pts], float)
        err = np.array([r.get(f"{key}_std", 0.0) for r in pts], float)
        ax.bar(x, y, yerr=err if np.any(err > 0) else None, capsize=3, color="0.55")
        ax.set(ylabel=label)
        ax.set_xticks(x, labels, rotation=60, ha="right", fontsize=7)
    ax = axes[0, -1]
    if sw.compare_ideal:
        w = 0.27
        for i, (key, label) in enumerate((("nrmse_mean_ratio", "NRMSE (window mean)"),
                                          ("erg_T_ratio", "ergodic metric at T"),
                                          ("efficiency_T_ratio", "sampling efficiency"))):
            ax.bar(x + (i - 1) * w, [r[key] for r in pts], w, label=label)
        ax.axhline(1.0, color="k", lw=0.8, ls=":")
        ax.set(ylabel="ratio to the ideal integrator [-]")
        ax.set_xticks(x, labels, rotation=60, ha="right", fontsize=7)
        style.legend(ax)
    n = len(sw.seeds)
    fig.suptitle(f"{sw.name}: {axis.name} ({n} seed{'s' * (n > 1)}"
                 f"{', error bars = ±1 std' if n > 1 else ''})")
    return style.save(fig, out, f"sweep_{axis.name}", fmt)


def sweep_axis_figure(out: Path, sw, rows: list[dict], axis, fmt: str) -> str | None:
    """A study of the robots (an axis of `dynamics`): tracking, lag, saturation, and the
    coverage metrics' ratio to the ideal twin; any other axis: `coverage_axis_figure`."""
    if axis.key is None:
        return preset_axis_figure(out, sw, rows, axis, fmt)
    if not axis.key.startswith("dynamics."):
        return coverage_axis_figure(out, sw, rows, axis, fmt)
    pts = _points(sw, rows, axis.name)
    if len(pts) < 2:
        return None
    x = np.array([r[axis.name] for r in pts], float)
    logx = bool(np.all(x > 0) and x.max() / x.min() >= 10)
    fig, axes = style.figure(4, width=3.3, height=3.0)
    for ax, (key, label) in zip(axes[0], TRACKING):
        _panel(ax, x, pts, key, None, axis.key, logx)
        ax.set(ylabel=label)
        ax.set_ylim(bottom=0)
    ax = axes[0, 3]
    if sw.compare_ideal:
        for key, label in (("nrmse_mean_ratio", "NRMSE (window mean)"),
                           ("erg_T_ratio", "ergodic metric vs phi at T"),
                           ("efficiency_T_ratio", "sampling efficiency")):
            _panel(ax, x, pts, key, label, axis.key, logx)
        ax.axhline(1.0, color="k", lw=0.8, ls=":")
        ax.set(ylabel="ratio to the ideal integrator [-]")
    else:
        for key, label in (("nrmse_mean", "NRMSE (window mean)"), ("nrmse_T", "NRMSE at T")):
            _panel(ax, x, pts, key, label, axis.key, logx)
        ax.set(ylabel="NRMSE [-]")
        ax.set_ylim(bottom=0)
    style.legend(ax)
    n = len(sw.seeds)
    fig.suptitle(f"{sw.name}: {axis.key} ({n} seed{'s' * (n > 1)}"
                 f"{', error bars = ±1 std' if n > 1 else ''})")
    return style.save(fig, out, f"sweep_{axis.name}", fmt)


def trace_figure(out: Path, sw, traces: dict, fmt: str) -> str:
    fig, axes = style.figure(1, len(traces), width=10.0, height=2.6)
    for ax, (name, tr) in zip(axes[:, 0], traces.items()):
        for c, comp in enumerate("xy"):
            (line,) = ax.step(tr["t_cmd"], tr["u"][:, c], where="post", lw=1.0,
                              label=f"commanded u_{comp}")
            ax.plot(tr["t"], tr["v"][:, c], color=line.get_color(), ls="--", lw=1.2,
                    label=f"actual v_{comp}")
        ax.set(title=f"{name}: robot {sw.trace.robot}", ylabel="velocity [m/s]")
        style.legend(ax)
    axes[-1, 0].set_xlabel("t [s]")
    return style.save(fig, out, "velocity_trace", fmt)


def sweep_figures(out: Path, sw, rows: list[dict], traces: dict, fmt: str = "png") -> list[str]:
    """sweep_<axis> for each axis with numeric values, velocity_trace; returns the names."""
    names = [sweep_axis_figure(out, sw, rows, ax, fmt) for ax in sw.axes]
    if traces:
        names.append(trace_figure(out, sw, traces, fmt))
    return [n for n in names if n]


# --- the paper's experiments -------------------------------------------------------------


def nrmse_bands(ax, by_method: dict[str, list[Result]], oracle: bool = False) -> None:
    for m, rs in by_method.items():
        style.band(ax, rs[0].t_s, [r.metrics["nrmse"] for r in rs], m)
    if oracle:
        first = next(iter(by_method.values()))[0]
        ax.plot(first.t_s, first.metrics["oracle"], "k:", label="oracle (RBF span)")
    style.metric_axes(ax, "nrmse")
    style.legend(ax)


def fig3(out: Path, p: Problem, by_method: dict[str, list[Result]], label: str,
         fmt: str) -> str:
    """Static field: the truth, each method's final model (first seed), NRMSE over seeds."""
    fig, axes = style.figure(len(by_method) + 2, width=3.6, height=3.3)
    im = style.heatmap(axes[0, 0], p.grid, p.phi0, "true phi", p.phi_max)
    for ax, (m, rs) in zip(axes[0, 1:], by_method.items()):
        phi_hat = p.rbf.evaluate(rs[0].a_hat[-1]).mean(axis=0)
        style.heatmap(ax, p.grid, np.clip(phi_hat, 0, None),
                      f"{m}: final model (seed {rs[0].scenario.seed})", p.phi_max)
    style.colorbar(fig, im, axes[0, :-1], "phi [field units], model clipped at 0")
    nrmse_bands(axes[0, -1], by_method, oracle=True)
    axes[0, -1].set_title("model error over seeds")
    return style.save(fig, out, f"fig3_{label}", fmt)


def fig4(out: Path, p: Problem, by_method: dict[str, list[Result]], label: str,
         fmt: str) -> str:
    """Trajectories and samples of the first seed of each method."""
    fig, axes = style.figure(len(by_method), width=4.4, height=4.3)
    for ax, (m, rs) in zip(axes[0], by_method.items()):
        r = rs[0]
        style.trajectories(ax, p, r.positions, r.samples, f"{m} (seed {r.scenario.seed})")
    style.legend(axes[0, -1], markerscale=1.5)
    return style.save(fig, out, f"fig4_{label}", fmt)


def fig5(out: Path, panels: Sequence[tuple[str, dict[str, list[Result]]]], label: str,
         fmt: str) -> str:
    """NRMSE over time with seed bands, one panel per (moving) scenario."""
    fig, axes = style.figure(len(panels), width=5.0, height=3.6)
    for ax, (title, by_method) in zip(axes[0], panels):
        nrmse_bands(ax, by_method)
        ax.set_title(title)
    return style.save(fig, out, f"fig5_{label}", fmt)
