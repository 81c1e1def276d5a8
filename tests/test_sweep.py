import csv

import numpy as np
import pytest

from mtg_mujoco.run import main
from mtg_mujoco.scenario import ScenarioError
from mtg_mujoco.studies.sweep import load_sweep, run_sweep

from .conftest import SCENARIOS

SMALL = f"""
study: small
base: {SCENARIOS / "static.yaml"}
set: {{duration: 5.0, methods: [adaptive], field.kind: python,
       field.callable: "tests.fieldfuncs:smooth"}}
seeds: [0]
axes:
  - {{name: tau, key: dynamics.tau, values: [0.02, 0.5]}}
  # glitch raises where the robots sample it, which validation does not: that setting fails
  - {{name: phi, key: field.callable, values: ["tests.fieldfuncs:smooth",
                                                "tests.fieldfuncs:glitch"]}}
"""
OK, BAD = "phi=tests.fieldfuncs:smooth", "phi=tests.fieldfuncs:glitch"


def write(tmp_path, text, name="sweep.yaml"):
    p = tmp_path / name
    p.write_text(text)
    return p


def test_sweep_writes_one_row_per_setting_and_survives_a_failing_one(tmp_path):
    sw = load_sweep(write(tmp_path, SMALL))
    assert [s.name for s in sw.settings] == ["base", "tau=0.02", "tau=0.5", OK, BAD]
    rows, _, failures = run_sweep(sw, jobs=2)
    assert len(rows) == 5
    by = {r["setting"]: r for r in rows}
    assert by[BAD]["status"].startswith("failed: FieldError: field.callable: expected a "
                                        "function that runs (RuntimeError: a sensor glitch")
    for name in ("base", "tau=0.02", "tau=0.5", OK):
        r = by[name]
        assert r["status"] == "ok" and np.isfinite(r["nrmse_mean_ratio"])
    assert by["tau=0.5"]["position_lag"] > by["tau=0.02"]["position_lag"]
    assert by["tau=0.5"]["tau"] == 0.5 and by["base"]["tau"] == 0.05
    # the base and phi=smooth are the same scenario: one run, the same numbers
    assert by["base"]["nrmse_T"] == by[OK]["nrmse_T"]


def test_cli_sweep_writes_the_table_and_figures(tmp_path, capsys):
    out = tmp_path / "out"
    assert main([str(write(tmp_path, SMALL)), "--out", str(out)]) == 0
    with open(out / "sweep.csv") as f:
        rows = list(csv.DictReader(f))
    assert len(rows) == 5 and sum(r["status"] == "ok" for r in rows) == 4
    assert (out / "sweep_tau.png").exists() and (out / "summary.json").exists()
    printed = capsys.readouterr().out
    assert "tau=0.5" in printed and "failed" in printed


def test_the_markdown_table_gives_each_statistic_as_a_band_over_seeds(tmp_path):
    out = tmp_path / "out"
    text = SMALL.replace("seeds: [0]", "seeds: [0, 1]")
    assert main([str(write(tmp_path, text)), "--out", str(out), "--quiet"]) == 0
    md = (out / "table.md").read_text().splitlines()
    assert "2 seeds, mean ± std over the seeds" in md[0]
    rows = [line for line in md if line.startswith("| tau=0.5 |")]
    assert len(rows) == 1 and rows[0].count(" ± ") >= 3  # the ratios are single numbers
    assert not any(BAD in line for line in md)  # a failed setting has no row


def test_one_setting_runs_as_a_normal_run(tmp_path):
    out = tmp_path / "one"
    assert main([str(write(tmp_path, SMALL)), "--setting", "tau=0.5", "--no-video",
                 "--out", str(out)]) == 0
    assert (out / "metrics.csv").exists() and (out / "trajectories.png").exists()
    assert "tau: 0.5" in (out / "scenario.yaml").read_text()


def test_seeds_are_averaged_and_grids_multiply(tmp_path):
    text = SMALL.replace("seeds: [0]", "seeds: [0, 1]").replace(
        "  # glitch raises where the robots sample it, which validation does not: that setting "
        "fails\n"
        '  - {name: phi, key: field.callable, values: ["tests.fieldfuncs:smooth",\n'
        '                                              "tests.fieldfuncs:glitch"]}\n',
        "  - {name: delay, key: dynamics.delay, values: [0.0, 0.1]}\n") + "mode: grid\n"
    sw = load_sweep(write(tmp_path, text))
    assert len(sw.settings) == 1 + 4
    rows, _, _ = run_sweep(sw, jobs=1)
    single = []
    for seed in (0, 1):
        r, _, _ = run_sweep(load_sweep(write(tmp_path, text.replace("seeds: [0, 1]",
                                                                 f"seeds: [{seed}]"), "s.yaml")),
                         jobs=1)
        single.append(r[0]["nrmse_T"])
    assert rows[0]["seeds"] == 2
    assert rows[0]["nrmse_T"] == pytest.approx(np.mean(single))


@pytest.mark.parametrize("edit, key", [
    (lambda t: t + "colour: red\n", "colour"),
    (lambda t: t.replace("dynamics.tau", "dynamics.tauu"), "axes.tau: dynamics.tauu"),
    (lambda t: t.replace("[0.02, 0.5]", "[0.02, -1]"), "axes.tau: dynamics.tau"),
    (lambda t: t.replace("seeds: [0]", "seeds: []"), "seeds"),
    (lambda t: t.replace("static.yaml", "nope.yaml"), "base"),
])
def test_bad_sweep_files_name_the_file_and_key(tmp_path, edit, key):
    path = write(tmp_path, edit(SMALL))
    with pytest.raises(ScenarioError) as e:
        load_sweep(path)
    assert str(e.value).startswith(f"{path}: {key}")


def test_a_stored_sweep_resumes_without_running_again(tmp_path, monkeypatch):
    sw = load_sweep(write(tmp_path, SMALL))
    store = tmp_path / "store"
    rows, _, _ = run_sweep(sw, jobs=1, store=store)
    files = sorted(store.glob("*.npz"))
    assert len(files) == 4  # base (= phi=smooth), tau x 2, their ideal twin; not the failure

    from mtg_mujoco.studies import sweep

    def boom(*args):
        raise AssertionError("ran again")

    monkeypatch.setattr(sweep, "simulate_job", boom)
    lost = store / f"{sweep.run_key(sw.setting('tau=0.5').scenario, 'adaptive')}.npz"
    lost.unlink()  # only that run goes again (and fails here, loudly)
    again, _, _ = run_sweep(sw, jobs=1, store=store)
    bad = {r["setting"] for r in again if r["status"] != "ok"}
    assert bad == {"tau=0.5", BAD}
    assert [r for r in again if r["status"] == "ok"] == [r for r in rows
                                                         if r["setting"] not in bad]


def test_the_tracking_study_loads_and_its_trace_fits_a_shorter_run():
    sw = load_sweep(SCENARIOS / "tracking.yaml", overrides=[("duration", 20.0)])
    assert {"tau=0.01", "tau=1", "delay=0.3", "control_dt=0.02", "contact=true"} <= {
        s.name for s in sw.settings}
    assert sw.trace.window == (10.0, 20.0)  # [100, 110] moved to the run's last 10 s
    assert all(s.scenario.duration == 20.0 for s in sw.settings)


def test_every_run_of_the_tracking_study_and_its_ideal_twin_is_a_valid_scenario():
    # the twin of a unicycle or quadrotor setting drops the body's own section (a point body
    # does not read it, and a scenario that sets it is refused)
    from mtg_mujoco.studies.sweep import _plan

    sw = load_sweep(SCENARIOS / "tracking.yaml", overrides=[("duration", 20.0)])
    runs, plan, labels = _plan(sw)
    twins = [s for s, _, _ in runs.values() if s.dynamics.backend == "ideal"]
    assert {s.dynamics.robot for s in twins} == {"point"}
    bodies = {st.scenario.dynamics.robot for st, *_ in plan}
    assert bodies == {"point", "unicycle", "quadrotor"}
    assert all(tks is not None and set(ks) | set(tks) <= set(runs) for _, _, ks, tks in plan)
    # the low-level settings share their twin: one per control period and seed, and one per
    # seed for each of the bodies as a run gets them whose high level differs (the unicycle's
    # filter, the office: with and without it)
    assert {s.filter_kind for s in twins} == {"none", "cbf"}
    assert len(twins) == (len({s.rates.control_dt for s in twins}) + 3) * len(sw.seeds) == 80


def test_a_trace_past_the_end_of_a_shorter_run_is_drawn(tmp_path):
    text = SMALL + "trace: {robot: 0, window: [100.0, 110.0], settings: [tau=0.5]}\n"
    out = tmp_path / "out"
    assert main([str(write(tmp_path, text)), "--out", str(out), "--jobs", "1"]) == 0
    assert (out / "velocity_trace.png").stat().st_size > 10_000
    assert BAD in (out / "failures.log").read_text()
    assert "Traceback" in (out / "failures.log").read_text()


def test_a_sweep_in_which_every_setting_fails_exits_1_and_stays_incomplete(tmp_path, capsys):
    text = SMALL.replace('values: ["tests.fieldfuncs:smooth",', 'values: [').replace(
        "  - {name: tau, key: dynamics.tau, values: [0.02, 0.5]}\n", "").replace(
        'field.callable: "tests.fieldfuncs:smooth"', 'field.callable: "tests.fieldfuncs:glitch"')
    out = tmp_path / "out"
    assert main([str(write(tmp_path, text)), "--out", str(out), "--jobs", "1"]) == 1
    err = capsys.readouterr().err
    assert "2 of 2 settings failed" in err
    assert not out.exists() and (tmp_path / "out.incomplete" / "failures.log").exists()


def test_a_file_a_setting_names_is_relative_to_the_sweep_file(tmp_path, monkeypatch):
    """`domain.file: rooms.png` in a setting is found beside the sweep file, from any working
    directory (as a scenario file's own files are)."""
    import shutil

    shutil.copy(SCENARIOS / "office.png", tmp_path / "rooms.png")
    text = f"""
study: walls
base: {SCENARIOS / "static.yaml"}
set: {{duration: 5.0, methods: [uniform]}}
seeds: [0]
axes:
  - name: where
    values:
      - {{label: open, domain.kind: rectangle}}
      - {{label: office, domain.kind: map, domain.file: rooms.png}}
"""
    path = write(tmp_path, text)
    monkeypatch.chdir(tmp_path.parent)
    sw = load_sweep(path)
    office = next(s for s in sw.settings if s.name == "where=office").scenario
    assert office.domain.kind == "map" and office.walls
    # beside the base scenario when not beside the sweep file; never the working directory's
    maze = write(tmp_path, text.replace("rooms.png", "maze.png"), "maze.yaml")
    assert next(s for s in load_sweep(maze).settings if s.name == "where=office").scenario.walls
    (tmp_path / "rooms.png").rename(tmp_path.parent / "rooms.png")
    with pytest.raises(ScenarioError, match="domain.file: expected an existing file"):
        load_sweep(path)
