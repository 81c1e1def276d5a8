"""Never silently wrong: each input a hostile pass found ending in exit 0 with a wrong or
meaningless result (or in something other than one clear line), and what must come back now:
refused before anything runs in one line naming the key, or a run that says what went wrong.

One row per finding, numbered as found: the input, and what is due. A row's check is the
smallest run that shows it; the longer studies of each are in the files the rows name."""

from __future__ import annotations

import os
import socket
import subprocess
import sys

import numpy as np
import pytest

from mtg_mujoco import simulate
from mtg_mujoco.cli import experiments_main, replay_main, run_main
from mtg_mujoco.episode import CommandError, Episode
from mtg_mujoco.problem import Problem
from mtg_mujoco.scenario import ScenarioError, replace

from .conftest import ROOT, needs_egl, scenario

SHORT = {"duration": 2.0, "video.enabled": False}


def short(name: str = "static", **changes):
    """A packaged scenario of 2 s without video, with dotted-key changes."""
    return scenario(name, **{**SHORT, **changes})


def refused(capsys, argv: list[str], says: str, main=run_main) -> None:
    """`argv` exits 2 with one line that says `says`, and writes no run folder."""
    assert main(argv) == 2
    err = capsys.readouterr().err.strip()
    assert len(err.splitlines()) == 1 and says in err, err


def args(tmp_path, *sets: str, name: str = "static") -> list[str]:
    """mtg-run's arguments for `name` with `sets` (--set each), in this process."""
    argv = [name, "--no-video", "--quiet", "--jobs", "1", "--out", str(tmp_path / "o")]
    for kv in sets:
        argv += ["--set", kv]
    return argv


def free_port() -> int:
    with socket.socket() as s:
        s.bind(("127.0.0.1", 0))
        return s.getsockname()[1]  # closed again: nothing listens there


# -- 1. unstable physics ------------------------------------------------------------------------

def unstable_settings(tmp_path, capsys):
    refused(capsys, args(tmp_path, "dynamics.robot=quadrotor",
                        "dynamics.quadrotor.attitude_bandwidth=1000"),
            "dynamics.quadrotor.attitude_bandwidth: expected")
    refused(capsys, args(tmp_path, "dynamics.robot=unicycle",
                        "dynamics.unicycle.friction=0"), "dynamics.unicycle.friction: expected")
    assert not (tmp_path / "o").exists()


def unstable_run(tmp_path, capsys, monkeypatch):
    """A simulation that goes bad mid-run stops with exit 1 and one line naming the body."""
    from mtg_mujoco import robots

    real = robots.MujocoTeam._step_direct

    def blown(self, u):  # as MuJoCo flags a bad acceleration (and resets the state)
        real(self, u)
        if self.ticks > 3:
            self.data.warning[robots.mujoco.mjtWarning.mjWARN_BADQACC].number += 1

    monkeypatch.setattr(robots.MujocoTeam, "_step_direct", blown)
    assert run_main(args(tmp_path, "duration=2")) == 1
    err = capsys.readouterr().err.strip().splitlines()
    assert len(err) == 1 and "unstable" in err[0] and "point" in err[0], err


# -- 2. space no robot can reach ----------------------------------------------------------------

def corridor(tmp_path, backend: str):
    occ = np.zeros((100, 100), bool)
    occ[49:51, :] = True
    occ[49:51, 50] = False  # a 0.2 m gap for discs of 0.5 m
    np.save(tmp_path / "wall.npy", occ)
    return short("static", **{
        "duration": 10.0, "dynamics.backend": backend, "domain.kind": "map",
        "domain.file": str(tmp_path / "wall.npy"),
        "team.initial_positions": [[3, 3], [3, 17], [6, 10], [8, 5]]})


def unreachable(tmp_path, capsys):
    for backend in ("ideal", "mujoco"):
        r = simulate(corridor(tmp_path, backend), "uniform")
        said = [w for w in r.warnings if "behind passages narrower than the robots' discs" in w]
        assert len(said) == 1 and "(50.0%)" in said[0], r.warnings
        assert r.tracking["unreachable"] == pytest.approx(0.5, abs=0.01)
        assert r.tracking["wall_contact"] > 0  # the ideal's discs overlap the walls there
    open_room = simulate(short("office", **{"dynamics.backend": "ideal"}), "uniform")
    assert open_room.tracking["unreachable"] == 0 and not open_room.warnings


def unresolved_polygon(tmp_path, capsys):
    refused(capsys, args(tmp_path, "domain.kind=polygon", "domain.grid=3",
                        "domain.outline=[[1,1],[19,1],[19,19],[1,18]]"),
            "domain.grid: expected a grid fine enough to resolve the outline")
    refused(capsys, args(tmp_path, "domain.kind=polygon", "domain.grid=4",
                        "domain.outline=[[0,0],[20,0],[20,20],[0,20]]"),
            "ergodic.n_coeffs: expected K^2 at most the 16 free cells")


# -- 3. robots outside A ------------------------------------------------------------------------

@pytest.mark.parametrize("backend, robot", [("ideal", "point"), ("ideal", "unicycle"),
                                            ("mujoco", "point"), ("mujoco", "unicycle"),
                                            ("mujoco", "quadrotor")])
def test_3_every_backend_and_body_stops_at_the_backstop(backend, robot):
    """Driven out of A for 10 s at u_max, a robot's centre stops dynamics.wall_margin beyond
    it (0.5 m, within MuJoCo's soft contact), and the run says so (no filter: it would keep the
    robot in A)."""
    s = short("static", **{"dynamics.backend": backend, "dynamics.robot": robot,
                           "duration": 10.0, "team.n_robots": 1, "safety.kind": "none",
                           "team.initial_positions": [[3.0, 3.0]]})
    ep = Episode(Problem(s), "uniform").reset()
    while not ep.done:
        ep.step(np.array([[-1.0, -1.0]]))
    centre = ep.team.poses[0, :2]
    assert np.all(centre > -0.5 - 0.02) and np.all(centre < -0.45), centre


def backstop(tmp_path, capsys):
    s = short("static", **{"dynamics.robot": "quadrotor", "team.u_max": 10.0,
                                       "duration": 10.0})
    r = simulate(s, "uniform")
    assert r.tracking["outside_max"] < 0.5 + 0.01
    said = [w for w in r.warnings if w.startswith("dynamics.wall_margin: robots were driven")]
    assert len(said) == 1, r.warnings
    assert not simulate(replace(s, **{"team.u_max": 1.0}), "uniform").warnings


# -- 4. studies that mix what they compare --------------------------------------------------------

def study_keys(tmp_path, capsys):
    for variant, key in (("x:dynamics.backend=mujoco", "dynamics.backend"),
                         ("x:duration=5", "duration"), ("x:video.fps=5", "video"),
                         ("x:seed=3", "seed")):
        refused(capsys, ["methods", "--variant", variant, "--seeds", "1", "--out",
                         str(tmp_path / "e")], f"--variant x: {key}: expected a key other",
                experiments_main)


# -- 5. settings that do nothing ------------------------------------------------------------------

NEEDLESS = [
    ("gaps.scale=0.3", "gaps.scale: expected its default"),
    ("gaps.until=0.5", "gaps.until: expected its default"),
    ("model.scale=0.3", "model.scale: expected its default"),
    ("team.comm.radius=3", "team.comm.radius: expected its default"),
    ("dynamics.unicycle.turn_gain=2", "dynamics.unicycle.turn_gain: expected to be left out"),
    ("dynamics.mass=2", "dynamics.mass: expected its default"),
]


def needless(tmp_path, capsys):
    for kv, says in NEEDLESS:
        extra = ("methods=[gaps]",) if kv.startswith("gaps") else ()
        extra += ("dynamics.robot=unicycle",) if kv.startswith("dynamics.mass") else ()
        refused(capsys, args(tmp_path, kv, *extra), says)
    refused(capsys, ["methods", "--fields", "0", "--field-seeds", "3", "--out",
                     str(tmp_path / "e")], "--field-seeds: expected to be left out",
            experiments_main)
    refused(capsys, ["methods", "--variant", "a:model.alpha=1;model.alpha=2", "--out",
                     str(tmp_path / "e")], "model.alpha: expected each key once",
            experiments_main)
    from mtg_mujoco.envs import CoverageEnv

    with pytest.raises(ScenarioError, match="each key once"):
        CoverageEnv("static", **{"team.n_robots": 2, "team__n_robots": 3})
    with pytest.raises(ScenarioError, match="method: expected a registered method"):
        CoverageEnv("static", method="")


# -- 6. PettingZoo actions for agents that do not exist -------------------------------------------

def agents(tmp_path, capsys):
    from mtg_mujoco.envs import parallel_env

    env = parallel_env(scenario="static", **{"duration": 2.0, "dynamics.backend": "ideal"})
    env.reset(seed=0)
    a = np.zeros(2, np.float32)
    for actions in ({0: a}, {"robot0": a}, {"robot_9": a}):
        with pytest.raises(CommandError, match="agents that are not in the episode"):
            env.step(actions)
    for actions in ([a] * 4, None):
        with pytest.raises(CommandError, match="expected a dict"):
            env.step(actions)


# -- 7. pictures that drop robots -----------------------------------------------------------------

@needs_egl
def test_7_every_robot_of_a_walled_quadrotor_team_is_drawn():
    from mtg_mujoco.outputs.video import Renderer

    p = Problem(short("lake", **{"dynamics.robot": "quadrotor"}))
    r = Renderer(p)
    try:
        r.bare(p.initial_positions())
        assert r.scn.ngeom < r.scn.maxgeom  # a full scene drops geoms, and says nothing
    finally:
        r.close()


# -- 8. the filter and the point it reads ---------------------------------------------------------

def filter_reads(tmp_path, capsys):
    refused(capsys, args(tmp_path, "dynamics.robot=unicycle", "safety.kind=cbf",
                        "dynamics.unicycle.reads=centre", name="office"),
            "safety.kind: expected none with this body (unicycle: the point it reads cannot "
            "move sideways")


# -- 9. overflow instead of a clip ----------------------------------------------------------------

def overflow(tmp_path, capsys):
    from mtg_mujoco.envs import CoverageEnv

    ep = Episode(Problem(short("static", **{"dynamics.backend": "ideal"})),
                 "uniform").reset()
    ep.step(np.full((4, 2), 1e200))
    assert np.all(np.isfinite(ep.x)) and ep.clipped == 1
    env = CoverageEnv("static", **{"duration": 2.0, "dynamics.backend": "ideal"})
    env.reset(seed=0)
    obs, *_ = env.step(np.full((4, 2), 1e200))
    assert np.all(np.isfinite(obs["positions"]))


# -- 10. Rerun ------------------------------------------------------------------------------------

def rerun(tmp_path, capsys):
    pytest.importorskip("rerun")
    (tmp_path / "FILE").write_text("")
    for address, says in (("rerun+http://", "--rerun: expected a .rrd file or a viewer's"),
                          ("rerun+http://127.0.0.1:99999/proxy", "expected a .rrd file"),
                          (f"rerun+http://127.0.0.1:{free_port()}/proxy",
                           "expected a Rerun viewer listening at 127.0.0.1")):
        refused(capsys, ["static", "--no-video", "--rerun", address, "--out",
                         str(tmp_path / "o")], says)
    assert not (tmp_path / "o").exists() and not (tmp_path / "o.incomplete").exists()
    assert run_main(["static", "--no-video", "--quiet", "--set", "duration=1", "--out",
                     str(tmp_path / "run")]) == 0
    capsys.readouterr()
    refused(capsys, [str(tmp_path / "run"), "--out", str(tmp_path / "FILE")],
            "--out: expected a folder", replay_main)


# -- 11. numbers refused for their type -----------------------------------------------------------

def numpy_ints(tmp_path, capsys):
    import gymnasium

    import mtg_mujoco  # noqa: F401 - registers the environment

    env = gymnasium.make("mtg_mujoco/Coverage-v0", scenario="static", ticks=np.int64(5),
                         grid=np.int32(8), **{"duration": 2.0, "dynamics.backend": "ideal"})
    obs, _ = env.reset(seed=1)
    assert obs["phi_hat"].shape == (8, 8)


# -- 12. the eigensolve outside the one-thread scope ----------------------------------------------

def eigensolve_threads(tmp_path, capsys, monkeypatch):
    from threadpoolctl import threadpool_info

    from mtg_mujoco import cache

    seen = []

    def solve(domain, n):
        seen.append({i["num_threads"] for i in threadpool_info() if i["user_api"] == "blas"})
        return real(domain, n)

    real = cache.eigenpairs
    monkeypatch.setattr(cache, "eigenpairs", solve)
    monkeypatch.setenv("XDG_CACHE_HOME", str(tmp_path))  # an empty cache: it is solved
    assert Problem(short("office", **{"dynamics.backend": "ideal"})).basis.n == 100
    assert seen and seen[0] <= {1}


# -- 13. messages ---------------------------------------------------------------------------------

def messages(tmp_path, capsys):
    refused(capsys, args(tmp_path, "team.initial_positions=[[2,9.6],[5,5],[8,8],[12,3]]",
                        name="office"), "(0.2 m here)")  # exact, not a cell centre's 0.25
    refused(capsys, args(tmp_path, "domain.kind=polygon",
                        "domain.outline=[[0,0],[5,5],[10,10]]"),
            "domain.outline: expected points that enclose an area (they lie on a line)")
    refused(capsys, args(tmp_path, "domain.kind=polygon"),
            "domain.outline: expected a list of [x, y] points in m (kind polygon)")
    assert "got None" not in capsys.readouterr().err
    refused(capsys, args(tmp_path, "team.n_robots=1", "team.clearance=0.24"),
            "team.clearance")
    s = short("static", **{"dynamics.backend": "ideal"})
    assert Episode(s, "uniform").reset().x.shape == (4, 2)  # a Scenario, not only a Problem
    from mtg_mujoco.envs import CoverageEnv, MethodPolicy

    env = CoverageEnv("static", **{"duration": 2.0, "dynamics.backend": "ideal"})
    with pytest.raises(RuntimeError, match="reset the environment"):
        MethodPolicy("uniform", env).commands()
    for bad in (None, 42):
        with pytest.raises(ScenarioError, match="scenario: expected a packaged scenario"):
            CoverageEnv(bad)
    with pytest.raises(ValueError, match="reset: expected a seed"):
        Episode(s, "uniform").reset(seed=-1)


# -- 14. minor ------------------------------------------------------------------------------------

def minor(tmp_path, capsys):
    s = short("static", **{"dynamics.backend": "ideal"})
    ep = Episode(s, "uniform")
    with pytest.raises(RuntimeError, match="reset"):
        assert ep.t
    for seed in (b"3", "3", True, np.array([1, 2])):
        with pytest.raises(ValueError, match="expected a seed"):
            ep.reset(seed=seed)
    ep.reset()
    with pytest.raises(CommandError):
        ep.step(np.full((4, 2), 1 + 1j))

    class Writes:
        def on_tick(self, ep, u):
            if u is not None:
                u[:] = np.nan

    ep.observers.append(Writes())
    with pytest.raises(ValueError):  # the held command is read-only to observers
        ep.step()

    class Fails:
        def on_reset(self, ep):
            raise RuntimeError("observer")

    ep = Episode(s, "uniform")
    ep.observers.append(Fails())
    with pytest.raises(RuntimeError, match="observer"):
        ep.reset()
    with pytest.raises(RuntimeError, match="reset"):
        ep.step()


# -- 15. a floor that is not one ------------------------------------------------------------------

def oracle(tmp_path, capsys):
    for name in ("lake", "office"):
        r = simulate(scenario(name, **{"duration": 30.0, "video.enabled": False,
                                       "dynamics.backend": "ideal"}), "uniform")
        assert np.all(r.metrics["nrmse"] >= r.metrics["oracle"]), name


# -- 16. workers whose parent died first ----------------------------------------------------------

def orphan(tmp_path, capsys):
    """A worker that finds another parent than the one that started it leaves at once (exit
    1), where a subreaper, not pid 1, adopted it (tests/test_jobs.py kills real parents)."""
    code = ("from mtg_mujoco.studies.jobs import _worker_init\n"
            f"_worker_init({{}}, parent={os.getpid() + 10**6})\nprint('alive')")
    out = subprocess.run([sys.executable, "-c", code], cwd=ROOT, capture_output=True,
                         text=True, timeout=60)
    assert out.returncode == 1 and "alive" not in out.stdout, out


ROWS = [  # (finding, the input, what must come back, check)
    ("1", "quadrotor attitude_bandwidth 1000; unicycle friction 0", "refused, naming the key",
     unstable_settings),
    ("1", "a MuJoCo state that goes bad mid-run", "exit 1, one line naming the body",
     unstable_run),
    ("2", "a 0.2 m passage for 0.5 m discs", "said in warnings and summary, both backends",
     unreachable),
    ("2", "a polygon on a 3 x 3 grid", "refused: domain.grid; the basis fits any domain",
     unresolved_polygon),
    ("3", "a quadrotor at u_max 10 on the rectangle", "stopped by the backstop, and said",
     backstop),
    ("4", "variants setting backend, duration, video, seed", "refused", study_keys),
    ("5", "settings that do nothing", "refused by their needs", needless),
    ("6", "actions for agents that do not exist", "CommandError", agents),
    ("8", "office, unicycles, cbf, reads: centre", "refused: safety.kind", filter_reads),
    ("9", "a command of 1e200", "clipped", overflow),
    ("10", "Rerun addresses that do not work; replay --out FILE", "exit 2 before the run",
     rerun),
    ("11", "numpy integers as environment keywords", "accepted", numpy_ints),
    ("12", "the eigensolve with an empty cache", "BLAS on one thread", eigensolve_threads),
    ("13", "messages", "exact, naming the key at fault", messages),
    ("14", "complex commands, odd seeds, observers that write or fail", "errors", minor),
    ("15", "NRMSE against the oracle on walled domains", "the oracle is a bound", oracle),
    ("16", "a worker whose parent died before it asked to die with it", "leaves at once",
     orphan),
]


@pytest.mark.parametrize("finding, given, due, check", ROWS,
                         ids=[f"{r[0]}-{r[3].__name__}" for r in ROWS])
def test_never_silently_wrong(finding, given, due, check, tmp_path, capsys, monkeypatch):
    args = (tmp_path, capsys, monkeypatch) if check.__code__.co_argcount == 3 else \
        (tmp_path, capsys)
    check(*args)
