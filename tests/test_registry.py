"""Registration that reaches every worker: entry points by name, objects by where they came
from, and a script's own method through spawned workers and through experiments."""

import subprocess
import sys

import numpy as np
import pytest

from mtg_mujoco.cli import run_main
from mtg_mujoco.record import load_run
from mtg_mujoco.registry import METHODS, origin
from mtg_mujoco.scenario import ScenarioError

from .conftest import scenario
from .plugins import Peak

FAST = ["--no-video", "--set", "duration=10", "--set", "dynamics.backend=ideal"]


@pytest.fixture
def peak(registered):
    registered(METHODS, "peak", Peak)


def test_a_registered_object_is_remembered_by_where_it_came_from(peak):
    assert origin(Peak) == "tests.plugins:Peak"
    assert METHODS.added() == {"peak": "tests.plugins:Peak"}
    assert METHODS.get("peak") is Peak


def test_registered_methods_and_an_entry_point_run_in_two_workers(peak, registered, tmp_path):
    """A new name, an entry point, and a built-in name registered again: all reach workers."""
    assert scenario("static", methods=["tests.plugins:Peak"]).methods == ("tests.plugins:Peak",)
    registered(METHODS, "lawnmower", Peak)
    assert METHODS.added() == {"peak": "tests.plugins:Peak", "lawnmower": "tests.plugins:Peak"}
    out = tmp_path / "run"
    assert run_main(["static", "--out", str(out), *FAST, "--jobs", "2", "--set",
                     "methods=[peak, 'tests.plugins:Peak', lawnmower, uniform]"]) == 0
    runs = load_run(out)
    assert list(runs) == ["peak", "tests.plugins:Peak", "lawnmower", "uniform"]
    for name in ("tests.plugins:Peak", "lawnmower"):
        np.testing.assert_array_equal(runs["peak"].positions, runs[name].positions)
    assert not np.array_equal(runs["peak"].positions, runs["uniform"].positions)


def test_unregister_brings_a_built_in_entry_back():
    METHODS.register("lawnmower", Peak)
    METHODS.unregister("lawnmower")
    assert METHODS.get("lawnmower").__name__ == "Lawnmower" and METHODS.added() == {}
    with pytest.raises(KeyError, match="not registered by user code"):
        METHODS.unregister("uniform")


@pytest.mark.parametrize("name, why", [
    ("nosuch.module:Thing", "cannot import 'nosuch.module:Thing' (ModuleNotFoundError"),
    ("tests.plugins:Nothing", "cannot import 'tests.plugins:Nothing' (AttributeError"),
    ("nothing", "a list of one of 'adaptive'"),
])
def test_a_method_that_cannot_be_imported_is_refused_naming_the_key(name, why):
    with pytest.raises(ScenarioError, match=r"methods: expected .*" + why.replace("(", r"\(")):
        scenario("static", methods=[name])


SCRIPT = '''
import sys
import numpy as np
from mtg_mujoco.core.methods import Uniform
from mtg_mujoco.registry import METHODS


class Mine(Uniform):
    """Uniform coverage at half speed: defined in the script's __main__."""

    def command(self, x, mu, mu_k, smc, owner):
        return 0.5 * super().command(x, mu, mu_k, smc, owner)


if __name__ == "__main__":
    METHODS.register("mine", Mine)
    if sys.argv[1] == "run":
        from mtg_mujoco.cli import run_main
        sys.exit(run_main(sys.argv[2:]))
    from mtg_mujoco.cli import experiments_main
    if sys.argv[1] == "experiments":
        sys.exit(experiments_main(sys.argv[2:]))
    import distributed  # the same on a Dask cluster of two worker processes
    with distributed.LocalCluster(n_workers=2, threads_per_worker=1, processes=True,
                                  dashboard_address=None) as cluster:
        sys.exit(experiments_main(sys.argv[2:] + ["--scheduler", cluster.scheduler_address]))
'''


@pytest.mark.parametrize("command", ["run", "experiments", "dask"])
def test_a_method_registered_under_main_reaches_spawned_workers(tmp_path, command):
    script = tmp_path / "mine.py"
    script.write_text(SCRIPT)
    out = tmp_path / "out"
    if command == "run":
        argv = ["run", "static", "--out", str(out), *FAST, "--set", "methods=[mine, uniform]",
                "--jobs", "2"]
    else:
        argv = [command, "methods", "--scenarios", "static", "--methods", "mine,uniform",
                "--fields", "0", "--backends", "ideal", "--seeds", "1", "--duration", "10",
                "--out", str(out), *(["--jobs", "2"] if command == "experiments" else [])]
    p = subprocess.run([sys.executable, str(script), *argv], cwd=tmp_path, capture_output=True,
                       text=True, timeout=300)
    assert p.returncode == 0, p.stderr
    assert "unknown method" not in p.stderr
    if command == "run":
        records = sorted(x.name for x in out.glob("run_*.npz"))
        assert records == ["run_mine.npz", "run_uniform.npz"]
    else:
        records = sorted(x.parent.name for x in out.rglob("seed*.npz"))
        assert records == ["mine", "uniform"]


@pytest.fixture
def orbit(registered):
    registered(METHODS, "orbit", "tests.plugins:Orbit")


def test_a_method_with_keys_of_its_own_is_one_file_and_a_registry_line(orbit, tmp_path):
    s = scenario("static", methods=["orbit"])
    assert s.orbit.radius == 5.0 and "orbit" in s.to_dict()
    assert scenario("static", methods=["orbit"], **{"orbit.radius": 3.0}).orbit.radius == 3.0
    with pytest.raises(ScenarioError, match=r"orbit.radius: expected a number of metres in "
                                            r"\[0.1, 1000\], got -1"):
        scenario("static", **{"orbit.radius": -1.0})
    with pytest.raises(ScenarioError, match=r"orbit.radius: expected to be left out unless "
                                            r"methods lists orbit \(nothing else reads it\)"):
        scenario("static", **{"orbit.radius": 3.0})  # orbit is not one of its methods
    with pytest.raises(ScenarioError, match="orbit.speed: expected one of the keys radius, gain"):
        scenario("static", **{"orbit.speed": 1.0})
    out = tmp_path / "run"
    assert run_main(["static", "--out", str(out), *FAST, "--set", "methods=[orbit, uniform]",
                     "--set", "orbit.radius=4", "--jobs", "2"]) == 0
    r = load_run(out)["orbit"]
    assert r.scenario.orbit.radius == 4.0
    d = np.linalg.norm(r.positions[-20:] - 10.0, axis=-1)
    assert np.all(np.abs(d - 4.0) < 0.5)  # on the circle of its own key
    again = tmp_path / "again"  # the scenario it wrote runs again, its section included
    assert run_main([str(out / "scenario.yaml"), "--out", str(again), "--no-video"]) == 0
    np.testing.assert_array_equal(load_run(again)["orbit"].positions, r.positions)


@pytest.mark.parametrize("changes, key, expected", [
    ({"field.file": "x.npy"}, "field.file", "to be left out unless field.kind is grid"),
    ({"field.scale": 2.0}, "field.scale", "to be left out unless field.kind is grid or random"),
    ({"dynamics.backend": "ideal", "dynamics.tau": 0.1}, "dynamics.tau",
     "to be left out unless dynamics.backend is mujoco"),
    ({"safety.gamma": 2.0}, "safety.gamma", "to be left out unless safety.kind is cbf"),
])
def test_a_key_of_another_kind_is_refused_naming_its_kind(changes, key, expected):
    with pytest.raises(ScenarioError, match=f"{key}: expected {expected}"):
        scenario("static", **changes)


def test_another_kind_takes_its_own_keys_and_leaves_the_old_kinds():
    s = scenario("static", **{"field.kind": "random", "field.count": 3})
    assert s.field.count == 3 and "bumps" not in s.to_dict()["field"]
    ideal = scenario("static", **{"dynamics.backend": "ideal"})
    assert set(ideal.to_dict()["dynamics"]) == {"backend", "radius", "robot", "wall_margin",
                                                "unicycle", "quadrotor"}
    assert not hasattr(ideal.dynamics, "tau")
    cbf = scenario("static", **{"safety.kind": "cbf", "safety.gamma": 2.0})
    assert cbf.to_dict()["safety"] == {"kind": "cbf", "distance": None, "gamma": 2.0,
                                       "walls": True}


@pytest.fixture
def ring(registered):
    from mtg_mujoco.registry import FIELDS

    registered(FIELDS, "ring", "tests.plugins:Ring")


def test_a_field_kind_with_keys_of_its_own(ring, tmp_path):
    s = scenario("static", **{"field.kind": "ring", "field.radius": 4.0, "field.width": 0.5})
    assert s.field.radius == 4.0 and s.to_dict()["field"] == {
        "kind": "ring", "noise_std": 0.0, "radius": 4.0, "width": 0.5}
    with pytest.raises(ScenarioError, match=r"field.width: expected a number of metres"):
        scenario("static", **{"field.kind": "ring", "field.width": 0.0})
    with pytest.raises(ScenarioError, match="field.bumps: expected to be left out unless "
                                            "field.kind is bumps"):
        scenario("static", **{"field.kind": "ring", "field.bumps": []})
    out = tmp_path / "run"
    assert run_main(["static", "--out", str(out), *FAST, "--set", "methods=[uniform]",
                     "--set", "field.kind=ring", "--set", "field.radius=4"]) == 0
    r = load_run(out)["uniform"]
    assert r.values.max() > 0.5 and r.scenario.field.radius == 4.0


@pytest.mark.parametrize("name", ["os:system", "tests.plugins:OrbitConfig", "numpy:pi"])
def test_an_entry_point_that_is_no_method_is_refused(name):
    with pytest.raises(ScenarioError, match="methods: expected method classes"):
        scenario("static", methods=[name])


def test_an_entry_point_with_settings_names_its_section():
    with pytest.raises(ScenarioError, match="methods: expected a method with settings of its "
                                            "own to name its `section`"):
        scenario("static", methods=["tests.plugins:Unnamed"])


def test_a_body_with_a_heading_has_it_recorded_and_reloaded(registered, tmp_path):
    from mtg_mujoco import simulate
    from mtg_mujoco.record import load, save
    from mtg_mujoco.registry import BACKENDS

    registered(BACKENDS, "pointing", "tests.plugins:Pointing")
    s = scenario("static", **{"duration": 5.0, "dynamics.backend": "pointing"})
    r = simulate(s, "uniform")
    u = r.commands
    np.testing.assert_allclose(r.headings[1:], np.arctan2(u[..., 1], u[..., 0]))
    save(tmp_path / "r.npz", r)
    np.testing.assert_array_equal(load(tmp_path / "r.npz").headings, r.headings)
    assert simulate(scenario("static", **{"duration": 5.0}), "uniform").headings is None


@pytest.mark.parametrize("kind, key, value", [
    ("METHODS", "methods", ["broken"]), ("BODIES", "dynamics.robot", "broken"),
    ("FILTERS", "safety.kind", "broken"), ("FIELDS", "field.kind", "broken"),
    ("DOMAINS", "domain.kind", "broken"), ("BACKENDS", "dynamics.backend", "broken")])
def test_a_registered_plugin_that_does_not_import_says_why(kind, key, value, registered):
    from mtg_mujoco import registry

    reg = getattr(registry, kind)
    registered(reg, "broken", "tests.nosuch:Thing")
    with pytest.raises(ScenarioError, match=rf"{key}: expected a {reg.kind} that imports "
                       rf"\({reg.kind} 'broken': cannot import 'tests.nosuch:Thing' "
                       r"\(ModuleNotFoundError"):
        scenario("static", **{key: value})
