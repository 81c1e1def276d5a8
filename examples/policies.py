"""A random policy and the registered methods on the Gymnasium environment's rewards.

    python examples/policies.py [--scenario moving] [--duration 60] [--backend ideal]

Each policy drives the team from the same seeded starts; the table gives its return under each
reward (the decrease of the ergodic metric against the target and against the truth, of the
model's NRMSE, of its uncertainty; each over its value at the reset) and the model's final
NRMSE. No training library is needed: a learnt policy goes in the same loop.
"""

from __future__ import annotations

import argparse

import gymnasium

import mtg_mujoco  # noqa: F401 - registers mtg_mujoco/Coverage-v0
from mtg_mujoco.envs import MethodPolicy
from mtg_mujoco.registry import METHODS

REWARDS = ("ergodic", "coverage", "nrmse", "information")


def rollout(policy_name: str, reward: str, args) -> tuple[float, float]:
    """(return, final NRMSE) of one policy under one reward."""
    env = gymnasium.make("mtg_mujoco/Coverage-v0", scenario=args.scenario, reward=reward,
                         method="uniform" if policy_name == "random" else policy_name,
                         **{"duration": args.duration, "dynamics.backend": args.backend})
    obs, info = env.reset(seed=args.seed)
    if policy_name == "random":
        env.action_space.seed(args.seed)
        policy = lambda obs: env.action_space.sample()  # noqa: E731
    else:
        policy = MethodPolicy(policy_name, env)
    total, truncated = 0.0, False
    while not truncated:
        obs, r, terminated, truncated, info = env.step(policy(obs))
        total += r
    env.close()
    return total, info["nrmse"]


def main() -> None:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--scenario", default="moving")
    ap.add_argument("--duration", type=float, default=60.0)
    ap.add_argument("--backend", default="ideal", choices=("ideal", "mujoco"))
    ap.add_argument("--seed", type=int, default=0)
    args = ap.parse_args()
    print(f"{args.scenario}, {args.duration:g} s, {args.backend}: return under each reward")
    print(f"| {'policy':<10} | " + " | ".join(f"{r:>11}" for r in REWARDS) + " | final NRMSE |")
    print("|" + "|".join("-" * (w + 2) for w in (10, *[11] * len(REWARDS), 11)) + "|")
    for name in ("random", *METHODS.names()):
        runs = [rollout(name, r, args) for r in REWARDS]
        print(f"| {name:<10} | " + " | ".join(f"{ret:11.4f}" for ret, _ in runs)
              + f" | {runs[0][1]:11.3f} |")


if __name__ == "__main__":
    main()
