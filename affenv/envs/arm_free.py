"""``affenv/ArmFree-v0``: the paper's arm and circle without a wall (free space)."""

from __future__ import annotations

from typing import Any

from affenv.envs._docs import OBSERVATION_TABLE
from affenv.envs.arm_env import ArmContactEnv


class ArmFreeEnv(ArmContactEnv):
    __doc__ = """Trajectory tracking in free space with the paper's two-link arm.

    The same arm, circle, start state and reward as ``affenv/ArmWall-v0`` but nothing to
    touch: ``tau_e = 0`` and ``x_r = x_d`` exactly, so the task is pure tracking under
    gravity and unknown dynamics.
    """ + OBSERVATION_TABLE + """
    ## Starting state

    As ``affenv/ArmWall-v0``: (0.4, 1.0) m at rest on the ``elbow_sign = -1`` branch.
    """

    def __init__(self, **kwargs: Any) -> None:
        for key in ("wall", "wall_x", "wall_stiffness", "wall_damping", "wall_friction"):
            if key in kwargs:
                raise ValueError(f"{key} is not an argument of ArmFree (no wall); use "
                                 f"affenv/ArmWall-v0")
        super().__init__(wall=None, **kwargs)
