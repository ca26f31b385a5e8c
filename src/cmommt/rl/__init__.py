"""Reinforcement-learning interface: CMOMMT as a PettingZoo parallel environment and as a
Gymnasium vector environment over the batched simulator core.

Needs the optional extra ``rl`` (``pip install 'cmommt[rl]'``: pettingzoo, gymnasium).
"""

from cmommt.rl.env import CmommtParallelEnv, agent_name
from cmommt.rl.policy import ControllerPolicy, run_episode
from cmommt.rl.vector_env import CmommtVectorEnv

__all__ = ["CmommtParallelEnv", "CmommtVectorEnv", "ControllerPolicy", "agent_name",
           "run_episode"]
