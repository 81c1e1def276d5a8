"""The run record: what a run folder stores reloads to what was computed, and replays."""

import imageio.v3 as iio
import numpy as np
import pytest

from mtg_mujoco import load_run, simulate
from mtg_mujoco.cli import replay_main, run_main
from mtg_mujoco.record import ARRAYS, RecordError, load, save
from mtg_mujoco.studies.store import Store

from .conftest import needs_egl, scenario

SMALL = ["--set", "duration=10", "--set", "video.speed=5", "--set", "video.fps=4",
         "--set", "video.width=160", "--set", "video.height=128"]


def assert_same(a, b):
    assert a.method == b.method and a.scenario == b.scenario
    for k in ARRAYS:
        np.testing.assert_array_equal(getattr(a, k), getattr(b, k), err_msg=k)
    assert a.metrics.keys() == b.metrics.keys()
    for k in a.metrics:
        np.testing.assert_array_equal(a.metrics[k], b.metrics[k], err_msg=k)
    assert a.tracking == b.tracking and a.warnings == b.warnings


def test_load_run_returns_what_simulate_returned(tmp_path):
    out = tmp_path / "run"
    assert run_main(["moving", "--out", str(out), "--no-video", "--set", "duration=10"]) == 0
    runs = load_run(out)
    assert list(runs) == ["adaptive", "uniform"]
    for method, r in runs.items():
        assert_same(r, simulate(r.scenario, method))


def test_records_keep_step_velocities_and_reject_a_truncated_file(tmp_path):
    r = simulate(scenario("static", duration=2.0), "uniform", record_steps=True)
    save(tmp_path / "r.npz", r)
    back = load(tmp_path / "r.npz")
    assert_same(back, r)
    np.testing.assert_array_equal(back.step_velocities, r.step_velocities)
    data = (tmp_path / "r.npz").read_bytes()
    (tmp_path / "cut.npz").write_bytes(data[: len(data) // 2])
    with pytest.raises(RecordError, match="not a readable run record"):
        load(tmp_path / "cut.npz")


def test_the_store_reruns_what_is_corrupt_or_of_another_configuration(tmp_path, capsys):
    s = scenario("static", duration=2.0, **{"dynamics.backend": "ideal"})
    store = Store(tmp_path)
    store.put("a", simulate(s, "uniform"))
    assert_same(store.get("a", s, "uniform"), simulate(s, "uniform"))
    assert store.get("a", s, "adaptive") is None
    assert store.get("a", scenario("static", duration=4.0), "uniform") is None
    store.path("a").write_bytes(b"")
    assert store.get("a", s, "uniform") is None
    assert capsys.readouterr().err.count("running it again") == 3


def test_replay_of_a_folder_without_records_is_one_line(tmp_path, capsys):
    assert replay_main([str(tmp_path)]) == 2
    err = capsys.readouterr().err.strip()
    assert len(err.splitlines()) == 1 and "no run records" in err


@needs_egl
def test_replay_redraws_and_rerenders_without_simulating(tmp_path, monkeypatch):
    out = tmp_path / "run"
    assert run_main(["static", "--out", str(out), *SMALL]) == 0
    first = iio.imread(out / "video_adaptive.mp4")
    from mtg_mujoco import sim

    def no(*args, **kwargs):
        raise AssertionError("replay simulated")

    monkeypatch.setattr(sim.Episode, "step", no)
    again = tmp_path / "again"
    assert replay_main([str(out), "--out", str(again), "--format", "pdf", "--jobs", "1",
                        "--heatmap", "truth"]) == 0
    for name in ("field", "models", "trajectories", "metrics"):
        assert (again / f"{name}.pdf").read_bytes().startswith(b"%PDF")
    frames = iio.imread(again / "video_adaptive.mp4")
    assert frames.shape == first.shape  # same frame count and size
    assert not np.array_equal(frames, first)  # the heat-map now shows the truth
    assert replay_main([str(out), "--out", str(again), "--video", "side_by_side"]) == 0
    both = iio.imread(again / "video_side_by_side.mp4")
    assert both.shape == (first.shape[0], first.shape[1], 2 * first.shape[2], 3)


@needs_egl
def test_side_by_side_layout_writes_one_video_with_every_method(tmp_path):
    out = tmp_path / "run"
    assert run_main(["moving", "--out", str(out), *SMALL, "--set",
                     "video.layout=side_by_side"]) == 0
    videos = sorted(p.name for p in out.glob("*.mp4"))
    assert videos == ["video_side_by_side.mp4"]
    frames = iio.imread(out / videos[0])
    assert frames.shape == (9, 128, 320, 3)
    left, right = frames[-1, :, :160], frames[-1, :, 160:]
    assert not np.array_equal(left, right)  # two methods, two different panels


def test_the_store_keeps_a_run_when_a_study_adds_methods(tmp_path):
    """A run of one method does not depend on the others a study lists: adding a method to
    --methods reuses every stored run."""
    from mtg_mujoco.scenario import replace

    s = scenario("static", duration=2.0, **{"dynamics.backend": "ideal"})
    store = Store(tmp_path)
    store.put("a", simulate(s, "uniform"))
    more = replace(s, methods=["uniform", "adaptive", "hedac"])
    assert store.get("a", more, "uniform") is not None


GONE = '''import numpy as np


def phi(x, t):
    return np.exp(-0.5 * ((x - 10.0) ** 2).sum(axis=1) / 9.0)
'''


def test_a_record_is_data_read_without_mujoco_or_user_code(tmp_path):
    """A run with a python field and a user's method, read back in a fresh process: no MuJoCo
    imported and no user module run. The field's module then goes away: the record still
    loads, and running it again (or replaying it) says what is missing."""
    import subprocess
    import sys

    from mtg_mujoco import Problem
    from mtg_mujoco.scenario import ScenarioError

    from .conftest import ROOT

    (tmp_path / "gone_field.py").write_text(GONE)
    f = tmp_path / "s.yaml"
    f.write_text("duration: 5.0\nmethods: ['tests.plugins:Orbit', uniform]\n"
                 "orbit: {radius: 4.0}\nvideo: {enabled: false}\n"
                 "field: {kind: python, callable: 'gone_field:phi', moving: false}\n")
    out = tmp_path / "run"
    run = subprocess.run([sys.executable, "-m", "mtg_mujoco.run", str(f), "--out", str(out)],
                         cwd=ROOT, capture_output=True, text=True)
    assert run.returncode == 0, run.stderr
    code = ("import sys; from mtg_mujoco import load_run; r = load_run(sys.argv[1]); "
            "print(sorted(r), r['uniform'].scenario.orbit.radius, 'mujoco' in sys.modules, "
            "[m for m in sys.modules if m.startswith(('gone_field', 'tests'))])")
    read = subprocess.run([sys.executable, "-c", code, str(out)], cwd=tmp_path,
                          capture_output=True, text=True, check=True)
    assert read.stdout.split("\n")[0] == "['tests.plugins:Orbit', 'uniform'] 4.0 False []"
    (tmp_path / "gone_field.py").unlink()
    runs = load_run(out)  # still whole, still data
    assert runs["uniform"].scenario.field.callable == "gone_field:phi"
    sys.modules.pop("gone_field", None)
    with pytest.raises(ScenarioError, match=r"field\.callable: expected an importable function "
                                            r"\(ModuleNotFoundError"):
        Problem(runs["uniform"].scenario)
    assert replay_main([str(out), "--figures"]) == 2


def test_a_record_of_format_1_reads_with_todays_keys(tmp_path):
    """Format 1 named the video's heat-map `video.floor` (a second meaning of floor)."""
    import json

    import yaml

    r = simulate(scenario("static", duration=2.0), "uniform")
    save(tmp_path / "r.npz", r)
    with np.load(tmp_path / "r.npz") as z:
        arrays = {k: z[k] for k in z.files}
    meta = json.loads(str(arrays.pop("meta")))
    data = yaml.safe_load(meta["scenario"])
    data["video"]["floor"] = data["video"].pop("heatmap")
    meta.update(format=1, scenario=yaml.safe_dump(data, sort_keys=False))
    np.savez_compressed(tmp_path / "old.npz", meta=np.array(json.dumps(meta)), **arrays)
    old = load(tmp_path / "old.npz")
    assert old.scenario == r.scenario and old.scenario.video.heatmap == "model"


def test_the_store_reads_auto_as_the_filter_it_runs(tmp_path):
    """A run stored with safety.kind none (before auto was the default) is the run auto makes
    of a point mass, not of a unicycle (auto gives it the barriers)."""
    from mtg_mujoco.scenario import replace

    s = scenario("static", duration=2.0, **{"dynamics.backend": "ideal"})
    store = Store(tmp_path)
    store.put("a", simulate(replace(s, **{"safety.kind": "none"}), "uniform"))
    assert s.safety.kind == "auto" and store.get("a", s, "uniform") is not None
    u = replace(s, **{"dynamics.robot": "unicycle"})
    store.put("u", simulate(replace(u, **{"safety.kind": "none"}), "uniform"))
    assert store.get("u", u, "uniform") is None
    store.put("c", simulate(replace(u, **{"safety.kind": "cbf"}), "uniform"))
    assert store.get("c", u, "uniform") is not None
