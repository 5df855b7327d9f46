"""The public step contract of the arm environments: one record per step, one value layout.

:meth:`affenv.envs.arm_env.ArmContactEnv.advance` runs one environment step and returns a
:class:`StepRecord`; :meth:`~affenv.envs.arm_env.ArmContactEnv.state_values` gives the
current values without stepping. ``step`` builds the Gymnasium observation and ``info``
from them, as do the native vector env (one row of a batch per sub-environment) and the
renderer.

The values are plain floats, two per key of :data:`VALUE_KEYS`, in that order: first the
22 observed entries (:data:`OBSERVATION_KEYS`, the layout of
:data:`affenv.observation.OBSERVATION_FIELDS`), then the ``info`` entries
(:data:`INFO_KEYS`). The info keys ``x``, ``xdot``, ``tau_e``, ``q``, ``qdot`` are the
plant's true values; the observation holds the measured ones (they differ only under a
scenario's sensor noise, bias or delay). The reference and the force reading appear in
both, so that the info rows are one contiguous range, iterated as views without a copy.
Units: m, m/s, m/s^2 (base frame), N (``tau_e_measured``, ``tau``, ``tau_e``), N m
(``torque``), rad and rad/s (``q``, ``qdot``).
"""

from __future__ import annotations

import struct
from typing import NamedTuple

from affenv.observation import OBSERVATION_SIZE

#: the observed entries, two floats each (``obs_`` marks a measured value)
OBSERVATION_KEYS = ("obs_x", "obs_xdot", "x_r", "xdot_r", "xddot_r", "x_d", "xdot_d",
                    "xddot_d", "tau_e_measured", "obs_q", "obs_qdot")
#: the ``info`` entries of shape (2,), two floats each
INFO_KEYS = ("x_r", "xdot_r", "xddot_r", "x_d", "xdot_d", "xddot_d", "tau_e_measured",
             "tau", "torque", "x", "xdot", "tau_e", "q", "qdot")
VALUE_KEYS = OBSERVATION_KEYS + INFO_KEYS
#: number of floats of :meth:`ArmContactEnv.state_values`
N_VALUES = 2 * len(VALUE_KEYS)
#: the range of the info entries in the values
INFO_RANGE = slice(OBSERVATION_SIZE, N_VALUES)
#: the two-float range of each info entry in the values
INFO_SLICES = {key: slice(OBSERVATION_SIZE + 2 * i, OBSERVATION_SIZE + 2 * i + 2)
               for i, key in enumerate(INFO_KEYS)}
assert 2 * len(OBSERVATION_KEYS) == OBSERVATION_SIZE
#: ``pack_values(buffer, offset, *values)`` writes the values as native float64 into a
#: writable buffer (a numpy array) at byte ``offset``: the same doubles as ``np.fromiter``,
#: at 0.4 of its cost (measured with callgrind, docs/performance.md).
pack_values = struct.Struct(f"{N_VALUES}d").pack_into


class StepRecord(NamedTuple):
    """What one environment step produced.

    Attributes:
        values: the :data:`VALUE_KEYS` floats after the step, or ``None`` after a failure
            (the plant diverged or a value is not finite; ``step`` then reports the last
            finite observation).
        reward: the step's reward (a finite penalty on a failure).
        terminated: the episode failed.
        truncated: the episode reached its duration.
        reward_tracking: the reward's tracking term.
        reward_effort: the reward's effort term.
        t: simulated time after the step, s.
        in_contact: the end-effector touches the wall or is pushed by the human.
        saturated: an action or torque was clipped during the step.
        failure: why the episode failed, or ``None``.
    """

    values: tuple[float, ...] | None
    reward: float
    terminated: bool
    truncated: bool
    reward_tracking: float
    reward_effort: float
    t: float
    in_contact: bool
    saturated: bool
    failure: str | None


def info_value(values: tuple[float, ...], key: str) -> tuple[float, float]:
    """The pair of info entry ``key`` (one of :data:`INFO_KEYS`) in ``values``."""
    return values[INFO_SLICES[key]]
