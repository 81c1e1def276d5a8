"""mtg_mujoco: feedback-driven adaptive ergodic coverage (Silva & Ayanian) on MuJoCo robots.

    from mtg_mujoco import load_scenario, simulate, load_run
    r = simulate(load_scenario("static"), "adaptive")
"""

import os

# Off-screen rendering through EGL; it must be chosen before mujoco is first imported.
os.environ.setdefault("MUJOCO_GL", "egl")

# gymnasium.make("mtg_mujoco/Coverage-v0", scenario="moving", ...) and make_vec(..., num_envs=B):
# the environment is imported only when it is made.
from gymnasium.envs.registration import register as _register  # noqa: E402

from .problem import Problem  # noqa: E402
from .record import load_run  # noqa: E402
from .registry import BACKENDS, FIELDS, FILTERS, METHODS  # noqa: E402
from .result import Result  # noqa: E402
from .scenario import Scenario, ScenarioError, load_scenario  # noqa: E402
from .sim import simulate  # noqa: E402
from .version import __version__  # noqa: E402

_register(id="mtg_mujoco/Coverage-v0", entry_point="mtg_mujoco.envs.coverage:CoverageEnv",
          vector_entry_point="mtg_mujoco.envs.vector:CoverageVectorEnv")
_register(id="mtg_mujoco/CoverageFamily-v0",
          entry_point="mtg_mujoco.envs.family:CoverageFamilyEnv")

__all__ = ["BACKENDS", "FIELDS", "FILTERS", "METHODS", "Problem", "Result", "Scenario",
           "ScenarioError", "load_run", "load_scenario", "simulate", "__version__"]
