"""The task: follow the target impedance's reference along a desired trajectory.

Following panda-gym's ``Task`` (reset, goal, reward, episode end), in plain floats:

- the desired trajectory ``t -> (x_d, xdot_d, xddot_d)`` (m, m/s, m/s^2, base frame; see
  :mod:`affenv.parts.trajectories`);
- the impedance reference ``x_r`` of eq. (3), integrated from the *measured* contact force
  (:class:`affenv.parts.impedance.ImpedanceReference`): where the arm must be;
- the reward ``-tracking_weight |x - x_r|^2 - effort_weight |tau|^2`` and its two terms
  (``x`` the true end-effector position in m, ``tau`` the applied Cartesian force in N);
- the episode end: truncation after ``duration`` s.
"""

from __future__ import annotations

import math
from typing import Any

from affenv.parts.impedance import ImpedanceReference, TargetImpedance
from affenv.parts.trajectories import Trajectory, make_trajectory
from affenv.sim.world import NONFINITE_OBSERVATION, NONFINITE_REWARD

Pair = tuple[float, float]
State = tuple[Pair, Pair, Pair]


# The task's arithmetic, one function each: the single env calls them as they are; the
# batched vector env compiles the same functions (affenv.envs.batched).
def reward_terms(x: float, y: float, x_r: float, y_r: float, tau_x: float, tau_y: float,
                 tracking_weight: float, effort_weight: float) -> tuple[float, float]:
    """``(tracking, effort)``: ``-tracking_weight |x - x_r|^2`` (m) and
    ``-effort_weight |tau|^2`` (N)."""
    ex = x - x_r
    ey = y - y_r
    # Products, not ** 2: the C library's pow(x, 2) is not always x * x rounded once (1 in
    # 1,200 random values here), and compiled code squares by multiplying.
    return (-tracking_weight * (ex * ex + ey * ey),
            -effort_weight * (tau_x * tau_x + tau_y * tau_y))


def reaches_duration(t: float, duration: float, dt: float) -> bool:
    """Whether ``t`` s (the time after a step) reaches ``duration`` s, within half a physics
    step ``dt``: the episode's truncation."""
    return t >= duration - 0.5 * dt


def step_outcome(failed: bool, values_finite: bool, tracking: float, effort: float,
                 tracking_weight: float, t: float, duration: float, dt: float
                 ) -> tuple[int, float, float, float, bool, bool]:
    """The end of an environment step, after its physics steps: ``(new failure, reward,
    tracking term, effort term, terminated, truncated)``.

    ``failed``: the plant diverged during the step; ``values_finite``: the step did not
    fail and every entry of its values row is finite (else the step reports the last
    finite observation, :func:`affenv.parts.record.failed_step_values`); ``tracking``,
    ``effort``: :func:`reward_terms` of the step.
    The new failure is :data:`~affenv.sim.world.NONFINITE_OBSERVATION` (values not finite)
    or :data:`~affenv.sim.world.NONFINITE_REWARD` (the reward not finite) for a step that
    had not failed, else 0. A failed step's reward is the finite penalty
    ``-tracking_weight`` (1 m^2 of tracking error); a non-finite term is reported as that
    penalty (tracking) or 0 (effort). ``t`` (s) after the step reaching ``duration`` within
    half a physics step ``dt`` truncates. The single env calls it as it is; the batched
    vector env compiles it."""
    new_failure = 0
    if not failed and not values_finite:
        new_failure = NONFINITE_OBSERVATION
    reward = tracking + effort
    if not failed and new_failure == 0 and not math.isfinite(reward):
        new_failure = NONFINITE_REWARD
    terminated = failed or new_failure != 0
    failure_reward = -tracking_weight
    if terminated:
        reward = failure_reward
    tracking = tracking if math.isfinite(tracking) else failure_reward
    effort = effort if math.isfinite(effort) else 0.0
    truncated = (not terminated) and reaches_duration(t, duration, dt)
    return new_failure, reward, tracking, effort, terminated, truncated


class ImpedanceTask:
    """Target-impedance tracking: trajectory, reference, reward weights and truncation (the
    reward itself is :func:`reward_terms` and :func:`step_outcome` with these weights).

    Args:
        trajectory: a name of :mod:`affenv.parts.trajectories` or a callable
            ``t -> (x_d, xdot_d, xddot_d)``.
        target_mass, target_damping, target_stiffness: ``M_d`` (kg), ``B_d`` (N s/m),
            ``K_d`` (N/m) of the target impedance: scalars, diagonal pairs or 2x2 matrices.
        tracking_weight: reward weight on ``|x - x_r|^2`` (per m^2).
        effort_weight: reward weight on ``|tau|^2`` (per N^2).
        duration: episode length in s before truncation.
    """

    def __init__(self, trajectory: str | Trajectory, target_mass: Any, target_damping: Any,
                 target_stiffness: Any, tracking_weight: float, effort_weight: float,
                 duration: float) -> None:
        self.trajectory = make_trajectory(trajectory)
        self.target_impedance = TargetImpedance(target_mass, target_damping, target_stiffness)
        self.reference = ImpedanceReference(self.target_impedance)
        self.tracking_weight = tracking_weight
        self.effort_weight = effort_weight
        self.duration = duration

    def reset(self) -> None:
        """The reference starts on the desired trajectory."""
        self.reference.reset()

    def reference_state(self, desired: State) -> State:
        """``(x_r, xdot_r, xddot_r)`` for the desired state, without advancing."""
        return self.reference.reference(*desired)

    def follow(self, tau_e_measured: Pair, dt: float, desired: State) -> State:
        """Advance the reference by ``dt`` s under the measured force (N, what the arm
        exerts) and return ``(x_r, xdot_r, xddot_r)`` for the desired state."""
        reference = self.reference
        # The reference yields to the *measured* force, as on a real robot.
        reference.step(tau_e_measured, dt)
        return reference.reference(*desired)

    def truncated(self, t: float, dt: float) -> bool:
        """Whether ``t`` s (the time after the step) reaches the duration, within half a
        physics step ``dt`` (:func:`reaches_duration`)."""
        return reaches_duration(t, self.duration, dt)
