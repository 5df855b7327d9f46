"""The actuators: from the agent's action to the torques applied at the joints.

A chain of small steps, each in plain floats (this runs at every physics step), in the
order a real drive applies them (safe-control-gym's disturbance chain as the model):

1. :meth:`Actuators.hold`: a Cartesian force action (N, base frame) is clipped to
   ``+-max_force`` per axis, once per environment step, and held over its ``frame_skip``
   physics steps; a joint-torque action (N m) is held as it is.
2. :meth:`Actuators.joint_torques`, every physics step: the ``J^T`` map of the held force to
   joint torques (``tau_joint = J(q)^T f``, with the Jacobian of the encoders' joint angles),
   the clipping to the episode's torque limit (N m per joint), then the scenario's input
   delay (the torques applied are those commanded ``input_delay`` s earlier).
3. :meth:`Actuators.cartesian_force`: the Cartesian force (N) that the applied torques are
   equivalent to, what ``info["tau"]`` reports.
"""

from __future__ import annotations

import math
from collections import deque

from affenv.parts.scenarios import Scenario

ACTION_MODES = ("cartesian_force", "joint_torque")
# Below this |det J| (m^2) the arm is treated as singular for reporting the Cartesian force.
SINGULAR_DET = 1e-9


# The arithmetic of the chain, one function each: plain floats in, plain floats out. The single
# env calls them as they are; the batched vector env compiles the same functions
# (affenv.envs.batched).
def clip_symmetric(value: float, bound: float) -> float:
    """``value`` clipped to ``[-bound, bound]`` (comparisons rather than min/max calls: this
    runs every step; ``value`` finite)."""
    return value if -bound <= value <= bound else math.copysign(bound, value)


def held_command(a0: float, a1: float, cartesian: bool, max_force: float
                 ) -> tuple[float, float, bool]:
    """``(u0, u1, saturated)``: the command held over one environment step, a force action
    clipped to ``+-max_force`` (N) or a torque action (N m) as it is, and whether it was
    clipped."""
    if not cartesian:
        return a0, a1, False
    f0, f1 = clip_symmetric(a0, max_force), clip_symmetric(a1, max_force)
    return f0, f1, f0 != a0 or f1 != a1


def joint_torque_command(u0: float, u1: float, j11: float, j12: float, j21: float,
                         j22: float, cartesian: bool, limit: float
                         ) -> tuple[float, float, bool]:
    """``(tau1, tau2, unclipped)``: the joint torques (N m) for the held command ``(u0, u1)``
    (a force through ``J^T`` with ``J = (J11, J12, J21, J22)`` (m), or torques as they are),
    clipped to ``+-limit``, and whether nothing was clipped."""
    if cartesian:
        t1 = j11 * u0 + j21 * u1
        t2 = j12 * u0 + j22 * u1
    else:
        t1, t2 = u0, u1
    c1 = clip_symmetric(t1, limit)
    c2 = clip_symmetric(t2, limit)
    return c1, c2, c1 == t1 and c2 == t2


def equivalent_force(torque1: float, torque2: float, j11: float, j12: float, j21: float,
                     j22: float) -> tuple[float, float]:
    """The Cartesian force (N) that the joint torques (N m) are worth through ``J`` (m):
    ``J^-T tau``, 0 at a singular pose (``|det J| <= SINGULAR_DET``)."""
    det = j11 * j22 - j12 * j21
    if abs(det) > SINGULAR_DET:
        return (j22 * torque1 - j21 * torque2) / det, (-j12 * torque1 + j11 * torque2) / det
    return 0.0, 0.0


class Actuators:
    """Clipping, the ``J^T`` map, torque limits and input delay (see the module docstring).

    Args:
        action_mode: ``"cartesian_force"`` or ``"joint_torque"``.
        max_force: bound of a Cartesian force action per axis, N.
        torque_limit: actuator limit per joint, N m (a scenario may lower it per episode).

    ``saturated`` says whether the last environment step clipped anything; ``torque`` holds
    the joint torques (N m) applied at the last physics step.
    """

    def __init__(self, action_mode: str, max_force: float, torque_limit: float) -> None:
        self.action_mode = action_mode
        self.cartesian = action_mode == "cartesian_force"
        self.max_force = max_force
        self.torque_limit = torque_limit
        self.limit = torque_limit
        self.delay_steps = 0
        self.reset()

    def configure(self, scenario: Scenario, dt: float) -> None:
        """The episode's torque limit (N m) and input delay (in physics steps of ``dt`` s)."""
        self.limit = (self.torque_limit if scenario.torque_limit is None
                      else min(self.torque_limit, scenario.torque_limit))
        self.delay_steps = round(scenario.input_delay / dt)

    def reset(self) -> None:
        """No torque commanded yet: the delay line is filled with zeros."""
        self._commands: deque | None = (deque([(0.0, 0.0)] * self.delay_steps)
                                        if self.delay_steps else None)
        self.torque = (0.0, 0.0)
        self.saturated = False
        self._jac = (1.0, 0.0, 0.0, 1.0)
        self._unclipped = True

    @property
    def pending(self) -> tuple[tuple[float, float], ...]:
        """The input delay line's commands (N m), oldest first (empty without delay)."""
        return () if self._commands is None else tuple(self._commands)

    @property
    def command_jacobian(self) -> tuple[float, float, float, float]:
        """The Jacobian (m) the last physics step's command was mapped with."""
        return self._jac

    @property
    def unclipped(self) -> bool:
        """Whether the last physics step's torques were within the limit."""
        return self._unclipped

    def hold(self, a0: float, a1: float) -> tuple[float, float]:
        """The command held over one environment step (:func:`held_command`)."""
        f0, f1, self.saturated = held_command(a0, a1, self.cartesian, self.max_force)
        return f0, f1

    def joint_torques(self, u0: float, u1: float,
                      jac: tuple[float, float, float, float]) -> tuple[float, float]:
        """The joint torques (N m) to apply this physics step for the held command
        ``(u0, u1)``, with ``jac = (J11, J12, J21, J22)`` (m) of the current joint angles."""
        j11, j12, j21, j22 = jac
        c1, c2, unclipped = joint_torque_command(u0, u1, j11, j12, j21, j22, self.cartesian,
                                                 self.limit)
        if not unclipped:
            self.saturated = True
        commands = self._commands
        if commands is not None:  # input delay: apply the command of d steps ago
            commands.append((c1, c2))
            applied = commands.popleft()
        else:
            applied = (c1, c2)
        self._jac = jac
        self._unclipped = unclipped
        self.torque = applied
        return applied

    def cartesian_force(self, held: tuple[float, float]) -> tuple[float, float]:
        """The Cartesian force (N) equivalent to the torques applied at the last physics
        step, through the Jacobian they were computed with (0 at a singular pose); the
        held force itself when nothing was clipped or delayed."""
        if self.cartesian and self._unclipped and self._commands is None:
            return held
        return equivalent_force(*self.torque, *self._jac)
