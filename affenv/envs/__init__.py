"""The registered environments, one per file."""

from affenv.envs.arm_env import ACTION_MODES, ArmContactEnv
from affenv.envs.arm_free import ArmFreeEnv
from affenv.envs.arm_human import ArmHumanEnv
from affenv.envs.arm_wall import ArmWallEnv

__all__ = ["ACTION_MODES", "ArmContactEnv", "ArmFreeEnv", "ArmHumanEnv", "ArmWallEnv"]
