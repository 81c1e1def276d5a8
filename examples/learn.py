"""A stock PPO (skrl's, on JAX, on the CPU) trained on the vector environment, then held against
the registered methods on the same unseen seeds.

    pip install -e ".[learn]"
    python examples/learn.py [--steps 200000] [--worlds 16] [--scenario moving]

It trains on B worlds of `gymnasium.make_vec(..., vectorization_mode="vector_entry_point")`
(flat observations of order one, actions over u_max, the `coverage` reward: the decrease of the
ergodic metric against the true field's density, over its value at the reset) and prints the
training's end-to-end steps per second. Then the learnt policy (its mean action) and every
method run from the same seeds, which training never drew, and the table gives each one's
return (the metric's decrease, over its start) and its final NRMSE, mean ± std over the seeds,
and the seeds on which the policy's return is above the method's.
"""

from __future__ import annotations

import argparse
import time

import gymnasium
import numpy as np

import mtg_mujoco  # noqa: F401 - registers mtg_mujoco/Coverage-v0
from mtg_mujoco.envs import MethodPolicy
from mtg_mujoco.registry import METHODS

EVAL_SEEDS = 10_000  # evaluation seeds start here; training draws its own


def train(args):
    """The trained agent, and the training's env-steps per second."""
    from skrl import config
    from skrl.envs.wrappers.jax import wrap_env
    from skrl.trainers.jax import SequentialTrainer
    from skrl.utils import set_seed

    from mtg_mujoco.studies.learn import Settings
    from mtg_mujoco.studies.learn import agent as ppo

    config.jax.device = "cpu"
    set_seed(args.seed)
    envs = gymnasium.make_vec("mtg_mujoco/Coverage-v0", num_envs=args.worlds,
                              vectorization_mode="vector_entry_point", **env_kwargs(args))
    env = wrap_env(envs, wrapper="gymnasium")
    # the study's PPO (its networks and settings: 128, 128 tanh, 4 epochs of 4 minibatches)
    agent = ppo(env, Settings(rollouts=args.rollouts))
    trainer = SequentialTrainer(env=env, agents=agent, cfg={
        "timesteps": args.steps // args.worlds, "headless": True,
        "disable_progressbar": not args.progress})
    t = time.perf_counter()
    trainer.train()
    wall = time.perf_counter() - t
    env.close()
    return agent, args.steps / wall


def env_kwargs(args) -> dict:
    return {"scenario": args.scenario, "reward": "coverage", "layout": "flat",
            "ticks": args.ticks, "duration": args.duration, "dynamics.backend": args.backend}


def rollout(make_policy, seed: int, args, method: str | None = None) -> tuple[float, float]:
    """(return, final NRMSE) from `seed` of the policy `make_policy(env)` gives, on an
    environment whose model is `method`'s (the scenario's first if None)."""
    env = gymnasium.make("mtg_mujoco/Coverage-v0", method=method, **env_kwargs(args))
    act = make_policy(env)
    obs, _ = env.reset(seed=seed)
    total, done = 0.0, False
    while not done:
        obs, r, terminated, truncated, info = env.step(act(obs))
        total, done = total + r, terminated or truncated
    env.close()
    return total, info["nrmse"]


def main() -> None:
    ap = argparse.ArgumentParser(description=__doc__.split("\n\n")[0].replace("\n", " "))
    ap.add_argument("--scenario", default="moving")
    ap.add_argument("--duration", type=float, default=60.0)
    ap.add_argument("--backend", default="ideal", choices=("ideal", "mujoco"))
    ap.add_argument("--ticks", type=int, default=5, help="control ticks per step")
    ap.add_argument("--worlds", type=int, default=16)
    ap.add_argument("--steps", type=int, default=200_000, help="environment steps in all")
    ap.add_argument("--rollouts", type=int, default=64, help="steps per world per update")
    ap.add_argument("--seeds", type=int, default=10, help="evaluation seeds")
    ap.add_argument("--seed", type=int, default=0)
    ap.add_argument("--progress", action="store_true")
    args = ap.parse_args()
    agent, rate = train(args)
    print(f"PPO (skrl, JAX on the CPU): {args.steps} steps on {args.worlds} worlds of "
          f"{args.scenario} ({args.backend}, {args.duration:g} s, {args.ticks} ticks a step): "
          f"{rate:.0f} steps/s end to end")

    import jax.numpy as jnp

    def learnt(env):
        def act(obs):
            _, out = agent.policy.act({"observations": jnp.asarray(obs[None])}, role="policy")
            return np.asarray(out["mean_actions"][0]).reshape(env.action_space.shape)
        return act

    seeds = range(EVAL_SEEDS, EVAL_SEEDS + args.seeds)
    policy = [rollout(learnt, s, args) for s in seeds]
    ret = np.array([r for r, _ in policy])
    print(f"\n{args.seeds} seeds never drawn in training: return (the metric's decrease over "
          "its start) and final NRMSE, mean ± std; seeds where the policy's return is higher")
    print("| policy | return | final NRMSE | PPO's return higher |")
    print("| --- | --- | --- | --- |")
    print(f"| PPO | {ret.mean():.3f} ± {ret.std(ddof=1):.3f} | "
          f"{np.mean([n for _, n in policy]):.3f} | |")
    for name in METHODS.names():
        runs = [rollout(lambda env, name=name: MethodPolicy(name, env), s, args, name)
                for s in seeds]
        r = np.array([x for x, _ in runs])
        print(f"| {name} | {r.mean():.3f} ± {r.std(ddof=1):.3f} | "
              f"{np.mean([n for _, n in runs]):.3f} | {int((ret > r).sum())} of {len(r)} |")


if __name__ == "__main__":
    main()
