"""Figures of one run: the true field, each method's final model, trajectories, metrics."""

from __future__ import annotations

from collections.abc import Sequence
from pathlib import Path

import numpy as np

from ..problem import Problem
from ..result import Result
from . import style

PHI = "phi [field units]"


def field_figure(p: Problem, out: Path, fmt: str) -> str:
    T = p.scenario.duration
    times = [0.0, T / 2, T] if p.truth.moving else [0.0]
    fig, axes = style.figure(len(times), width=3.6, height=3.2)
    for ax, t in zip(axes[0], times):
        im = style.heatmap(ax, p.grid, p.truth.on_grid(p.grid, t), f"true phi, t = {t:g} s",
                           p.phi_max)
    style.colorbar(fig, im, axes, PHI)
    return style.save(fig, out, "field", fmt)


def models_figure(p: Problem, results: Sequence[Result], out: Path, fmt: str) -> str:
    T = p.scenario.duration
    fig, axes = style.figure(len(results) + 1, width=3.6, height=3.2)
    im = style.heatmap(axes[0, 0], p.grid, p.truth.on_grid(p.grid, T), f"true phi, t = {T:g} s",
                       p.phi_max)
    for ax, r in zip(axes[0, 1:], results):
        phi_hat = p.rbf.evaluate(r.a_hat[-1]).mean(axis=0)  # mean over per-robot models
        style.heatmap(ax, p.grid, np.clip(phi_hat, 0, None),
                      f"{r.method}: final model (NRMSE {r.metrics['nrmse'][-1]:.3f})", p.phi_max)
    style.colorbar(fig, im, axes, PHI + ", model clipped at 0")
    return style.save(fig, out, "models", fmt)


def trajectories_figure(p: Problem, results: Sequence[Result], out: Path, fmt: str) -> str:
    fig, axes = style.figure(len(results), width=4.2, height=4.0)
    for ax, r in zip(axes[0], results):
        style.trajectories(ax, p, r.positions, r.samples, f"{r.method}: paths and samples")
    style.legend(axes[0, -1], markerscale=1.5)
    return style.save(fig, out, "trajectories", fmt)


def metrics_figure(results: Sequence[Result], out: Path, fmt: str) -> str:
    fig, axes = style.figure(2, width=5.0, height=3.6)
    a1, a2 = axes[0]
    for r in results:
        (line,) = a1.plot(r.t_s, r.metrics["nrmse"], label=r.method)
        a2.plot(r.t_s[1:], r.metrics["erg_target"][1:], color=line.get_color(),
                label=f"{r.method} vs its target")
        a2.plot(r.t_s[1:], r.metrics["erg_true"][1:], color=line.get_color(), ls="--",
                label=f"{r.method} vs true phi")
    a1.plot(results[0].t_s, results[0].metrics["oracle"], "k:", label="oracle (RBF span)")
    style.metric_axes(a1, "nrmse")
    a1.set_title("model error")
    style.metric_axes(a2, "erg_true", log=True)
    a2.set(ylabel="ergodic metric [-]", title="ergodic metric")
    style.legend(a1)
    style.legend(a2)
    return style.save(fig, out, "metrics", fmt)


def figures(out: Path, p: Problem, results: Sequence[Result], fmt: str = "png") -> list[str]:
    """field, models, trajectories, metrics (.png, .pdf or .svg); returns the file names."""
    return [field_figure(p, out, fmt), models_figure(p, results, out, fmt),
            trajectories_figure(p, results, out, fmt), metrics_figure(results, out, fmt)]
