"""Environments over the Episode that learning libraries drive: Gymnasium (one agent, the team)
and PettingZoo (one agent per robot), Gymnasium's vector environment of B worlds, a family of
fields as one environment, and the registered methods as baseline policies."""

from .coverage import CoverageEnv
from .family import CoverageFamilyEnv
from .parallel import ParallelCoverageEnv, parallel_env
from .policy import MethodPolicy
from .vector import CoverageVectorEnv

__all__ = ["CoverageEnv", "CoverageFamilyEnv", "CoverageVectorEnv", "MethodPolicy",
           "ParallelCoverageEnv", "parallel_env"]
