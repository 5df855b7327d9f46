"""The sensors: what the joint encoders and the force sensor report.

The scenario's perturbations are applied in a chain (safe-control-gym's disturbances as
the model): bounded uniform noise on the joint angles (rad), joint rates (rad/s) and the
force reading (N), a constant force bias (N), then a delay (the reading of ``sensor_delay``
s ago). The end-effector position and velocity (m, m/s, base frame) are computed from the
measured joint state with the controller's (nominal) link lengths, as a robot's encoders
would give them. Without perturbations the true values pass through unchanged.
"""

from __future__ import annotations

from collections import deque
from typing import Any

from affenv.parts.scenarios import Scenario
from affenv.sim.model import kinematics_scalar

Pair = tuple[float, float]
_NO_NOISE = (0.0,) * 6


def sensor_sample(q1: float, q2: float, dq1: float, dq2: float, f1: float, f2: float,
                  position_noise: float, velocity_noise: float, force_noise: float,
                  bias1: float, bias2: float, noise: Any) -> tuple[float, ...]:
    """One reading ``(q1, q2, dq1, dq2, fx, fy)`` before the delay line: the true joint
    state (rad, rad/s) and force (N) plus each amplitude times its ``noise`` number (six in
    ``[-1, 1]``) and the force bias (N). The single env calls it as it is; the batched vector
    env compiles it (:mod:`affenv.envs.batched`)."""
    return (q1 + position_noise * noise[0], q2 + position_noise * noise[1],
            dq1 + velocity_noise * noise[2], dq2 + velocity_noise * noise[3],
            f1 + bias1 + force_noise * noise[4], f2 + bias2 + force_noise * noise[5])


class Sensors:
    """Joint encoders and a force sensor, with the scenario's noise, bias and delay.

    Args:
        link_lengths: the nominal link lengths (m) used to map joint readings to the
            end-effector.
    """

    def __init__(self, link_lengths: Pair) -> None:
        self.link_lengths = link_lengths
        self.configure(Scenario(), 1.0)
        self.reset()

    def configure(self, scenario: Scenario, dt: float) -> None:
        """The episode's noise amplitudes, bias and delay (in physics steps of ``dt`` s)."""
        self.position_noise = scenario.joint_position_noise
        self.velocity_noise = scenario.joint_velocity_noise
        self.force_noise = scenario.force_noise
        self.force_bias = scenario.force_bias
        self.delay_steps = round(scenario.sensor_delay / dt)
        self.noisy = (scenario.force_noise > 0 or scenario.joint_position_noise > 0
                      or scenario.joint_velocity_noise > 0)
        #: whether any reading differs from the true value
        self.perturbed = (self.noisy or self.delay_steps > 0
                          or scenario.force_bias != (0.0, 0.0))

    def reset(self) -> None:
        """Empty the delay line (the first reading is reported until it fills)."""
        self._buffer: deque = deque()

    @property
    def pending(self) -> tuple[tuple[float, ...], ...]:
        """The delay line's samples ``(q1, q2, dq1, dq2, fx, fy)``, oldest first."""
        return tuple(self._buffer)

    def read(self, q: Pair, dq: Pair, x: Pair, xdot: Pair, tau_e: Pair,
             noise: Any) -> tuple[Pair, Pair, Pair, Pair, Pair]:
        """``(q, qdot, x, xdot, tau_e)`` as measured, from the true values; ``noise``: six
        numbers in ``[-1, 1]`` (scaled by the amplitudes ``q1, q2, dq1, dq2, fx, fy``; unused
        unless the scenario is noisy)."""
        if not self.perturbed:
            return q, dq, x, xdot, tau_e
        if not self.noisy:
            noise = _NO_NOISE
        bias = self.force_bias
        sample = sensor_sample(q[0], q[1], dq[0], dq[1], tau_e[0], tau_e[1],
                               self.position_noise, self.velocity_noise, self.force_noise,
                               bias[0], bias[1], noise)
        buffer = self._buffer
        buffer.append(sample)
        # Until the delay has elapsed the sensors report their first sample.
        observed = buffer[0] if len(buffer) <= self.delay_steps else buffer.popleft()
        q1, q2, dq1, dq2, fx, fy = observed
        l1, l2 = self.link_lengths
        ox, oy, vx, vy, *_ = kinematics_scalar(q1, q2, dq1, dq2, l1, l2)
        return (q1, q2), (dq1, dq2), (ox, oy), (vx, vy), (fx, fy)
