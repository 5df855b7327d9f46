"""The shared environment class: a pymunk arm (robot), a contact partner and the task.

:class:`ArmContactEnv` composes its parts, after panda-gym's ``RobotTaskEnv``:

- the simulator :class:`affenv.sim.world.ArmWorld` (pymunk: the arm, the wall's contact);
- the actuators :class:`affenv.parts.actuators.Actuators` (clipping, the ``J^T`` map, torque
  limits, input delay) and the sensors :class:`affenv.parts.sensors.Sensors` (noise, bias,
  delay), each a chain of the scenario's perturbations;
- the task :class:`affenv.parts.task.ImpedanceTask` (trajectory, impedance reference, reward and
  its terms, truncation).

The state after each physics step is one record, :class:`affenv.parts.record.StepState`, made
by ``reset`` and written by the step's act, simulate, observe and score. One step is
:meth:`ArmContactEnv.advance`, which returns the public
:class:`affenv.parts.record.StepRecord`; ``step``, the native vector env and the renderer
read the environment through it and :meth:`ArmContactEnv.state_values`. The registered
environments are thin subclasses, one per file: :mod:`affenv.envs.arm_wall`,
:mod:`affenv.envs.arm_free` and :mod:`affenv.envs.arm_human`, whose docstrings hold the
tables of observation, action, reward, start state and episode end.
"""

from __future__ import annotations

import copy
import math
import pickle
import warnings
from array import array
from collections import deque
from collections.abc import Sequence
from dataclasses import asdict, replace
from typing import Any

import gymnasium as gym
import numpy as np
from gymnasium import spaces

from affenv.parts.actuators import ACTION_MODES, Actuators
from affenv.parts.human import HumanProfile
from affenv.parts.impedance import TargetImpedance
from affenv.parts.observation import OBSERVATION_SIZE
from affenv.parts.record import (
    N_VALUES,
    ArmEpisode,
    ArmState,
    StepRecord,
    StepState,
    failed_step_values,
    pack_values,
    step_info,
)
from affenv.parts.scenarios import (
    NOMINAL,
    Scenario,
    ScenarioDistribution,
    ScenarioMixture,
    make_distribution,
)
from affenv.parts.sensors import Sensors
from affenv.parts.task import ImpedanceTask, reward_terms, step_outcome
from affenv.parts.trajectories import Trajectory
from affenv.sim.model import ArmParameters, inverse_kinematics, kinematics_scalar
from affenv.sim.world import (
    ArmWorld,
    WallParameters,
    exerted_force,
    failure_reason,
    rates_within_limit,
)
from affenv.util.validation import check_choice, check_number

__all__ = ["ACTION_MODES", "MAX_DT", "ArmContactEnv"]

#: The pivots open only when the integration blows up; checking them costs a few pymunk
#: calls, so every this many physics steps (joint speeds are checked every step).
PIVOT_CHECK_EVERY = 10
_TRACE_LENGTH = 1000
_NO_PUSH = (0.0, 0.0)  # the external force of a step that nobody pushes (N)
#: The layout of a pickled environment (its private attributes); a snapshot of another
#: layout is refused at load. 1: before the per-step record ``StepState`` (affenv before
#: commit 8177970, untagged, without ``_state``); 2: with it (tagged from this layout on);
#: 3: the sensor noise of the episode drawn at reset (``_noise``; before: one draw per step).
SNAPSHOT_LAYOUT = 3
#: Largest physics step (s) accepted. Measured (docs/environments.md, "The time step"): at
#: 4 ms zero action, PD and AFFTCFIC all hold a full 10 s episode on the default wall with
#: the pivots closed within 0.6 mm; AFFTCFIC opens a pivot at 4.5 ms, zero action at 10 ms.
MAX_DT = 4e-3


def _arm_parameters(arm_params: ArmParameters | dict[str, Any] | None,
                    payload_mass: float | None) -> ArmParameters:
    """The arm's true parameters from the constructor's ``arm_params`` and ``payload_mass``."""
    if arm_params is None:
        arm_params = ArmParameters()
    elif isinstance(arm_params, dict):
        arm_params = ArmParameters(**arm_params)
    elif not isinstance(arm_params, ArmParameters):
        raise ValueError(f"arm_params must be ArmParameters, a dict or None, "
                         f"got {type(arm_params).__name__}")
    if payload_mass is not None:
        arm_params = replace(arm_params, payload_mass=payload_mass)
    return arm_params


def _wall_parameters(wall: str | None, wall_x: float, stiffness: float, damping: float,
                     friction: float, reach: float) -> WallParameters | None:
    """The wall of the constructor's arguments (``None``: free space); its surface ``wall_x``
    (m) must lie inside the arm's ``reach`` (m)."""
    if wall is None:
        return None
    params = WallParameters(position=float(wall_x), model=wall, stiffness=float(stiffness),
                            damping=float(damping), friction=float(friction))
    if not (-reach < params.position < reach):
        raise ValueError(f"wall_x must lie within the arm's reach, in ({-reach}, {reach}) m, "
                         f"got {wall_x}")
    return params


class ArmContactEnv(gym.Env):
    """Target-impedance tracking with a two-link arm (see the subclasses' docstrings).

    Args:
        arm_params: the arm's true physical parameters, as :class:`ArmParameters` or a dict
            of its fields (default: the paper's arm).
        payload_mass: kg at the end-effector; overrides ``arm_params.payload_mass``.
        wall: ``"compliant"`` (default; penalty spring-damper), ``"rigid"`` (pymunk
            contact) or ``None`` (free space). See ``docs/environments.md`` for why the
            paper's scenario uses the compliant model by default.
        wall_x: x position of the wall surface in m; must lie inside the arm's reach.
        wall_stiffness: N/m, compliant wall only.
        wall_damping: N s/m, compliant wall only.
        wall_friction: Coulomb friction coefficient along the wall.
        dt: physics time step in s (default 1e-3, the paper's 1 kHz), at most
            :data:`MAX_DT` = 4e-3 (the largest step measured to hold the joints together).
        frame_skip: physics steps per environment step (the action is held).
        duration: episode length in s before truncation (default 10, the paper's).
        trajectory: ``"circle"`` (the paper's), ``"figure_eight"``, ``"fixed_point"`` or a
            callable ``t -> (x_d, xdot_d, xddot_d)`` (see :mod:`affenv.parts.trajectories`).
        target_mass, target_damping, target_stiffness: the target impedance ``M_d``
            (kg), ``B_d`` (N s/m), ``K_d`` (N/m): scalars, diagonal pairs or 2x2 matrices.
        action_mode: ``"cartesian_force"`` (N at the end-effector, mapped with ``J^T``) or
            ``"joint_torque"`` (N m at the joints).
        max_force: bound of the Cartesian force action per axis, N.
        torque_limit: actuator limit per joint, N m; torques beyond it are clipped and
            ``info["saturated"]`` is set.
        tracking_weight: reward weight on ``|x - x_r|^2`` (per m^2).
        effort_weight: reward weight on ``|tau|^2`` (per N^2).
        start_position: the end-effector start (m), reached by inverse kinematics.
        elbow_sign: the inverse-kinematics branch, sign of ``q2`` (-1: the paper's).
        start_noise: half-width (m) of a uniform, seeded perturbation of the start position.
        ee_radius: radius of the end-effector's contact circle in m (rigid wall).
        scenario: ``None`` (nominal), a preset name (``"nominal"``, ``"easy"``,
            ``"medium"``, ``"hard"``), ``"train"`` (the residual agents' training mixture
            of the three graded presets, :data:`affenv.parts.scenarios.TRAINING`), a list
            of preset names (a mixture picking one uniformly at every reset; repeat a name
            to weight it) or a :class:`affenv.parts.scenarios.ScenarioDistribution`:
            perturbations of plant, sensors, actuators and contact drawn at every reset
            from the seed (``reset(options={"scenario": {...}})`` pins one exactly).
        render_mode: ``None``, ``"rgb_array"`` or ``"human"``. ``metadata["render_fps"]``
            is ``round(1 / env.dt)`` per instance (Gymnasium's convention): one frame per
            env step plays in real time. ``human`` mode keeps to real time (it skips drawing
            frames beyond 60 per second); for a real-time video of a 1 kHz environment wrap
            it in :class:`affenv.envs.wrappers.RenderEvery`.

    Snapshots: ``pickle`` and ``copy.deepcopy`` are exact. pymunk does not pickle its
    solver's warm-start state, so a copy rebuilds the episode from its start (the random
    state and options of the last ``reset``) and replays the actions taken since; this costs
    16 bytes per step of memory (the action log) and the replay's time at unpickling. A
    snapshot carries its layout (:data:`SNAPSHOT_LAYOUT`): one pickled by an affenv of
    another layout is refused at load (``pickle.UnpicklingError`` naming both).
    """

    # render_fps is set per instance to round(1 / dt); 1000 is that of the defaults.
    metadata = {"render_modes": ["human", "rgb_array"], "render_fps": 1000}

    def __init__(
        self,
        *,
        arm_params: ArmParameters | dict[str, Any] | None = None,
        payload_mass: float | None = None,
        wall: str | None = "compliant",
        wall_x: float = 0.8,
        wall_stiffness: float = 5000.0,
        wall_damping: float = 50.0,
        wall_friction: float = 0.0,
        dt: float = 1e-3,
        frame_skip: int = 1,
        duration: float = 10.0,
        trajectory: str | Trajectory = "circle",
        target_mass: Any = (1.0, 1.0),
        target_damping: Any = (15.0, 15.0),
        target_stiffness: Any = (60.0, 60.0),
        action_mode: str = "cartesian_force",
        max_force: float = 1000.0,
        torque_limit: float = 1000.0,
        tracking_weight: float = 1000.0,
        effort_weight: float = 1e-5,
        start_position: tuple[float, float] = (0.4, 1.0),
        elbow_sign: int = -1,
        start_noise: float = 0.0,
        ee_radius: float = 0.02,
        scenario: str | Sequence[str] | ScenarioDistribution | ScenarioMixture | None = None,
        render_mode: str | None = None,
    ) -> None:
        super().__init__()
        self.arm_params: ArmParameters = _arm_parameters(arm_params, payload_mass)
        self._set_rates(dt, frame_skip)
        self.start_noise = check_number("start_noise", start_noise, nonnegative=True)
        self.ee_radius = check_number("ee_radius", ee_radius, positive=True)
        self._actuators = Actuators(
            check_choice("action_mode", action_mode, ACTION_MODES),
            check_number("max_force", max_force, positive=True),
            check_number("torque_limit", torque_limit, positive=True))
        self._task = ImpedanceTask(
            trajectory, target_mass, target_damping, target_stiffness,
            check_number("tracking_weight", tracking_weight, nonnegative=True),
            check_number("effort_weight", effort_weight, nonnegative=True),
            check_number("duration", duration, positive=True))
        # The controller's (nominal) link lengths: what the kinematics of the encoders use.
        self._link_lengths = self.arm_params.link_lengths
        self._sensors = Sensors(self._link_lengths)
        if elbow_sign not in (-1, 1):
            raise ValueError(f"elbow_sign must be -1 or +1, got {elbow_sign!r}")
        self.elbow_sign = elbow_sign
        if render_mode is not None and render_mode not in self.metadata["render_modes"]:
            raise ValueError(f"render_mode must be one of {self.metadata['render_modes']} or "
                             f"None, got {render_mode!r}")
        self.render_mode = render_mode
        self.wall = _wall_parameters(wall, wall_x, wall_stiffness, wall_damping,
                                     wall_friction, self.arm_params.reach)
        self.start_position = (float(start_position[0]), float(start_position[1]))
        self._start_q = self._start_joint_angles(self.start_position)
        self._human: HumanProfile | None = None
        # Whether a subclass overrides _external_force (skips a call per step otherwise).
        self._pushed = type(self)._external_force is not ArmContactEnv._external_force
        bound = self.max_force if action_mode == "cartesian_force" else self.torque_limit
        self.action_space = spaces.Box(-bound, bound, shape=(2,), dtype=np.float32)
        self.observation_space = spaces.Box(-np.inf, np.inf, shape=(OBSERVATION_SIZE,),
                                            dtype=np.float32)
        self.scenario_distribution = make_distribution(scenario)
        self._world = ArmWorld(self.arm_params, self.wall, self.dt_physics, self.ee_radius)
        self._apply_scenario(NOMINAL)
        self._renderer = None
        # x_d and x_r traces for rendering, sampled every 10 ms of simulated time.
        self._trace_every = max(1, round(0.01 / self.dt))
        self.traces: tuple[deque, deque] = (deque(maxlen=_TRACE_LENGTH),
                                             deque(maxlen=_TRACE_LENGTH))
        # For exact snapshots: how the episode began (None: as constructed; else the random
        # state and options of the last reset) and the actions since, two floats per step.
        self._episode_start: tuple[dict[str, Any], dict[str, Any]] | None = None
        self._action_log = array("d")
        self._reset_state(self._start_q, (0.0, 0.0))

    def _set_rates(self, dt: float, frame_skip: int) -> None:
        self.dt_physics = check_number("dt", dt, positive=True)
        if self.dt_physics > MAX_DT:
            raise ValueError(f"dt must be in (0, {MAX_DT}] s: larger physics steps open the "
                             f"arm's joints within a 10 s episode (docs/environments.md); got "
                             f"{dt}. For a slower control rate, use frame_skip")
        if not (isinstance(frame_skip, (int, np.integer)) and frame_skip >= 1):
            raise ValueError(f"frame_skip must be an integer >= 1, got {frame_skip!r}")
        self.frame_skip = int(frame_skip)
        # Gymnasium's convention (as MuJoCo's Reacher-v5): one frame per env step in real time.
        self.metadata = {**type(self).metadata, "render_fps": int(round(1.0 / self.dt))}

    # ------------------------------------------------------------------ properties
    @property
    def dt(self) -> float:
        """Duration of one environment step in s (``dt * frame_skip``)."""
        return self.dt_physics * self.frame_skip

    @property
    def plant_params(self) -> ArmParameters:
        """The true arm parameters of the current episode (``arm_params`` perturbed by the
        scenario); controllers other than an oracle must not read them."""
        return self._world.params

    @property
    def scenario(self) -> Scenario:
        """The scenario of the current episode."""
        return self._scenario

    @property
    def time(self) -> float:
        """Simulated time since reset, in s."""
        return self._state.steps * self.dt_physics

    # ------------------------------------------------------------------ the parts' settings
    @property
    def action_mode(self) -> str:
        """``"cartesian_force"`` (N at the end-effector) or ``"joint_torque"`` (N m)."""
        return self._actuators.action_mode

    @property
    def max_force(self) -> float:
        """Bound of the Cartesian force action per axis, N."""
        return self._actuators.max_force

    @property
    def torque_limit(self) -> float:
        """Actuator limit per joint, N m (before a scenario's lower limit)."""
        return self._actuators.torque_limit

    @property
    def trajectory(self) -> Trajectory:
        """The desired trajectory ``t -> (x_d, xdot_d, xddot_d)`` (m, m/s, m/s^2)."""
        return self._task.trajectory

    @property
    def target_impedance(self) -> TargetImpedance:
        """The target impedance ``M_d``, ``B_d``, ``K_d`` of the task."""
        return self._task.target_impedance

    @property
    def duration(self) -> float:
        """Episode length in s before truncation."""
        return self._task.duration

    @duration.setter
    def duration(self, value: float) -> None:
        self._task.duration = check_number("duration", value, positive=True)

    @property
    def tracking_weight(self) -> float:
        """Reward weight on ``|x - x_r|^2`` (per m^2)."""
        return self._task.tracking_weight

    @tracking_weight.setter
    def tracking_weight(self, value: float) -> None:
        self._task.tracking_weight = check_number("tracking_weight", value, nonnegative=True)

    @property
    def effort_weight(self) -> float:
        """Reward weight on ``|tau|^2`` (per N^2)."""
        return self._task.effort_weight

    @effort_weight.setter
    def effort_weight(self, value: float) -> None:
        self._task.effort_weight = check_number("effort_weight", value, nonnegative=True)

    def config(self) -> dict[str, Any]:
        """The environment's configuration as plain data (for logs and reports)."""
        return {
            "arm_params": {k: v for k, v in asdict(self.arm_params).items() if k != "_derived"},
            "wall": None if self.wall is None else asdict(self.wall),
            "dt": self.dt_physics,
            "frame_skip": self.frame_skip,
            "duration": self.duration,
            "trajectory": repr(self.trajectory),
            "target_impedance": {
                "mass": self.target_impedance.mass.tolist(),
                "damping": self.target_impedance.damping.tolist(),
                "stiffness": self.target_impedance.stiffness.tolist(),
            },
            "action_mode": self.action_mode,
            "max_force": self.max_force,
            "torque_limit": self.torque_limit,
            "start_position": self.start_position,
            "elbow_sign": self.elbow_sign,
            "scenario_distribution": self.scenario_distribution.name,
            "scenario": self._scenario.as_dict(),
        }

    # ------------------------------------------------------------------ helpers
    def _start_joint_angles(self, position: tuple[float, float]) -> tuple[float, float]:
        if self.wall is not None and not position[0] < self.wall.position:
            raise ValueError(f"start_position x must lie on the free side of the wall, "
                             f"< wall_x = {self.wall.position} m, got {position[0]}")
        try:
            q = inverse_kinematics(position, self.arm_params, self.elbow_sign)
        except ValueError as err:
            raise ValueError(f"start_position {position}: {err}") from None
        return float(q[0]), float(q[1])

    def _reset_state(self, q: tuple[float, float], dq: tuple[float, float]) -> None:
        self._world.set_joint_state(q, dq)
        # The joint state the episode starts from: the batched vector env places its arm so.
        self.start_joint_state = (q, dq)
        self._task.reset()
        self._actuators.reset()
        self._sensors.reset()
        # The one record of the per-step state (affenv.parts.record.StepState), made afresh.
        state = self._state = StepState()
        self._read_state(state)
        state.reference = self._task.reference_state(state.desired)
        self._noise = (self.np_random.uniform(-1.0, 1.0, size=(1 + self._planned_steps(), 6))
                       if self._sensors.noisy else None)
        self._measure(state)
        state.last_values = state.values()

    def _read_state(self, state: StepState) -> None:
        """The plant's true joint state, end-effector state and Jacobian, and the desired
        state at the current time, into ``state``."""
        q1, q2, dq1, dq2 = self._world.joint_state()
        l1, l2 = self._link_lengths
        state.q = (q1, q2)
        state.dq = (dq1, dq2)
        x, y, vx, vy, j11, j12, j21, j22 = kinematics_scalar(q1, q2, dq1, dq2, l1, l2)
        state.x = (x, y)
        state.xdot = (vx, vy)
        state.jacobian = (j11, j12, j21, j22)
        state.desired = self._task.trajectory(state.steps * self.dt_physics)

    def _measure(self, state: StepState) -> None:
        """What the sensors report now (:class:`affenv.parts.sensors.Sensors`), into ``state``;
        the true values when the scenario leaves the sensors unperturbed."""
        if not self._sensors.perturbed:
            state.obs_q, state.obs_dq = state.q, state.dq
            state.obs_x, state.obs_xdot = state.x, state.xdot
            state.tau_e_measured = state.tau_e
            return
        noise = None
        if self._noise is not None:
            noise = self.sensor_noise(state.steps)[state.steps].tolist()
        (state.obs_q, state.obs_dq, state.obs_x, state.obs_xdot,
         state.tau_e_measured) = self._sensors.read(state.q, state.dq, state.x, state.xdot,
                                                    state.tau_e, noise)

    def _planned_steps(self) -> int:
        """The physics steps of a full episode: the first multiple of ``frame_skip`` at which
        the task truncates."""
        dt, skip, task = self.dt_physics, self.frame_skip, self._task
        steps = skip * max(1, math.ceil((task.duration / dt - 0.5) / skip))
        while steps > skip and task.truncated((steps - skip) * dt, dt):
            steps -= skip
        while not task.truncated(steps * dt, dt):
            steps += skip
        return steps

    def sensor_noise(self, steps: int | None = None) -> np.ndarray | None:
        """The sensor noise of this episode's physics steps ``0 .. steps`` (default: a full
        episode at the current duration; ``None`` unless the scenario is noisy): one row of
        six uniform numbers in ``[-1, 1]`` per step (the scale of ``q1, q2, dq1, dq2, fx,
        fy``'s noise), row 0 for the reading at reset.

        The order of the draws from the environment's generator: at ``reset``, after the
        start noise, the scenario and the task's own draws, the rows of a full episode
        (:meth:`_planned_steps`); rows beyond it (the duration raised, or steps after the
        truncation) are drawn when first asked for. The batched vector env reads each arm's
        rows here, so that its arms see the numbers a single env sees.
        """
        block = self._noise
        if block is None:
            return None
        if steps is None:
            steps = self._planned_steps()
        if steps >= len(block):
            more = self.np_random.uniform(-1.0, 1.0, size=(steps + 1 - len(block), 6))
            block = self._noise = np.concatenate([block, more])
        return block[:steps + 1]

    def _apply_scenario(self, scenario: Scenario) -> None:
        """Make ``scenario`` the plant, sensors, actuators and contact of the next episode."""
        self._scenario = scenario
        wall = self.wall
        if wall is not None:
            wall = replace(
                wall,
                position=wall.position if scenario.wall_x is None else scenario.wall_x,
                stiffness=wall.stiffness if scenario.wall_stiffness is None
                else scenario.wall_stiffness,
                damping=wall.damping if scenario.wall_damping is None else scenario.wall_damping,
                friction=wall.friction if scenario.wall_friction is None
                else scenario.wall_friction)
            if not self.start_position[0] < wall.position:
                raise ValueError(f"scenario wall_x {wall.position} m must lie beyond the start "
                                 f"x = {self.start_position[0]} m")
        plant = scenario.plant(self.arm_params)
        if plant != self._world.params or wall != self._world.wall:
            self._world = ArmWorld(plant, wall, self.dt_physics, self.ee_radius)
        self._actuators.configure(scenario, self.dt_physics)
        self._sensors.configure(scenario, self.dt_physics)

    def state_values(self) -> tuple[float, ...]:
        """The current values as plain floats, in the order of
        :data:`affenv.parts.record.VALUE_KEYS` (:meth:`affenv.parts.record.StepState.values`):
        the 22 observed entries, then the reference, the force reading, tau, torque and the true
        x, xdot, tau_e, q, qdot."""
        return self._state.values()

    def arm_state(self) -> ArmState:
        """The state the next step starts from, by name (:class:`affenv.parts.record.ArmState`):
        the step record's fields, the actuators' last command Jacobian, clipping flags and
        delay line, the sensors' delay line, the impedance reference's offset and the
        joint state the episode started from."""
        state, actuators = self._state, self._actuators
        return ArmState(
            q=state.q, dq=state.dq, x=state.x, xdot=state.xdot, jacobian=state.jacobian,
            obs_q=state.obs_q, obs_dq=state.obs_dq, obs_x=state.obs_x,
            obs_xdot=state.obs_xdot, tau_e=state.tau_e, tau_e_measured=state.tau_e_measured,
            desired=state.desired, offset=self._task.reference.offset,
            reference=state.reference, tau=state.tau, torque=state.torque,
            command_jacobian=actuators.command_jacobian, unclipped=actuators.unclipped,
            saturated=actuators.saturated, in_contact=state.in_contact, steps=state.steps,
            reward_terms=state.reward_terms, failure=state.failure,
            commands=actuators.pending, samples=self._sensors.pending,
            start_joint_state=self.start_joint_state)

    def episode(self) -> ArmEpisode:
        """The current episode's configuration (:class:`affenv.parts.record.ArmEpisode`)."""
        actuators, sensors, task = self._actuators, self._sensors, self._task
        inverse_mass, damping, stiffness = task.reference.coefficients
        return ArmEpisode(
            self._world.params, self._world.wall, actuators.cartesian, actuators.max_force,
            actuators.limit, actuators.delay_steps, sensors.perturbed, sensors.noisy,
            sensors.position_noise, sensors.velocity_noise, sensors.force_noise,
            sensors.force_bias, sensors.delay_steps, self._link_lengths, inverse_mass,
            damping, stiffness, task.trajectory, task.tracking_weight, task.effort_weight,
            task.duration, self.dt_physics, self._external_force if self._pushed else None)

    def _last_observation(self) -> np.ndarray:
        """The observation (float32) of the last finite values."""
        return np.array(self._state.last_values[:OBSERVATION_SIZE], dtype=np.float32)

    def _info(self, values: np.ndarray | None = None) -> dict[str, Any]:
        """Named float64 quantities: row views of one array (one allocation per step)."""
        if values is None:
            values = np.empty(N_VALUES)
            pack_values(values, 0, *self.state_values())
        state = self._state
        return step_info(values, state.steps * self.dt_physics, state.in_contact,
                         self._actuators.saturated, state.failure)

    def _validate_action(self, action: Any) -> tuple[float, float]:
        if type(action) is np.ndarray and action.shape == (2,):  # the common case, inline
            a0, a1 = action.tolist()
            try:
                if math.isfinite(a0) and math.isfinite(a1):
                    return a0, a1
            except TypeError:  # not numbers (an array of strings): the error below
                pass
        try:
            values = np.asarray(action, dtype=float)
        except (TypeError, ValueError):
            unit = "N" if self.action_mode == "cartesian_force" else "N m"
            raise ValueError(f"action must be two numbers ({unit}), got {action!r}") from None
        if values.shape != (2,):
            raise ValueError(f"action must have shape (2,), got {values.shape}")
        a0, a1 = values.tolist()
        if not (math.isfinite(a0) and math.isfinite(a1)):
            raise ValueError(f"action must be finite (no NaN or inf), got {[a0, a1]}")
        return a0, a1

    def _external_force(self, t: float) -> tuple[float, float]:
        """Force (N) applied to the end-effector by something other than the wall."""
        return (0.0, 0.0)

    # ------------------------------------------------------------------ gymnasium API
    def reset(self, *, seed: int | None = None, options: dict[str, Any] | None = None):
        """Reset to the start state; ``options`` may set ``"q"`` and ``"qdot"`` (rad,
        rad/s), or ``"start_position"`` (m), and ``"scenario"`` (see the class docstring)."""
        super().reset(seed=seed)
        options = dict(options or {})
        if "dq" in options:  # the name before "qdot" (info and observation say qdot)
            if "qdot" in options:
                raise ValueError("reset options 'qdot' and 'dq' (its deprecated name) were both "
                                 "given; use 'qdot'")
            warnings.warn("reset option 'dq' is deprecated; use 'qdot'", DeprecationWarning,
                          stacklevel=2)
            options["qdot"] = options.pop("dq")
        # What an exact snapshot replays from (see __setstate__): the random state before
        # this reset's draws and a private copy of the options.
        start = (self.np_random.bit_generator.state, copy.deepcopy(options))
        self._start_episode(options)
        self._episode_start = start
        self._action_log = array("d")
        if self.render_mode == "human":
            self.render()
        info = self._info()
        info["scenario"] = self._scenario.as_dict()
        return self._last_observation(), info

    def _start_episode(self, options: dict[str, Any]) -> None:
        """The state changes of :meth:`reset` after seeding (consumes ``options``)."""
        if "q" in options:
            q = np.asarray(options.pop("q"), dtype=float)
            if q.shape != (2,) or not np.all(np.isfinite(q)):
                raise ValueError(f"options['q'] must be two finite angles in rad, got {q}")
            q0 = (float(q[0]), float(q[1]))
        else:
            position = options.pop("start_position", self.start_position)
            if self.start_noise > 0:
                noise = self.np_random.uniform(-self.start_noise, self.start_noise, size=2)
                position = (position[0] + noise[0], position[1] + noise[1])
            q0 = (self._start_q if position == self.start_position
                  else self._start_joint_angles(tuple(position)))
        qdot = np.asarray(options.pop("qdot", (0.0, 0.0)), dtype=float)
        if qdot.shape != (2,) or not np.all(np.isfinite(qdot)):
            raise ValueError(f"options['qdot'] must be two finite joint rates in rad/s, "
                             f"got {qdot}")
        pinned = options.pop("scenario", None)
        if pinned is None:
            scenario = (NOMINAL if self.scenario_distribution.name == "nominal" else
                        self.scenario_distribution.sample(
                            self.np_random, None if self.wall is None else self.wall.position))
        elif isinstance(pinned, Scenario):
            scenario = pinned
        elif isinstance(pinned, dict):
            scenario = Scenario.from_dict(pinned)
        else:
            raise ValueError(f"options['scenario'] must be a dict of scenario parameters or a "
                             f"Scenario, got {type(pinned).__name__}")
        self._apply_scenario(scenario)
        self._reset_options(options)
        if options:
            raise ValueError(f"unknown reset options {sorted(options)}; valid: 'q', 'qdot', "
                             f"'start_position', 'scenario'{self._extra_option_names()}")
        self._reset_state(q0, (float(qdot[0]), float(qdot[1])))
        for trace in self.traces:
            trace.clear()
        self._record_traces()

    def _reset_options(self, options: dict[str, Any]) -> None:
        """Hook for subclasses: consume their own reset options and draw randomness."""

    def _extra_option_names(self) -> str:
        return ""

    def step(self, action: Any):
        values, reward, terminated, truncated = self._advance(action)
        obs, info = self._outputs(values)
        if self.render_mode == "human":
            self.render()
        return obs, reward, terminated, truncated, info

    def advance(self, action: Any) -> StepRecord:
        """One environment step, the public step contract: hold the action for
        ``frame_skip`` physics steps, then score it (see :class:`StepRecord`)."""
        values, reward, terminated, truncated = self._advance(action)
        state = self._state
        # self.time inline: the property call costs 0.5 % of a vector env step
        return StepRecord(values, reward, terminated, truncated, *state.reward_terms,
                          state.steps * self.dt_physics, state.in_contact,
                          self._actuators.saturated, state.failure)

    def step_outputs(self, record: StepRecord) -> tuple[np.ndarray, dict[str, Any]]:
        """The observation and ``info`` that :meth:`step` returns, for the ``record`` of the
        :meth:`advance` just taken (a wrapper that needs them only at some steps, as the
        residual env, builds them only there)."""
        return self._outputs(record.values)

    def _outputs(self, values: tuple[float, ...] | None) -> tuple[np.ndarray, dict[str, Any]]:
        if values is not None:
            array = np.empty(N_VALUES)
            pack_values(array, 0, *values)
            obs = array[:OBSERVATION_SIZE].astype(np.float32)
            info = self._info(array)
        else:  # failed: the last finite observation, finite info
            array = np.array(self.state_values())
            failed_step_values(array, np.array(self._state.last_values))
            obs = array[:OBSERVATION_SIZE].astype(np.float32)
            info = self._info(array)
        info["reward_tracking"], info["reward_effort"] = self._state.reward_terms
        return obs, info

    def _advance(self, action: Any) -> tuple[tuple[float, ...] | None, float, bool, bool]:
        """:meth:`advance` as a plain ``(values, reward, terminated, truncated)``; the rest
        of the record is in the env's state. ``step`` uses it: building the named record
        costs 2 % of a step."""
        if type(action) is np.ndarray and action.shape == (2,):  # the common case, inline
            a0, a1 = action.tolist()
            try:
                valid = math.isfinite(a0) and math.isfinite(a1)
            except TypeError:  # not numbers (an array of strings): the error below
                valid = False
            if not valid:
                a0, a1 = self._validate_action(action)
        else:
            a0, a1 = self._validate_action(action)
        state = self._state
        if state.failure is not None:
            raise RuntimeError(f"step() called after the episode failed ({state.failure}); "
                               f"call reset()")
        log = self._action_log  # for exact snapshots (__setstate__ replays it)
        log.append(a0)
        log.append(a1)
        actuators = self._actuators
        held = actuators.hold(a0, a1)
        world = self._world
        dt = self.dt_physics
        external = None
        for _ in range(self.frame_skip):
            # act
            applied = actuators.joint_torques(held[0], held[1], state.jacobian)
            if self._pushed:
                external = self._external_force(state.steps * dt)
            # simulate
            world.step(applied[0], applied[1], external, (*state.x, *state.xdot))
            state.steps += 1
            # observe
            # the force the end-effector exerts (tau_e) and the contact flag
            cx, cy = world.contact_force
            ex, ey = _NO_PUSH if external is None else external
            tau_x, tau_y, state.in_contact = exerted_force(cx, cy, ex, ey, external is not None,
                                                           world.in_contact)
            state.tau_e = (tau_x, tau_y)
            self._read_state(state)
            self._measure(state)
            state.reference = self._task.follow(state.tau_e_measured, dt, state.desired)
            if ((not rates_within_limit(*state.dq) or state.steps % PIVOT_CHECK_EVERY == 0)
                    and self._diverged(state)):
                break
        state.tau = actuators.cartesian_force(held)
        state.torque = actuators.torque
        return self._score(state)

    def _diverged(self, state: StepState) -> bool:
        """Whether the plant diverged at this physics step (the reason into ``state``), the
        full check: the step runs it only where the joint rates are out of bounds (or NaN,
        :func:`~affenv.sim.world.rates_within_limit`) and every few steps for the pivots;
        the rest of the state is checked for finiteness in :meth:`_score`."""
        state.failure = self._world.diverged(
            *state.q, *state.dq, check_pivots=state.steps % PIVOT_CHECK_EVERY == 0)
        return state.failure is not None

    def _score(self, state: StepState) -> tuple[tuple[float, ...] | None, float, bool, bool]:
        """The values, reward, termination and truncation after a step."""
        values: tuple[float, ...] | None = state.values()
        failed = state.failure is not None
        task = self._task
        x, x_r, tau = state.x, state.reference[0], state.tau
        tracking, effort = reward_terms(x[0], x[1], x_r[0], x_r[1], tau[0], tau[1],
                                        task.tracking_weight, task.effort_weight)
        # A sum of floats is finite only if every term is (or it overflowed: also bad).
        values_finite = not failed and math.isfinite(sum(values))
        new_failure, reward, tracking, effort, terminated, truncated = step_outcome(
            failed, values_finite, tracking, effort, task.tracking_weight,
            state.steps * self.dt_physics, task.duration, self.dt_physics)
        if new_failure:
            state.failure = failure_reason(new_failure)
        if not values_finite:
            values = None  # diverged or not finite: the caller reports the last observation
        else:
            state.last_values = values
        state.reward_terms = (tracking, effort)
        if self.render_mode is not None and state.steps % self._trace_every == 0:
            self._record_traces()
        return values, float(reward), terminated, truncated

    # ------------------------------------------------------------------ rendering
    def _record_traces(self) -> None:
        if self.render_mode is not None:
            self.traces[0].append(self._state.desired[0])
            self.traces[1].append(self._state.reference[0])

    def render(self):
        if self.render_mode is None:
            gym.logger.warn("render() called without a render_mode; pass render_mode="
                            "'rgb_array' or 'human' to gym.make")
            return None
        if self._renderer is None:
            from affenv.parts.rendering import ArmRenderer

            self._renderer = ArmRenderer(self, human=self.render_mode == "human")
        return self._renderer.render(self)

    def close(self) -> None:
        if self._renderer is not None:
            self._renderer.close()
            self._renderer = None

    # ------------------------------------------------------------------ snapshots
    def __getstate__(self) -> dict[str, Any]:
        state = self.__dict__.copy()
        state["_renderer"] = None  # pygame surfaces do not pickle; a new one draws on demand
        state["_snapshot_layout"] = SNAPSHOT_LAYOUT
        return state

    def __setstate__(self, state: dict[str, Any]) -> None:
        """Exact restore: pymunk pickles its bodies but not its solver's warm-start state
        (the joints' and contacts' accumulated impulses), so a space unpickled mid-episode
        steps differently. The episode is therefore rebuilt from its start and the logged
        actions replayed; the result is checked bit for bit against the pickled bodies and
        random state. If they differ (the environment was changed behind its back during
        the episode), the pickled state is used as it is, with a warning. A snapshot of
        another layout than :data:`SNAPSHOT_LAYOUT` is refused."""
        state = dict(state)
        # untagged snapshots: layout 2 if they hold the step record, else layout 1
        layout = state.pop("_snapshot_layout", 2 if "_state" in state else 1)
        if layout != SNAPSHOT_LAYOUT:
            from affenv import __version__

            raise pickle.UnpicklingError(
                f"{type(self).__name__}: this snapshot has layout {layout} (see "
                f"affenv.envs.arm_env.SNAPSHOT_LAYOUT; layout 1 is affenv before the step "
                f"record StepState, commit 8177970, layout 2 before the episode's sensor "
                f"noise was drawn at reset), this affenv {__version__} reads layout "
                f"{SNAPSHOT_LAYOUT} only: make the environment anew and reset it (a snapshot "
                f"does not carry across layouts)")
        if not state.get("_action_log"):  # no step since the world was built: nothing lost
            self.__dict__.update(state)
            return
        replayed = type(self).__new__(type(self))
        replayed.__dict__.update(state)
        try:
            replayed._replay_from(state)
            exact = _same_episode_state(replayed, state)
        except Exception as err:  # pragma: no cover - a replay that cannot run
            exact, reason = False, f"{type(err).__name__}: {err}"
        else:
            reason = "the replayed state differs from the pickled one"
        if exact:
            self.__dict__.update(replayed.__dict__)
        else:
            warnings.warn(f"{type(self).__name__}: the snapshot could not be made exact by "
                          f"replay ({reason}; was the environment modified during the "
                          f"episode?); continuing from the pickled state, whose pymunk solver "
                          f"has lost its warm start", UserWarning, stacklevel=2)
            self.__dict__.update(state)

    def _replay_from(self, state: dict[str, Any]) -> None:
        """Rebuild the episode of ``state`` from its start in fresh objects, then replay its
        action log (the objects of ``state`` are left untouched)."""
        world = state["_world"]
        self._world = ArmWorld(world.params, world.wall, self.dt_physics, self.ee_radius)
        # The parts hold the episode's state: fresh copies, as for the world.
        self._task = copy.deepcopy(state["_task"])
        self._actuators = copy.deepcopy(state["_actuators"])
        self._sensors = copy.deepcopy(state["_sensors"])
        self.traces = (deque(maxlen=_TRACE_LENGTH), deque(maxlen=_TRACE_LENGTH))
        self._action_log = array("d")
        start = state["_episode_start"]
        self._np_random = copy.deepcopy(state.get("_np_random"))
        if start is None:  # stepped without a reset: from the state the constructor made
            self._apply_scenario(NOMINAL)
            self._reset_state(self._start_q, (0.0, 0.0))
        else:
            rng_state, options = start
            self._np_random.bit_generator.state = rng_state
            self._start_episode(copy.deepcopy(options))
        actions = state["_action_log"]
        action = np.empty(2)
        for k in range(0, len(actions), 2):
            action[0], action[1] = actions[k], actions[k + 1]
            self._advance(action)


def _same_floats(a: Any, b: Any) -> bool:
    """Bit-for-bit equal sequences of floats (NaN equal to NaN)."""
    a, b = tuple(a), tuple(b)
    if len(a) != len(b):
        return False
    return all(x == y or (x != x and y != y) for x, y in zip(a, b, strict=True))


def _same_episode_state(env: ArmContactEnv, state: dict[str, Any]) -> bool:
    """Whether the replayed ``env`` matches the pickled ``state``: both links' pose and
    velocity, the step count, the failure and the random generator."""
    for name in ("link1", "link2"):
        mine, theirs = getattr(env._world, name), getattr(state["_world"], name)
        if not _same_floats((*mine.position, *mine.velocity, mine.angle, mine.angular_velocity),
                            (*theirs.position, *theirs.velocity, theirs.angle,
                             theirs.angular_velocity)):
            return False
    rng, pickled_rng = env._np_random, state.get("_np_random")
    if (rng is None) != (pickled_rng is None) or (
            rng is not None and rng.bit_generator.state != pickled_rng.bit_generator.state):
        return False
    mine, theirs = env._state, state["_state"]
    return (mine.steps == theirs.steps and mine.failure == theirs.failure
            and _same_floats(mine.last_values, theirs.last_values))
