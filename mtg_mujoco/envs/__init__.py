"""Environments over the Episode that learning libraries drive: Gymnasium (one agent, the team)
and PettingZoo (one agent per robot), and the registered methods as baseline policies."""

from .coverage import CoverageEnv
from .parallel import ParallelCoverageEnv, parallel_env
from .policy import MethodPolicy

__all__ = ["CoverageEnv", "MethodPolicy", "ParallelCoverageEnv", "parallel_env"]
