"""Training as a study: a stock PPO trained on the vector environment over several training
seeds, with learning curves, checkpoints, resume, and the configuration beside the policy.

    python -m mtg_mujoco.experiments learn --scenario moving --steps 200000 --seeds 3

The learner is skrl's PPO on JAX on the CPU (the `learn` extra, pinned: a learner's numbers
change with its versions), one Gaussian policy for the team over the `flat` observation,
trained on B worlds of the native vector environment (`mtg_mujoco/Coverage-v0`, autoreset in
the same step, so that no transition crosses an episode's end). Per training seed,
OUT/seedK/ holds:

    policy.npz     the policy (mtg_mujoco.learned.Policy: `methods: [learned]` runs it)
    curve.csv      after each update: env-steps, wall seconds, episodes ended, their mean
                   return and final NRMSE
    agent.pkl      skrl's checkpoint (the policy, the value function, the optimiser), and
    state.json     how far it got: `--resume` goes on from there

and OUT/config.yaml the study's settings, the scenario as it ran and the libraries' versions.
The policy and the checkpoint are written every `every` env-steps and at the end, together,
so a study killed at any point resumes from the last pair (the environments start new
episodes there).
"""

from __future__ import annotations

import csv
import dataclasses
import json
import math
import time
from dataclasses import dataclass
from pathlib import Path
from typing import Any

import numpy as np
import yaml

from ..config import ScenarioError
from ..learned import Policy
from ..schema import Scenario

TARGETS = ("adaptive", "uniform")
EXTRA = "pip install -e '.[learn]'"
CURVE = ("steps", "wall_s", "episodes", "return", "nrmse")


@dataclass(frozen=True)
class Settings:
    """What a training study is: the environment, the learner and the budget."""

    steps: int = 200_000  # env-steps in all, per training seed
    worlds: int = 16  # B
    ticks: int = 5  # control ticks a step
    reward: str = "coverage"
    target: str = "adaptive"  # the method whose target the team covers
    grid: int = 8  # the coarse views' cells per axis
    layers: tuple[int, ...] = (128, 128)
    rollouts: int = 64  # steps per world per update
    epochs: int = 4
    minibatches: int = 4
    lr: float = 3e-4
    gamma: float = 0.99
    every: int = 20_000  # env-steps between checkpoints
    family: str | None = None  # train on a family's members (an episode each), or None
    members: int = 60

    def env(self, s: Scenario) -> dict[str, Any]:
        kw = {"scenario": s, "method": self.target, "reward": self.reward, "layout": "flat",
              "grid": self.grid, "ticks": self.ticks}
        if self.family is not None:
            kw.update(family=self.family, members=self.members)
        return kw

    def vector(self, s: Scenario):
        """The B worlds: the native vector environment, or on a family a SyncVectorEnv of its
        environments (each episode on a member), autoreset in the same step."""
        import gymnasium
        from gymnasium.vector import AutoresetMode

        if self.family is None:
            return gymnasium.make_vec("mtg_mujoco/Coverage-v0", num_envs=self.worlds,
                                      vectorization_mode="vector_entry_point",
                                      autoreset_mode="same_step", **self.env(s))
        return gymnasium.make_vec("mtg_mujoco/CoverageFamily-v0", num_envs=self.worlds,
                                  vectorization_mode="sync",
                                  vector_kwargs={"autoreset_mode": AutoresetMode.SAME_STEP},
                                  **self.env(s))


def check(st: Settings, s: Scenario) -> None:
    """Refuse, before anything runs, a study that cannot run (ScenarioError naming the flag)."""
    import importlib.util

    if importlib.util.find_spec("skrl") is None or importlib.util.find_spec("jax") is None:
        raise ScenarioError("experiments learn", "learner", f"skrl and JAX ({EXTRA})")
    if st.target not in TARGETS:
        raise ScenarioError("experiments learn", "--target", f"one of {', '.join(TARGETS)}",
                            st.target)
    if st.steps < st.worlds * st.rollouts:
        raise ScenarioError("experiments learn", "--steps", f"at least --worlds x --rollouts "
                            f"= {st.worlds * st.rollouts} (one update)", st.steps)
    from ..core.families import FAMILY_SIZE, STREAMS
    from ..envs.common import REWARDS

    flags = (("--reward", st.reward in REWARDS, f"one of {', '.join(REWARDS)}", st.reward),
             ("--grid", 1 <= st.grid <= 256, "an integer in [1, 256]", st.grid),
             ("--family", st.family in (None, *STREAMS), "train or test", st.family),
             ("--members", 1 <= st.members <= FAMILY_SIZE, f"an integer in [1, {FAMILY_SIZE}]",
              st.members))
    for flag, ok, what, got in flags:
        if not ok:
            raise ScenarioError("experiments learn", flag, what, got)
    from ..envs.coverage import CoverageEnv
    from ..envs.family import CoverageFamilyEnv

    env = CoverageEnv if st.family is None else CoverageFamilyEnv
    env(**st.env(s)).close()  # the environment's own checks: reward, grid, ticks, family


def _versions() -> dict[str, str]:
    from importlib.metadata import version

    out = {}
    for lib in ("mtg_mujoco", "skrl", "jax", "flax", "optax", "numpy", "mujoco", "gymnasium"):
        try:
            out[lib] = version(lib)
        except Exception:  # noqa: BLE001 - a library not installed has no version
            out[lib] = "-"
    return out


def unresumable(out: Path, seeds: int) -> str | None:
    """Why `out` is not a study to go on with (None: it is, or it is new or empty)."""
    if not out.is_dir() or not any(out.iterdir()):
        return None
    if not (out / "config.yaml").is_file():
        return f"a study's folder (with its config.yaml), got '{out}'"
    for k in range(seeds):
        f = out / f"seed{k}"
        if (f / "state.json").is_file():
            try:
                state = json.loads((f / "state.json").read_text())
            except ValueError:
                return f"a readable {f / 'state.json'}"
            lost = [n for n in ("agent.pkl", "policy.npz") if not (f / n).is_file()]
            if state.get("timestep") and lost:
                return f"the checkpoint {f / 'state.json'} names, with its {', '.join(lost)}"
    return None


def differs(out: Path, st: Settings, s: Scenario) -> str | None:
    """What differs between these settings and those `out` was trained with (None: nothing,
    or nothing trained there yet)."""
    path = out / "config.yaml"
    if not path.is_file():
        return None
    old = yaml.safe_load(path.read_text()) or {}
    new = yaml.safe_load(yaml.safe_dump({"settings": dataclasses.asdict(st),
                                         "scenario": s.to_dict()}))
    for part in ("settings", "scenario"):
        a, b = old.get(part) or {}, new[part]
        for key in sorted(set(a) | set(b)):
            if a.get(key) != b.get(key):
                return f"{part} {key}: {a.get(key)!r} there, {b.get(key)!r} here"
    return None


def write_config(out: Path, st: Settings, s: Scenario, seeds: int, command: str) -> None:
    """config.yaml: the settings, the scenario, the versions and the command; a resumed study
    keeps its first command and adds each resume's to `resumed`."""
    path = out / "config.yaml"
    old = yaml.safe_load(path.read_text()) if path.is_file() else None
    data = {"command": command, "seeds": seeds, "settings": dataclasses.asdict(st),
            "scenario": s.to_dict(), "versions": _versions()}
    if isinstance(old, dict) and old.get("command"):
        data["resumed"] = [*old.get("resumed", []), command]
        data["command"] = old["command"]
        data["seeds"] = max(seeds, int(old.get("seeds", 0)))
    tmp = out / ".config.part.yaml"
    tmp.write_text(yaml.safe_dump(data, sort_keys=False))
    tmp.replace(path)


def agent(env, st: Settings, folder: Path | None = None):
    """skrl's PPO for `env` (skrl-wrapped) with the study's networks and settings; it writes
    nothing of its own (no TensorBoard, no checkpoints: the study writes its own in `folder`)."""
    from skrl.agents.jax.base import ExperimentCfg
    from skrl.agents.jax.ppo import PPO, PPO_CFG
    from skrl.memories.jax import RandomMemory
    from skrl.utils.model_instantiators.jax import deterministic_model, gaussian_model

    net = [{"name": "net", "input": "OBSERVATIONS", "layers": list(st.layers),
            "activations": "tanh"}]
    models = {
        "policy": gaussian_model(observation_space=env.observation_space,
                                 action_space=env.action_space, device=env.device,
                                 network=net, output="ACTIONS", initial_log_std=-0.5),
        "value": deterministic_model(observation_space=env.observation_space,
                                     action_space=env.action_space, device=env.device,
                                     network=net, output="ONE"),
    }
    for role, m in models.items():
        m.init_state_dict(role=role)
    quiet = ExperimentCfg(directory=str(folder or ""), experiment_name="skrl",
                          write_interval=0, checkpoint_interval=0)
    cfg = PPO_CFG(rollouts=st.rollouts, learning_epochs=st.epochs, mini_batches=st.minibatches,
                  learning_rate=st.lr, discount_factor=st.gamma, entropy_loss_scale=0.0,
                  experiment=quiet)
    memory = RandomMemory(memory_size=st.rollouts, num_envs=env.num_envs, device=env.device)
    return PPO(models=models, memory=memory, observation_space=env.observation_space,
               action_space=env.action_space, device=env.device, cfg=cfg)


def export(agent, st: Settings, s: Scenario, obs_shape: tuple[int, ...], trained: dict) -> Policy:
    """The agent's policy network (its mean) as a Policy: numpy weights, and what it saw."""
    params = agent.policy.state_dict.params["params"]["net_container"]
    layers = sorted(params, key=lambda k: int(k.rsplit("_", 1)[1]))
    W = [np.asarray(params[k]["kernel"], np.float32) for k in layers]
    b = [np.asarray(params[k]["bias"], np.float32) for k in layers]
    env = {"layout": "flat", "grid": st.grid, "window": 5, "ticks": st.ticks,
           "method": st.target, "reward": st.reward}
    return Policy(W, b, env, s.team.n_robots, tuple(s.domain.size), tuple(obs_shape), trained)


class Curve:
    """Each world's running return; the episodes ended since the last row."""

    def __init__(self, path: Path, B: int, keep_to: int | None):
        self.path, self.ret = path, np.zeros(B)
        self.ended: list[tuple[float, float]] = []
        rows = []
        if keep_to is not None and path.is_file():  # resume: the rows up to the checkpoint
            with open(path) as f:
                rows = [r for r in csv.DictReader(f) if int(r["steps"]) <= keep_to]
        with open(path, "w", newline="") as f:
            w = csv.DictWriter(f, CURVE)
            w.writeheader()
            w.writerows(rows)

    def add(self, rewards: np.ndarray, done: np.ndarray, nrmse: np.ndarray) -> None:
        self.ret += rewards
        for b in np.flatnonzero(done):
            self.ended.append((float(self.ret[b]), float(nrmse[b])))
            self.ret[b] = 0.0

    def row(self, steps: int, wall: float) -> None:
        r = np.array(self.ended) if self.ended else np.full((1, 2), math.nan)
        with open(self.path, "a", newline="") as f:
            csv.writer(f).writerow([steps, f"{wall:.2f}", len(self.ended),
                                    f"{np.mean(r[:, 0]):.6g}", f"{np.mean(r[:, 1]):.6g}"])
        self.ended = []


def _final_nrmse(infos: dict, B: int) -> np.ndarray:
    """The NRMSE at each world's last step (same-step autoreset keeps it in final_info)."""
    fin = infos.get("final_info", {}) if isinstance(infos, dict) else {}
    v = fin.get("nrmse", infos.get("nrmse") if isinstance(infos, dict) else None)
    return np.full(B, math.nan) if v is None else np.asarray(v, float).reshape(-1)[:B]


def train(st: Settings, s: Scenario, seed: int, folder: Path, resume: bool,
          progress=None) -> dict:
    """One training seed into `folder`; returns its state (steps, wall seconds, finished)."""
    import jax.numpy as jnp
    from skrl import config
    from skrl.envs.wrappers.jax import wrap_env
    from skrl.utils import set_seed

    folder.mkdir(parents=True, exist_ok=True)
    state_path = folder / "state.json"
    state = {"timestep": 0, "steps": 0, "wall_s": 0.0, "finished": False, "seed": seed}
    if resume and state_path.is_file():
        state = json.loads(state_path.read_text())
        if state.get("finished"):
            return state
    config.jax.device = "cpu"
    set_seed(seed + 1000 * state["timestep"])  # a resumed run draws anew, reproducibly
    envs = st.vector(s)
    obs_shape = envs.single_observation_space.shape
    envs.reset(seed=1_000_000 * (seed + 1) + state["timestep"])  # later resets draw from it
    env = wrap_env(envs, wrapper="gymnasium")
    ppo = agent(env, st, folder)
    ppo.init()
    if state["timestep"] and (folder / "agent.pkl").is_file():
        ppo.load(str(folder / "agent.pkl"))
    curve = Curve(folder / "curve.csv", st.worlds, state["steps"])
    T = math.ceil(st.steps / st.worlds)
    every = max(1, round(st.every / (st.worlds * st.rollouts))) * st.rollouts
    ppo.enable_training_mode(True)
    obs, infos = env.reset()
    t0, wall0 = time.perf_counter(), state["wall_s"]
    for t in range(state["timestep"], T):
        ppo.pre_interaction(timestep=t, timesteps=T)
        actions, _ = ppo.act(obs, None, timestep=t, timesteps=T)
        nxt, rewards, terminated, truncated, infos = env.step(actions)
        ppo.record_transition(observations=obs, states=None, actions=actions,
                                rewards=rewards, next_observations=nxt, next_states=None,
                                terminated=terminated, truncated=truncated, infos=infos,
                                timestep=t, timesteps=T)
        ppo.post_interaction(timestep=t, timesteps=T)
        done = np.asarray(jnp.logical_or(terminated, truncated)).reshape(-1)
        curve.add(np.asarray(rewards).reshape(-1), done, _final_nrmse(infos, st.worlds))
        obs = nxt
        if (t + 1) % st.rollouts == 0 or t + 1 == T:
            wall = wall0 + time.perf_counter() - t0
            curve.row((t + 1) * st.worlds, wall)
            if (t + 1) % every == 0 or t + 1 == T:
                state = {"timestep": t + 1, "steps": (t + 1) * st.worlds, "wall_s": wall,
                         "finished": t + 1 == T, "seed": seed}
                _checkpoint(ppo, st, s, obs_shape, folder, state)
            if progress is not None:
                progress((t + 1) / T)
    env.close()
    return state


def _checkpoint(agent, st: Settings, s: Scenario, obs_shape, folder: Path, state: dict) -> None:
    """The policy, skrl's checkpoint and the state, each replaced whole (state last: it says
    the other two are there)."""
    trained = {"library": "skrl PPO (JAX, CPU)", "steps": state["steps"],
               "wall_s": round(state["wall_s"], 1), "seed": state["seed"],
               "worlds": st.worlds, "scenario": s.name, "reward": st.reward,
               "family": st.family, "members": st.members if st.family else None}
    export(agent, st, s, obs_shape, trained).save(folder / "policy.npz")
    tmp = folder / ".agent.part.pkl"
    agent.save(str(tmp))
    tmp.replace(folder / "agent.pkl")
    part = folder / ".state.part.json"
    part.write_text(json.dumps(state))
    part.replace(folder / "state.json")
