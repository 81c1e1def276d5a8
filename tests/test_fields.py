"""Field kinds of one's own: arrays and images stretched over A, seeded random fields, Python
functions, and the one-line errors for bad ones."""

import imageio.v3 as iio
import numpy as np
import pytest

from mtg_mujoco import simulate
from mtg_mujoco.core.basis import Grid
from mtg_mujoco.problem import Problem
from mtg_mujoco.scenario import ScenarioError, load_scenario

from . import fieldfuncs
from .conftest import scenario

SIZE = (20.0, 10.0)


def grid_scenario(tmp_path, values, name="f.npy", **field):
    path = tmp_path / name
    if name.endswith(".npy"):
        np.save(path, values)
    elif name.endswith(".csv"):
        np.savetxt(path, values, delimiter=",")
    else:
        iio.imwrite(path, values)
    text = (f"domain: {{size: [{SIZE[0]}, {SIZE[1]}], grid: 40}}\nduration: 10.0\n"
            f"field: {{kind: grid, file: {name}"
            + "".join(f", {k}: {v}" for k, v in field.items()) + "}\n")
    (tmp_path / "s.yaml").write_text(text)
    return load_scenario(tmp_path / "s.yaml")


def centres(n, L):
    return (np.arange(n) + 0.5) * L / n


@pytest.mark.parametrize("name", ["f.npy", "f.csv"])
def test_a_grid_field_equals_its_array_at_the_cell_centres(tmp_path, name):
    a = np.arange(12.0).reshape(4, 3) + 1.0  # asymmetric in both axes, [ix, iy]
    p = Problem(grid_scenario(tmp_path, a, name, scale=2.0))
    X, Y = np.meshgrid(centres(4, SIZE[0]), centres(3, SIZE[1]), indexing="ij")
    got = p.truth(np.stack([X.ravel(), Y.ravel()], axis=1), 0.0).reshape(4, 3)
    np.testing.assert_allclose(got, a * 2.0 / a.max())  # peak = field.scale
    # bilinear between centres, clamped beyond them
    mid = np.array([[0.5 * (X[0, 0] + X[1, 0]), Y[0, 0]], [0.0, 0.0], [SIZE[0], SIZE[1]]])
    np.testing.assert_allclose(p.truth(mid, 0.0), np.array(
        [(a[0, 0] + a[1, 0]) / 2, a[0, 0], a[-1, -1]]) * 2.0 / a.max())
    # on_grid is the same interpolation
    g = Grid(*SIZE, 7)
    Xg, Yg = np.meshgrid(g.xs, g.ys, indexing="ij")
    np.testing.assert_allclose(p.truth.on_grid(g, 0.0),
                               p.truth(np.stack([Xg.ravel(), Yg.ravel()], 1), 0.0).reshape(7, 7))


def test_an_image_is_read_as_seen_top_row_far_edge_light_high(tmp_path):
    img = np.zeros((5, 8), np.uint8)  # 5 rows (y), 8 columns (x)
    img[0, 7] = 255  # top right: x near Lx, y near Ly
    img[4, 0] = 100  # bottom left
    p = Problem(grid_scenario(tmp_path, img, "f.png"))
    x = np.array([[centres(8, SIZE[0])[7], centres(5, SIZE[1])[4]],
                  [centres(8, SIZE[0])[0], centres(5, SIZE[1])[0]]])
    np.testing.assert_allclose(p.truth(x, 0.0), [1.0, 100 / 255])
    rgb = np.repeat(img[:, :, None], 3, axis=2)  # colour images read as luminance
    q = Problem(grid_scenario(tmp_path, rgb, "g.png"))
    np.testing.assert_allclose(q.truth(x, 0.0), [1.0, 100 / 255], rtol=1e-6)


def test_a_moving_grid_field_is_linear_in_time_between_frames(tmp_path):
    frames = np.stack([np.ones((3, 3)), 3 * np.ones((3, 3))])
    p = Problem(grid_scenario(tmp_path, frames, frame_times="[2.0, 6.0]"))
    x = np.array([[5.0, 5.0]])
    assert p.truth.moving
    assert [float(p.truth(x, t)[0]) for t in (0.0, 2.0, 4.0, 6.0, 9.0)] == \
        pytest.approx([1 / 3, 1 / 3, 2 / 3, 1.0, 1.0])


@pytest.mark.parametrize("values, extra, key, expected", [
    (-np.ones((3, 3)), {}, "field.file", "values >= 0"),
    (np.full((3, 3), np.nan), {}, "field.file", "finite values"),
    (np.zeros((3, 3)), {}, "field.file", "not all zero"),
    (np.ones(3), {}, "field.file", "a 2-D array"),
    (np.ones((2, 3, 3)), {}, "field.frame_times", "2 times in s"),
    (np.ones((2, 3, 3)), {"frame_times": "[1.0, 1.0]"}, "field.frame_times", "increasing"),
])
def test_bad_grid_fields_are_one_line_errors(tmp_path, values, extra, key, expected):
    with pytest.raises(ScenarioError, match=f"{key}: expected .*{expected}") as e:
        grid_scenario(tmp_path, values, **extra)
    assert "\n" not in str(e.value) and "s.yaml" in str(e.value)


def test_an_unreadable_or_missing_file_is_one_line(tmp_path):
    (tmp_path / "bad.png").write_bytes(b"not an image")
    for name in ("bad.png", "missing.npy", "s.txt"):
        (tmp_path / "s.yaml").write_text(f"field: {{kind: grid, file: {name}}}\n")
        if name == "s.txt":
            (tmp_path / name).write_text("1")
        with pytest.raises(ScenarioError, match="field.file: expected") as e:
            load_scenario(tmp_path / "s.yaml")
        assert "\n" not in str(e.value)


def test_a_file_is_found_beside_the_scenario_and_the_resolved_one_reruns(tmp_path):
    s = grid_scenario(tmp_path, np.eye(3) + 0.1)
    assert s.field.file == str(tmp_path / "f.npy")  # absolute once resolved
    other = tmp_path / "elsewhere"
    other.mkdir()
    (other / "s.yaml").write_text(s.to_yaml())
    assert load_scenario(other / "s.yaml") == s


def test_random_fields_are_seeded_by_their_own_seed():
    def field(**k):
        return Problem(scenario("static", **{"field.kind": "random", **k})).phi0

    a = field(**{"field.seed": 3})
    np.testing.assert_array_equal(a, field(**{"field.seed": 3, "seed": 9}))
    assert not np.allclose(a, field(**{"field.seed": 4}))
    p = Problem(scenario("static", **{"field.kind": "random", "field.drift": 5.0}))
    assert p.truth.moving and len(p.truth.paths()) == 6
    assert np.all(np.linalg.norm(p.truth.c1 - p.truth.c0, axis=1) <= 5.0 + 1e-12)


def test_a_python_field_is_called_with_the_documented_shapes():
    fieldfuncs.calls.clear()
    s = scenario("static", **{"field.kind": "python", "field.callable": "tests.fieldfuncs:ridge",
                              "duration": 5.0, "dynamics.backend": "ideal"})
    r = simulate(s, "adaptive")
    shapes = {c[0] for c in fieldfuncs.calls}
    assert (4, 2) in shapes and (100 * 100, 2) in shapes  # the robots' samples, the grid
    assert {c[1] for c in fieldfuncs.calls} == {float}
    np.testing.assert_allclose(r.values[3], np.exp(-0.5 * (r.samples[3][:, 0] - 5.0
                                                           - r.t_s[3] / 10) ** 2))
    assert Problem(s).truth.moving


@pytest.mark.parametrize("name, expected", [
    ("tests.fieldfuncs:negative", "values >= 0"), ("tests.fieldfuncs:wrong_shape", "shape"),
    ("tests.fieldfuncs:nothing", "an importable function"), ("nomodule_x:f", "importable"),
    ("no_colon", "package.module:function")])
def test_bad_python_fields_are_one_line_errors(name, expected):
    with pytest.raises(ScenarioError, match=f"field.callable: expected .*{expected}"):
        scenario("static", **{"field.kind": "python", "field.callable": name})


def test_a_field_file_is_read_once_for_validation_and_the_problem(monkeypatch, tmp_path):
    from mtg_mujoco import fields

    reads = []
    real = fields.read_array
    monkeypatch.setattr(fields, "read_array", lambda p: reads.append(p) or real(p))
    arr = tmp_path / "f.npy"
    np.save(arr, np.outer(np.arange(1.0, 9.0), np.ones(6)))
    s = load_scenario("static", [("field.kind", "grid"), ("field.file", str(arr))])
    Problem(s)
    Problem(s)
    assert len(reads) == 1
    np.save(arr, np.outer(np.ones(9), np.arange(1.0, 7.0)))  # a new file is read again
    Problem(load_scenario("static", [("field.kind", "grid"), ("field.file", str(arr))]))
    assert len(reads) == 2
