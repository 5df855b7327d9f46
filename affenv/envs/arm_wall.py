"""``affenv/ArmWall-v0``: the paper's scenario, a two-link arm tracking a circle that cuts
through a wall at x = 0.8 m."""

from __future__ import annotations

from typing import Any

from affenv.envs._docs import OBSERVATION_TABLE
from affenv.envs.arm_env import ArmContactEnv


class ArmWallEnv(ArmContactEnv):
    __doc__ = """Target-impedance tracking against a wall (Ma et al., IEEE Access 2021, Sec. V).

    A two-link arm (links 1 m, 1 kg, 0.25 kg m^2 about the centroid) on a vertical plane
    under gravity follows the circle ``x_d(t) = (0.7 - 0.2 cos t, 0.7 + 0.2 sin t)`` m. Its
    right part lies beyond the wall at ``wall_x = 0.8`` m, so the end-effector meets the
    wall and must then behave like the target impedance ``M_d = diag(1, 1)`` kg,
    ``B_d = diag(15, 15)`` N s/m, ``K_d = diag(60, 60)`` N/m: the environment integrates
    the reference ``x_r`` of eq. (3) from the measured contact force and every controller
    tracks it. Physics is pymunk at 1 kHz.
    """ + OBSERVATION_TABLE + """
    ## Starting state

    End-effector at ``start_position = (0.4, 1.0)`` m at rest, by inverse kinematics on the
    ``elbow_sign = -1`` branch (``q ~ (2.19, -2.00)`` rad; the paper's printed
    ``q(0) = (pi/2, -pi/2)`` puts the end-effector at (1, 1), behind the wall). With
    ``start_noise > 0`` the start is drawn uniformly within that half-width (m) from the
    seed. ``reset(options={"q": [q1, q2], "qdot": [qdot1, qdot2]})`` sets any joint state.

    ## Arguments

    ``wall="compliant"`` (default: a massless penalty spring-damper with
    ``wall_stiffness = 5000`` N/m and ``wall_damping = 50`` N s/m) or ``"rigid"`` (pymunk's
    own contact; its impact reading is an impulse over one step, of order ``m v / dt``);
    all other keyword arguments of :class:`affenv.envs.arm_env.ArmContactEnv`.
    """

    def __init__(self, wall: str = "compliant", **kwargs: Any) -> None:
        if wall is None:
            raise ValueError("wall must be 'rigid' or 'compliant' for ArmWall; use "
                             "affenv/ArmFree-v0 for free space")
        super().__init__(wall=wall, **kwargs)
