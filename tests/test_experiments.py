import csv
import math

import numpy as np
import pytest

from mtg_mujoco.cli import experiments_main
from mtg_mujoco.record import load
from mtg_mujoco.studies import experiments as ex

from .conftest import SCENARIOS

SENS = f"""
study: sens
base: {SCENARIOS / "static.yaml"}
set: {{duration: 10.0, methods: [adaptive], dynamics.backend: ideal}}
seeds: [0]
compare_ideal: false
axes:
  - {{name: floor, key: target.floor, values: [0.01, 0.2]}}
"""


def test_aggregation_means_spreads_and_paired_wins():
    values = {
        ("static", "ideal", "adaptive", "nrmse", "T"): {0: 0.1, 1: 0.3, 2: 0.2},
        ("static", "ideal", "uniform", "nrmse", "T"): {0: 0.2, 1: 0.1, 2: 0.25},
        ("static", "ideal", "adaptive", "efficiency", "T"): {0: 0.5, 1: 0.4, 2: 0.1},
        ("static", "ideal", "uniform", "efficiency", "T"): {0: 0.1, 1: 0.4, 2: 0.2},
    }
    rows = {(r["method"], r["metric"]): r for r in ex.aggregate(values)}
    a = rows[("adaptive", "nrmse")]
    assert a["n"] == 3 and a["mean"] == pytest.approx(0.2)
    assert a["std"] == pytest.approx(0.1)  # sample standard deviation
    assert a["wins"] == 2 and rows[("uniform", "nrmse")]["wins"] == 1  # lower wins
    # higher efficiency wins; a tie (seed 1) is nobody's win
    assert rows[("adaptive", "efficiency")]["wins"] == 1
    assert rows[("uniform", "efficiency")]["wins"] == 1


def test_values_are_read_at_the_last_sample_before_a_time_and_over_the_window():
    t = np.arange(0, 100.5, 0.5)
    v = t.copy()
    assert ex.value_at(t, v, 30.0, 100.0) == 30.0
    assert ex.value_at(t, v, "T", 100.0) == 100.0
    assert ex.value_at(t, v, "window", 100.0) == pytest.approx(50.0)
    assert math.isnan(ex.value_at(t, v, 120.0, 100.0))
    assert ex.whens(100.0) == [30.0, 60.0, "T", "window"]


def args(out, *extra):
    return ["paper", "--seeds", "2", "--duration", "10", "--out", str(out), *extra]


@pytest.fixture(scope="module")
def small(tmp_path_factory):
    """The whole experiment, small: 2 seeds, 10 s, both backends, a 2-setting sensitivity."""
    root = tmp_path_factory.mktemp("exp")
    sens = root / "sens.yaml"
    sens.write_text(SENS)
    out = root / "res"
    docs = root / "docs"
    assert experiments_main(args(out, "--sensitivity", str(sens), "--docs", str(docs))) == 0
    return out, docs


def test_small_experiment_writes_every_figure_and_table(small):
    out, docs = small
    for b in ("ideal", "mujoco"):
        for name in (f"fig3_static_{b}.png", f"fig4_trajectories_static_{b}.png",
                     f"fig4_trajectories_moving_{b}.png", f"fig5_moving_{b}.png"):
            assert (out / name).stat().st_size > 10_000
            assert (docs / "results" / name).exists()
    with open(out / "table.csv") as f:
        rows = list(csv.DictReader(f))
    # 3 scenarios x 2 backends x 2 methods x 4 metrics x (t = T, window) (T = 10 s < 30 s)
    assert len(rows) == 3 * 2 * 2 * 4 * 2
    assert {r["n"] for r in rows} == {"2"}
    md = (out / "results.md").read_text()
    for part in ("## The paper's claims, and what was measured", "## Figures", "## Table",
                 "## Sensitivity", "floor=0.2", "mujoco 4.0.1".lower()):
        assert part.lower() in md.lower()
    assert "supported" not in md and "contradicted" not in md  # measured, not graded
    assert (docs / "RESULTS.md").read_text().count("](results/fig") == 10
    assert len(list((out / "runs").rglob("*.npz"))) == 24
    assert (out / "sensitivity" / "sweep.csv").exists()


def test_resume_skips_finished_runs(small, tmp_path, capsys):
    out, _ = small
    files = sorted((out / "runs").rglob("*.npz"))
    before = {p: p.stat().st_mtime_ns for p in files}
    files[0].unlink()
    assert experiments_main(args(out, "--resume", "--no-sensitivity")) == 0
    assert "24 runs, 23 already done" in capsys.readouterr().err
    assert files[0].exists()
    assert all(p.stat().st_mtime_ns == before[p] for p in files[1:])


def test_existing_results_need_resume(small, capsys):
    out, _ = small
    assert experiments_main(args(out, "--no-sensitivity")) == 2
    assert "--resume" in capsys.readouterr().err


def test_dask_path_gives_the_same_numbers_as_the_local_path(tmp_path):
    distributed = pytest.importorskip("distributed")
    base = ["paper", "--seeds", "2", "--duration", "10", "--scenarios", "static",
            "--backends", "ideal,mujoco", "--no-sensitivity"]
    assert experiments_main([*base, "--out", str(tmp_path / "local"), "--jobs", "1"]) == 0
    # Worker processes import mtg_mujoco afresh: the packaged scenarios must be found there too.
    with distributed.LocalCluster(n_workers=2, threads_per_worker=1, processes=True,
                                  dashboard_address=None) as cluster:
        assert experiments_main([*base, "--out", str(tmp_path / "dask"),
                        "--scheduler", cluster.scheduler_address]) == 0
    for p in sorted((tmp_path / "local" / "runs").rglob("*.npz")):
        q = tmp_path / "dask" / p.relative_to(tmp_path / "local")
        a, b = load(p), load(q)
        for k in ("positions", "a_hat", "samples"):
            np.testing.assert_array_equal(getattr(a, k), getattr(b, k))
        np.testing.assert_array_equal(a.metrics["nrmse"], b.metrics["nrmse"])
    assert (tmp_path / "local" / "table.csv").read_text() == \
        (tmp_path / "dask" / "table.csv").read_text()


def test_resume_reuses_only_runs_of_the_same_configuration(tmp_path, capsys):
    base = ["paper", "--seeds", "1", "--scenarios", "static", "--backends", "ideal",
            "--no-sensitivity", "--out", str(tmp_path / "res")]
    assert experiments_main([*base, "--duration", "10"]) == 0
    capsys.readouterr()
    assert experiments_main([*base, "--duration", "5", "--resume"]) == 0
    err = capsys.readouterr().err
    assert "2 runs, 0 already done" in err and err.count("stored for another configuration") == 2
    r = load(tmp_path / "res" / "runs" / "static" / "ideal" / "adaptive" / "seed000.npz")
    assert r.scenario.duration == 5.0


def test_resume_after_sigkill_writes_the_same_tables(tmp_path):
    """Kill the experiments mid-way, resume: every finished run is kept, the tables are the
    uninterrupted run's to the byte."""
    import subprocess
    import sys
    import time

    from .conftest import ROOT

    base = ["paper", "--seeds", "3", "--duration", "10", "--scenarios", "static", "--backends",
            "ideal", "--no-sensitivity", "--jobs", "1"]
    assert experiments_main([*base, "--out", str(tmp_path / "whole")]) == 0
    out = tmp_path / "killed"
    p = subprocess.Popen([sys.executable, "-m", "mtg_mujoco.experiments", *base, "--out",
                          str(out)], cwd=ROOT, stdout=subprocess.DEVNULL,
                         stderr=subprocess.DEVNULL)
    deadline = time.time() + 120
    while time.time() < deadline and not list(out.glob("runs/**/*.npz")):
        time.sleep(0.05)
    p.kill()
    p.wait()
    kept = sorted(out.glob("runs/**/*.npz"))
    assert 0 < len(kept) < 6 and not (out / "table.csv").exists()
    stamps = {q: q.stat().st_mtime_ns for q in kept}
    assert experiments_main([*base, "--out", str(out), "--resume"]) == 0
    assert all(q.stat().st_mtime_ns == stamps[q] for q in kept)  # reused, not rerun
    for name in ("table.csv", "table.md"):  # results.md adds the command and what was kept
        assert (out / name).read_bytes() == (tmp_path / "whole" / name).read_bytes(), name
