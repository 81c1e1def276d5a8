import os
import subprocess
import sys

import numpy as np
import pytest

from mtg_mujoco.run import main

from .conftest import ROOT, SCENARIOS


def run_bad(tmp_path, capsys, text=None, extra=(), scenario=None):
    path = scenario or tmp_path / "bad.yaml"
    if text is not None:
        path.write_text(text)
    out = tmp_path / "out"
    code = main([str(path), "--out", str(out), "--no-video", *extra])
    err = capsys.readouterr().err.strip()
    assert not out.exists() and not (tmp_path / "out.incomplete").exists()
    return code, err, str(path)


@pytest.mark.parametrize("text, key, expected", [
    ("field:\n  gama: 0.3\n", "field.gama", "one of the keys"),
    ("team:\n  n_robots: four\n", "team.n_robots", "an integer"),
    ("rates:\n  sample_rate: -2\n", "rates.sample_rate", "a positive finite number"),
    ("ergodic:\n  n_coeffs: 0\n", "ergodic.n_coeffs", "an integer in [1, 100]"),
    ("field:\n  gamma: 1.5\n", "field.gamma", "a number in (0, 1]"),
    ("rates:\n  sample_rate: 20\n", "rates.sample_rate", "at most the control rate"),
    ("dynamics:\n  backend: bullet\n", "dynamics.backend", "one of 'mujoco', 'ideal'"),
    ("field:\n  bumps:\n    - {center: [1, 2], sigma: -1}\n", "field.bumps[0].sigma",
     "a number of metres in"),
    ("team:\n  initial_positions: [[1, 2]]\n", "team.initial_positions", "4 positions"),
    ("model:\n  tau_forget: null\n", "model.tau_forget", "a number"),
    ("duration: 10.05\n", "duration", "a whole number of control periods"),
    ("dynamics:\n  delay: 0.0031\n", "dynamics.delay", "a whole multiple of rates.physics_dt"),
    ("- just\n- a list\n", "<top>", "a mapping"),
    ("field: {gamma: [0.2\n", "line", "valid YAML"),
])
def test_bad_scenario_values_exit_2_with_file_key_and_expectation(tmp_path, capsys, text, key,
                                                                  expected):
    code, err, path = run_bad(tmp_path, capsys, text)
    assert code == 2
    assert len(err.splitlines()) == 1
    assert err.startswith(f"error: {path}: {key}")
    assert expected in err


def test_missing_file_exits_2(tmp_path, capsys):
    code, err, path = run_bad(tmp_path, capsys, scenario=tmp_path / "nope.yaml")
    assert code == 2 and path in err and "an existing scenario file" in err


@pytest.mark.parametrize("item, key", [("field.gama=0.3", "field.gama"),
                                       ("team.n_robots.x=1", "team.n_robots.x"),
                                       ("novalue", "novalue")])
def test_bad_overrides_exit_2_naming_the_key(tmp_path, capsys, item, key):
    code, err, _ = run_bad(tmp_path, capsys, scenario=SCENARIOS / "static.yaml",
                           extra=["--set", item])
    assert code == 2 and err.startswith(f"error: --set: {key}")


def test_override_values_are_validated_too(tmp_path, capsys):
    code, err, _ = run_bad(tmp_path, capsys, scenario=SCENARIOS / "static.yaml",
                           extra=["--set", "field.gamma=0"])
    assert code == 2 and "field.gamma: expected a number in (0, 1], got 0" in err


def test_existing_output_folder_is_refused(tmp_path, capsys):
    out = tmp_path / "out"
    out.mkdir()
    code = main([str(SCENARIOS / "static.yaml"), "--out", str(out), "--no-video"])
    assert code == 2 and "does not exist yet" in capsys.readouterr().err


def test_a_failing_run_leaves_a_folder_marked_incomplete(tmp_path, capsys, monkeypatch):
    from mtg_mujoco.outputs import figures as report

    def broken(*args, **kwargs):
        raise RuntimeError("figure backend exploded")

    monkeypatch.setattr(report, "figures", broken)
    out = tmp_path / "out"
    code = main([str(SCENARIOS / "static.yaml"), "--out", str(out), "--no-video",
                 "--set", "duration=2"])
    assert code == 1 and not out.exists()
    marker = tmp_path / "out.incomplete" / "INCOMPLETE"
    assert "figure backend exploded" in marker.read_text()
    assert "partial output" in capsys.readouterr().err


def cli(args, env=None):
    return subprocess.run([sys.executable, "-m", "mtg_mujoco.run", *args], cwd=ROOT,
                          capture_output=True, text=True, env=env, timeout=300)


def test_cli_process_exit_code_and_single_line(tmp_path):
    bad = tmp_path / "bad.yaml"
    bad.write_text("ergodic:\n  n_coeffs: 0\n")
    p = cli([str(bad), "--no-video"])
    assert p.returncode == 2
    assert p.stderr.strip().count("\n") == 0 and "ergodic.n_coeffs" in p.stderr


def test_missing_egl_is_one_actionable_line_and_no_video_still_works(tmp_path):
    env = dict(os.environ, MUJOCO_GL="egl", __EGL_VENDOR_LIBRARY_FILENAMES="/nonexistent.json")
    probe = subprocess.run([sys.executable, "-c", "from mtg_mujoco.outputs.video import probe; "
                            "import sys; sys.exit(probe() is None)"], env=env, cwd=ROOT)
    if probe.returncode != 0:
        pytest.skip("could not hide EGL from a child process here")
    p = cli([str(SCENARIOS / "static.yaml"), "--out", str(tmp_path / "a")], env)
    assert p.returncode == 3
    assert p.stderr.strip().count("\n") == 0
    assert "libegl1 libegl-mesa0 libgl1-mesa-dri" in p.stderr and "--no-video" in p.stderr
    assert not (tmp_path / "a").exists()
    p = cli([str(SCENARIOS / "static.yaml"), "--out", str(tmp_path / "b"), "--no-video",
             "--set", "duration=2"], env)
    assert p.returncode == 0, p.stderr
    assert (tmp_path / "b" / "summary.json").exists()


def test_parallel_and_serial_runs_write_the_same_numbers(tmp_path, capsys):
    args = [str(SCENARIOS / "moving.yaml"), "--no-video", "--set", "duration=20"]
    assert main([*args, "--out", str(tmp_path / "serial"), "--jobs", "1"]) == 0
    assert main([*args, "--out", str(tmp_path / "parallel"), "--jobs", "2"]) == 0
    a = (tmp_path / "serial" / "metrics.csv").read_text()
    assert a == (tmp_path / "parallel" / "metrics.csv").read_text()
    assert "adaptive" in capsys.readouterr().out  # the summary table


def test_the_scenario_a_run_wrote_reruns_to_the_same_numbers(tmp_path, capsys):
    first = tmp_path / "first"
    assert main(["static", "--out", str(first), "--no-video", "--set", "duration=2"]) == 0
    again = tmp_path / "again"
    assert main([str(first / "scenario.yaml"), "--out", str(again)]) == 0
    assert (first / "metrics.csv").read_text() == (again / "metrics.csv").read_text()
    assert (first / "scenario.yaml").read_text() == (again / "scenario.yaml").read_text()


def test_a_packaged_scenario_runs_by_name_from_any_directory(tmp_path):
    p = subprocess.run([sys.executable, "-m", "mtg_mujoco.run", "static", "--no-video",
                        "--set", "duration=2", "--out", "here"], cwd=tmp_path,
                       capture_output=True, text=True, timeout=300)
    assert p.returncode == 0, p.stderr
    assert (tmp_path / "here" / "run_adaptive.npz").exists()


@pytest.mark.parametrize("extra, expected", [
    (["--set", "duration=0.5"], "duration: expected at least two sample periods"),
    (["--set", "rates.sample_rate=0.01", "--set", "duration=20"], "at least two sample periods"),
    (["--seed", "-1"], "seed: expected an integer in [0, 2**63)"),
    (["--set", "seed=18446744073709551616"], "seed: expected an integer in [0, 2**63)"),
    (["--set", "name=../../escaped"], "name: expected a plain file name"),
    (["--set", 'name="a\\0b"'], "name: expected a plain file name"),
    # values that would hang, or give NaN
    (["--set", "team.n_robots=100000"], "team.n_robots: expected an integer in [1, 256]"),
    (["--set", "ergodic.n_coeffs=10000"], "ergodic.n_coeffs: expected an integer in [1, 100]"),
    (["--set", "video.width=16384"], "video.width: expected a multiple of 16"),
    (["--set", "field.bumps=[{center: [-60.0, 10.0], end: [10.0, 10.0], sigma: 2.0}]"],
     "field.bumps: expected a bump that reaches A at t = 0"),
    (["--set", "field.bumps=[{center: [.inf, 10.0], sigma: 2.0}]"], "finite coordinates"),
    (["--set", "field.bumps=[{center: [5.0, 10.0], sigma: 1e-300}]"], "sigma: expected"),
    (["--set", "field.bumps=[{center: [5.0, 10.0], amplitude: 1e-300}]"], "amplitude: expected"),
    (["--set", "model.width=1e-300"], "model.width: expected a number in [0.01, 100]"),
    (["--set", "field.noise_std=1e200"], "field.noise_std: expected a number in [0, 1000]"),
])
def test_values_that_cannot_run_are_refused_up_front(tmp_path, capsys, extra, expected):
    code, err, _ = run_bad(tmp_path, capsys, scenario=SCENARIOS / "static.yaml", extra=extra)
    assert code == 2 and len(err.splitlines()) == 1 and expected in err, err


@pytest.mark.parametrize("text, expected", [
    ("field:\n  gamma: 0.2\n  gamma: 0.3\n", "line 3: expected each key once ('gamma'"),
    (b"\xff\xfe m\x00", "expected a UTF-8 text file"),
])
def test_duplicate_keys_and_binary_files_are_one_line(tmp_path, capsys, text, expected):
    path = tmp_path / "bad.yaml"
    path.write_bytes(text if isinstance(text, bytes) else text.encode())
    code, err, _ = run_bad(tmp_path, capsys, scenario=path)
    assert code == 2 and len(err.splitlines()) == 1 and expected in err, err


def test_numbers_in_exponent_form_are_numbers(tmp_path):
    from mtg_mujoco.scenario import load_scenario

    path = tmp_path / "s.yaml"
    path.write_text("dynamics:\n  force_limit: 1e6\nduration: 3e1\n")
    s = load_scenario(path)
    assert s.dynamics.force_limit == 1e6 and s.duration == 30.0


def test_jobs_below_one_are_refused(tmp_path):
    p = cli(["static", "--no-video", "--jobs", "0", "--out", str(tmp_path / "x")])
    assert p.returncode == 2 and "expected an integer >= 1" in p.stderr
    assert not (tmp_path / "x").exists()


def test_a_left_over_incomplete_folder_is_never_deleted(tmp_path, capsys):
    stale = tmp_path / "out.incomplete"
    stale.mkdir()
    (stale / "mine.txt").write_text("a user's file")
    code = main(["static", "--no-video", "--set", "duration=2", "--out", str(tmp_path / "out")])
    err = capsys.readouterr().err
    assert code == 2 and "out.incomplete" in err and len(err.strip().splitlines()) == 1
    assert (stale / "mine.txt").read_text() == "a user's file"


def test_a_numeric_overflow_in_the_simulation_is_an_error_not_a_warning(tmp_path, capsys,
                                                                         monkeypatch):
    from mtg_mujoco.core.field import Bumps

    monkeypatch.setattr(Bumps, "__call__", lambda self, x, t: np.full(len(x), 1e300) * 1e10)
    out = tmp_path / "out"
    code = main(["static", "--no-video", "--set", "duration=5", "--set", "methods=[adaptive]",
                 "--out", str(out)])
    err = capsys.readouterr().err.strip()
    assert code == 1 and "FloatingPointError: overflow" in err and len(err.splitlines()) == 1
    assert "FloatingPointError" in (tmp_path / "out.incomplete" / "INCOMPLETE").read_text()


def test_two_runs_on_one_folder_never_mix(tmp_path):
    """Concurrent runs with the same --out: one owns the folder, the other exits 2 at once."""
    out = tmp_path / "out"
    args = [sys.executable, "-m", "mtg_mujoco.run", "static", "--no-video", "--set",
            "duration=30", "--out", str(out), "--jobs", "1"]
    procs = [subprocess.Popen([*args, "--seed", str(seed)], cwd=ROOT, stdout=subprocess.PIPE,
                              stderr=subprocess.PIPE, text=True) for seed in (1, 2)]
    results = [(p.wait(timeout=300), p.stderr.read()) for p in procs]
    codes = sorted(code for code, _ in results)
    assert codes == [0, 2], results
    loser = next(err for code, err in results if code == 2)
    assert len(loser.strip().splitlines()) == 1 and "--out" in loser
    import json

    import yaml

    summary = json.loads((out / "summary.json").read_text())
    written = yaml.safe_load((out / "scenario.yaml").read_text())
    assert summary["seed"] == written["seed"] and not (tmp_path / "out.incomplete").exists()
    from mtg_mujoco import load_run

    assert {r.scenario.seed for r in load_run(out).values()} == {summary["seed"]}


def test_a_video_of_too_many_frames_is_refused():
    from mtg_mujoco.scenario import ScenarioError, load_scenario

    with pytest.raises(ScenarioError, match="video.speed: expected at most 100000 frames"):
        load_scenario("static", [("video.speed", 1e-6)])


@pytest.mark.parametrize("out", ["/etc/hostname/sub", "/proc/x"])
def test_an_output_folder_that_cannot_be_made_is_one_line(out, capsys):
    code = main(["static", "--no-video", "--set", "duration=2", "--out", out])
    err = capsys.readouterr().err.strip()
    assert code == 2 and len(err.splitlines()) == 1 and "cannot create" in err


@pytest.mark.parametrize("module", ["run", "experiments"])
def test_no_out_in_a_working_directory_that_takes_no_folder_is_one_line(module):
    # /proc takes no new folder, even for root: the default runs/ or results/ cannot be made.
    args = ["static", "--no-video", "--set", "duration=2"] if module == "run" else \
        ["paper", "--seeds", "1", "--duration", "2"]
    p = subprocess.run([sys.executable, "-m", f"mtg_mujoco.{module}", *args], cwd="/proc",
                       capture_output=True, text=True, timeout=120,
                       env={**os.environ, "PYTHONPATH": str(ROOT)})
    err = p.stderr.strip()
    assert p.returncode == 2 and len(err.splitlines()) == 1 and "cannot create" in err, err


@pytest.mark.parametrize("backend, commands", [
    ("bogus", ("help", "no-video", "video")), ("osmesa", ("no-video",)), ("glfw", ("video",))])
def test_help_and_no_video_need_no_gl_backend(backend, commands, tmp_path):
    env = {k: v for k, v in os.environ.items() if k not in ("DISPLAY", "WAYLAND_DISPLAY")}
    env["MUJOCO_GL"] = backend
    if "help" in commands:
        assert cli(["--help"], env).returncode == 0
    if "no-video" in commands:
        p = cli(["static", "--no-video", "--set", "duration=2", "--out", str(tmp_path / "a")],
                env)
        assert p.returncode == 0, p.stderr
    if "video" in commands:  # refused before simulating, in one line
        p = cli(["static", "--set", "duration=2", "--out", str(tmp_path / "b")], env)
        assert p.returncode == 3 and p.stderr.strip().count("\n") == 0, p.stderr
        assert "--no-video" in p.stderr and not (tmp_path / "b").exists()
        assert not (tmp_path / "b.incomplete").exists()


@pytest.mark.parametrize("args", [[], ["static", "--format", "jpg"], ["static", "--jobs", "x"]])
def test_argument_errors_are_one_line(args, capsys):
    with pytest.raises(SystemExit) as e:
        main(args)
    err = capsys.readouterr().err.strip()
    assert e.value.code == 2 and len(err.splitlines()) == 1 and err.startswith("error: mtg-run")


def test_a_multi_line_failure_is_still_one_line(tmp_path, capsys, monkeypatch):
    from mtg_mujoco import scene

    def broken(s):
        raise ValueError("Error: repeated name 'r0_hull'\nElement name 'r0_hull', id 3")

    monkeypatch.setattr(scene, "build_model", broken)
    code = main(["static", "--no-video", "--set", "duration=2", "--set", "methods=[adaptive]",
                 "--out", str(tmp_path / "out")])
    err = capsys.readouterr().err.strip()
    assert code == 1 and len(err.splitlines()) == 1 and "repeated name" in err


def test_the_run_table_says_what_ran_the_body_backend_and_filter(tmp_path, capsys):
    args = ["moving", "--set", "duration=2", "--set", "dynamics.contact=false",
            "--set", "safety.kind=cbf", "--no-video", "--quiet", "--out", str(tmp_path / "o")]
    assert main(args) == 0
    out = capsys.readouterr().out.splitlines()
    assert out[1] == "point robots on mujoco, safety filter cbf"
    rows = [line.split() for line in out if line.startswith(("adaptive", " uniform"))]
    assert rows and all(r[7] == "off" for r in rows)  # contacts switched off, not "0.000"
    import json
    summary = json.loads((tmp_path / "o" / "summary.json").read_text())
    assert (summary["robot"], summary["backend"], summary["filter"], summary["contact"]) == \
        ("point", "mujoco", "cbf", False)
