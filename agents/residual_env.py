"""``affenv/ArmWallResidual-v0`` and ``affenv/ArmHumanResidual-v0``: residual RL on top of a
baseline controller.

Inside, a base controller (AFFTCFIC by default, any of :data:`baselines.CONTROLLERS` by
kwarg) drives the arm at the physics rate (1 kHz); the agent acts at a lower rate
(``agent_dt``, default 0.02 s = 50 Hz). The action spaces are classes of
:mod:`agents.action_spaces` (what an action means, the correction it adds at each physics
step, what the effort terms charge), chosen by ``residual=`` and its kwargs
(:func:`action_space_of`); the scales and weights of the cost, the reward and the
observation are one :class:`ResidualSettings`:

- ``"force"``: the agent's action is a force added to the base command and held between
  agent steps, ``u = clip(base + residual_scale * force_bound * a, +-max_force)``. With
  ``constant_correction=`` (an :class:`ImpedanceCorrection`, only its centre gains used)
  the force is added on top of that constant-gain correction, evaluated at every physics
  step: ``u = clip(base + clip(K_p (x_r - x) + K_d (xdot_r - xdot) + f_ff,
  +-correction_bound) + residual_scale * force_bound * a, +-max_force)``; its zero action
  is then the constant-gain correction, bit for bit.
- ``"impedance"`` (in the spirit of VICES, Martin-Martin et al. 2019): the agent sets the
  gains of a feedback correction that the environment evaluates at every physics step,
  ``u = clip(base + clip(K_p (x_r - x) + K_d (xdot_r - xdot) + f_ff, +-correction_bound),
  +-max_force)``, with ``K_p``, ``K_d``, ``f_ff`` per axis mapped linearly from
  ``a in [-1, 1]^6`` around a centre (:class:`ImpedanceCorrection`): the zero action is a
  constant correction (by default ``K_p = 1000 N/m``, ``K_d = 50 N s/m``, ``f_ff = 0``).

``base_only=True`` switches the correction off whatever the action, so the base is scored
in the very same environment (with ``residual="force"`` the zero action does the same, bit
for bit; a test checks both).

The *evaluation cost* of an agent step (``info["cost"]``; what ``affenv-eval-residual``
and ``docs/residual.md`` report, per agent step) is the mean over its physics steps of
:func:`affenv.parts.cost.physics_step_cost` plus a small penalty on the correction's size
and change, and on a failure ``failure_cost * (agent steps left + 1)``. The *training
reward* is minus the same quantity with every physics step's cost clipped at ``cost_clip``
(the start offset and the impacts, which no residual changes, would otherwise dominate the
return) and the failure penalty ``cost_clip * (agent steps left + 1)``, so it is bounded
and failing never pays.

Scenarios: ``scenario=`` is the base environment's (a preset name, ``"train"`` for the
training distribution of :data:`affenv.parts.scenarios.TRAINING`, or a distribution), drawn at
every reset from the environment's seed; ``reset(options={"scenario": {...}})`` pins one
exactly, as in the base environments.
"""

from __future__ import annotations

import math
from dataclasses import asdict, dataclass, field
from typing import Any

import gymnasium as gym
import numpy as np
from gymnasium import spaces

from affenv.benchmark.protocol import V1
from affenv.envs.arm_env import ArmContactEnv
from affenv.envs.arm_human import ArmHumanEnv
from affenv.envs.arm_wall import ArmWallEnv
from affenv.envs.rollout import RECORDED_KEYS, Rollout
from affenv.parts.cost import add_row_costs
from affenv.parts.observation import FIELD_SLICES, OBSERVATION_SIZE
from affenv.parts.record import INFO_SLICES, N_VALUES, pack_values
from affenv.util.validation import check_choice, check_number, check_range
from agents.action_spaces import (
    ActionSpace,
    AgentStep,
    ForceOnConstantGains,
    ForceResidual,
    ImpedanceCorrection,
    ImpedanceGains,
    NoCorrection,
    correction_of,
)
from baselines import CONTROLLERS

TASKS: dict[str, type[ArmContactEnv]] = {"wall": ArmWallEnv, "human": ArmHumanEnv}
RESIDUAL_MODES = ("force", "impedance")
_TAU_E = FIELD_SLICES["tau_e"]
_X, _X_R, _X_D = FIELD_SLICES["x"], FIELD_SLICES["x_r"], FIELD_SLICES["x_d"]
_XDOT, _XDOT_R = FIELD_SLICES["xdot"], FIELD_SLICES["xdot_r"]
# the inner env's true contact force in its step record (affenv.parts.record): the peak force
_V_TAU_E = INFO_SLICES["tau_e"]
#: the first columns of x, x_r, x_d, xdot_d, xddot_d, xdot and tau_e in a values row, as the
#: compiled cost reads them (affenv.parts.cost.add_row_costs)
COST_COLUMNS = np.array([INFO_SLICES[key].start for key in
                         ("x", "x_r", "x_d", "xdot_d", "xddot_d", "xdot", "tau_e")])
#: the observation is clipped to this (after scaling, every entry is O(1) in normal use)
OBSERVATION_CLIP = 10.0
#: what the observation's history holds of each previous agent step (``observe_history``)
HISTORY_NAMES = ("tau_e_x", "tau_e_y", "xdot_x", "xdot_y")
MAX_OBSERVED_HISTORY = 50


def history_entries(inner_obs: np.ndarray) -> np.ndarray:
    """The history's entries of an inner observation (or a batch of them, leading axis):
    the force reading (N) and the velocity (m/s), in the order of :data:`HISTORY_NAMES`."""
    return np.concatenate([inner_obs[..., _TAU_E], inner_obs[..., _XDOT]], axis=-1)


def push_history(history: np.ndarray, inner_obs: np.ndarray) -> None:
    """Shift ``history`` (``(..., lags, 4)``) one agent step back, in place, and put the
    entries of ``inner_obs`` (the observation the agent step starts from) first."""
    if history.shape[-2]:
        history[..., 1:, :] = history[..., :-1, :]
        history[..., 0, :] = history_entries(inner_obs)


def protocol_env_kwargs(version: str, preset: str = "train") -> dict[str, Any]:
    """The residual env's kwargs that make its episodes and its cost a benchmark protocol's
    (``"v1"`` or ``"v2"``) on ``preset``: the task env's start, actuation and scenario, and the
    start-up window its cost leaves uncharged. With them and a zero correction, the mean
    ``info["cost"]`` per agent step plus the protocol's resolution floor is the protocol's
    cost of the episode (tested)."""
    from affenv.benchmark.protocol import get_protocol

    protocol = get_protocol(version)
    kwargs = {k: v for k, v in protocol.env_kwargs(preset).items() if k != "dt"}
    return {**kwargs, "startup_window": protocol.startup_window}


@dataclass(frozen=True)
class ResidualSettings:
    """The residual env's scales and weights, in one place.

    Cost and reward (:func:`affenv.parts.cost.physics_step_cost`): ``error_scale`` (m) and
    ``force_scale`` (N) are the tracking error and impedance-force error of cost 1,
    ``force_weight`` weighs the force term, ``startup_window`` (s) is the start of an
    episode that is not charged (protocol v2's 0.5 s; 0 charges every step, v1's rule),
    ``residual_weight`` and ``change_weight`` the effort terms, ``deviation_weight`` the
    training pull towards the zero action (the impedance space only), ``failure_cost`` the
    evaluation cost and ``cost_clip`` the clipped training cost per agent step left on a
    failure.

    Observation: the tracking error over ``error_scale`` and its rate over
    ``velocity_error_factor * error_scale`` (m/s); the position relative to
    ``workspace_centre`` (m, the paper's circle) over ``position_scale`` (m); the velocity
    over ``velocity_scale`` (m/s); the impedance reference's deflection ``x_r - x_d`` over
    ``deflection_scale`` (m); the force reading over ``force_scale``; a base's adaptive
    state over :meth:`state_scale`.
    """

    # the cost's scales are the benchmark protocol's (v1 and v2 share them): one home
    error_scale: float = V1.error_scale
    force_scale: float = V1.force_scale
    force_weight: float = V1.force_weight
    residual_weight: float = 0.01
    change_weight: float = 0.01
    deviation_weight: float = 0.0
    failure_cost: float = V1.failure_cost
    cost_clip: float = 50.0
    startup_window: float = V1.startup_window
    velocity_error_factor: float = 10.0
    workspace_centre: tuple[float, float] = (0.7, 0.7)
    position_scale: float = 0.3
    velocity_scale: float = 0.5
    deflection_scale: float = 0.05

    def __post_init__(self) -> None:
        for name in ("error_scale", "force_scale", "cost_clip", "velocity_error_factor",
                     "position_scale", "velocity_scale", "deflection_scale"):
            object.__setattr__(self, name, check_number(name, getattr(self, name),
                                                        positive=True))
        for name in ("force_weight", "residual_weight", "change_weight", "deviation_weight",
                     "failure_cost", "startup_window"):
            object.__setattr__(self, name, check_number(name, getattr(self, name),
                                                        nonnegative=True))

    def state_scale(self, key: str) -> float:
        """The scale of a base's adaptive state ``key`` (AFFTCFIC: ``Ghat`` 1 N, ``xi1``
        0.01 m, ``v1`` and ``z1`` ``error_scale``, ``z2`` 0.2 m/s; others 1)."""
        if key in ("v1", "z1"):
            return self.error_scale
        return {"g_hat": 1.0, "xi1": 0.01, "z2": 0.2}.get(key, 1.0)


def action_space_of(residual: str, base_only: bool, residual_bound: float,
                    impedance: ImpedanceCorrection,
                    constant_correction: ImpedanceCorrection | None) -> ActionSpace:
    """The action space that the residual env's ``residual=`` and related kwargs name."""
    size = ImpedanceGains.size if residual == "impedance" else ForceResidual.size
    if base_only:
        return NoCorrection(size)
    if residual == "impedance":
        return ImpedanceGains(impedance)
    if constant_correction is not None:
        return ForceOnConstantGains(constant_correction, residual_bound)
    return ForceResidual(residual_bound)


def _check_arguments(task: str, base: str | None, residual: str, constant_correction: Any,
                     env_kwargs: dict[str, Any]) -> None:
    """The residual env's choices that must agree with each other and the base env's."""
    if task not in TASKS:
        raise ValueError(f"task must be one of {sorted(TASKS)}, got {task!r}")
    check_choice("residual", residual, RESIDUAL_MODES)
    if "scenarios" in env_kwargs:
        raise ValueError("the residual env's 'scenarios' kwarg is gone: use scenario= "
                         "(a preset name, 'train' or a distribution), as in the base envs")
    if env_kwargs.get("frame_skip", 1) != 1:
        raise ValueError("frame_skip must be 1: the base controller runs at the physics "
                         "rate; set agent_dt for the agent's rate")
    if env_kwargs.get("action_mode", "cartesian_force") != "cartesian_force":
        raise ValueError("the residual environment needs action_mode='cartesian_force'")
    if base is not None and base not in CONTROLLERS:
        raise ValueError(f"base must be None or one of {sorted(CONTROLLERS)}, got {base!r}")
    if constant_correction is not None and residual != "force":
        raise ValueError("constant_correction needs residual='force' (the impedance "
                         "space sets those gains itself: use impedance= for its centre)")
    if constant_correction is not None and base is None:
        raise ValueError("constant_correction needs a base controller (base=None is "
                         "learning from scratch)")


@dataclass
class PhysicsTrace:
    """The physics-rate recording of an episode (``record=True``), one entry per physics
    step after the reset's: the inner env's step values (:mod:`affenv.parts.record`), its time
    (s) and flags, and the base command and the correction (N) that led there."""

    values: list[np.ndarray] = field(default_factory=list)
    t: list[float] = field(default_factory=list)
    in_contact: list[bool] = field(default_factory=list)
    saturated: list[bool] = field(default_factory=list)
    base_command: list[np.ndarray] = field(default_factory=list)
    residual: list[np.ndarray] = field(default_factory=list)

    def rollout(self, failure: str | None, dt: float) -> Rollout:
        """The trace as an :class:`affenv.envs.rollout.Rollout` (``diagnostics``: the base command
        and the correction of each physics step)."""
        values = np.array(self.values)  # (steps + 1, N_VALUES)
        signals = {k: values[:, INFO_SLICES[k]].copy() for k in RECORDED_KEYS}
        signals["in_contact"] = np.array(self.in_contact, dtype=bool)
        signals["saturated"] = np.array(self.saturated, dtype=bool)
        return Rollout(t=np.array(self.t), signals=signals,
                       diagnostics={"base_command": np.array(self.base_command[1:]),
                                    "residual": np.array(self.residual[1:])},
                       failure=failure, dt=dt)


def agent_step_costs(settings: ResidualSettings, pulls_to_centre: bool, episode_steps: int,
                     agent_steps: np.ndarray, n: np.ndarray, track: np.ndarray,
                     force: np.ndarray, clipped: np.ndarray, terminated: np.ndarray,
                     effective: np.ndarray, prev_effective: np.ndarray, actions: np.ndarray
                     ) -> tuple[np.ndarray, np.ndarray, np.ndarray, np.ndarray]:
    """The evaluation cost, the reward, the effort and the deviation term of one agent step
    (the class docstring's Reward), for rows of envs (a leading axis on every array; the
    single env passes one row): ``agent_steps`` done including this one, ``n`` physics steps
    run (>= 1), the sums ``track``, ``force`` and ``clipped`` of
    :func:`affenv.parts.cost.add_row_costs`, whether the step ``terminated``, the applied
    correction ``effective`` and the last step's, and the actions (for the deviation term).
    Each row's effort is its own 1-D dot products, so that a row's numbers do not depend on
    the batch."""
    w = settings
    effort = np.array([w.residual_weight * float(e @ e) + w.change_weight * float(c @ c)
                       for e, c in zip(effective, effective - prev_effective, strict=True)])
    # training only: a pull towards the zero action (the centre gains), not a cost
    deviation = (np.array([w.deviation_weight * float(a @ a) for a in actions])
                 if pulls_to_centre else np.zeros(len(actions)))
    left = np.maximum(episode_steps - agent_steps, 0)
    cost = np.where(terminated, w.failure_cost * (left + 1),
                    (track + w.force_weight * force) / n)
    reward = np.where(terminated, -w.cost_clip * (left + 1) - effort - deviation,
                      -clipped / n - effort - deviation)
    return cost, reward, effort, deviation


def agent_step_info(inner_info: dict[str, Any], base: np.ndarray, reported: dict[str, Any],
                    last_residual: np.ndarray, max_force: float, cost: float, effort: float,
                    reward: float, deviation: float, track: float, force: float, n: int,
                    peak_force: float, failure: str | None) -> dict[str, Any]:
    """One env's ``info`` of an agent step: the inner env's ``info`` of its last physics
    step, the base command (N), the step's correction as the action space reports it
    (``reported``, :meth:`AgentStep.info`), the command of its last physics step
    (``base + last_residual`` clipped to ``max_force``), the cost and reward terms (from
    :func:`agent_step_costs`; ``track`` and ``force`` the sums over ``n`` physics steps), the
    peak contact force (N) and the failure."""
    out = dict(inner_info)
    out.update(
        base_command=base.copy(), residual=reported["residual"],
        command=np.clip(base + last_residual, -max_force, max_force),
        cost=float(cost + effort), cost_tracking=float(track / n), cost_force=float(force / n),
        peak_contact_force=float(peak_force),
        reward_tracking=float(reward + effort + deviation), reward_effort=float(-effort),
        reward_deviation=float(-deviation), failure=failure)
    out.update({key: value for key, value in reported.items() if key != "residual"})
    return out


@dataclass
class _PhysicsRun:
    """The sums over the physics steps of one agent step (:func:`affenv.parts.cost.add_row_costs`'
    sums, one row each); ``residual`` the correction of its last physics step (N)."""

    residual: np.ndarray
    n: int = 0
    peak_force: float = 0.0
    track_sum: np.ndarray = field(default_factory=lambda: np.zeros(1))
    force_sum: np.ndarray = field(default_factory=lambda: np.zeros(1))
    clipped_sum: np.ndarray = field(default_factory=lambda: np.zeros(1))
    terminated: bool = False
    truncated: bool = False
    info: dict[str, Any] = field(default_factory=dict)


class ArmResidualEnv(gym.Env):
    """Residual RL: the agent corrects a base controller's force command.

    ## Action

    ``residual="force"``: ``Box(-1, 1, (2,), float32)``, a force in units of
    ``residual_scale * force_bound`` N per axis (default 30 N), held for ``agent_dt`` s.
    ``residual="impedance"``: ``Box(-1, 1, (6,), float32)``, the gains of
    :class:`ImpedanceCorrection`, held for ``agent_dt`` s while the correction is evaluated
    at every physics step. Values outside ``[-1, 1]`` are clipped; the sum with the base
    command is clipped to ``max_force`` (the base environment's actuator bound).

    ## Observation

    float32, every entry scaled to O(1) by a fixed, stated scale and clipped to
    ``+-OBSERVATION_CLIP``; :meth:`observation_names` names them. In order: the tracking
    error ``(x - x_r) / error_scale`` (2) and ``(xdot - xdot_r) / (10 error_scale)`` (2);
    the position relative to the circle's centre (0.7, 0.7) m / 0.3 m (2); ``xdot`` / 0.5 m/s
    (2); ``(x_r - x_d) / 0.05 m`` (2, the impedance reference's deflection: nonzero in
    contact); ``tau_e / force_scale`` (2); with ``observe_phase`` the phase of the circle,
    ``sin t``, ``cos t`` and ``t / duration`` (3); with ``observe_base_command`` the base
    command for the next physics step / ``force_bound`` (2); with ``observe_base_state``
    and a base that has ``internal_state()`` (AFFTCFIC, AFIC) its adaptive state (AFFTCFIC:
    ``Ghat`` / 1 N, ``xi1`` / 0.01 m, ``v1`` / error_scale, ``z2`` / 0.2 m/s; 8); with
    ``observe_history = k`` the force reading and the velocity at each of the k previous
    agent steps, most recent first, ``tau_e / force_scale`` and ``xdot`` / 0.5 m/s (4 k;
    at an episode's start every lag holds the start's values); the previous action (2 or 6).
    The history is what lets a policy tell a stiff wall from a soft one: in contact the
    force changes by the wall's stiffness times the displacement between two agent steps.

    ## Reward

    Minus the clipped cost: ``-(mean over the agent step's physics steps of
    min(tracking + force_weight * force, cost_clip)) - effort`` with the terms of
    :func:`affenv.parts.cost.physics_step_cost` and
    ``effort = residual_weight |c|^2 + change_weight |c - c_prev|^2``,
    ``c`` the applied correction in units of its bound (the action itself for
    ``"force"``; the mean correction over the agent step / ``correction_bound`` for
    ``"impedance"``; 0 with ``base_only``). On a failure (the plant or the base
    diverges) the episode terminates with reward ``-cost_clip * (agent steps left + 1)``.
    ``info["cost"]`` is the unclipped evaluation cost of the step (failure:
    ``failure_cost * (agent steps left + 1)``; physics steps within ``startup_window`` s of
    the start add nothing: :func:`protocol_env_kwargs` makes it protocol v2's);
    ``info["cost_tracking"]``, ``info["cost_force"]`` its mean terms,
    ``info["peak_contact_force"]`` the largest ``|tau_e|`` (N, the true contact force) of its
    physics steps (what training-time safety counts), ``info["reward_effort"]`` ``-effort``. With
    ``"impedance"``, ``deviation_weight |a|^2`` (default 0) is subtracted from the reward
    too (``info["reward_deviation"]``): a pull towards the centre gains for training, not
    part of the cost.

    Args:
        task: ``"wall"`` (:class:`affenv.envs.arm_wall.ArmWallEnv`) or ``"human"``
            (:class:`affenv.envs.arm_human.ArmHumanEnv`), the task env the correction acts in.
        base: a name of :data:`baselines.CONTROLLERS`, or ``None`` (no base: the action is
            the whole command, for learning from scratch).
        base_config: the base controller's config dataclass (default: its own).
        residual: ``"force"`` (a Cartesian force added to the base's) or ``"impedance"``
            (the gains of an impedance correction set each agent step).
        impedance: the impedance correction's centre gains and bounds, an
            :class:`ImpedanceCorrection` or a dict of its fields.
        constant_correction: with ``residual="force"``, constant gains applied under the
            force residual (an :class:`ImpedanceCorrection`; only its centre used).
        base_only: no correction whatever the action (the base alone, in the same env).
        agent_dt: the agent's period in s, a multiple of the physics ``dt``.
        residual_scale: the force residual's share of ``force_bound``: an action of 1 is
            ``residual_scale * force_bound`` N per axis.
        force_bound: N per axis, the scale of the force residual and of the observed base
            command.
        observe_base_command: observe the base's next command (over ``force_bound``).
        observe_base_state: observe the base's adaptive state (scaled).
        observe_phase: observe the phase of the desired trajectory (cos, sin).
        observe_history: the number of previous agent steps whose force reading and
            velocity the observation holds (0 to 50; 0: none).
        error_scale: m, the tracking error of cost 1 (the protocol's).
        force_scale: N, the impedance-force error of cost 1 (the protocol's).
        force_weight: the weight of the force term in the cost.
        residual_weight: the reward's weight on the squared action (effort).
        change_weight: the reward's weight on the squared change of the action.
        deviation_weight: the impedance space's training pull towards the zero action.
        failure_cost: the evaluation cost per agent step left when an episode fails.
        cost_clip: the training cost per physics step is clipped here, and a failure costs
            it per agent step left.
        startup_window: s at an episode's start that are not charged (0: v1's rule, every
            step; 0.5: protocol v2's).
        record: keep the physics-rate trace of each episode for :meth:`physics_rollout`.
        render_mode: ``None``, ``"rgb_array"`` or ``"human"`` (the task env's drawing).
        env_kwargs: ``scenario`` and every other keyword argument go to the task env
            (``frame_skip`` must stay 1).
    """

    metadata = {"render_modes": ["human", "rgb_array"], "render_fps": 50}

    def __init__(
        self,
        *,
        task: str = "wall",
        base: str | None = "AFFTCFIC",
        base_config: Any = None,
        residual: str = "force",
        impedance: ImpedanceCorrection | dict[str, Any] | None = None,
        constant_correction: ImpedanceCorrection | dict[str, Any] | None = None,
        base_only: bool = False,
        agent_dt: float = 0.02,
        residual_scale: float = 0.3,
        force_bound: float = 100.0,
        observe_base_command: bool = True,
        observe_base_state: bool = True,
        observe_phase: bool = True,
        observe_history: int = 0,
        error_scale: float = V1.error_scale,
        force_scale: float = V1.force_scale,
        force_weight: float = V1.force_weight,
        residual_weight: float = 0.01,
        change_weight: float = 0.01,
        deviation_weight: float = 0.0,
        failure_cost: float = V1.failure_cost,
        cost_clip: float = 50.0,
        startup_window: float = V1.startup_window,
        record: bool = False,
        render_mode: str | None = None,
        **env_kwargs: Any,
    ) -> None:
        super().__init__()
        _check_arguments(task, base, residual, constant_correction, env_kwargs)
        self.task = task
        self.base_name = base
        self.base_config = base_config
        self.residual = residual
        self.impedance = correction_of(impedance) or ImpedanceCorrection()
        self.constant_correction = correction_of(constant_correction)
        self.base_only = bool(base_only)
        self.residual_scale = check_number("residual_scale", residual_scale, positive=True)
        self.force_bound = check_number("force_bound", force_bound, positive=True)
        self.residual_bound = self.residual_scale * self.force_bound
        self.observe_base_command = bool(observe_base_command)
        self.observe_base_state = bool(observe_base_state)
        self.observe_phase = bool(observe_phase)
        self.observe_history = check_range("observe_history", observe_history, 0,
                                           MAX_OBSERVED_HISTORY, integer=True)
        self.settings = ResidualSettings(
            error_scale=error_scale, force_scale=force_scale, force_weight=force_weight,
            residual_weight=residual_weight, change_weight=change_weight,
            deviation_weight=deviation_weight, failure_cost=failure_cost, cost_clip=cost_clip,
            startup_window=startup_window)
        self.actions: ActionSpace = action_space_of(residual, self.base_only,
                                                    self.residual_bound, self.impedance,
                                                    self.constant_correction)
        self.record = bool(record)
        self.render_mode = render_mode
        self._env_kwargs = dict(env_kwargs)
        self.inner: ArmContactEnv = TASKS[task](**env_kwargs, render_mode=render_mode)
        self.controller = (None if base is None else
                           CONTROLLERS[base].from_env(self.inner, base_config))
        self._set_agent_rate(agent_dt)
        n_action = self.actions.size
        self.action_space = spaces.Box(-1.0, 1.0, shape=(n_action,), dtype=np.float32)
        self._state_keys: tuple[str, ...] = (
            tuple(getattr(self.controller, "STATE_KEYS", ())) if self.observe_base_state else ())
        self._names = self._build_names(n_action)
        self._workspace_centre = np.array(self.settings.workspace_centre)
        self.observation_space = spaces.Box(-OBSERVATION_CLIP, OBSERVATION_CLIP,
                                            shape=(len(self._names),), dtype=np.float32)
        self._reset_episode_state(np.zeros(self.inner.observation_space.shape), 0.0)

    # ------------------------------------------------------------------ construction
    def _set_agent_rate(self, agent_dt: float) -> None:
        dt = self.inner.dt_physics
        ratio = float(agent_dt) / dt
        if not (ratio >= 1 and abs(ratio - round(ratio)) < 1e-9):
            raise ValueError(f"agent_dt must be a positive multiple of dt = {dt} s, "
                             f"got {agent_dt!r}")
        self.n_inner = int(round(ratio))
        self.agent_dt = self.n_inner * dt
        # Gymnasium's convention (as Reacher-v5): one frame per agent step plays in real time
        self.metadata = {**type(self).metadata, "render_fps": int(round(1.0 / self.agent_dt))}
        self.episode_steps = int(math.ceil(self.inner.duration / self.agent_dt - 1e-9))
        self.max_force = self.inner.max_force

    def _build_names(self, n_action: int) -> tuple[str, ...]:
        names = ["e_x", "e_y", "edot_x", "edot_y", "x_x", "x_y", "xdot_x", "xdot_y",
                 "deflection_x", "deflection_y", "tau_e_x", "tau_e_y"]
        if self.observe_phase:
            names += ["sin_t", "cos_t", "t_fraction"]
        if self.observe_base_command:
            names += ["base_x", "base_y"]
        for key in self._state_keys:
            names += [f"{key}_x", f"{key}_y"]
        for lag in range(1, self.observe_history + 1):
            names += [f"{name}_lag{lag}" for name in HISTORY_NAMES]
        names += [f"prev_action_{i}" for i in range(n_action)]
        return tuple(names)

    def observation_names(self) -> tuple[str, ...]:
        """The name of each observation entry, in order."""
        return self._names

    def _reset_episode_state(self, inner_obs: np.ndarray, t: float) -> None:
        self._inner_obs = inner_obs
        self._t = t
        self._base = np.zeros(2)
        self._prev_action = np.zeros(self.action_space.shape[0])
        self._prev_effective = np.zeros(self.actions.effort_size)
        self._agent_steps = 0
        self._failure: str | None = None
        self._trace = PhysicsTrace()
        self._xdot_prev = np.zeros((1, 2))
        self._history = np.empty((self.observe_history, len(HISTORY_NAMES)))
        self._history[:] = history_entries(inner_obs)

    @property
    def dt(self) -> float:
        """The agent's period in s."""
        return self.agent_dt

    @property
    def time(self) -> float:
        return self.inner.time

    @property
    def target_impedance(self):
        return self.inner.target_impedance

    def config(self) -> dict[str, Any]:
        """The configuration as plain data (for logs, reports and rebuilding the env)."""
        return {
            "task": self.task, "base": self.base_name,
            "base_config": repr(self.base_config) if self.base_config is not None else None,
            "residual": self.residual, "impedance": asdict(self.impedance),
            "constant_correction": (None if self.constant_correction is None
                                    else asdict(self.constant_correction)),
            "base_only": self.base_only,
            "agent_dt": self.agent_dt, "residual_scale": self.residual_scale,
            "force_bound": self.force_bound, "observe_base_command": self.observe_base_command,
            "observe_base_state": self.observe_base_state, "observe_phase": self.observe_phase,
            "observe_history": self.observe_history,
            **{name: getattr(self.settings, name) for name in (
                "error_scale", "force_scale", "force_weight", "residual_weight",
                "change_weight", "deviation_weight", "failure_cost", "cost_clip",
                "startup_window")},
            "action_space": repr(self.actions),
            "env_kwargs": dict(self._env_kwargs), "inner": self.inner.config(),
        }

    # ------------------------------------------------------------------ helpers
    def _agent_observation(self) -> np.ndarray:
        state = self.controller.internal_state() if self._state_keys else {}
        return self.observe(self._inner_obs, self._t, self._base,
                            {key: value[0] for key, value in state.items()}, self._history,
                            self._prev_action)

    def observe(self, inner_obs: np.ndarray, t: Any, base: np.ndarray,
                base_state: dict[str, np.ndarray], history: np.ndarray,
                prev_action: np.ndarray) -> np.ndarray:
        """The agent's observation (see the class docstring) from the inner env's
        observation (float64, 22 entries), the time (s), the base command for the next
        physics step (N), the base's adaptive state (``STATE_KEYS`` -> pairs), the history
        (``(observe_history, 4)``: :func:`history_entries` of the previous agent steps, most
        recent first) and the previous action; for one env, or a batch of them (a leading
        axis on every input, ``t`` an array: the vectorised residual env's; the same numbers
        per row)."""
        o, scales = inner_obs, self.settings
        parts = [
            (o[..., _X] - o[..., _X_R]) / scales.error_scale,
            (o[..., _XDOT] - o[..., _XDOT_R]) / (scales.velocity_error_factor
                                                 * scales.error_scale),
            (o[..., _X] - self._workspace_centre) / scales.position_scale,
            o[..., _XDOT] / scales.velocity_scale,
            (o[..., _X_R] - o[..., _X_D]) / scales.deflection_scale,
            o[..., _TAU_E] / scales.force_scale,
        ]
        if self.observe_phase:
            duration = self.inner.duration
            phase = [[math.sin(v), math.cos(v), v / duration] for v in np.ravel(t).tolist()]
            parts.append(np.array(phase).reshape(*np.shape(t), 3))
        if self.observe_base_command:
            parts.append(base / self.force_bound)
        parts += [base_state[key] / scales.state_scale(key) for key in self._state_keys]
        if self.observe_history:
            scaled = history / np.array([scales.force_scale, scales.force_scale,
                                         scales.velocity_scale, scales.velocity_scale])
            parts.append(scaled.reshape(*scaled.shape[:-2], -1))
        parts.append(prev_action)
        obs = np.concatenate(parts, axis=-1)
        np.clip(obs, -OBSERVATION_CLIP, OBSERVATION_CLIP, out=obs)
        return obs.astype(np.float32)

    @property
    def history(self) -> np.ndarray:
        """A copy of the history the next observation holds (raw units: N and m/s)."""
        return self._history.copy()

    @property
    def state_keys(self) -> tuple[str, ...]:
        """The base's adaptive state entries the observation holds (``observe_base_state``)."""
        return self._state_keys

    def _observation(self) -> np.ndarray:
        """The current observation (without advancing anything), as the base envs'."""
        return self._agent_observation()

    def _base_command(self, obs: np.ndarray, episode_start: bool) -> np.ndarray:
        if self.controller is None:
            return np.zeros(2)
        action, _ = self.controller.predict(obs, episode_start=np.array([episode_start]))
        return action.astype(np.float64)

    def _record(self, values: np.ndarray, t: float, in_contact: bool, saturated: bool,
                base: np.ndarray, residual: np.ndarray) -> None:
        """One physics-rate row of the recording: the inner env's step values (the layout
        of :mod:`affenv.parts.record`, the numbers its ``info`` holds) and flags, and the base
        command and correction (N) applied to reach it."""
        tr = self._trace
        tr.values.append(values)
        tr.t.append(t)
        tr.in_contact.append(in_contact)
        tr.saturated.append(saturated)
        tr.base_command.append(base.copy())
        tr.residual.append(residual)

    def _validate_action(self, action: Any) -> np.ndarray:
        n = self.action_space.shape[0]
        try:
            a = np.asarray(action)
        except (TypeError, ValueError):
            raise ValueError(f"action must be {n} real numbers, got {action!r}") from None
        if a.dtype.kind not in "biuf":
            raise ValueError(f"action must be real numbers (got dtype {a.dtype}): "
                             f"a Box(-1, 1, ({n},)) action, {action!r}")
        if a.shape != (n,):
            raise ValueError(f"action must have shape ({n},), got {a.shape}")
        a = a.astype(np.float64)
        if not np.all(np.isfinite(a)):
            raise ValueError(f"action must be finite (no NaN or inf), got {a}")
        return np.clip(a, -1.0, 1.0)

    # ------------------------------------------------------------------ gymnasium API
    def reset(self, *, seed: int | None = None, options: dict[str, Any] | None = None):
        """Reset; ``options`` go to the base environment's reset (``scenario``, ``q``,
        ``qdot``, ``start_position``, ...) and are validated there, except ``task_seed``:
        the seed of the inner task environment's reset (default: drawn from this env's
        generator), so that an episode is the task env's ``reset(seed=task_seed)`` episode,
        as the benchmark protocol defines its episodes."""
        super().reset(seed=seed)
        options = dict(options or {})
        task_seed = options.pop("task_seed", None)
        if task_seed is None:
            task_seed = int(self.np_random.integers(2**31 - 1))
        elif isinstance(task_seed, bool) or not isinstance(task_seed, (int, np.integer)):
            raise ValueError(f"reset option task_seed must be an integer seed, got "
                             f"{task_seed!r}")
        inner_obs, info = self.inner.reset(seed=int(task_seed), options=options or None)
        self._reset_episode_state(inner_obs.astype(np.float64), float(info["t"]))
        self._xdot_prev = np.array(info["xdot"], dtype=np.float64).reshape(1, 2)
        try:
            self._base = self._base_command(inner_obs, episode_start=True)
        except FloatingPointError as err:  # pragma: no cover - a base that fails at t = 0
            raise RuntimeError(f"base controller failed at reset: {err}") from err
        zeros = np.zeros(2)
        if self.record:
            values = np.empty(N_VALUES)
            pack_values(values, 0, *self.inner.state_values())
            self._record(values, float(info["t"]), bool(info["in_contact"]),
                         bool(info["saturated"]), zeros, zeros)
        info = dict(info)
        info.update(base_command=self._base.copy(), residual=zeros)
        return self._agent_observation(), info

    def step(self, action: Any):
        a = self._validate_action(action)
        if self._failure is not None:
            raise RuntimeError(f"step() called after the episode failed ({self._failure}); "
                               f"call reset()")
        step = self.actions.begin(a)
        push_history(self._history, self._inner_obs)
        run = self._run_physics_steps(step)
        self._agent_steps += 1
        n = max(run.n, 1)
        effective = step.effort(n)
        (cost,), (reward,), (effort,), (deviation,) = agent_step_costs(
            self.settings, self.actions.pulls_to_centre, self.episode_steps,
            np.array([self._agent_steps]), np.array([n]), run.track_sum, run.force_sum,
            run.clipped_sum, np.array([run.terminated]), effective[None],
            self._prev_effective[None], a[None])
        self._prev_effective = effective
        self._prev_action = a
        out = agent_step_info(run.info, self._base, step.info(n, run.residual), run.residual,
                              self.max_force, cost, effort, reward, deviation,
                              run.track_sum[0], run.force_sum[0], n, run.peak_force,
                              self._failure)
        truncated = run.truncated and not run.terminated
        return self._agent_observation(), float(reward), bool(run.terminated), bool(truncated), out

    def _run_physics_steps(self, step: AgentStep) -> _PhysicsRun:
        """The physics steps of one agent step: base command plus the action's correction,
        the inner env's step, its cost (:func:`affenv.parts.cost.add_row_costs`), the base's next
        command."""
        impedance = self.inner.target_impedance.stacked
        dt = self.inner.dt_physics
        bound = self.max_force
        w = self.settings
        run = _PhysicsRun(residual=np.zeros(2))
        xdot_prev = self._xdot_prev  # (1, 2): add_row_costs moves it on
        one = np.ones(1, dtype=bool)  # the one row runs (a failed step breaks before)
        o = self._inner_obs
        inner = self.inner
        last = self.n_inner - 1
        for k in range(self.n_inner):
            base = self._base
            run.residual = step.correction(o)
            command = np.clip(base + run.residual, -bound, bound)
            # The inner env's public step contract: its info dict is built only where it is
            # used (recording, and the last physics step, whose info the agent step returns).
            record = inner.advance(command)
            run.n += 1
            run.terminated, run.truncated = record.terminated, record.truncated
            if run.terminated:
                run.info = inner.step_outputs(record)[1]
                self._failure = record.failure or "terminated"
                break
            values = np.empty(N_VALUES)
            pack_values(values, 0, *record.values)
            obs = values[:OBSERVATION_SIZE].astype(np.float32)  # what inner.step returns
            add_row_costs(values[None], COST_COLUMNS, np.array([record.in_contact]), one,
                          np.array([record.t]), w.startup_window, impedance, dt,
                          w.error_scale, w.force_scale, w.force_weight, w.cost_clip,
                          xdot_prev, run.track_sum, run.force_sum, run.clipped_sum)
            tau_e = values[_V_TAU_E]
            run.peak_force = max(run.peak_force, math.hypot(tau_e[0], tau_e[1]))
            if self.record:
                self._record(values, record.t, record.in_contact, record.saturated, base,
                             command - base)
            if run.truncated or k == last:
                run.info = inner.step_outputs(record)[1]
            o = self._inner_obs = obs.astype(np.float64)
            self._t = record.t
            try:
                self._base = self._base_command(obs, episode_start=False)
            except FloatingPointError as err:
                self._failure = f"base controller diverged: {err}"
                run.terminated = True
                run.info = inner.step_outputs(record)[1]
                break
            if run.truncated:
                break
        return run

    # ------------------------------------------------------------------ recording
    def physics_rollout(self) -> Rollout:
        """The recorded episode at the physics rate as an :class:`affenv.envs.rollout.Rollout`
        (needs ``record=True``); ``diagnostics`` holds ``base_command`` and ``residual``
        (N, one row per physics step)."""
        if not self.record or not self._trace.t:
            raise RuntimeError("physics_rollout() needs record=True and a reset")
        return self._trace.rollout(self._failure, self.inner.dt_physics)

    # ------------------------------------------------------------------ rendering
    def render(self):
        return self.inner.render()

    def close(self) -> None:
        self.inner.close()


class ArmWallResidualEnv(ArmResidualEnv):
    """``affenv/ArmWallResidual-v0``: :class:`ArmResidualEnv` on ``affenv/ArmWall-v0``."""

    def __init__(self, **kwargs: Any) -> None:
        if "task" in kwargs:
            raise ValueError("task is fixed to 'wall' for ArmWallResidual")
        super().__init__(task="wall", **kwargs)


class ArmHumanResidualEnv(ArmResidualEnv):
    """``affenv/ArmHumanResidual-v0``: :class:`ArmResidualEnv` on ``affenv/ArmHuman-v0``."""

    def __init__(self, **kwargs: Any) -> None:
        if "task" in kwargs:
            raise ValueError("task is fixed to 'human' for ArmHumanResidual")
        super().__init__(task="human", **kwargs)
