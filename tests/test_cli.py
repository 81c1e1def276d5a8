import os
import subprocess
import sys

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
    ("ergodic:\n  n_coeffs: 0\n", "ergodic.n_coeffs", "an integer >= 1"),
    ("field:\n  gamma: 1.5\n", "field.gamma", "a number in (0, 1]"),
    ("rates:\n  sample_rate: 20\n", "rates.sample_rate", "at most the control rate"),
    ("dynamics:\n  backend: bullet\n", "dynamics.backend", "one of 'mujoco', 'ideal'"),
    ("field:\n  bumps:\n    - {center: [1, 2], sigma: -1}\n", "field.bumps[0].sigma", "positive"),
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
