"""One plotting style for runs, sweeps and experiments.

Labelled axes with units, labelled colorbars, limits from the data (nothing clipped), spread over
seeds as bands, trajectories with start and end markers drawn over their samples; PNG at 150 dpi,
or PDF / SVG.
"""

from __future__ import annotations

from collections.abc import Iterator, Sequence
from contextlib import contextmanager
from pathlib import Path

import matplotlib

matplotlib.use("Agg")
import matplotlib.pyplot as plt  # noqa: E402
import numpy as np  # noqa: E402

from ..colors import SAMPLE, robot_color  # noqa: E402
from ..core.metrics import HIGH, SUPPORT  # noqa: E402
from ..record import atomic  # noqa: E402

FORMATS = ("png", "pdf", "svg")
DPI = 150
STYLE = {"font.size": 9, "axes.titlesize": 9, "axes.labelsize": 9, "legend.fontsize": 8,
         "xtick.labelsize": 8, "ytick.labelsize": 8, "axes.grid": True, "grid.alpha": 0.3,
         "savefig.dpi": DPI, "figure.constrained_layout.use": True}
LABELS = {  # metric -> axis label with its unit
    "nrmse": "NRMSE over A [-]", "nrmse_hi": f"NRMSE where phi >= {SUPPORT:g} max [-]",
    "oracle": "oracle NRMSE [-]", "erg_target": "ergodic metric vs target [-]",
    "erg_true": "ergodic metric vs true phi [-]",
    "efficiency": f"share of samples at phi >= {HIGH:g} max [-]",
    "tracking_rms": "RMS |u - v| [m/s]",
}


plt.rcParams.update(STYLE)  # this module is the only one that draws


def figure(ncols: int = 1, nrows: int = 1, width: float = 4.0, height: float = 3.4):
    """A figure of ncols x nrows panels, each about width x height inches; axes as a 2-D array."""
    fig, axes = plt.subplots(nrows, ncols, figsize=(width * ncols, height * nrows),
                             squeeze=False, layout="constrained")
    return fig, axes


@contextmanager
def resolution(dpi: int) -> Iterator[None]:
    """PNGs at `dpi` inside the block (the lighter copies beside the repository's docs)."""
    global DPI
    saved, DPI = DPI, dpi
    try:
        yield
    finally:
        DPI = saved


def save(fig, out: Path, stem: str, fmt: str = "png") -> str:
    """Write `fig` as OUT/STEM.FMT (atomically) and close it; returns the file name."""
    if fmt not in FORMATS:
        raise ValueError(f"format {fmt!r}: expected one of {', '.join(FORMATS)}")
    name = f"{stem}.{fmt}"
    with atomic(Path(out) / name) as tmp:
        fig.savefig(tmp, format=fmt, dpi=DPI)
    plt.close(fig)
    return name


def heatmap(ax, grid, values: np.ndarray, title: str, vmax: float | None = None):
    """values (Gx, Gy) [ix, iy] over A, x right and y up; returns the image for a colorbar."""
    im = ax.imshow(values.T, origin="lower", extent=(0, grid.Lx, 0, grid.Ly), cmap="viridis",
                   vmin=0, vmax=vmax, interpolation="nearest")
    ax.set(title=title, xlabel="x [m]", ylabel="y [m]")
    ax.grid(False)
    return im


def colorbar(fig, im, axes, label: str) -> None:
    fig.colorbar(im, ax=list(np.ravel(axes)), shrink=0.9, label=label)


def band(ax, t: np.ndarray, curves: Sequence[np.ndarray], label: str, color=None,
         counted: bool = True, **kw):
    """Mean over seeds with a +-1 std band (a plain line for one seed); returns the line.
    `counted` puts the number of seeds in the label (else the caller says it)."""
    c = np.asarray(curves, float)
    mean = np.nanmean(c, axis=0)
    (line,) = ax.plot(t, mean, label=label if len(c) == 1 or not counted else
                      f"{label} (mean ± std, {len(c)} seeds)", color=color, **kw)
    if len(c) > 1:
        std = np.nanstd(c, axis=0, ddof=1)
        ax.fill_between(t, mean - std, mean + std, color=line.get_color(), alpha=0.25, lw=0)
    return line


def plain_log(axis) -> None:
    """Tick labels of a log axis as plain numbers (0.05, not 5 x 10^-2); minor ticks labelled
    only where the axis spans less than a decade (else they crowd)."""
    from matplotlib.ticker import FormatStrFormatter, NullFormatter

    ax = axis.axes
    lo, hi = sorted(ax.get_ylim() if axis is ax.yaxis else ax.get_xlim())  # autoscaled now
    axis.set_major_formatter(FormatStrFormatter("%g"))
    axis.set_minor_formatter(FormatStrFormatter("%g") if lo > 0 and hi / lo < 10
                             else NullFormatter())


def metric_axes(ax, metric: str, log: bool = False) -> None:
    """Label a metric-over-time panel; limits stay the data's (NRMSE from 0)."""
    ax.set(xlabel="t [s]", ylabel=LABELS.get(metric, metric))
    if log:
        ax.set_xscale("log")
        ax.set_yscale("log")
    elif metric.startswith("nrmse") or metric in ("efficiency", "oracle"):
        ax.set_ylim(bottom=0)


def trajectories(ax, problem, positions: np.ndarray, samples: np.ndarray, title: str) -> None:
    """The field's contours (or its features' paths), samples, then each robot's path with its
    start (circle) and end (square) on top, so that no marker hides a trail."""
    grid, truth = problem.grid, problem.truth
    if truth.moving:
        for a, b in truth.paths():
            ax.annotate("", b, a, arrowprops={"arrowstyle": "->", "color": "0.5", "ls": "--",
                                              "lw": 1.0})
    else:
        ax.contour(grid.xs, grid.ys, problem.phi0.T, levels=5, colors="0.7", linewidths=0.6)
    ax.plot(samples[..., 0].ravel(), samples[..., 1].ravel(), ".", color=SAMPLE, ms=1.0,
            alpha=0.35, zorder=1, label="samples")
    for i in range(positions.shape[1]):
        c = robot_color(i)
        ax.plot(positions[:, i, 0], positions[:, i, 1], color=c, lw=0.7, zorder=2)
        ax.plot(*positions[0, i], "o", color=c, ms=5, mec="k", mew=0.6, zorder=3)
        ax.plot(*positions[-1, i], "s", color=c, ms=5, mec="k", mew=0.6, zorder=3)
    ax.plot([], [], "o", color="0.6", mec="k", label="start")
    ax.plot([], [], "s", color="0.6", mec="k", label="end")
    ax.set(xlim=(0, grid.Lx), ylim=(0, grid.Ly), aspect="equal", title=title, xlabel="x [m]",
           ylabel="y [m]")
    ax.grid(False)


def legend(ax, **kw) -> None:
    """A legend beside the panel (right of it), where it can hide no data."""
    ax.legend(loc="upper left", bbox_to_anchor=(1.02, 1.0), borderaxespad=0.0, **kw)
