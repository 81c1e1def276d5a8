"""Refused before anything runs, in one line naming the key: what a hostile user tried."""

import numpy as np
import pytest

from mtg_mujoco import METHODS, simulate
from mtg_mujoco.cli import replay_main, run_main
from mtg_mujoco.scenario import ScenarioError, replace

from .conftest import scenario

B = ["--no-video", "--set", "dynamics.backend=ideal", "--set", "duration=20"]
CBF = ["--set", "safety.kind=cbf"]


def sets(*pairs):
    return [x for p in pairs for x in ("--set", p)]


ROWS = [  # (command line after B, the key the one line names, what it says)
    (CBF + sets("team.initial_positions=[[5,5],[5.1,5],[10,10],[15,15]]"),
     "team.initial_positions", "starts at least the safety filter's distance"),
    (CBF + sets("team.initial_positions=[[5,5],[5,5],[10,10],[15,15]]"),
     "team.initial_positions", "robots 0 and 1 are 0 m apart"),
    (sets("duration=1e300"), "duration", "at most 1e+07 control ticks"),
    (sets("duration=1e12"), "duration", "at most 1e+07 control ticks"),
    (sets("team.n_robots=256", "duration=400000"), "duration", "a run record of at most"),
    (sets("rates.physics_dt=1e-7", "rates.control_dt=0.1"), "rates.physics_dt", "at least"),
    (sets("dynamics.backend=mujoco", "rates.physics_dt=0.00002", "duration=300000",
          "rates.control_dt=0.1"), "rates.physics_dt", "at most 2e+10 robot physics steps"),
    (CBF + sets("safety.distance=15"), "safety.distance", "starts that fit"),
    (CBF + sets("safety.distance=50", "safety.gamma=1"), "safety.distance", "starts that fit"),
    (CBF + sets("team.n_robots=30", "safety.distance=5"), "safety.distance", "starts that fit"),
    (sets("team.clearance=0.2499", "team.n_robots=50"), "team.clearance", "starts that fit"),
    (sets("field.kind=python", "field.callable=mtg_hostile_syntax:phi"),
     "field.callable", "SyntaxError"),
    (sets("field.kind=python", "field.callable=mtg_hostile_raise:phi"),
     "field.callable", "RuntimeError: raised on import"),
    (sets("field.kind=python", "field.callable=:phi"), "field.callable", "package.module"),
    (sets("methods=[mtg_hostile_syntax:Mine]"), "methods", "cannot import "
     "'mtg_hostile_syntax:Mine' (SyntaxError"),
    (sets("methods=[mtg_hostile_raise:Mine]"), "methods", "(RuntimeError: raised on import)"),
    (sets("field.kind=python", "field.callable=.fields:phi"), "field.callable", "package.module"),
    (sets("field.kind=python", "field.callable=tests.fieldfuncs:complex_values"),
     "field.callable", "real values"),
    (sets("field.kind=python", "field.callable=tests.fieldfuncs:exits"),
     "field.callable", "SystemExit: 3"),
    (sets("field.bumps=[{center: [10.05, 10.05], sigma: 0.001}]"), "field.bumps",
     "zero (or nearly) on the grid at t = 0 s"),
    (sets("field.bumps=[{center: [10, 10], sigma: 2, end: [1000, 1000]}]"), "field.bumps",
     "zero (or nearly) on the grid at t = 2 s"),
    (sets("field.kind=python", "field.callable=tests.fieldfuncs:zero_late"), "field.callable",
     "zero (or nearly) on the grid at t = 8 s"),
    (sets("field.kind=python", "field.callable=tests.fieldfuncs:huge"), "field.callable",
     "too large at t = 0 s"),
    (sets("field.kind=python", "field.callable=tests.fieldfuncs:tiny"), "field.callable",
     "zero (or nearly)"),
    # bodies and filters of one's own that cannot serve (the body's MJCF is checked on MuJoCo)
    (sets("dynamics.robot=builtins:dict"), "dynamics.robot", "a body class"),
    (sets("dynamics.robot=mtg_mujoco.core.methods:Uniform"), "dynamics.robot", "a body class"),
    (sets("dynamics.robot=tests.plugins:Fragile"), "dynamics.robot",
     "a body that can be built (ValueError: no such robot in stock)"),
    (sets("dynamics.backend=mujoco", "dynamics.robot=tests.plugins:NoHull"), "dynamics.robot",
     "a geom named `hull`"),
    (sets("dynamics.backend=mujoco", "dynamics.robot=tests.plugins:Missing"), "dynamics.robot",
     "a body whose MJCF file exists"),
    (sets("safety.kind=builtins:dict"), "safety.kind", "a filter class"),
    (sets("safety.kind=nosuch.module:Filter"), "safety.kind", "cannot import"),
    # settings that would do nothing
    (sets("gaps.scale=0.3"), "gaps.scale", "to be left out unless methods lists gaps"),
    (sets("methods=[gaps]", "gaps.scale=0.3"), "gaps.scale", "unless gaps.forget is 'residual'"),
    (sets("methods=[gaps]", "gaps.until=0.5"), "gaps.until", "unless gaps.start is 'uniform'"),
    (sets("model.scale=0.5"), "model.scale", "unless model.forget is 'residual'"),
    (sets("team.comm.radius=3"), "team.comm.radius", "unless team.comm.kind is 'disk'"),
    (sets("team.comm.kind=all", "team.comm.radius=3"), "team.comm.radius", "is 'disk'"),
    (sets("team.comm.drop=0.2"), "team.comm.drop", "unless team.comm.kind is 'all' or 'disk'"),
    (sets("dynamics.unicycle.rate=50"), "dynamics.unicycle.rate",
     "to be left out unless dynamics.robot is unicycle"),
    (sets("dynamics.robot=unicycle", "dynamics.quadrotor.altitude=2"),
     "dynamics.quadrotor.altitude", "unless dynamics.robot is quadrotor"),
    (sets("dynamics.robot=unicycle", "dynamics.unicycle.turn_gain=2"),
     "dynamics.unicycle.turn_gain", "unless dynamics.unicycle.control is 'heading'"),
    (sets("dynamics.backend=mujoco", "dynamics.robot=unicycle", "dynamics.mass=50"),
     "dynamics.mass", "unless dynamics.robot is 'point'"),
]


@pytest.fixture
def bad_modules(tmp_path, monkeypatch):
    """A module with a syntax error and one that raises on import, importable by name."""
    (tmp_path / "mtg_hostile_syntax.py").write_text("def phi(x, t):\n    return x[:, 0] +\n")
    (tmp_path / "mtg_hostile_raise.py").write_text('raise RuntimeError("raised on import")\n')
    monkeypatch.syspath_prepend(str(tmp_path))


@pytest.mark.parametrize("extra, key, says", ROWS)
def test_bad_input_is_one_line_naming_the_key_before_anything_runs(extra, key, says, tmp_path,
                                                                   capsys, bad_modules):
    out = tmp_path / "out"
    assert run_main(["static", *B, "--out", str(out), *extra]) == 2
    err = capsys.readouterr().err.strip()
    assert len(err.splitlines()) == 1, err
    assert f"{key}: expected" in err and says in err, err
    assert not out.exists() and not (tmp_path / "out.incomplete").exists()


@pytest.mark.parametrize("make, says", [
    (lambda p: np.save(p / "f.npy", np.ones((4, 4)) * (1 + 1j)), "an array of real numbers"),
    (lambda p: np.save(p / "f.npy", np.zeros(3, dtype=[("a", "f8")])), "an array of real"),
    (lambda p: (p / "f.csv").write_text(""), "a .csv file with values"),
    (lambda p: np.save(p / "f.npy", np.full((4, 4), 1e-310)), "an array whose peak is at least"),
])
def test_field_files_that_are_no_real_array_are_refused(make, says, tmp_path, capsys):
    """(and a frames file with a frame of zeros: below)"""
    import warnings

    make(tmp_path)
    name = next(tmp_path.iterdir())
    with warnings.catch_warnings():
        warnings.simplefilter("error")  # no warning before the line either
        code = run_main(["static", *B, "--out", str(tmp_path / "o"), *sets(
            "field.kind=grid", f"field.file={name}")])
    assert code == 2 and "field.file: expected " + says in capsys.readouterr().err


@pytest.mark.parametrize("text, says", [
    ("name: x\n? [a, b]\n: 1\n", "line 2: expected keys that are plain values"),
    ("methods: [" + ", ".join(["&a [x,x,x,x,x,x,x,x,x]"] + [
        f"&{n} [" + ",".join([f"*{p}"] * 9) + "]" for p, n in zip("abcdefgh", "bcdefghi")])
     + "]\n", "methods[0]: expected a string"),
    ("a: &a [x]\nb: [" + ", ".join(["*a"] * 120) + "]\n", "at most 100 aliases"),
])
def test_yaml_that_is_no_configuration_is_one_line_and_quick(text, says, tmp_path, capsys):
    f = tmp_path / "s.yaml"
    f.write_text(text)
    assert run_main([str(f), "--no-video"]) == 2
    err = capsys.readouterr().err.strip()
    assert len(err.splitlines()) == 1 and says in err, err


@pytest.mark.parametrize("axes, says", [
    ("  - {name: g, key: field.gamma, values: [0.1, 0.2]}\n"
     "  - {name: g, key: field.gamma, values: [0.3]}\n", "axes: expected a non-empty list of axes "
     "with distinct names and keys"),
    ("  - {name: g, key: field.gamma, values: [0.1, 0.1]}\n", "values: expected a non-empty list "
     "of distinct values"),
])
def test_a_sweep_with_repeated_axes_or_values_is_refused(axes, says, tmp_path, capsys):
    f = tmp_path / "sw.yaml"
    f.write_text(f"study: s\nbase: static.yaml\naxes:\n{axes}")
    assert run_main([str(f), "--out", str(tmp_path / "o")]) == 2
    assert says in capsys.readouterr().err


def test_gaps_where_no_feature_reaches_is_fully_uncertain_not_nan():
    s = scenario("static", **{"duration": 5.0, "dynamics.backend": "ideal", "model.n_basis": 2,
                              "model.width": 0.01})
    r = simulate(s, "gaps")
    assert np.all(np.isfinite(r.positions))


def test_numpy_integers_are_integers_and_relative_files_are_resolved(tmp_path, monkeypatch):
    s = replace(scenario("static"), **{"team.n_robots": np.int64(3), "seed": np.int64(2)})
    assert s.team.n_robots == 3 and type(s.seed) is int
    with pytest.raises(ScenarioError, match="team.n_robots: expected an integer"):
        replace(scenario("static"), **{"team.n_robots": np.bool_(True)})
    monkeypatch.chdir(tmp_path)
    (tmp_path / "g").mkdir()
    np.save(tmp_path / "g" / "f.npy", np.ones((3, 3)))
    g = replace(scenario("static"), **{"field.kind": "grid", "field.file": "g/f.npy"})
    assert g.field.file == str(tmp_path / "g" / "f.npy")
    assert "lawnmower" in METHODS


def test_replay_of_a_missing_folder_says_so(tmp_path, capsys):
    assert replay_main([str(tmp_path / "nothing")]) == 2
    assert "there is no such folder" in capsys.readouterr().err


def test_a_python_field_moves_unless_declared_static():
    from mtg_mujoco.problem import Problem

    base = {"field.kind": "python", "duration": 20.0, "dynamics.backend": "ideal"}
    s = scenario("static", **base, **{"field.callable": "tests.fieldfuncs:spill"})
    r = simulate(s, "uniform")  # the spill, between the probes, is in the truth the run uses
    k = np.searchsorted(r.t_s, 7.5)
    phi = Problem(s).phi(7.5)
    assert Problem(s).truth.moving and phi.max() > 1.5
    assert r.metrics["nrmse"][k] > r.metrics["nrmse"][k - 4]  # the model misses the spill
    with pytest.raises(ScenarioError, match="field.moving: expected true: the function changes"):
        scenario("static", **base, **{"field.callable": "tests.fieldfuncs:ridge",
                                      "field.moving": False})
    still = scenario("static", **base, **{"field.callable": "tests.fieldfuncs:smooth",
                                          "field.moving": False})
    assert not Problem(still).truth.moving


def test_a_scenarios_own_modules_are_found_from_anywhere_and_on_replay(tmp_path):
    """A field function beside the scenario file: run by the installed command from another
    folder, replayed from a third (the console script has no working folder on its path)."""
    import subprocess
    import sys
    from pathlib import Path

    here, there, elsewhere = (tmp_path / n for n in ("scen", "run", "replay"))
    for d in (here, there, elsewhere):
        d.mkdir()
    (here / "my_phi_beside.py").write_text(
        "import numpy as np\ndef phi(x, t):\n"
        "    return np.exp(-0.5 * ((x - 10.0) ** 2).sum(axis=1) / 4.0)\n")
    (here / "s.yaml").write_text('field: {kind: python, callable: "my_phi_beside:phi"}\n'
                                 "duration: 5\nvideo: {enabled: false}\n"
                                 "dynamics: {backend: ideal}\n")
    bin_ = Path(sys.executable).parent
    p = subprocess.run([str(bin_ / "mtg-run"), str(here / "s.yaml"), "--out", "r"], cwd=there,
                       capture_output=True, text=True, timeout=120)
    assert p.returncode == 0, p.stderr
    q = subprocess.run([str(bin_ / "mtg-replay"), str(there / "r"), "--figures"],
                       cwd=elsewhere, capture_output=True, text=True, timeout=120)
    assert q.returncode == 0, q.stderr
    assert (there / "r" / "field.png").exists()


def test_sigterm_while_a_slow_field_is_checked_is_143_and_one_line(tmp_path):
    import signal
    import subprocess
    import sys
    import time

    (tmp_path / "slow_phi_mod.py").write_text(
        "import pathlib, time\nimport numpy as np\ndef phi(x, t):\n"
        "    pathlib.Path('called').touch()\n    time.sleep(2)\n    return np.ones(len(x))\n")
    p = subprocess.Popen([sys.executable, "-m", "mtg_mujoco.run", "static", "--no-video",
                          "--set", "field.kind=python", "--set", "field.callable=slow_phi_mod:phi",
                          "--out", "o"], cwd=tmp_path, stderr=subprocess.PIPE, text=True)
    for _ in range(600):  # until it calls the field to check it
        if (tmp_path / "called").exists():
            break
        time.sleep(0.05)
    p.send_signal(signal.SIGTERM)
    _, err = p.communicate(timeout=60)
    assert p.returncode == 143
    assert err.strip().splitlines() == ["terminated (SIGTERM) while the input was checked; "
                                        "nothing was written"]
    assert not (tmp_path / "o").exists()


def test_a_frames_file_with_a_frame_of_zeros_is_refused(tmp_path, capsys):
    a = np.ones((3, 10, 10))
    a[1] = 0.0
    np.save(tmp_path / "f.npy", a)
    assert run_main(["static", *B, "--out", str(tmp_path / "o"), *sets(
        "field.kind=grid", f"field.file={tmp_path / 'f.npy'}", "field.frame_times=[0, 10, 20]")]
        ) == 2
    assert "field.file: expected a field whose peak" in capsys.readouterr().err


@pytest.mark.parametrize("extra, says", [
    (["methods", "--variant", "a:methods=[uniform]"], "--variant a: methods: expected a key "
     "other than methods, seed"),
    (["methods", "--variant", "a:dynamics.backend=mujoco"], "--variant a: dynamics.backend: "
     "expected a key other than"),
    (["methods", "--variant", "a:video.fps=5"], "--variant a: video: expected a key other"),
    (["methods", "--variant", "a:model.alpha=1;model.alpha=2"], "--variant a: model.alpha: "
     "expected each key once"),
    (["methods", "--fields", "0", "--field-seeds", "3"], "--field-seeds: expected to be left "
     "out with --fields 0"),
    (["methods", "--random", "static"], "--random: expected a scenario whose field.kind is "
     "random"),
    (["paper", "--docs", "FILE"], "--docs: expected a folder"),
    (["paper", "--scheduler", "tcp://127.0.0.1:1"], "--scheduler: expected a Dask scheduler "
     "that answers"),
])
def test_experiments_check_what_they_write_and_reach_up_front(extra, says, tmp_path, capsys):
    from mtg_mujoco.cli import experiments_main

    (tmp_path / "FILE").write_text("")
    extra = [str(tmp_path / "FILE") if x == "FILE" else x for x in extra]
    out = tmp_path / "res"
    assert experiments_main([*extra, "--seeds", "1", "--duration", "10", "--backends", "ideal",
                             "--out", str(out)]) == 2
    err = capsys.readouterr().err.strip()
    assert len(err.splitlines()) == 1 and says in err, err
    assert not out.exists()


def test_replay_keeps_runs_apart(tmp_path, capsys):
    a, b = tmp_path / "a", tmp_path / "b"
    for out, seed in ((a, "1"), (b, "2")):
        assert run_main(["static", *B, "--out", str(out), "--seed", seed, "--set",
                         "duration=5"]) == 0
    capsys.readouterr()
    assert replay_main([str(a), "--out", str(b), "--figures"]) == 2  # b holds another run
    assert "--out: expected a folder without another run's records" in capsys.readouterr().err
    (a / "run_adaptive.npz").replace(b / "run_adaptive.npz")  # b now mixes two runs
    assert replay_main([str(b), "--figures"]) == 2
    assert "records of different runs in one folder" in capsys.readouterr().err


@pytest.mark.parametrize("craft, says", [
    (lambda meta, arrays: meta.pop("scenario"), "its meta lacks scenario"),
    (lambda meta, arrays: meta.pop("method"), "its meta lacks method"),
    (lambda meta, arrays: meta.update(scenario=""), "its scenario is empty"),
    (lambda meta, arrays: arrays.update(positions=arrays["positions"][:-3]),
     "positions has shape"),
    (lambda meta, arrays: arrays["metric_nrmse"].__setitem__(2, np.nan), "NRMSE is not finite"),
])
def test_crafted_records_are_refused_on_load(craft, says, tmp_path, capsys):
    import json

    out = tmp_path / "run"
    assert run_main(["static", *B, "--out", str(out), "--set", "duration=5"]) == 0
    path = out / "run_uniform.npz"
    with np.load(path) as z:
        arrays = {k: z[k] for k in z.files}
    meta = json.loads(str(arrays.pop("meta")))
    craft(meta, arrays)
    np.savez(path, meta=np.array(json.dumps(meta)), **arrays)
    capsys.readouterr()
    assert replay_main([str(out), "--figures"]) == 2
    err = capsys.readouterr().err.strip()
    assert len(err.splitlines()) == 1 and says in err, err


def test_a_bad_value_given_with_set_is_named_as_given(tmp_path, capsys):
    assert run_main(["static", *B, "--out", str(tmp_path / "o"), *sets("team.n_robots=0")]) == 2
    assert capsys.readouterr().err.startswith("error: --set: team.n_robots: expected an integer")


def test_a_qp_that_fails_stops_its_robots_and_is_reported(tmp_path, capsys, monkeypatch):
    import json

    from mtg_mujoco.core import safety

    monkeypatch.setattr(safety.CBF, "_qp", lambda self, *a: (None, None))  # no QP answers
    out = tmp_path / "run"
    assert run_main(["static", *B, "--out", str(out), *CBF, *sets(
        "methods=[uniform]", "team.n_robots=12", "safety.distance=3")]) == 0
    err = capsys.readouterr().err
    assert "warning: uniform: safety filter:" in err and "QPs without a solution" in err
    summary = json.loads((out / "summary.json").read_text())
    assert any("safety filter" in w for w in summary["methods"]["uniform"]["warnings"])
    tracking = summary["methods"]["uniform"]["tracking"]
    assert tracking["qp_failures"] > 0
    assert tracking["min_distance"] >= 3.0 - 1e-9  # stopped robots keep every barrier



def test_a_run_keeps_the_field_file_it_ran_on(tmp_path, capsys, monkeypatch):
    """The source changes after the run, the folder is moved: replay, re-run and load_run use the
    copy the folder keeps; a copy changed in the folder is said, in one line."""
    from mtg_mujoco.record import load_run
    from mtg_mujoco.scenario import load_scenario

    monkeypatch.chdir(tmp_path)
    x = np.linspace(0.0, 1.0, 12)
    np.save("f.npy", np.outer(np.exp(-(x - 0.3) ** 2 / 0.02), np.exp(-(x - 0.6) ** 2 / 0.03)))
    grid = sets("field.kind=grid", "field.file=f.npy", "duration=5")
    assert run_main(["static", *B, *grid, "--out", "a"]) == 0
    (kept,) = (tmp_path / "a").glob("field-*.npy")
    assert load_scenario("a/scenario.yaml").field.file == str(kept)
    np.save("f.npy", np.ones((12, 12)))  # the original changes
    (tmp_path / "a").rename(tmp_path / "moved")  # and the folder moves
    monkeypatch.chdir(tmp_path / "moved")
    first = load_run(".")["adaptive"]
    assert first.scenario.field.file == str(tmp_path / "moved" / kept.name)
    capsys.readouterr()
    assert replay_main([".", "--figures"]) == 0
    assert run_main(["scenario.yaml", "--no-video", "--out", str(tmp_path / "again")]) == 0
    assert (tmp_path / "again" / "metrics.csv").read_text() == \
        (tmp_path / "moved" / "metrics.csv").read_text()
    np.save(kept.name, np.ones((12, 12)))  # the kept copy is edited
    capsys.readouterr()
    assert replay_main([".", "--figures"]) == 2
    err = capsys.readouterr().err.strip()
    assert len(err.splitlines()) == 1 and "changed since the run" in err, err


def test_readmes_table_of_the_default_runs_is_what_its_command_prints():
    """README's "What the default runs show" is scripts/defaults.py's output (rows, columns and
    the line naming the command), so it is regenerated, never typed."""
    import importlib.util
    from pathlib import Path

    root = Path(__file__).resolve().parents[1]
    spec = importlib.util.spec_from_file_location("defaults", root / "scripts" / "defaults.py")
    defaults = importlib.util.module_from_spec(spec)
    spec.loader.exec_module(defaults)
    runs = defaults.jobs(duration=1.0, seeds=2)
    text = defaults.table(runs, [simulate(s, m) for s, m in runs])
    readme = (root / "README.md").read_text()
    block = readme.split(defaults.BEGIN)[1].split(defaults.END)[0].strip()

    def layout(t):  # the made-by line's command, the header, and each row's first two cells
        lines = t.splitlines()
        return (lines[0].split(" on ")[0], lines[2],
                [row.split(" | ")[:2] for row in lines[4:]])

    assert layout(block) == layout(text)
    assert len(layout(text)[2]) == len(defaults.SCENARIOS) * len(defaults.METHODS)
    assert " ± " in block.splitlines()[-1]  # MuJoCo as a band over seeds, never one run


@pytest.mark.parametrize("mode, says", [(1, "expected commands of shape (4, 2), got (1, 2)"),
                                        (2, "a command that is not finite for robot 0")])
def test_a_filters_commands_are_held_to_a_methods(mode, says, registered):
    """What a filter returns is checked as a method's commands are, naming the filter."""
    from mtg_mujoco.episode import CommandError
    from mtg_mujoco.registry import FILTERS

    from .plugins import Broken

    registered(FILTERS, "broken", Broken)
    Broken.mode = mode
    s = scenario("static", **{"duration": 2.0, "dynamics.backend": "ideal",
                              "safety.kind": "broken"})
    with pytest.raises(CommandError, match=r"safety filter 'broken': .*" + says.replace(
            "(", r"\(").replace(")", r"\)")):
        simulate(s, "uniform")
    Broken.mode = 3  # too fast: clipped to u_max, and counted
    r = simulate(s, "uniform")
    assert np.linalg.norm(r.commands, axis=-1).max() <= 1.0 + 1e-9
    assert any("clipped" in w for w in r.warnings)


def test_a_record_with_broken_metadata_is_one_line(tmp_path, capsys):
    import json

    from mtg_mujoco.record import save

    r = simulate(scenario("static", **{"duration": 2.0, "dynamics.backend": "ideal"}), "uniform")
    for what, change in (("not YAML", {"scenario": "a: [b"}),
                         ("a YAML object", {"scenario": "!!python/object/apply:os.system [ls]"}),
                         ("search folders", {"search": 5})):
        folder = tmp_path / what.replace(" ", "_")
        save(folder / "run_uniform.npz", r)
        with np.load(folder / "run_uniform.npz") as z:
            arrays = {k: z[k] for k in z.files}
        meta = json.loads(str(arrays.pop("meta")))
        meta.update(change)
        np.savez_compressed(folder / "run_uniform.npz", meta=np.array(json.dumps(meta)),
                            **arrays)
        assert replay_main([str(folder), "--figures"]) == 2, what
        err = capsys.readouterr().err.strip()
        assert len(err.splitlines()) == 1 and "not a readable run record" in err, err


def test_a_record_of_a_filter_registered_elsewhere_replays_with_one_line(tmp_path, capsys):
    """Registered by name in the process that ran it, unknown in the one that replays it."""
    from mtg_mujoco.registry import FILTERS

    from .plugins import Geofence

    FILTERS.register("fence", Geofence)
    try:
        assert run_main(["static", *B, "--out", str(tmp_path / "r"),
                         *sets("safety.kind=fence")]) == 0
    finally:
        FILTERS.unregister("fence")
    capsys.readouterr()
    assert replay_main([str(tmp_path / "r"), "--figures"]) == 2
    err = capsys.readouterr().err.strip()
    said = "safety.kind: expected one of 'auto', 'none', 'cbf'"
    assert len(err.splitlines()) == 1 and said in err, err


def test_flags_that_do_nothing_or_name_the_wrong_source_are_one_line(tmp_path, capsys):
    assert run_main(["static", *B, "--out", str(tmp_path / "r"), "--seed", "-1"]) == 2
    assert capsys.readouterr().err.startswith("error: --seed: expected an integer")
    assert run_main(["static", *B, "--out", str(tmp_path / "r")]) == 0
    capsys.readouterr()
    assert replay_main([str(tmp_path / "r"), "--figures", "--heatmap", "truth"]) == 2
    assert "--heatmap: expected --video" in capsys.readouterr().err


def test_a_kind_named_by_entry_point_takes_its_own_keys_with_set():
    s = replace(scenario("static"), **{"field.kind": "tests.plugins:Ring", "field.radius": 3.0})
    assert s.field.radius == 3.0
