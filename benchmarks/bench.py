"""Speed of the default scenario: simulation per method, the controller and model kernels, video.

    python benchmarks/bench.py [SCENARIO] [--repeat 3] [--frames 150]

Prints wall time per method without video, simulated seconds per wall second, microseconds per
control tick (controller alone, model update alone) and frames per second of render + encode.
Best of --repeat runs, since this machine is shared and noisy.
"""

from __future__ import annotations

import argparse
import tempfile
import time
from pathlib import Path

import numpy as np

from mtg_mujoco import load_scenario, simulate
from mtg_mujoco.basis import CosineBasis, Grid, RBFBasis
from mtg_mujoco.ergodic import SMC
from mtg_mujoco.model import EnvModel
from mtg_mujoco.scenario import replace
from mtg_mujoco.target import target_density

ROOT = Path(__file__).resolve().parent.parent


def best(f, repeat: int) -> float:
    times = []
    for _ in range(repeat):
        t = time.perf_counter()
        f()
        times.append(time.perf_counter() - t)
    return min(times)


def kernels(s, repeat: int) -> tuple[float, float]:
    """Microseconds per control tick of the controller, and per model update (one sample)."""
    N = s.team.n_robots
    grid = Grid(*s.domain.size, s.domain.grid)
    basis = CosineBasis(grid, s.ergodic.n_coeffs)
    rbf = RBFBasis(grid, s.model.n_basis, s.model.width)
    rng = np.random.default_rng(0)
    xs = rng.uniform(0, grid.Lx, (600, N, 2))
    mu_k = basis.project(target_density(rbf.evaluate(rng.normal(size=rbf.m)), grid, 0.01))[None]
    owner = np.zeros(N, int)

    def control():
        smc = SMC(basis, N, s.team.u_max)
        for j, x in enumerate(xs):
            smc.accumulate(x, 0.1 * j, mu_k)
            smc.command(x, mu_k, owner)

    def model():
        m = EnvModel(rbf, N, alpha=s.model.alpha, tau_forget=s.model.tau_forget,
                     dts=1 / s.rates.sample_rate)
        for x in xs:
            m.adapt(0.5)
            m.measure(x, rng.uniform(size=N))
            basis.project(target_density(m.phi_hat(), grid, s.target.floor))

    return best(control, repeat) / len(xs) * 1e6, best(model, repeat) / len(xs) * 1e6


def video_fps(s, frames: int) -> float:
    from mtg_mujoco.render import write_video

    short = replace(s, duration=frames * s.video.speed / s.video.fps, methods=["adaptive"])
    r = simulate(short, "adaptive")
    with tempfile.TemporaryDirectory() as d:
        t = time.perf_counter()
        n = write_video(r, Path(d) / "v.mp4")
        return n / (time.perf_counter() - t)


def main() -> None:
    p = argparse.ArgumentParser()
    p.add_argument("scenario", nargs="?", default=str(ROOT / "scenarios" / "moving.yaml"))
    p.add_argument("--repeat", type=int, default=3)
    p.add_argument("--frames", type=int, default=150)
    args = p.parse_args()
    s = load_scenario(args.scenario)
    print(f"scenario {s.name}: T = {s.duration:g} s, N = {s.team.n_robots}, "
          f"{s.n_ticks} ticks x {s.substeps} physics steps")
    simulate(replace(s, duration=5.0), s.methods[0])  # warm-up: imports, first model compile
    for backend in ("mujoco", "ideal"):
        sb = replace(s, **{"dynamics.backend": backend})
        for method in s.methods:
            w = best(lambda sb=sb, method=method: simulate(sb, method), args.repeat)
            print(f"  {backend:6s} {method:8s} {w:6.2f} s wall   {s.duration / w:7.1f} sim s / s")
    c, m = kernels(s, args.repeat)
    print(f"  controller (C_k + feedback law)    {c:7.1f} us / control tick")
    print(f"  model update (adapt, measure, mu_k) {m:7.1f} us / sample")
    if s.video.enabled:
        fps = video_fps(s, args.frames)
        print(f"  render + encode {s.video.width}x{s.video.height}: {fps:.1f} frames / s")


if __name__ == "__main__":
    main()
