"""The interactive record: a Rerun recording, read back with Rerun's own reader, holds what was
logged (trajectories, samples, the model's heat-map, the metrics), live or from a run folder."""

import numpy as np
import pytest
import rerun as rr

from mtg_mujoco import simulate
from mtg_mujoco.cli import replay_main, run_main
from mtg_mujoco.outputs.rerun import TEXELS, Live
from mtg_mujoco.problem import Problem
from mtg_mujoco.record import load_run

from .conftest import scenario

FAST = ["--no-video", "--set", "duration=10", "--set", "dynamics.backend=ideal"]


def read(path, contents: str) -> dict:
    """Columns of the recording at `path` on the timeline t, by Rerun's own reader (a server
    on the loopback address)."""
    with rr.server.Server(host="127.0.0.1", datasets={"run": [str(path)]}) as server:
        ds = server.client().get_dataset("run")
        return ds.filter_contents(contents).reader(index="t").to_arrow_table().to_pydict()


def seconds(column) -> np.ndarray:
    return np.array([x.total_seconds() for x in column])


def check(path, r):
    """The recording at `path` holds what result `r` computed."""
    m = r.method
    got = read(path, f"/{m}/metrics/nrmse")
    col = f"/{m}/metrics/nrmse:Scalars:scalars"
    np.testing.assert_allclose(seconds(got["t"]), r.t_s)
    np.testing.assert_array_equal([v[0] for v in got[col]], r.metrics["nrmse"])
    got = read(path, f"/{m}/robots")
    np.testing.assert_allclose(seconds(got["t"]), r.t, atol=1e-9)
    pos = np.array([np.array(v) for v in got[f"/{m}/robots:Points2D:positions"]])
    np.testing.assert_allclose(pos, r.positions.astype(np.float32), rtol=1e-6)
    got = read(path, f"/{m}/model")
    buf = got[f"/{m}/model:Image:buffer"]
    assert len(buf) == len(r.t_s)
    last = np.frombuffer(bytes(np.array(buf[-1][0], np.uint8)), np.float32)
    assert last.shape == (TEXELS * TEXELS,) and last.max() > 0.3  # the model learnt a bump


def test_run_writes_a_recording_that_reads_back(tmp_path):
    out, rrd = tmp_path / "run", tmp_path / "run.rrd"
    assert run_main(["static", "--out", str(out), *FAST, "--rerun", str(rrd)]) == 0
    for r in load_run(out).values():
        check(rrd, r)
    again = tmp_path / "again.rrd"  # replay writes the same from the run records
    assert replay_main([str(out), "--rerun", str(again)]) == 0
    check(again, load_run(out)["adaptive"])
    assert not list(tmp_path.glob(".*part*"))


def test_the_live_stream_is_the_run_as_it_went(tmp_path):
    s = scenario("moving", **{"duration": 5.0, "dynamics.backend": "ideal"})
    p = Problem(s)
    rrd = tmp_path / "live.rrd"

    live = Live(rrd, p, "gaps", "test-recording")
    r = simulate(p, "gaps", observers=[live])
    live.close()
    check(rrd, r)


@pytest.mark.parametrize("extra, expected", [
    (["--rerun", "run.txt"], "--rerun: expected a new .rrd file"),
    (["--rerun", "nosuch/run.rrd"], "--rerun: expected a new .rrd file in an existing folder"),
    (["--rerun", "http://x"], "--rerun: expected a .rrd file or a viewer's address"),
    (["--rerun", "/proc/x.rrd"], "in an existing folder it may write"),
    (["--rerun", "rerun+http://"], "--rerun: expected a .rrd file or a viewer's address"),
    (["--rerun", "rerun+http://127.0.0.1:99999/proxy"], "a viewer's address"),
    (["--rerun", "rerun+http://127.0.0.1:9/proxy"], "a Rerun viewer listening at 127.0.0.1:9"),
])
def test_bad_rerun_targets_are_one_line(tmp_path, monkeypatch, capsys, extra, expected):
    monkeypatch.chdir(tmp_path)
    assert run_main(["static", "--out", "out", *FAST, *extra]) == 2
    err = capsys.readouterr().err.strip()
    assert len(err.splitlines()) == 1 and expected in err
    assert not (tmp_path / "out").exists()


def test_a_sweep_is_not_streamed(tmp_path, capsys):
    assert run_main(["tracking", "--out", str(tmp_path / "o"), "--rerun",
                     str(tmp_path / "x.rrd")]) == 2
    assert "not a whole sweep" in capsys.readouterr().err


def test_without_rerun_sdk_the_flag_says_what_to_install(tmp_path, monkeypatch, capsys):
    import importlib.util

    real = importlib.util.find_spec
    monkeypatch.setattr(importlib.util, "find_spec",
                        lambda name, *a: None if name == "rerun" else real(name, *a))
    assert run_main(["static", "--out", str(tmp_path / "o"), *FAST, "--rerun",
                     str(tmp_path / "x.rrd")]) == 2
    assert "pip install 'mtg_mujoco[rerun]'" in capsys.readouterr().err
