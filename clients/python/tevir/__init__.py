"""TeViR rewards for Python RL code (docs/python.md).

RewardClient scores views you send; SimClient and Env drive the tasks of a tevir-sim bridge,
rewarded by tevir-server; RewardWrapper gives any env that renders its views TeViR's reward.
"""

from ._tevir import (InvalidArgument, PendingReward, Reward, RewardClient, SimClient,
                     StatusError, TimeoutError)
from .env import ACTION_DIM, INSTRUCTIONS, STATE_DIM, TASKS, VIEWS, Env, register
from .wrapper import RewardWrapper

__all__ = ["ACTION_DIM", "Env", "INSTRUCTIONS", "InvalidArgument", "PendingReward", "Reward",
           "RewardClient", "RewardWrapper", "STATE_DIM", "SimClient", "StatusError", "TASKS",
           "TimeoutError", "VIEWS", "register"]

register()  # tevir/<task> with Gymnasium, when it imports
