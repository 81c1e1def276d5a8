"""Speed of the default scenario: simulation per method, the controller and model kernels, video.

    python benchmarks/bench.py [SCENARIO] [--repeat 3] [--frames 300]

Prints wall time per method without video, simulated seconds per wall second, the cost per tick
against the team's size, a run of each robot body against the point mass's (and its mj_step
alone), the environments' steps per second (and against simulate's ticks, and two environments
in an AsyncVectorEnv against one), the vector environment's team-steps per second against its
worlds B (and the memory a world adds), the batched episode's against B on one thread and on
every core, a stock PPO's steps per second on the vector environment, microseconds per control
tick (controller alone, model update alone), and the video pipeline's frames per second beside
the bare renderer's (scene update + render + read-back of the same scene, same size), both
measured here in one run. Best of --repeat runs, since this machine is shared and noisy.
"""

from __future__ import annotations

import argparse
import os
import tempfile
import time
from pathlib import Path

import numpy as np

from mtg_mujoco import Problem, load_scenario, simulate
from mtg_mujoco.core.ergodic import SMC
from mtg_mujoco.core.model import EnvModel
from mtg_mujoco.scenario import replace


def best(f, repeat: int) -> float:
    times = []
    for _ in range(repeat):
        t = time.perf_counter()
        f()
        times.append(time.perf_counter() - t)
    return min(times)


def kernels(p: Problem, repeat: int) -> tuple[float, float]:
    """Microseconds per control tick of the controller, and per model update (one sample)."""
    s = p.scenario
    N = s.team.n_robots
    rng = np.random.default_rng(0)
    xs = rng.uniform(0, p.grid.Lx, (600, N, 2))
    rule = p.method("adaptive")
    mu_k = p.basis.project(rule.density(p.rbf.evaluate(rng.normal(size=(1, p.rbf.m)))))
    owner = np.zeros(N, int)

    def control():
        smc = SMC(p.basis, N, s.team.u_max)
        for j, x in enumerate(xs):
            smc.accumulate(x, 0.1 * j, mu_k)
            smc.command(x, mu_k, owner)

    def model():
        m = EnvModel(p.rbf, N, alpha=s.model.alpha, tau_forget=s.model.tau_forget,
                     dts=1 / s.rates.sample_rate)
        for x in xs:
            m.adapt(0.5)
            m.measure(x, rng.uniform(size=N))
            p.basis.project(rule.density(m.phi_hat()))

    from threadpoolctl import threadpool_limits

    with threadpool_limits(1, "blas"):
        return best(control, repeat) / len(xs) * 1e6, best(model, repeat) / len(xs) * 1e6


def video(s, frames: int, repeat: int) -> tuple[float, float]:
    """(pipeline fps, bare renderer fps) for `frames` frames of the scenario's video."""
    from mtg_mujoco.outputs.video import Renderer, write_video

    short = replace(s, duration=frames * s.video.speed / s.video.fps, methods=["adaptive"])
    p = Problem(short)
    r = simulate(p, "adaptive")

    def bare():
        ren = Renderer(p)
        for x in r.positions[:: max(1, len(r.positions) // frames)][:frames]:
            ren.bare(x)
        ren.close()

    with tempfile.TemporaryDirectory() as d:
        n = write_video(p, [r], Path(d) / "v.mp4")
        pipeline = best(lambda: write_video(p, [r], Path(d) / "v.mp4"), repeat)
    return n / pipeline, frames / best(bare, repeat)


def teams(s) -> None:
    """Cost per control tick against N, MuJoCo robots, with and without the safety filter
    (one run each of the full T: the filter's cost depends on how the team crowds)."""
    wall = {}
    for N in (4, 16, 64):
        for kind in ("none", "cbf"):
            r = simulate(replace(s, **{"team.n_robots": N, "safety.kind": kind,
                                       "dynamics.backend": "mujoco"}), s.methods[0])
            wall[N, kind] = r.wall_time
            extra = (f"   filter {1e3 * r.tracking['qp_time_mean']:.2f} ms / tick, closest "
                     f"{r.tracking['min_distance']:.3f} m, contact {r.tracking['contact']:.3f}"
                     if kind == "cbf" else f"   contact {r.tracking['contact']:.3f}")
            print(f"  N = {N:2d} {kind:4s} {r.wall_time:6.2f} s wall   "
                  f"{1e3 * r.wall_time / s.n_ticks:6.2f} ms / control tick{extra}")
    print(f"N=64 cbf / N=4: {wall[64, 'cbf'] / wall[4, 'none']:.1f}")


def physics(p: Problem, steps: int = 20000) -> float:
    """Seconds of mj_step alone over a whole run of p's team (timed on the team at its starts,
    driven for a second first, and scaled to the run's physics steps)."""
    import mujoco

    from mtg_mujoco.robots import MujocoTeam

    s = p.scenario
    team = MujocoTeam(p)
    team.reset(p.initial_positions())
    u = np.tile([s.team.u_max, 0.0], (s.team.n_robots, 1))
    for _ in range(round(1.0 / s.rates.control_dt)):
        team.step(u)
    m, d = team.model, team.data
    t = time.perf_counter()
    for _ in range(steps):
        mujoco.mj_step(m, d)
    return (time.perf_counter() - t) / steps * s.duration / s.rates.physics_dt


def bodies(s, repeat: int) -> None:
    """A whole run of each robot body on MuJoCo, as a ratio to the point mass's, and how much
    of it MuJoCo's steps alone take."""
    runs = {robot: Problem(replace(s, **{"dynamics.robot": robot, "dynamics.backend": "mujoco"}))
            for robot in ("point", "unicycle", "quadrotor")}
    times = {robot: [] for robot in runs}
    for _ in range(repeat):  # the bodies in turn, so that a busy spell slows every one of them
        for robot, p in runs.items():
            times[robot].append(best(lambda p=p: simulate(p, s.methods[0]), 1))
    wall = {robot: min(v) for robot, v in times.items()}
    for robot, p in runs.items():
        alone = min(physics(p) for _ in range(repeat))
        print(f"  {robot:9s} {wall[robot]:6.2f} s wall   "
              f"{wall[robot] / wall['point']:4.2f} x the point mass   physics alone "
              f"{alone:5.2f} s = {alone / wall['point']:4.2f} x")


def envs(s, repeat: int, T: float = 60.0) -> None:
    """Environment steps per second (the method's own commands through MethodPolicy) against
    simulate() per tick, and a 2-environment AsyncVectorEnv against one environment."""
    import gymnasium

    from mtg_mujoco.envs import CoverageEnv, MethodPolicy

    method = s.methods[0]
    rates = {}
    for backend in ("ideal", "mujoco"):
        kw = {"duration": T, "dynamics.backend": backend}
        env = CoverageEnv(s, method=method, **kw)
        policy = MethodPolicy(method, env)

        def episode(env=env, policy=policy):
            obs, _ = env.reset(seed=s.seed)  # the same episode each time
            done = False
            while not done:
                obs, _, _, done, _ = env.step(policy(obs))

        step = best(episode, repeat) / env.episode.n_ticks
        sim = best(lambda kw=kw: simulate(replace(s, **kw), method), repeat) / \
            env.episode.n_ticks
        rates[backend] = (1 / step, step / sim)
    (i, ri), (m, rm) = rates["ideal"], rates["mujoco"]
    print(f"env step: {i:.0f} steps/s ideal, {m:.0f} mujoco; step / simulate per tick: "
          f"{ri:.2f} ideal, {rm:.2f} mujoco")
    for ticks, n in ((1, 1000), (5, 200)):  # steps, random actions drawn before the clock
        actions = np.random.default_rng(0).uniform(  # over u_max, the environments' unit
            -1.0, 1.0, (n, 2, s.team.n_robots, 2)).astype(np.float32)
        kw = dict(scenario=s, method=method, ticks=ticks, **{
            "duration": n * ticks * s.rates.control_dt, "dynamics.backend": "mujoco"})

        def steps(env, acts) -> float:
            env.reset(seed=0)
            t = time.perf_counter()
            for a in acts:
                env.step(a)
            return time.perf_counter() - t

        single = gymnasium.make("mtg_mujoco/Coverage-v0", **kw)
        one = min(steps(single, actions[:, 0]) for _ in range(repeat))
        single.close()
        vec = gymnasium.vector.AsyncVectorEnv(
            [lambda kw=kw: gymnasium.make("mtg_mujoco/Coverage-v0", **kw)] * 2, context="spawn")
        two = min(steps(vec, actions) for _ in range(repeat))
        vec.close()
        print(f"AsyncVectorEnv of 2 (mujoco, {ticks} tick{'s' * (ticks > 1)} a step): "
              f"{2 * n / two:.0f} steps/s = {2 * one / two:.2f}x one environment's {n / one:.0f}")


def rss() -> int:
    """This process's resident memory now [bytes]."""
    with open("/proc/self/statm") as f:
        return int(f.read().split()[1]) * os.sysconf("SC_PAGE_SIZE")


WORLDS = (1, 16, 64, 256, 1024)


def worlds(s, counts: tuple[int, ...] = WORLDS, ticks: int = 3000) -> None:
    """Team-steps per second (one control tick of one team each) of the vector environment
    against its number of worlds B, on each backend and for the unicycle, random actions drawn
    before the clock, and the memory each world adds. Its worlds are one batched episode, on
    every core."""
    import gymnasium

    print("vector environment (make_vec vector_entry_point, 1 tick a step, every core):")
    print("  | body, backend | " + " | ".join(f"B = {B}" for B in counts) + " | MB / world |")
    for label, kw in (("point, ideal", {"dynamics.backend": "ideal"}),
                      ("point, mujoco", {"dynamics.backend": "mujoco"}),
                      ("unicycle, mujoco", {"dynamics.backend": "mujoco",
                                            "dynamics.robot": "unicycle"})):
        cells, per = [], []
        for B in counts:
            steps = max(10, ticks // B)  # two sample periods at least: their model updates
            before = rss()
            envs = gymnasium.make_vec("mtg_mujoco/Coverage-v0", num_envs=B, scenario=s,
                                      vectorization_mode="vector_entry_point", **kw)
            envs.reset(seed=0)
            per.append((rss() - before) / B / 1e6)
            acts = np.random.default_rng(0).uniform(
                -1.0, 1.0, (steps, *envs.action_space.shape)).astype(np.float32)
            t = time.perf_counter()
            for a in acts:
                envs.step(a)
            cells.append(f"{B * steps / (time.perf_counter() - t):.0f}")
            envs.close()
        print(f"  | {label} | " + " | ".join(cells) + f" | {per[-1]:.2f} |")


def batched(s, counts: tuple[int, ...] = WORLDS, ticks: int = 3000) -> None:
    """Team-steps per second of the batched episode (mtg_mujoco.batch) against its worlds B, the
    method's own commands, on one thread and on every core, beside a loop of Episodes; and where
    a world's time goes (the model's exact update, the rest)."""
    from mtg_mujoco.batch import Batch
    from mtg_mujoco.episode import Episode
    from mtg_mujoco.numerics import numerics

    cores = len(os.sched_getaffinity(0))
    method = s.methods[0]
    print(f"batched episode ({method}, team-steps/s; one thread / {cores} threads):")
    print("  | backend | Episode | " + " | ".join(f"B = {B}" for B in counts) + " |")
    for label, kw in (("ideal", {"dynamics.backend": "ideal"}),
                      ("ideal, backward Euler", {"dynamics.backend": "ideal",
                                                 "model.integrator": "backward_euler"}),
                      ("mujoco", {"dynamics.backend": "mujoco"}),
                      ("unicycle, mujoco", {"dynamics.backend": "mujoco",
                                            "dynamics.robot": "unicycle"})):
        p = Problem(replace(s, **kw))
        n = min(ticks, p.n_ticks)
        ep = Episode(p, method).reset()
        with numerics():
            t = time.perf_counter()
            for _ in range(n):
                ep.step()
            cells = [f"{n / (time.perf_counter() - t):.0f}"]
        for B in counts:
            rates = []
            for threads in (1, cores):
                b = Batch(p, method, B, threads=threads).reset()
                steps = min(p.n_ticks, max(10, ticks // B))
                with numerics():
                    t = time.perf_counter()
                    for _ in range(steps):
                        b.step()
                    rates.append(B * steps / (time.perf_counter() - t))
                b.close()
            cells.append(" / ".join(f"{r:.0f}" for r in rates))
        print(f"  | {label} | " + " | ".join(cells) + " |")
    update(s)


def update(s, B: int = 256, repeat: int = 5) -> None:
    """The model's update per team and sample at B worlds, on one thread, for the exact
    integrator (an eigh each) and backward Euler (a solve each), on the Gammas of B worlds
    after 20 s of the scenario."""
    from mtg_mujoco.batch import Batch
    from mtg_mujoco.core.model import backward_euler_step, exact_step
    from mtg_mujoco.numerics import numerics

    p = Problem(replace(s, **{"dynamics.backend": "ideal"}))
    b = Batch(p, s.methods[0], B, threads=1).reset()
    with numerics():
        for _ in range(round(20.0 / p.dt)):
            b.step()
        cells = []
        for step in (exact_step, backward_euler_step):
            times = []
            for _ in range(repeat):
                t = time.perf_counter()
                step(b.a_hat, b.Gamma, b.lam, b.alpha, b.dts)
                times.append(time.perf_counter() - t)
            cells.append(f"{step.__name__} {1e3 * min(times) / B:.3f} ms")
    b.close()
    print(f"model update per team and sample at B = {B}, one thread: " + ", ".join(cells))


def ppo(s, steps: int = 20000, B: int = 16) -> None:
    """A stock PPO's end-to-end steps per second on the vector environment (examples/learn.py),
    where the [learn] extra is installed."""
    import importlib.util
    import types

    if importlib.util.find_spec("skrl") is None:
        print("PPO: not measured (pip install -e '.[learn]')")
        return
    spec = importlib.util.spec_from_file_location(
        "learn", Path(__file__).resolve().parents[1] / "examples" / "learn.py")
    learn = importlib.util.module_from_spec(spec)
    spec.loader.exec_module(learn)
    args = types.SimpleNamespace(scenario=s, duration=60.0, backend="ideal", ticks=5, worlds=B,
                                 steps=steps, rollouts=64, seed=0, progress=False)
    _, rate = learn.train(args)
    print(f"PPO (skrl, JAX on the CPU, {B} worlds, ideal, 5 ticks a step): {rate:.0f} steps/s "
          "end to end")


def main() -> None:
    p = argparse.ArgumentParser()
    p.add_argument("scenario", nargs="?", default="moving")
    p.add_argument("--repeat", type=int, default=3)
    p.add_argument("--frames", type=int, default=300)
    args = p.parse_args()
    s = load_scenario(args.scenario)
    print(f"{time.strftime('%Y-%m-%d %H:%M')}  scenario {s.name}: T = {s.duration:g} s, "
          f"N = {s.team.n_robots}, {s.n_ticks} ticks x {s.substeps} physics steps")
    simulate(replace(s, duration=5.0), s.methods[0])  # warm-up: imports, first model compile
    for backend in ("mujoco", "ideal"):
        sb = Problem(replace(s, **{"dynamics.backend": backend}))
        for method in s.methods:
            w = best(lambda sb=sb, method=method: simulate(sb, method), args.repeat)
            print(f"  {backend:6s} {method:8s} {w:6.2f} s wall   {s.duration / w:7.1f} sim s / s")
    teams(s)
    bodies(s, args.repeat)
    envs(s, args.repeat)
    worlds(s)
    batched(s)
    ppo(s)
    c, m = kernels(Problem(s), args.repeat)
    print(f"  controller (C_k + feedback law)    {c:7.1f} us / control tick")
    print(f"  model update (adapt, measure, mu_k) {m:7.1f} us / sample")
    fps, bare = video(s, args.frames, args.repeat)
    print(f"  bare render {s.video.width}x{s.video.height}: {bare:.1f} fps "
          f"(scene update + render + read-back)")
    print(f"video pipeline: {fps:.1f} fps = {fps / bare:.2f} of bare render")


if __name__ == "__main__":
    main()
