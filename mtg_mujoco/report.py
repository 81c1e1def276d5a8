"""Outputs of a run: metrics.csv, summary.json, figures and the printed summary table."""

from __future__ import annotations

import csv
import json
import platform
from pathlib import Path

import matplotlib

matplotlib.use("Agg")
import matplotlib.pyplot as plt  # noqa: E402
import mujoco  # noqa: E402
import numpy as np  # noqa: E402

from . import __version__, metrics  # noqa: E402
from .basis import Grid, RBFBasis  # noqa: E402
from .field import Truth  # noqa: E402
from .scenario import Scenario  # noqa: E402
from .scene import robot_color  # noqa: E402
from .sim import Result  # noqa: E402


def write_metrics(path: Path, results: list[Result]) -> None:
    """One row per method and sample instant; empty cells where a metric is undefined (t = 0)."""
    cols = list(metrics.COLUMNS)
    with open(path, "w", newline="") as f:
        w = csv.writer(f)
        w.writerow(["method", "t", *cols])
        for r in results:
            for k, t in enumerate(r.t_s):
                vals = [r.metrics[c][k] for c in cols]
                cells = ("" if np.isnan(v) else f"{v:.6g}" for v in vals)
                w.writerow([r.method, f"{t:.3f}", *cells])


def versions() -> dict:
    return {"mtg_mujoco": __version__, "mujoco": mujoco.__version__, "numpy": np.__version__,
            "python": platform.python_version(), "platform": platform.platform()}


def write_summary(path: Path, s: Scenario, results: list[Result], wall_time: float,
                  extra: dict | None = None) -> dict:
    methods = {r.method: r.summary() for r in results}
    first = methods[results[0].method]
    summary = {
        "scenario": s.name,
        "seed": s.seed,
        "target_floor": s.target.floor,
        "methods": methods,
        "oracle_floor": {"final": first["final"]["oracle"],
                         "window_mean": first["window_mean"]["oracle"]},
        "metrics": metrics.COLUMNS,
        "config": s.to_dict(),
        "versions": versions(),
        "wall_time_s": wall_time,
        **(extra or {}),
    }
    path.write_text(json.dumps(summary, indent=2, allow_nan=False, default=_json_default) + "\n")
    return summary


def _json_default(x):
    if isinstance(x, np.generic):
        return x.item()
    raise TypeError(type(x))


def table(summary: dict) -> str:
    """The one-screen summary: final and window-mean values per method."""
    head = ("method", "nrmse(T)", "nrmse~", "nrmse_hi~", "erg_true~", "effic.(T)", "track rms",
            "contact", "wall s")
    rows = []
    for name, m in summary["methods"].items():
        f, w, tr = m["final"], m["window_mean"], m["tracking"]
        rows.append((name, f"{f['nrmse']:.4f}", f"{w['nrmse']:.4f}", f"{w['nrmse_hi']:.4f}",
                     f"{w['erg_true']:.3g}", f"{f['efficiency']:.3f}",
                     f"{tr['tracking_rms']:.3f}", f"{tr['contact']:.3f}",
                     f"{m['wall_time_s']:.1f}"))
    widths = [max(len(h), *(len(r[i]) for r in rows)) for i, h in enumerate(head)]
    line = "  ".join(h.rjust(wd) for h, wd in zip(head, widths))
    oracle = summary["oracle_floor"]["final"]
    out = [f"scenario {summary['scenario']}  seed {summary['seed']}  "
           f"target floor {summary['target_floor']}  oracle nrmse {oracle:.4f}",
           line, "-" * len(line)]
    out += ["  ".join(c.rjust(wd) for c, wd in zip(r, widths)) for r in rows]
    out.append("~ = mean over [0.1 T, 0.9 T]; contact = fraction of time in robot-robot contact")
    return "\n".join(out)


# --- figures -----------------------------------------------------------------------------


def _heat(ax, grid: Grid, values: np.ndarray, title: str, vmax: float | None = None):
    im = ax.imshow(values.T, origin="lower", extent=(0, grid.Lx, 0, grid.Ly), cmap="viridis",
                   vmin=0, vmax=vmax)
    ax.set_title(title, fontsize=9)
    ax.set_xlabel("x [m]")
    ax.set_ylabel("y [m]")
    return im


def figures(out: Path, s: Scenario, results: list[Result]) -> list[str]:
    """field.png, models.png, trajectories.png, metrics.png; returns their names."""
    grid = Grid(*s.domain.size, s.domain.grid)
    truth = Truth(s.field, s.duration)
    rbf = RBFBasis(grid, s.model.n_basis, s.model.width)
    T = s.duration
    vmax = float(truth.on_grid(grid, 0.0).max())
    names = []

    times = [0.0, T / 2, T] if truth.moving else [0.0]
    fig, axes = plt.subplots(1, len(times), figsize=(3.4 * len(times) + 1.0, 3.2), squeeze=False,
                             layout="constrained")
    for ax, t in zip(axes[0], times):
        im = _heat(ax, grid, truth.on_grid(grid, t), f"true phi, t = {t:g} s", vmax)
    fig.colorbar(im, ax=axes[0].tolist(), shrink=0.9)
    fig.savefig(out / "field.png", dpi=110)
    plt.close(fig)
    names.append("field.png")

    fig, axes = plt.subplots(1, len(results) + 1, figsize=(3.4 * (len(results) + 1) + 1.0, 3.2),
                             squeeze=False, layout="constrained")
    im = _heat(axes[0, 0], grid, truth.on_grid(grid, T), f"true phi, t = {T:g} s", vmax)
    for ax, r in zip(axes[0, 1:], results):
        phi_hat = rbf.evaluate(r.a_hat[-1]).mean(axis=0)  # mean over per-robot models
        _heat(ax, grid, np.clip(phi_hat, 0, None), f"{r.method}: final model "
              f"(nrmse {r.metrics['nrmse'][-1]:.3f})", vmax)
    fig.colorbar(im, ax=axes[0].tolist(), shrink=0.9)
    fig.savefig(out / "models.png", dpi=110)
    plt.close(fig)
    names.append("models.png")

    fig, axes = plt.subplots(1, len(results), figsize=(4.2 * len(results), 4.0), squeeze=False)
    for ax, r in zip(axes[0], results):
        if truth.moving:  # the bumps' paths, start marked
            for c0, c1 in zip(truth.c0, truth.c1):
                ax.annotate("", c1, c0, arrowprops={"arrowstyle": "->", "color": "0.5",
                                                     "ls": "--", "lw": 1.0})
        else:
            ax.contour(grid.xs, grid.ys, truth.on_grid(grid, 0.0).T, levels=5, colors="0.6",
                       linewidths=0.6)
        for i in range(r.positions.shape[1]):
            c = robot_color(i)
            ax.plot(r.positions[:, i, 0], r.positions[:, i, 1], color=c, lw=0.6, alpha=0.8)
            ax.plot(*r.positions[0, i], "o", color=c, ms=5, mec="k")
        ax.plot(r.samples[..., 0].ravel(), r.samples[..., 1].ravel(), ".", color="red", ms=1.2)
        ax.set_xlim(0, grid.Lx)
        ax.set_ylim(0, grid.Ly)
        ax.set_aspect("equal")
        ax.set_title(f"{r.method}: trajectories, samples (red)", fontsize=9)
        ax.set_xlabel("x [m]")
        ax.set_ylabel("y [m]")
    fig.tight_layout()
    fig.savefig(out / "trajectories.png", dpi=110)
    plt.close(fig)
    names.append("trajectories.png")

    fig, (a1, a2) = plt.subplots(1, 2, figsize=(10, 3.8))
    for r in results:
        (line,) = a1.plot(r.t_s, r.metrics["nrmse"], label=r.method)
        a2.loglog(r.t_s[1:], r.metrics["erg_target"][1:], color=line.get_color(),
                  label=f"{r.method} vs target")
        a2.loglog(r.t_s[1:], r.metrics["erg_true"][1:], color=line.get_color(), ls="--",
                  label=f"{r.method} vs true phi")
    a1.plot(results[0].t_s, results[0].metrics["oracle"], "k:", label="oracle (RBF span)")
    a1.set_xlabel("t [s]")
    a1.set_ylabel("NRMSE")
    a1.set_ylim(0, 1.05)
    a1.legend(fontsize=8)
    a1.set_title("model error", fontsize=9)
    a2.set_xlabel("t [s]")
    a2.set_ylabel("ergodic metric")
    a2.legend(fontsize=7)
    a2.set_title("ergodic metric", fontsize=9)
    fig.tight_layout()
    fig.savefig(out / "metrics.png", dpi=110)
    plt.close(fig)
    names.append("metrics.png")
    return names
