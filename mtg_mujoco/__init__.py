"""mtg_mujoco: feedback-driven adaptive ergodic coverage (Silva & Ayanian) on MuJoCo robots."""

import os

# Off-screen rendering through EGL; it must be chosen before mujoco is first imported.
os.environ.setdefault("MUJOCO_GL", "egl")

from .scenario import Scenario, ScenarioError, load_scenario  # noqa: E402
from .sim import Result, simulate  # noqa: E402

__version__ = "0.1.0"
__all__ = ["Result", "Scenario", "ScenarioError", "load_scenario", "simulate", "__version__"]
