"""Figures in one style: labelled axes and colorbars, nothing clipped, every format."""

import numpy as np
import pytest

from mtg_mujoco import Problem, simulate
from mtg_mujoco.outputs import figures as run_figures
from mtg_mujoco.outputs import style

from .conftest import scenario


@pytest.fixture(scope="module")
def short_moving():
    """30 s of the moving field: the NRMSE ends far above 1 (the s-curve's first jump)."""
    s = scenario("moving", duration=30.0, **{"dynamics.backend": "ideal"})
    p = Problem(s)
    return p, [simulate(p, m) for m in s.methods]


def drawn(monkeypatch):
    figs = []
    real = style.save

    def keep(fig, out, stem, fmt="png"):
        figs.append((stem, fig))
        return real(fig, out, stem, fmt)

    monkeypatch.setattr(style, "save", keep)
    return figs


def test_run_figures_label_every_axis_and_clip_no_data(short_moving, tmp_path, monkeypatch):
    p, results = short_moving
    figs = drawn(monkeypatch)
    names = run_figures.figures(tmp_path, p, results)
    assert names == ["field.png", "models.png", "trajectories.png", "metrics.png"]
    assert max(r.metrics["nrmse"].max() for r in results) > 1.05  # would have been cut off
    for stem, fig in figs:
        for ax in fig.axes:
            if ax.get_label() == "<colorbar>":
                assert ax.get_ylabel(), f"{stem}: colorbar without a label"
                continue
            assert ax.get_xlabel() and ax.get_ylabel(), f"{stem}: unlabelled axes"
            lo, hi = ax.get_ylim()
            for line in ax.get_lines():
                y = np.asarray(line.get_ydata(), float)
                y = y[np.isfinite(y)]
                if len(y) > 1:
                    assert lo <= y.min() and y.max() <= hi, f"{stem}: {line.get_label()} clipped"
    assert "[m]" in figs[2][1].axes[0].get_xlabel()


@pytest.mark.parametrize("fmt, magic", [("png", b"\x89PNG"), ("pdf", b"%PDF"),
                                        ("svg", b"<?xml")])
def test_figures_are_written_in_every_format(short_moving, tmp_path, fmt, magic):
    p, results = short_moving
    for name in run_figures.figures(tmp_path, p, results, fmt):
        assert (tmp_path / name).read_bytes().startswith(magic)


def test_png_figures_are_at_least_150_dpi(short_moving, tmp_path):
    from PIL import Image

    p, results = short_moving
    run_figures.metrics_figure(results, tmp_path, "png")
    dpi = Image.open(tmp_path / "metrics.png").info["dpi"]
    assert min(dpi) >= 149.5


def test_bands_show_the_spread_over_seeds(tmp_path):
    fig, axes = style.figure()
    t = np.linspace(0, 1, 5)
    style.band(axes[0, 0], t, [t, t + 1, t + 2], "m")
    assert len(axes[0, 0].collections) == 1  # the +-1 std band
    np.testing.assert_allclose(axes[0, 0].get_lines()[0].get_ydata(), t + 1)
    style.save(fig, tmp_path, "band")
