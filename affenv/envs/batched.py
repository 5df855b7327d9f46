"""The native vector env's batched path: every sub-environment's arm in one pymunk space.

:class:`BatchedGroup` steps ``n`` sub-environments of one arm environment class as one:
their arms live in one :class:`affenv.sim.batch_world.BatchArmWorld` (one ``space.step`` for
all), and what :meth:`ArmContactEnv.advance` does around the physics step (the actuators'
clipping, ``J^T`` map, torque limit and input delay; the encoders' kinematics; the
sensors' noise, bias and delay; the impedance reference; the divergence checks; the reward
and the episode end) runs for all arms at once in four compiled kernels over one typed
per-arm record, :data:`STATE` (shape ``(n,)``, named fields, SI units, base frame). One
physics step reads: act (:func:`command`), simulate (``BatchArmWorld.step``), observe
(:func:`sense`); one environment step ends with score (:func:`score`), which writes each
arm's :data:`affenv.parts.record.VALUE_KEYS` row, from which the vector env builds the
observation and ``info`` as for the per-env path.

The result is bit for bit what the sub-environments would have returned stepped one by one
(tested against gymnasium's ``SyncVectorEnv`` through autoresets under ``hard``
scenarios), because the arithmetic is the single env's own: each part of the step is one
plain function in the module of its concept, which the single env calls and these kernels
compile (numba, no fast-math, no fused multiply-add, the C library's ``cos``, ``sin`` and
``tanh`` as CPython): the actuators' :func:`~affenv.parts.actuators.held_command`,
:func:`~affenv.parts.actuators.clip_symmetric`,
:func:`~affenv.parts.actuators.joint_torque_command` and
:func:`~affenv.parts.actuators.equivalent_force`, the sensors'
:func:`~affenv.parts.sensors.sensor_sample`, the reference's
:func:`~affenv.parts.impedance.offset_step` and :func:`~affenv.parts.impedance.reference_of`,
the task's
:func:`~affenv.parts.task.reward_terms` and :func:`~affenv.parts.task.step_outcome`,
the world's :func:`~affenv.sim.world.exerted_force`, :func:`~affenv.sim.world.joint_failure`
and :func:`~affenv.sim.world.links_pivot_gap`, and :func:`affenv.sim.model.kinematics_scalar`,
:func:`affenv.parts.trajectories.circle_state` and
:func:`~affenv.parts.trajectories.figure_eight_state`. The kernels hold only the loop over
arms and the per-arm record's plumbing (its delay rings, where the single env keeps deques).

numba's on-disk cache of a kernel is invalidated when *this* file changes, not when a
function it compiles from another module does: at import this module drops its cached
machine code if one of those modules is newer
(:func:`affenv.util.compiled.drop_stale_machine_code`).

The sub-environment objects stay the authority for everything an episode *starts* with:
``reset`` runs on them (the seed, the scenario drawn, the start state, the reset ``info``),
and the batch copies their episode into its record and its world. They are not stepped: a
sub-environment read through ``call`` or ``get_attr`` shows its configuration and its
episode's start, not the batch's current state. Each arm's sensor noise is its
sub-environment's, drawn at its reset (:meth:`ArmContactEnv.sensor_noise`): the numbers a
single env sees, with nothing drawn ahead or given back.

Scope (:func:`batchable`): the three registered classes, free space or the compliant wall,
the three named trajectories, no rendering. Everything else (the rigid wall, a custom
trajectory callable or subclass, ``render_mode``) keeps the per-env path.
"""

from __future__ import annotations

import math
from typing import Any

import numpy as np
from numba import literal_unroll, njit
from numba.extending import register_jitable

from affenv.envs.arm_env import PIVOT_CHECK_EVERY, ArmContactEnv
from affenv.envs.arm_free import ArmFreeEnv
from affenv.envs.arm_human import ArmHumanEnv
from affenv.envs.arm_wall import ArmWallEnv
from affenv.envs.groups import SubEnvGroup
from affenv.parts import actuators, impedance, record, sensors, task, trajectories
from affenv.parts.actuators import (
    clip_symmetric,
    equivalent_force,
    held_command,
    joint_torque_command,
)
from affenv.parts.impedance import offset_step, reference_of
from affenv.parts.record import (
    SCALAR_IN_CONTACT,
    SCALAR_REWARD_EFFORT,
    SCALAR_REWARD_TRACKING,
    SCALAR_SATURATED,
    SCALAR_T,
    STEP_SCALARS,
    VALUE_KEYS,
    ArmEpisode,
    StepBatch,
    failed_step_values,
)
from affenv.parts.sensors import sensor_sample
from affenv.parts.task import reaches_duration, reward_terms, step_outcome
from affenv.parts.trajectories import (
    Circle,
    FigureEight,
    FixedPoint,
    circle_state,
    figure_eight_state,
)
from affenv.sim import model, world
from affenv.sim.batch_world import BODY_ANGLE, BODY_W, BODY_X, BODY_Y, BatchArmWorld
from affenv.sim.model import kinematics_scalar
from affenv.sim.world import (
    MAX_PIVOT_GAP,
    PIVOT_OPENED,
    exerted_force,
    failure_reason,
    joint_failure,
    links_pivot_gap,
    pivot_gap_of,
    rates_within_limit,
)
from affenv.util.compiled import drop_stale_machine_code

_FLOAT, _BOOL, _INT = np.float64, np.bool_, np.int64
#: One arm's state after a step: the plant's true joint and end-effector state (``q``,
#: ``qdot``, ``x``, ``xdot``, the Jacobian ``jac`` of ``q`` with the nominal link lengths), what
#: the sensors report (``obs_*``, ``tau_e_measured``), the true force ``tau_e`` the
#: end-effector exerts, the desired state, the impedance reference's offset (``e``, ``de``,
#: ``dde``) and reference, the actuators' held command, applied torque and its Cartesian
#: equivalent, the step's flags, the physics step count, the failure code (0: none;
#: :data:`affenv.sim.world.FAILURE_REASONS`) and the reward terms.
STATE = np.dtype([
    ("q", _FLOAT, 2), ("qdot", _FLOAT, 2), ("x", _FLOAT, 2), ("xdot", _FLOAT, 2),
    ("jac", _FLOAT, 4),
    ("obs_q", _FLOAT, 2), ("obs_qdot", _FLOAT, 2), ("obs_x", _FLOAT, 2), ("obs_xdot", _FLOAT, 2),
    ("tau_e", _FLOAT, 2), ("tau_e_measured", _FLOAT, 2),
    ("x_d", _FLOAT, 2), ("xdot_d", _FLOAT, 2), ("xddot_d", _FLOAT, 2),
    ("e", _FLOAT, 2), ("de", _FLOAT, 2), ("dde", _FLOAT, 2),
    ("x_r", _FLOAT, 2), ("xdot_r", _FLOAT, 2), ("xddot_r", _FLOAT, 2),
    ("held", _FLOAT, 2), ("tau", _FLOAT, 2), ("torque", _FLOAT, 2), ("command_jac", _FLOAT, 4),
    ("unclipped", _BOOL), ("saturated", _BOOL), ("in_contact", _BOOL),
    ("steps", _INT), ("failure", _INT), ("gap", _FLOAT),
    ("command_head", _INT), ("samples", _INT),
    ("reward", _FLOAT), ("reward_tracking", _FLOAT), ("reward_effort", _FLOAT),
    ("terminated", _BOOL), ("truncated", _BOOL),
])
#: One arm's episode configuration, copied from its sub-environment at each reset.
CONFIG = np.dtype([
    ("cartesian", _BOOL), ("max_force", _FLOAT), ("torque_limit", _FLOAT), ("input_delay", _INT),
    ("perturbed", _BOOL), ("noisy", _BOOL), ("position_noise", _FLOAT), ("velocity_noise", _FLOAT),
    ("force_noise", _FLOAT), ("force_bias", _FLOAT, 2), ("sensor_delay", _INT),
    ("link_lengths", _FLOAT, 2),
    ("inverse_mass", _FLOAT, 4), ("damping", _FLOAT, 4), ("stiffness", _FLOAT, 4),
    ("trajectory", _INT), ("center", _FLOAT, 2), ("radius", _FLOAT), ("rate", _FLOAT),
    ("amplitude", _FLOAT, 2),
    ("tracking_weight", _FLOAT), ("effort_weight", _FLOAT), ("duration", _FLOAT), ("dt", _FLOAT),
    ("pushed", _BOOL), ("pivot_every", _INT),
])
_CIRCLE, _FIGURE_EIGHT, _FIXED_POINT = range(3)
_TRAJECTORIES = {Circle: _CIRCLE, FigureEight: _FIGURE_EIGHT, FixedPoint: _FIXED_POINT}
_BATCHABLE_CLASSES = (ArmWallEnv, ArmFreeEnv, ArmHumanEnv)
# Compiled lazily at the first call and cached on disk; error_model="numpy": a division by
# zero gives inf or NaN, as float arithmetic does, instead of raising.
_jit = njit(cache=True, error_model="numpy")
# the kernels compile functions of these modules: a cache older than any of them is stale
drop_stale_machine_code(__name__, (actuators, impedance, model, record, sensors, task,
                                   trajectories, world))
# the shared functions that other shared functions call, compiled where they are called
register_jitable(clip_symmetric)
register_jitable(reaches_duration)
register_jitable(pivot_gap_of)
_kinematics = _jit(kinematics_scalar)
_held_command = _jit(held_command)
_joint_torque_command = _jit(joint_torque_command)
_equivalent_force = _jit(equivalent_force)
_sensor_sample = _jit(sensor_sample)
_offset_step = _jit(offset_step)
_reference_of = _jit(reference_of)
_reward_terms = _jit(reward_terms)
_step_outcome = _jit(step_outcome)
_joint_failure = _jit(joint_failure)
_rates_within_limit = _jit(rates_within_limit)
_links_pivot_gap = _jit(links_pivot_gap)
_exerted_force = _jit(exerted_force)
_circle = _jit(circle_state)
_figure_eight = _jit(figure_eight_state)
_failed_step_values = _jit(failed_step_values)


class NotBatchable(ValueError):
    """These environments have no batched path (the reason is the message): a caller with
    a one-environment-at-a-time fallback catches this, and only this."""


def batchable(env: ArmContactEnv) -> str | None:
    """Why ``env`` cannot be stepped by :class:`BatchedGroup`, or ``None`` if it can."""
    if type(env) not in _BATCHABLE_CLASSES:
        return f"{type(env).__name__} is not one of the registered arm classes"
    if env.wall is not None and env.wall.model != "compliant":
        return f"the {env.wall.model!r} wall keeps one pymunk space per arm"
    if type(env.trajectory) not in _TRAJECTORIES:
        return f"the trajectory {env.trajectory!r} is not one of the named ones"
    if env.render_mode is not None:
        return "rendering draws each sub-environment's own world"
    return None


# ---------------------------------------------------------------------------------------
# The kernels: the single env's per-step arithmetic (ArmContactEnv._advance and its
# parts: Actuators, Sensors, ImpedanceReference, ImpedanceTask) for every active arm, in
# the same float operations and order.


@_jit
def hold(state, config, active, actions):
    """:meth:`Actuators.hold`: each arm's action, clipped to ``+-max_force`` (N) if it is a
    force, held over the environment step."""
    for i in range(state.shape[0]):
        if not active[i]:
            continue
        s, c = state[i], config[i]
        s.held[0], s.held[1], s.saturated = _held_command(actions[i, 0], actions[i, 1],
                                                          c.cartesian, c.max_force)


@_jit
def command(state, config, active, commands, torques, tip):
    """:meth:`Actuators.joint_torques` for one physics step: the ``J^T`` map, the torque
    limit and the input delay; ``torques`` ``(n, 2)`` (N m) and ``tip`` ``(n, 4)`` (the true
    ``x, xdot`` the compliant wall reads) for the world's step (zeros for idle arms)."""
    for i in range(state.shape[0]):
        s, c = state[i], config[i]
        tip[i, 0], tip[i, 1], tip[i, 2], tip[i, 3] = s.x[0], s.x[1], s.xdot[0], s.xdot[1]
        if not active[i]:
            torques[i, 0] = torques[i, 1] = 0.0
            continue
        jac = s.jac
        c1, c2, unclipped = _joint_torque_command(s.held[0], s.held[1], jac[0], jac[1], jac[2],
                                                  jac[3], c.cartesian, c.torque_limit)
        if not unclipped:
            s.saturated = True
        delay = c.input_delay
        if delay > 0:  # a delay line of `delay` commands: apply the oldest, keep the newest
            head = s.command_head
            a1, a2 = commands[i, head, 0], commands[i, head, 1]
            commands[i, head, 0], commands[i, head, 1] = c1, c2
            s.command_head = (head + 1) % delay
        else:
            a1, a2 = c1, c2
        for k in range(4):
            s.command_jac[k] = jac[k]
        s.unclipped = unclipped
        s.torque[0], s.torque[1] = a1, a2
        torques[i, 0], torques[i, 1] = a1, a2


@_jit
def sense(state, config, active, bodies, contact_force, world_contact, external, noise,
          samples, plant_l1):
    """After the world's step: the joint state (as :meth:`ArmWorld.joint_state`), the force
    the end-effector exerts, the encoders' kinematics, the sensors, the desired state, the
    impedance reference (:class:`ImpedanceReference`) and the divergence checks of
    :meth:`ArmContactEnv._advance`; a failing arm gets its code in ``state["failure"]``.
    Returns the number of arms that failed."""
    failed = 0
    for i in range(state.shape[0]):
        if not active[i]:
            continue
        s, c = state[i], config[i]
        q1 = bodies[i, 0, BODY_ANGLE]
        q2 = bodies[i, 1, BODY_ANGLE] - q1
        dq1 = bodies[i, 0, BODY_W]
        dq2 = bodies[i, 1, BODY_W] - dq1
        s.steps += 1
        e0, e1, s.in_contact = _exerted_force(contact_force[i, 0], contact_force[i, 1],
                                              external[i, 0], external[i, 1], c.pushed,
                                              world_contact[i])
        s.tau_e[0], s.tau_e[1] = e0, e1
        l1, l2 = c.link_lengths[0], c.link_lengths[1]
        x, y, vx, vy, j11, j12, j21, j22 = _kinematics(q1, q2, dq1, dq2, l1, l2)
        s.q[0], s.q[1], s.qdot[0], s.qdot[1] = q1, q2, dq1, dq2
        s.x[0], s.x[1], s.xdot[0], s.xdot[1] = x, y, vx, vy
        s.jac[0], s.jac[1], s.jac[2], s.jac[3] = j11, j12, j21, j22
        t = s.steps * c.dt
        if c.trajectory == _CIRCLE:
            xd, yd, vxd, vyd, axd, ayd = _circle(c.center[0], c.center[1], c.radius, c.rate, t)
        elif c.trajectory == _FIGURE_EIGHT:
            xd, yd, vxd, vyd, axd, ayd = _figure_eight(c.center[0], c.center[1],
                                                      c.amplitude[0], c.amplitude[1],
                                                      c.rate, t)
        else:
            xd, yd, vxd, vyd, axd, ayd = c.center[0], c.center[1], 0.0, 0.0, 0.0, 0.0
        s.x_d[0], s.x_d[1], s.xdot_d[0], s.xdot_d[1] = xd, yd, vxd, vyd
        s.xddot_d[0], s.xddot_d[1] = axd, ayd
        if c.perturbed:
            _measure(s, c, i, noise, samples)
        else:
            s.obs_q[0], s.obs_q[1], s.obs_qdot[0], s.obs_qdot[1] = q1, q2, dq1, dq2
            s.obs_x[0], s.obs_x[1], s.obs_xdot[0], s.obs_xdot[1] = x, y, vx, vy
            s.tau_e_measured[0], s.tau_e_measured[1] = e0, e1
        _follow(s, c)
        pivots = s.steps % c.pivot_every == 0
        if not _rates_within_limit(dq1, dq2) or pivots:
            s.failure = _diverged(s, bodies, i, q1, q2, dq1, dq2, pivots, plant_l1[i])
            if s.failure != 0:
                failed += 1
    return failed


@_jit
def _measure(s, c, i, noise, samples):
    """:meth:`Sensors.read`: noise, bias, then the delay line (its first sample is reported
    until the delay has elapsed); ``samples[i]`` is a ring of ``sensor_delay + 1``."""
    n = noise[i]
    size = c.sensor_delay + 1
    count = s.samples
    slot = samples[i, count % size]
    (slot[0], slot[1], slot[2], slot[3], slot[4], slot[5]) = _sensor_sample(
        s.q[0], s.q[1], s.qdot[0], s.qdot[1], s.tau_e[0], s.tau_e[1], c.position_noise,
        c.velocity_noise, c.force_noise, c.force_bias[0], c.force_bias[1], n)
    count += 1
    s.samples = count
    oldest = count - 1 - c.sensor_delay
    observed = samples[i, (oldest if oldest > 0 else 0) % size]
    q1, q2, dq1, dq2 = observed[0], observed[1], observed[2], observed[3]
    ox, oy, vx, vy, _, _, _, _ = _kinematics(q1, q2, dq1, dq2, c.link_lengths[0],
                                             c.link_lengths[1])
    s.obs_q[0], s.obs_q[1], s.obs_qdot[0], s.obs_qdot[1] = q1, q2, dq1, dq2
    s.obs_x[0], s.obs_x[1], s.obs_xdot[0], s.obs_xdot[1] = ox, oy, vx, vy
    s.tau_e_measured[0], s.tau_e_measured[1] = observed[4], observed[5]


@_jit
def _follow(s, c):
    """:meth:`ImpedanceReference.step` under the measured force, then its reference."""
    e0, e1, de0, de1, dde0, dde1 = _offset_step(
        s.e[0], s.e[1], s.de[0], s.de[1], s.tau_e_measured[0], s.tau_e_measured[1],
        c.inverse_mass, c.damping, c.stiffness, c.dt)
    s.e[0], s.e[1], s.de[0], s.de[1], s.dde[0], s.dde[1] = e0, e1, de0, de1, dde0, dde1
    x_r, xdot_r, xddot_r = _reference_of(s.x_d, s.xdot_d, s.xddot_d, (e0, e1), (de0, de1),
                                         (dde0, dde1))
    s.x_r[0], s.x_r[1] = x_r
    s.xdot_r[0], s.xdot_r[1] = xdot_r
    s.xddot_r[0], s.xddot_r[1] = xddot_r


@_jit
def _diverged(s, bodies, i, q1, q2, dq1, dq2, pivots, l1):
    """:meth:`ArmWorld.diverged` as a failure code (0: none); the pivot gap (m) in ``gap``."""
    code = _joint_failure(q1, q2, dq1, dq2)
    if code != 0:
        return code
    if pivots:
        gap = _links_pivot_gap(bodies[i, 0, BODY_X], bodies[i, 0, BODY_Y],
                               bodies[i, 0, BODY_ANGLE], l1, bodies[i, 1, BODY_X],
                               bodies[i, 1, BODY_Y])
        s.gap = gap
        if not gap < MAX_PIVOT_GAP:
            return PIVOT_OPENED
    return 0


@_jit
def score(state, config, active, values, previous, scalars, rewards):
    """The end of an environment step (:meth:`ArmContactEnv._score`): the Cartesian force
    the applied torques are worth, each arm's values row (the last finite observation and
    finite info after a failure), the reward and its terms, termination and truncation;
    into ``scalars`` each row's :data:`affenv.parts.record.STEP_SCALARS` and into ``rewards``
    its reward (zeros for the idle rows)."""
    for i in range(state.shape[0]):
        if not active[i]:
            rewards[i] = 0.0
            for k in range(scalars.shape[1]):
                scalars[i, k] = 0.0
            continue
        s, c = state[i], config[i]
        _cartesian_force(s, c)
        row = values[i]
        _pack(s, row)
        failed = s.failure != 0
        values_finite = False
        if not failed:
            total = 0.0
            for k in range(row.shape[0]):
                total += row[k]
            values_finite = math.isfinite(total)
        if not values_finite:  # diverged or not finite: the last finite observation
            _failed_step_values(row, previous[i])
        tracking, effort = _reward_terms(s.x[0], s.x[1], s.x_r[0], s.x_r[1], s.tau[0],
                                         s.tau[1], c.tracking_weight, c.effort_weight)
        (new_failure, s.reward, s.reward_tracking, s.reward_effort, s.terminated,
         s.truncated) = _step_outcome(failed, values_finite, tracking, effort,
                                      c.tracking_weight, s.steps * c.dt, c.duration, c.dt)
        if new_failure != 0:
            s.failure = new_failure
        rewards[i] = s.reward
        scalars[i, SCALAR_T] = s.steps * c.dt
        scalars[i, SCALAR_IN_CONTACT] = s.in_contact
        scalars[i, SCALAR_SATURATED] = s.saturated
        scalars[i, SCALAR_REWARD_TRACKING] = s.reward_tracking
        scalars[i, SCALAR_REWARD_EFFORT] = s.reward_effort


@_jit
def _cartesian_force(s, c):
    """:meth:`Actuators.cartesian_force`: the held force when nothing was clipped or
    delayed, else the applied torques through the Jacobian they were computed with."""
    if c.cartesian and s.unclipped and c.input_delay == 0:
        s.tau[0], s.tau[1] = s.held[0], s.held[1]
        return
    jac = s.command_jac
    s.tau[0], s.tau[1] = _equivalent_force(s.torque[0], s.torque[1], jac[0], jac[1], jac[2],
                                           jac[3])


@_jit
def _pack(s, row):
    """The values row of :data:`affenv.parts.record.VALUE_KEYS`, each key a field of
    :data:`STATE` (the layout's one definition; the single env's
    :meth:`~affenv.parts.record.StepState.values` writes it out by hand, for speed)."""
    k = 0
    for key in literal_unroll(VALUE_KEYS):
        pair = s[key]
        row[k], row[k + 1] = pair[0], pair[1]
        k += 2


# ---------------------------------------------------------------------------------------
# The group: the sub-environments' episodes in one record and one world.


class BatchedGroup(SubEnvGroup):
    """``envs`` (all :func:`batchable`, of one class and configuration) stepped as one:
    :class:`~affenv.envs.groups.SubEnvGroup`'s reset and autoreset, every arm in one world."""

    def __init__(self, envs: list[ArmContactEnv]) -> None:
        for env in envs:
            reason = batchable(env)
            if reason is not None:
                raise NotBatchable(f"the batched vector env cannot step this environment: "
                                   f"{reason}; pass batched=False")
        super().__init__(envs)
        n = self.n
        first = envs[0]
        self.frame_skip, self.dt = first.frame_skip, first.dt_physics
        self.state = np.zeros(n, dtype=STATE)
        self.config = np.zeros(n, dtype=CONFIG)
        self.commands = np.zeros((n, 1, 2))  # input delay lines (grown as scenarios need)
        self.samples = np.zeros((n, 1, 6))  # sensor delay lines
        #: each arm's sensor noise per physics step (its env's rows: ArmContactEnv.sensor_noise)
        self.noise_rows = np.zeros((n, 1, 6))
        self._external_forces: list[Any] = [None] * n  # the human's t -> force, per arm
        episodes = [env.episode() for env in envs]
        self.world = BatchArmWorld([e.plant for e in episodes], [e.wall for e in episodes],
                                   self.dt)
        self.world.set_arms([self._load(i, env) for i, env in enumerate(envs)])
        #: arms whose episode the record holds but the world not yet: placed at their next
        #: step (the world steps every arm, so a reset arm that idles must wait)
        self._pending: dict[int, tuple[Any, ...]] = {}
        self._torques = np.zeros((n, 2))
        self._tip = np.zeros((n, 4))
        self._external = np.zeros((n, 2))
        self._noise = np.zeros((n, 6))

    # ------------------------------------------------------------------ episodes
    def _configure(self, i: int, env: ArmContactEnv) -> ArmEpisode:
        """Arm ``i``'s configuration row from its sub-environment's current episode."""
        episode = env.episode()
        row = self.config[i]
        row["cartesian"], row["max_force"] = episode.cartesian, episode.max_force
        row["torque_limit"], row["input_delay"] = episode.torque_limit, episode.input_delay_steps
        row["perturbed"], row["noisy"] = episode.sensors_perturbed, episode.sensors_noisy
        row["position_noise"] = episode.position_noise
        row["velocity_noise"] = episode.velocity_noise
        row["force_noise"], row["force_bias"] = episode.force_noise, episode.force_bias
        row["sensor_delay"] = episode.sensor_delay_steps
        row["link_lengths"] = episode.link_lengths
        row["inverse_mass"], row["damping"] = episode.inverse_mass, episode.damping
        row["stiffness"] = episode.stiffness
        trajectory = episode.trajectory
        row["trajectory"] = _TRAJECTORIES[type(trajectory)]
        if isinstance(trajectory, FixedPoint):
            row["center"] = trajectory.point
        else:
            row["center"], row["rate"] = trajectory.center, trajectory.angular_rate
            if isinstance(trajectory, Circle):
                row["radius"] = trajectory.radius
            else:
                row["amplitude"] = trajectory.amplitude
        row["tracking_weight"] = episode.tracking_weight
        row["effort_weight"] = episode.effort_weight
        row["duration"], row["dt"] = episode.duration, episode.dt
        row["pushed"] = episode.external_force is not None
        row["pivot_every"] = PIVOT_CHECK_EVERY
        self._external_forces[i] = episode.external_force
        self.commands = _grown(self.commands, episode.input_delay_steps)
        self.samples = _grown(self.samples, episode.sensor_delay_steps + 1)
        return episode

    def _load(self, i: int, env: ArmContactEnv) -> tuple[Any, ...]:
        """Copy sub-environment ``i``'s episode (just reset) into the record; returns the
        placement of its arm for :meth:`BatchArmWorld.set_arms`."""
        episode = self._configure(i, env)
        arm = env.arm_state()
        if arm.failure is not None:
            raise ValueError(f"sub-environment {i} starts failed ({arm.failure})")
        if arm.commands and any(c != (0.0, 0.0) for c in arm.commands):
            raise ValueError(f"sub-environment {i} starts with torques in its delay line")
        (x_d, xdot_d, xddot_d), (e, de, dde) = arm.desired, arm.offset
        x_r, xdot_r, xddot_r = arm.reference
        state = self.state
        for name, value in (
                ("q", arm.q), ("qdot", arm.dq), ("x", arm.x), ("xdot", arm.xdot),
                ("jac", arm.jacobian), ("obs_q", arm.obs_q), ("obs_qdot", arm.obs_dq),
                ("obs_x", arm.obs_x), ("obs_xdot", arm.obs_xdot), ("tau_e", arm.tau_e),
                ("tau_e_measured", arm.tau_e_measured), ("x_d", x_d), ("xdot_d", xdot_d),
                ("xddot_d", xddot_d), ("e", e), ("de", de), ("dde", dde), ("x_r", x_r),
                ("xdot_r", xdot_r), ("xddot_r", xddot_r), ("held", (0.0, 0.0)),
                ("tau", arm.tau), ("torque", arm.torque),
                ("command_jac", arm.command_jacobian), ("unclipped", arm.unclipped),
                ("saturated", arm.saturated), ("in_contact", arm.in_contact),
                ("steps", arm.steps), ("failure", 0), ("gap", 0.0), ("command_head", 0),
                ("samples", len(arm.samples)), ("reward", 0.0),
                ("reward_tracking", arm.reward_terms[0]),
                ("reward_effort", arm.reward_terms[1]), ("terminated", False),
                ("truncated", False)):
            state[name][i] = value
        self.commands[i] = 0.0
        for k, sample in enumerate(arm.samples):
            self.samples[i, k] = sample
        self._copy_noise(i)
        q, dq = arm.start_joint_state
        return (i, episode.plant, episode.wall, q, dq)

    def _copy_noise(self, i: int, steps: int | None = None) -> None:
        """Arm ``i``'s sensor noise for its physics steps ``0 .. steps`` (default: a full
        episode), from its sub-environment (:meth:`ArmContactEnv.sensor_noise`)."""
        rows = self.envs[i].sensor_noise(steps)
        if rows is not None:
            self.noise_rows = _grown(self.noise_rows, len(rows))
            self.noise_rows[i, :len(rows)] = rows

    def restart(self, i: int) -> np.ndarray:
        """Take over sub-environment ``i``'s episode after it was reset (by this group or by
        a caller, as the vectorised residual env does): its record now, its arm in the world
        before the row next steps (it may idle meanwhile: the world steps every arm).
        Returns its values row (:data:`affenv.parts.record.VALUE_KEYS`)."""
        self._pending[i] = self._load(i, self.envs[i])
        return super().restart(i)

    # ------------------------------------------------------------------ stepping
    def advance(self, actions: np.ndarray, active: np.ndarray) -> StepBatch:
        """One environment step of the ``active`` rows (the others idle and keep their
        values): :meth:`ArmContactEnv.advance` for each, all arms in one world."""
        n, state, config, world = self.n, self.state, self.config, self.world
        ready = [i for i in self._pending if active[i]]
        if ready:
            world.set_arms([self._pending.pop(i) for i in ready])
        values = self.values.copy()
        hold(state, config, active, np.asarray(actions, dtype=np.float64))
        running = active.copy()
        # fixed over the step: which arms draw sensor noise, which the human pushes
        noisy = bool(config["noisy"].any())
        pushed = np.flatnonzero(config["pushed"]).tolist()
        for _ in range(self.frame_skip):
            self._physics_step(running, noisy, pushed)
        scalars, rewards = np.empty((n, len(STEP_SCALARS))), np.empty(n)
        score(state, config, active, values, self.values, scalars, rewards)
        terminated = state["terminated"] & active
        truncated = state["truncated"] & active
        failures: list[str | None] = [None] * n
        for i in np.flatnonzero(terminated).tolist():
            failures[i] = failure_reason(int(state["failure"][i]), float(state["gap"][i]))
        self.values = values
        return StepBatch(values, rewards, terminated, truncated, scalars, failures,
                         active.copy(), [])

    def _physics_step(self, running: np.ndarray, noisy: bool, pushed: list[int]) -> None:
        """Act, simulate, observe, for the ``running`` arms (the others idle with zero
        torque); an arm that fails stops running and is parked."""
        state, config, world = self.state, self.config, self.world
        noise, external = self._noise, self._external
        if noisy:
            rows = np.flatnonzero(running & config["noisy"])
            if rows.size:
                steps = state["steps"][rows] + 1  # the step about to be taken
                if steps.max() >= self.noise_rows.shape[1]:  # past a full episode
                    for i in rows[steps >= self.noise_rows.shape[1]].tolist():
                        self._copy_noise(i, int(state["steps"][i]) + 1)
                noise[rows] = self.noise_rows[rows, steps]
        for i in pushed:
            if running[i]:
                external[i] = self._external_forces[i](int(state["steps"][i]) * self.dt)
        command(state, config, running, self.commands, self._torques, self._tip)
        world.step(self._torques, self._tip, external)
        if sense(state, config, running, world.bodies, world.contact_force, world.in_contact,
                 external, noise, self.samples, world.link1_lengths):
            failed = np.flatnonzero(running & (state["failure"] != 0))
            # A diverged arm could go non-finite, and a NaN impulse on the static body that
            # holds every arm's base pivot would reach the other arms: park it at rest.
            running[failed] = False
            world.set_arms([(i, world.params[i], world.walls[i],
                             self.envs[i].arm_state().start_joint_state[0], (0.0, 0.0))
                            for i in failed.tolist()])

    def set_attr(self, name: str, values: list[Any]) -> None:
        super().set_attr(name, values)
        for i, env in enumerate(self.envs):  # a weight or the duration may have changed
            self._configure(i, env)
            self._copy_noise(i)


def _grown(rings: np.ndarray, size: int) -> np.ndarray:
    """``rings`` ``(n, k, m)`` with room for ``size`` entries per arm (zeros added)."""
    if size <= rings.shape[1]:
        return rings
    grown = np.zeros((rings.shape[0], size, rings.shape[2]))
    grown[:, :rings.shape[1]] = rings
    return grown
