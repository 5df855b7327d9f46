"""The public step contract of the arm environments: one record per step, one value layout.

:meth:`affenv.envs.arm_env.ArmContactEnv.advance` runs one environment step and returns a
:class:`StepRecord`; :meth:`~affenv.envs.arm_env.ArmContactEnv.state_values` gives the
current values without stepping. ``step`` builds the Gymnasium observation and ``info``
from them, as do the native vector env (one row of a batch per sub-environment) and the
renderer.

The values are plain floats, two per key of :data:`VALUE_KEYS`, in that order: first the
22 observed entries (:data:`OBSERVATION_KEYS`, the layout of
:data:`affenv.parts.observation.OBSERVATION_FIELDS`), then the ``info`` entries
(:data:`INFO_KEYS`). The info keys ``x``, ``xdot``, ``tau_e``, ``q``, ``qdot`` are the
plant's true values; the observation holds the measured ones (they differ only under a
scenario's sensor noise, bias or delay). The reference and the force reading appear in
both, so that the info rows are one contiguous range, iterated as views without a copy.
Units: m, m/s, m/s^2 (base frame), N (``tau_e_measured``, ``tau``, ``tau_e``), N m
(``torque``), rad and rad/s (``q``, ``qdot``).
"""

from __future__ import annotations

import math
import struct
from dataclasses import dataclass
from typing import Any, NamedTuple

import numpy as np

from affenv.parts.observation import OBSERVATION_SIZE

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
#: the info entries' rows of ``values.reshape(-1, 2)``
INFO_ROWS = slice(OBSERVATION_SIZE // 2, None)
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


def failed_step_values(row: np.ndarray, last: np.ndarray) -> None:
    """Make ``row`` (a failed step's values row, float64, :data:`N_VALUES` entries) what the
    step reports: the observation of ``last`` (the last finite values row), every other
    entry kept where finite and 0 where not. The single env, the per-env vector group and
    the batched kernel (compiled) all report a failure through it."""
    for k in range(OBSERVATION_SIZE):
        row[k] = last[k]
    for k in range(OBSERVATION_SIZE, row.shape[0]):
        v = row[k]
        row[k] = v if math.isfinite(v) else 0.0


def step_info(values: np.ndarray, t: float, in_contact: bool, saturated: bool,
              failure: str | None) -> dict[str, Any]:
    """A step's ``info`` from its values (a float64 array of :data:`N_VALUES`): a ``(2,)``
    row view per :data:`INFO_KEYS` entry (no copy), then the simulated time ``t`` (s),
    whether the end-effector is in contact, whether an action or torque was clipped, and
    why the episode failed (or ``None``). The single env's ``step`` and the vectorised
    residual env's inner steps build their ``info`` here."""
    # strict=False: the lengths match by construction, and zip's strict check on an array
    # iterator costs 0.7 us per step.
    info: dict[str, Any] = dict(zip(INFO_KEYS, values.reshape(-1, 2)[INFO_ROWS],
                                    strict=False))
    info["t"] = t
    info["in_contact"] = in_contact
    info["saturated"] = saturated
    info["failure"] = failure
    return info


def info_value(values: tuple[float, ...], key: str) -> tuple[float, float]:
    """The pair of info entry ``key`` (one of :data:`INFO_KEYS`) in ``values``."""
    return values[INFO_SLICES[key]]


Pair = tuple[float, float]
Quad = tuple[float, float, float, float]


@dataclass(slots=True)
class StepState:
    """The single environment's state after its last physics step: one mutable record with
    named fields, written by its step (act, simulate, observe, score) and by ``reset``, and
    read by :meth:`values` (what ``step``, the vector env, the residual env and the
    renderer build their outputs from) and :meth:`ArmContactEnv.arm_state`. The batched
    vector env keeps the same quantities for N arms in ``affenv.envs.batched.STATE``. SI
    units, base frame.

    Attributes:
        q, dq: the plant's joint angles (rad) and rates (rad/s).
        x, xdot, jacobian: the end-effector's position (m), velocity (m/s) and Jacobian
            ``(J11, J12, J21, J22)`` (m) from ``q`` with the nominal link lengths.
        desired: ``(x_d, xdot_d, xddot_d)`` now; reference: ``(x_r, xdot_r, xddot_r)``.
        tau_e: the force the end-effector exerts (N, true).
        obs_q, obs_dq, obs_x, obs_xdot, tau_e_measured: what the sensors report.
        tau, torque: the Cartesian force (N) and joint torques (N m) last applied.
        in_contact: the end-effector touches the wall or is pushed.
        steps: physics steps since reset.
        reward_terms: the last step's ``(tracking, effort)`` reward terms.
        failure: why the episode failed, or ``None``.
        last_values: the last finite :meth:`values` (what a failed step reports).
    """

    q: Pair = (0.0, 0.0)
    dq: Pair = (0.0, 0.0)
    x: Pair = (0.0, 0.0)
    xdot: Pair = (0.0, 0.0)
    jacobian: Quad = (1.0, 0.0, 0.0, 1.0)
    desired: tuple[Pair, Pair, Pair] = ((0.0, 0.0), (0.0, 0.0), (0.0, 0.0))
    reference: tuple[Pair, Pair, Pair] = ((0.0, 0.0), (0.0, 0.0), (0.0, 0.0))
    tau_e: Pair = (0.0, 0.0)
    obs_q: Pair = (0.0, 0.0)
    obs_dq: Pair = (0.0, 0.0)
    obs_x: Pair = (0.0, 0.0)
    obs_xdot: Pair = (0.0, 0.0)
    tau_e_measured: Pair = (0.0, 0.0)
    tau: Pair = (0.0, 0.0)
    torque: Pair = (0.0, 0.0)
    in_contact: bool = False
    steps: int = 0
    reward_terms: Pair = (0.0, 0.0)
    failure: str | None = None
    last_values: tuple[float, ...] = ()

    def values(self) -> tuple[float, ...]:
        """The values as plain floats, in the order of :data:`VALUE_KEYS`."""
        x_d, xdot_d, xddot_d = self.desired
        x_r, xdot_r, xddot_r = self.reference
        tau_e_measured = self.tau_e_measured
        return (*self.obs_x, *self.obs_xdot, *x_r, *xdot_r, *xddot_r, *x_d, *xdot_d,
                *xddot_d, *tau_e_measured, *self.obs_q, *self.obs_dq,
                *x_r, *xdot_r, *xddot_r, *x_d, *xdot_d, *xddot_d, *tau_e_measured,
                *self.tau, *self.torque, *self.x, *self.xdot, *self.tau_e,
                *self.q, *self.dq)


class ArmState(NamedTuple):
    """Everything an arm environment's next step depends on, by name: what
    :meth:`ArmContactEnv.arm_state` returns between steps (the batched vector env copies an
    episode's start from it). SI units, base frame.

    Attributes:
        q, dq: the plant's joint angles (rad) and rates (rad/s).
        x, xdot, jacobian: the end-effector's position (m), velocity (m/s) and Jacobian
            ``(J11, J12, J21, J22)`` (m) from ``q`` with the nominal link lengths.
        obs_q, obs_dq, obs_x, obs_xdot, tau_e_measured: what the sensors report.
        tau_e: the force the end-effector exerts (N, true).
        desired: ``(x_d, xdot_d, xddot_d)`` now; offset: the impedance reference's
            ``(e, de, dde)`` (``e = x_d - x_r``); reference: ``(x_r, xdot_r, xddot_r)``.
        tau, torque: the Cartesian force (N) and joint torques (N m) last applied;
            command_jacobian: the Jacobian they were mapped with; unclipped: nothing was
            clipped at the last physics step; saturated: something was in the last env step.
        in_contact, steps, reward_terms, failure: the last step's contact flag, the physics
            steps since reset, the ``(tracking, effort)`` reward terms and why the episode
            failed (``None``).
        commands: the input delay line, oldest first (N m pairs; empty without delay).
        samples: the sensors' pending samples, oldest first (``q1, q2, dq1, dq2, fx, fy``).
        start_joint_state: ``(q, dq)`` the episode started from.
    """

    q: Pair
    dq: Pair
    x: Pair
    xdot: Pair
    jacobian: Quad
    obs_q: Pair
    obs_dq: Pair
    obs_x: Pair
    obs_xdot: Pair
    tau_e: Pair
    tau_e_measured: Pair
    desired: tuple[Pair, Pair, Pair]
    offset: tuple[Pair, Pair, Pair]
    reference: tuple[Pair, Pair, Pair]
    tau: Pair
    torque: Pair
    command_jacobian: Quad
    unclipped: bool
    saturated: bool
    in_contact: bool
    steps: int
    reward_terms: Pair
    failure: str | None
    commands: tuple[Pair, ...]
    samples: tuple[tuple[float, ...], ...]
    start_joint_state: tuple[Pair, Pair]


class ArmEpisode(NamedTuple):
    """An arm environment's configuration for its current episode (the scenario applied):
    what :meth:`ArmContactEnv.episode` returns.

    Attributes:
        plant, wall: the true arm parameters and wall (``None``: free space) of the episode.
        cartesian, max_force, torque_limit, input_delay_steps: the actuators (a force action
            bound in N, the episode's torque limit in N m, the input delay in physics steps).
        sensors_perturbed, sensors_noisy, position_noise, velocity_noise, force_noise,
            force_bias, sensor_delay_steps: the sensors (rad, rad/s, N; physics steps).
        link_lengths: the nominal link lengths (m) of the encoders' kinematics.
        inverse_mass, damping, stiffness: the target impedance's ``M_d^-1``, ``B_d``,
            ``K_d``, row-major.
        trajectory: the desired trajectory; tracking_weight, effort_weight, duration: the
            reward's weights and the episode length (s); dt: the physics step (s).
        external_force: ``t -> (fx, fy)`` (N) applied to the end-effector besides the wall
            (the human), or ``None``.
    """

    plant: Any
    wall: Any
    cartesian: bool
    max_force: float
    torque_limit: float
    input_delay_steps: int
    sensors_perturbed: bool
    sensors_noisy: bool
    position_noise: float
    velocity_noise: float
    force_noise: float
    force_bias: Pair
    sensor_delay_steps: int
    link_lengths: Pair
    inverse_mass: Quad
    damping: Quad
    stiffness: Quad
    trajectory: Any
    tracking_weight: float
    effort_weight: float
    duration: float
    dt: float
    external_force: Any


#: The columns of :attr:`StepBatch.scalars`, each with the dtype ``info`` reports it in.
STEP_SCALARS = (("t", np.float64), ("in_contact", np.bool_), ("saturated", np.bool_),
                ("reward_tracking", np.float64), ("reward_effort", np.float64))
#: Their indices (the compiled kernels write and the residual env reads them by these).
SCALAR_T, SCALAR_IN_CONTACT, SCALAR_SATURATED, SCALAR_REWARD_TRACKING, SCALAR_REWARD_EFFORT = \
    range(len(STEP_SCALARS))


@dataclass
class StepBatch:
    """One step (or reset) of a contiguous group of a vector env's sub-environments, before
    the ``info`` is assembled: each row's values (:data:`VALUE_KEYS`), reward, flags, the
    scalars ``t, in_contact, saturated, reward_tracking, reward_effort``, the failure
    reasons, which rows stepped (``False``: reset instead) and the resets' ``(row, info)``."""

    values: np.ndarray  # (k, N_VALUES) float64
    rewards: np.ndarray  # (k,)
    terminations: np.ndarray  # (k,) bool
    truncations: np.ndarray  # (k,) bool
    scalars: np.ndarray  # (k, len(STEP_SCALARS)) float64
    failures: list[str | None]
    stepped: np.ndarray  # (k,) bool
    reset_infos: list[tuple[int, dict[str, Any]]]
