import json
import os
from pathlib import Path

import imageio.v3 as iio
import numpy as np
import pytest

from mtg_mujoco import Problem, simulate
from mtg_mujoco.outputs.video import Heatmap, Renderer, frame_at
from mtg_mujoco.run import main

from .conftest import SCENARIOS, needs_egl, scenario

GOLDEN = Path(__file__).parent / "golden" / "frame.png"


def golden_frame():
    """A fixed small frame: a 10 s adaptive run on ideal robots, the model's heat-map, trails,
    samples."""
    s = scenario("static", duration=10.0, **{"dynamics.backend": "ideal", "video.width": 96,
                                             "video.height": 64, "video.texture": 32})
    p = Problem(s)
    res = simulate(p, "adaptive")
    r = Renderer(Problem(s))
    try:
        return frame_at(r, [Heatmap(p, res, "model")], s.duration, True)
    finally:
        r.close()


@needs_egl
def test_frame_has_the_right_size_and_is_not_blank():
    img = golden_frame()
    assert img.shape == (64, 96, 3) and img.dtype == np.uint8
    assert img.std() > 20  # not one flat colour
    assert len(np.unique(img.reshape(-1, 3), axis=0)) > 50


@needs_egl
def test_frame_matches_the_golden_image():
    img = golden_frame().astype(float)
    if os.environ.get("MTG_WRITE_GOLDEN"):  # a deliberate change of the scene: write, commit
        iio.imwrite(GOLDEN, img.astype(np.uint8))
    assert GOLDEN.exists(), f"{GOLDEN} is missing (MTG_WRITE_GOLDEN=1 writes it)"
    ref = iio.imread(GOLDEN).astype(float)
    rms = np.sqrt(np.mean((img - ref) ** 2))
    assert rms < 10.0, rms  # tolerant of GL driver differences, not of a changed scene


@needs_egl
def test_short_cli_run_writes_a_complete_run_folder(tmp_path):
    out = tmp_path / "run"
    code = main([str(SCENARIOS / "moving.yaml"), "--out", str(out), "--seed", "3",
                 "--set", "duration=10", "--set", "video.speed=5", "--set", "video.fps=4",
                 "--set", "video.width=320", "--set", "video.height=240"])
    assert code == 0
    assert not (out.parent / "run.incomplete").exists() and not (out / "INCOMPLETE").exists()
    names = {p.name for p in out.iterdir()}
    assert {"metrics.csv", "summary.json", "scenario.yaml", "field.png", "models.png",
            "trajectories.png", "metrics.png", "video_adaptive.mp4", "video_uniform.mp4"} <= names
    summary = json.loads((out / "summary.json").read_text())
    assert summary["seed"] == 3 and set(summary["methods"]) == {"adaptive", "uniform"}
    assert summary["versions"]["mujoco"] == "4.0.1"
    rows = (out / "metrics.csv").read_text().strip().splitlines()
    assert len(rows) == 1 + 2 * 21  # header + 2 methods x 21 samples (0..10 s at 2 Hz)
    frames = iio.imread(out / "video_adaptive.mp4")
    assert frames.shape == (9, 240, 320, 3)  # 10 s at 5x speed, 4 fps: frames at 0, 1.25, .. 10
    assert frames.std() > 10


@needs_egl
def test_replacing_the_base_level_renders_as_a_full_texture_upload():
    """Where the ground is magnified, only the base level is sampled: the quick upload is
    exact."""
    s = scenario("static", **{"video.width": 320, "video.height": 240, "video.texture": 64})
    r = Renderer(Problem(s))
    try:
        assert r._sub is not None
        rng = np.random.default_rng(0)
        x = np.array([[4.0, 4.0], [15.0, 5.0], [5.0, 15.0], [14.0, 16.0]])
        r.ground(rng.integers(0, 255, (64, 64, 3), dtype=np.uint8))
        rgb = rng.integers(0, 255, (64, 64, 3), dtype=np.uint8)
        r.ground(rgb)  # base level only
        quick = r.bare(x).copy()
        r.tex[:] = rgb
        r.mj.mjr_uploadTexture(r.model, r.con, r.texid)  # every level
        np.testing.assert_array_equal(quick, r.bare(x))
    finally:
        r.close()


@needs_egl
def test_a_minified_ground_uploads_every_level():
    s = scenario("static", **{"video.width": 96, "video.height": 64, "video.texture": 256})
    r = Renderer(Problem(s))
    try:
        assert r._sub is None
    finally:
        r.close()


def test_trails_shorten_for_large_teams_only():
    from mtg_mujoco.outputs.video import trail_length

    assert trail_length(scenario("static", **{"team.n_robots": 8})) == 30.0
    assert trail_length(scenario("static", **{"team.n_robots": 64})) == 240.0 / 64
    assert trail_length(scenario("static", **{"team.n_robots": 64, "video.trail": 2.0})) == 2.0


@needs_egl
def test_a_quadrotor_s_trail_ends_where_its_body_is_drawn():
    """Under the perspective camera a body at 1 m altitude is drawn farther from the image's
    centre than its ground point: the trail is projected at the body's recorded height, so it
    ends under the drawn body, not beside it (18 px at 640 x 480, 1 m up, near a corner)."""
    s = scenario("static", duration=1.0, **{"dynamics.backend": "mujoco", "team.n_robots": 1,
                                            "dynamics.robot": "quadrotor",
                                            "video.width": 640, "video.height": 480})
    p = Problem(s)
    res = simulate(p, "uniform")
    r = Renderer(p)
    try:
        pose = res.poses[-1].copy()  # (1, 7)
        k = s.n_ticks // s.ticks_per_sample
        (dots, _, _), (trail, _, _) = Heatmap(p, res, "model").marks(s.n_ticks, k, r.project)
        here = r.project(pose[:, :2], pose[:, 2])[0]  # the last tick, at its height
        assert np.linalg.norm(trail - here, axis=1).min() < 1e-9
        # and so is the sample it took there (the last tick is a sample instant)
        assert np.linalg.norm(dots - here, axis=1).min() < 1e-9
        pose[0, :2] = [2.0, 2.0]  # near a corner, where the perspective shows most
        away = pose + [100.0, 100.0, 0, 0, 0, 0, 0]  # the robot out of the picture
        blank, img = r.frame(away).astype(int), r.frame(pose).astype(int)
        drawn = np.argwhere(np.abs(img - blank).sum(axis=2) > 60)  # the body's pixels
        centre = drawn.mean(axis=0)[::-1]  # (col, row)
        aloft = r.project(pose[:, :2], pose[:, 2])[0]
        ground = r.project(pose[:, :2])[0]
    finally:
        r.close()
    assert np.linalg.norm(aloft - centre) < 2.0
    assert np.linalg.norm(ground - centre) > 5.0  # 7.9 px: the ground point is beside it


def test_headings_tilts_and_crashes_are_marked_where_the_bodies_are_too_small_to_show_them():
    from mtg_mujoco.outputs.video import body_marks

    uni = Problem(scenario("static", **{"dynamics.robot": "unicycle"}))
    centres = np.array([[100.0, 100.0], [200.0, 100.0]])
    pose = np.array([[5.0, 5.0, 0.0], [8.0, 5.0, np.pi / 2]])
    (stroke, _, _), = body_marks(uni, pose, centres, 5.0)
    stroke = stroke.reshape(-1, 2, 2)  # (S, N, (col, row))
    assert np.allclose(stroke[:, 0, 1], 100.0) and stroke[-1, 0, 0] == pytest.approx(112.5)
    assert np.allclose(stroke[:, 1, 0], 200.0) and stroke[-1, 1, 1] == pytest.approx(87.5)
    quad = Problem(scenario("static", **{"dynamics.robot": "quadrotor"}))
    a = np.radians(35.0) / 2  # a 35 degree tilt about y: the thrust leans toward +x
    pose = np.array([[5.0, 5.0, 1.0, 1.0, 0.0, 0.0, 0.0],
                     [8.0, 5.0, 1.0, np.cos(a), 0.0, np.sin(a), 0.0]])
    marks = body_marks(quad, pose, centres, 5.0)
    assert len(marks) == 2  # both aloft: their arms and tilts, no cross
    arms = marks[0][0].reshape(6, 2, 4, 2) - centres[None, :, None]  # (S, N, arm, (col, row))
    assert np.allclose(np.abs(arms[-1, 0]), 8.0 / np.sqrt(2))  # at yaw 0: the diagonals, 8 px
    stroke = marks[1][0].reshape(-1, 2, 2)
    assert np.allclose(stroke[:, 0], centres[0])  # level: no lean
    assert stroke[-1, 1, 0] - 200.0 == pytest.approx(40 * np.sin(np.radians(35.0)))
    assert len(body_marks(quad, pose, centres, 5.0, np.array([False, False]))) == 2
    marks = body_marks(quad, pose, centres, 5.0, np.array([False, True]))  # robot 1 crashed
    cross = marks[2][0]
    assert len(marks) == 3 and np.abs(cross - centres[1]).max() == pytest.approx(7.5)
    assert body_marks(Problem(scenario("static")), pose[:, :2], centres, 5.0) == []
