"""``affenv/ArmWallResidual-v0`` and ``affenv/ArmHumanResidual-v0``: residual RL on top of a
baseline controller.

Inside, a base controller (AFFTCFIC by default, any of :data:`baselines.CONTROLLERS` by
kwarg) drives the arm at the physics rate (1 kHz); the agent acts at a lower rate
(``agent_dt``, default 0.02 s = 50 Hz) and its residual is held between agent steps. At
every physics step the applied Cartesian force is

    u = clip(base(obs) + residual_scale * force_bound * clip(a, -1, 1), -max_force, max_force)

where ``a`` is the agent's action in ``[-1, 1]^2``. With ``a = 0`` the environment
reproduces the base controller's trajectory bit for bit (a test checks it).

The reward is minus the evaluation cost (:func:`step_cost`, the same function that
``affenv-eval-residual`` applies to a recorded episode), averaged over the physics steps of
the agent step, minus a small penalty on the residual's size and change.

Scenarios: ``scenarios="train"`` draws a scenario (payload mismatch, wall stiffness and
position, start perturbation) from the environment's seed at every reset
(:func:`draw_scenario`, the one function to switch to the environment's scenario presets
once they exist); ``scenarios=None`` (default) keeps the keyword arguments as given, the
nominal paper scenario by default.
"""

from __future__ import annotations

import math
from typing import Any

import gymnasium as gym
import numpy as np
from gymnasium import spaces

from affenv.envs.arm_env import ArmContactEnv
from affenv.envs.arm_human import ArmHumanEnv
from affenv.envs.arm_wall import ArmWallEnv
from affenv.observation import FIELD_SLICES, OBSERVATION_SIZE
from affenv.rollout import RECORDED_FLAGS, RECORDED_KEYS, Rollout

TASKS: dict[str, type[ArmContactEnv]] = {"wall": ArmWallEnv, "human": ArmHumanEnv}
SCENARIO_DISTRIBUTIONS = ("train", "nominal")
#: the kwargs a scenario may set, with their nominal (paper) values
NOMINAL_SCENARIO: dict[str, Any] = {
    "payload_mass": 0.0,
    "wall_stiffness": 5000.0,
    "wall_x": 0.8,
    "start_noise": 0.0,
}
_TAU_E = FIELD_SLICES["tau_e"]
_X, _X_R = FIELD_SLICES["x"], FIELD_SLICES["x_r"]
_XDOT, _XDOT_R = FIELD_SLICES["xdot"], FIELD_SLICES["xdot_r"]


def draw_scenario(rng: np.random.Generator, distribution: str = "train",
                  task: str = "wall") -> dict[str, Any]:
    """Keyword arguments of one scenario, drawn from ``rng``.

    ``"train"``: where AFFTCFIC is measurably imperfect (``docs/residual.md``): a payload
    the controller does not know, ``U(0, 1.5)`` kg; a wall stiffness log-uniform in
    ``[3e3, 2e4]`` N/m (the impact and bouncing grow with it); the wall at
    ``U(0.76, 0.82)`` m; a start perturbation of up to 3 cm. Every scenario contains the
    adaptation transient (the controller starts with zero weights). ``"nominal"``: the
    paper's scenario. For ``task="human"`` the wall entries are left out.

    This is the one place that defines the scenario distribution; once the environment's
    ``scenario="easy|medium|hard"`` presets exist it can return those instead.
    """
    if distribution == "nominal":
        out = dict(NOMINAL_SCENARIO)
    elif distribution == "train":
        out = {
            "payload_mass": float(rng.uniform(0.0, 1.5)),
            "wall_stiffness": float(np.exp(rng.uniform(np.log(3e3), np.log(2e4)))),
            "wall_x": float(rng.uniform(0.76, 0.82)),
            "start_noise": 0.03,
        }
    else:
        raise ValueError(f"scenario distribution must be one of {SCENARIO_DISTRIBUTIONS}, "
                         f"got {distribution!r}")
    if task == "human":
        out = {k: v for k, v in out.items() if not k.startswith("wall")}
    return out


def step_cost(err: np.ndarray, impedance_residual: np.ndarray, in_contact: np.ndarray,
              error_scale: float, force_scale: float) -> tuple[np.ndarray, np.ndarray]:
    """The per-physics-step evaluation cost: ``(|x - x_r| / error_scale)^2`` (tracking) and
    ``in_contact * (|r| / force_scale)^2`` (force error, ``r`` the impedance residual
    ``M_d (xdd_d - xdd) + B_d (xd_d - xd) + K_d (x_d - x) - tau_e`` with ``xdd`` the
    backward difference of the measured velocity). Arrays of shape ``(n, 2)`` / ``(n,)``."""
    track = np.sum(np.square(err), axis=-1) / error_scale**2
    force = np.where(in_contact, np.sum(np.square(impedance_residual), axis=-1), 0.0)
    return track, force / force_scale**2


class ArmResidualEnv(gym.Env):
    """Residual RL: the agent's action is added to a base controller's force command.

    ## Action

    ``Box(-1, 1, (2,), float32)``: the residual in units of ``residual_scale *
    force_bound`` N per axis (default 0.3 * 100 N = 30 N), held for ``agent_dt`` s. Values
    outside ``[-1, 1]`` are clipped; the sum with the base command is clipped to
    ``max_force`` (the actuator limit of the base environment).

    ## Observation

    float32, 28 entries: the base environment's 22 entries (see ``affenv.observation``)
    with the force-sensor reading ``tau_e`` in units of ``force_bound``; then (with
    ``observe_error``, default) the tracking error ``(x - x_r) / error_scale`` and
    ``(xdot - xdot_r) / (10 error_scale)``, functions of the base entries that an MLP
    cannot easily form itself from two inputs near 0.7 m that differ by millimetres; then
    (with ``observe_base_command``, default; drop it for the ablation) the base command
    for the next physics step in units of ``force_bound``.

    ## Reward

    ``-(mean over the agent step's physics steps of tracking + force_weight * force)
    - residual_weight |a|^2 - change_weight |a - a_prev|^2`` with the terms of
    :func:`step_cost`. ``info["reward_tracking"]`` holds the first part (with any failure
    penalty), ``info["reward_effort"]`` the residual penalty. On a failure (the plant or
    the base controller diverges) the episode terminates with reward
    ``-failure_cost * (agent steps left + 1)``, so that failing early never pays.

    ## Arguments

    ``task``: ``"wall"`` (ArmWall) or ``"human"`` (ArmHuman). ``base``: a name of
    :data:`baselines.CONTROLLERS` or ``None`` (no base: the agent's action is the whole
    command, for learning from scratch). ``base_config``: the controller's config dataclass.
    ``agent_dt``: agent period in s (a multiple of ``dt``). ``scenarios``: ``None``,
    ``"train"`` or ``"nominal"`` (see :func:`draw_scenario`). ``record``: keep the
    physics-rate trace of each episode for :meth:`physics_rollout`. Every other keyword
    argument goes to the base environment (``frame_skip`` must stay 1).
    """

    metadata = {"render_modes": ["human", "rgb_array"], "render_fps": 50}

    def __init__(
        self,
        *,
        task: str = "wall",
        base: str | None = "AFFTCFIC",
        base_config: Any = None,
        agent_dt: float = 0.02,
        residual_scale: float = 0.3,
        force_bound: float = 100.0,
        observe_base_command: bool = True,
        observe_error: bool = True,
        scenarios: str | None = None,
        error_scale: float = 0.02,
        force_scale: float = 40.0,
        force_weight: float = 1.0,
        residual_weight: float = 0.01,
        change_weight: float = 0.01,
        failure_cost: float = 100.0,
        record: bool = False,
        render_mode: str | None = None,
        **env_kwargs: Any,
    ) -> None:
        super().__init__()
        if task not in TASKS:
            raise ValueError(f"task must be one of {sorted(TASKS)}, got {task!r}")
        if env_kwargs.get("frame_skip", 1) != 1:
            raise ValueError("frame_skip must be 1: the base controller runs at the physics "
                             "rate; set agent_dt for the agent's rate")
        if env_kwargs.get("action_mode", "cartesian_force") != "cartesian_force":
            raise ValueError("the residual environment needs action_mode='cartesian_force'")
        if scenarios is not None and scenarios not in SCENARIO_DISTRIBUTIONS:
            raise ValueError(f"scenarios must be None or one of {SCENARIO_DISTRIBUTIONS}, "
                             f"got {scenarios!r}")
        for name, value in (("residual_scale", residual_scale), ("force_bound", force_bound),
                            ("error_scale", error_scale), ("force_scale", force_scale)):
            if not (math.isfinite(float(value)) and float(value) > 0):
                raise ValueError(f"{name} must be > 0 and finite, got {value!r}")
        for name, value in (("force_weight", force_weight), ("residual_weight", residual_weight),
                            ("change_weight", change_weight), ("failure_cost", failure_cost)):
            if not (math.isfinite(float(value)) and float(value) >= 0):
                raise ValueError(f"{name} must be >= 0 and finite, got {value!r}")
        if base is not None:
            from baselines import CONTROLLERS

            if base not in CONTROLLERS:
                raise ValueError(f"base must be None or one of {sorted(CONTROLLERS)}, "
                                 f"got {base!r}")
        self.task = task
        self.base_name = base
        self.base_config = base_config
        self.residual_scale = float(residual_scale)
        self.force_bound = float(force_bound)
        self.residual_bound = self.residual_scale * self.force_bound
        self.observe_base_command = bool(observe_base_command)
        self.observe_error = bool(observe_error)
        self.scenarios = scenarios
        self.error_scale = float(error_scale)
        self.force_scale = float(force_scale)
        self.force_weight = float(force_weight)
        self.residual_weight = float(residual_weight)
        self.change_weight = float(change_weight)
        self.failure_cost = float(failure_cost)
        self.record = bool(record)
        self.render_mode = render_mode
        self._env_kwargs = dict(env_kwargs)
        self.scenario: dict[str, Any] = {}
        self._build_inner({})
        dt = self.inner.dt_physics
        ratio = float(agent_dt) / dt
        if not (ratio >= 1 and abs(ratio - round(ratio)) < 1e-9):
            raise ValueError(f"agent_dt must be a positive multiple of dt = {dt} s, "
                             f"got {agent_dt!r}")
        self.n_inner = int(round(ratio))
        self.agent_dt = self.n_inner * dt
        self.episode_steps = int(math.ceil(self.inner.duration / self.agent_dt - 1e-9))
        self.max_force = self.inner.max_force
        self.action_space = spaces.Box(-1.0, 1.0, shape=(2,), dtype=np.float32)
        size = (OBSERVATION_SIZE + (4 if self.observe_error else 0)
                + (2 if self.observe_base_command else 0))
        self.observation_space = spaces.Box(-np.inf, np.inf, shape=(size,), dtype=np.float32)
        self._reset_episode_state(self.inner._last_obs.astype(np.float64))

    # ------------------------------------------------------------------ construction
    def _build_inner(self, scenario: dict[str, Any]) -> None:
        kwargs = {**self._env_kwargs, **scenario, "render_mode": self.render_mode}
        self.inner: ArmContactEnv = TASKS[self.task](**kwargs)
        if self.base_name is None:
            self.controller = None
        else:
            from baselines import CONTROLLERS

            self.controller = CONTROLLERS[self.base_name].from_env(self.inner, self.base_config)

    def _reset_episode_state(self, inner_obs: np.ndarray) -> None:
        self._inner_obs = inner_obs
        self._base = np.zeros(2)
        self._prev_action = np.zeros(2)
        self._agent_steps = 0
        self._failure: str | None = None
        self._trace: dict[str, list] = {}
        self._xdot_prev = np.zeros(2)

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
        """The configuration as plain data (for logs and reports)."""
        return {
            "task": self.task, "base": self.base_name,
            "base_config": repr(self.base_config) if self.base_config is not None else None,
            "agent_dt": self.agent_dt, "residual_scale": self.residual_scale,
            "force_bound": self.force_bound, "observe_base_command": self.observe_base_command,
            "observe_error": self.observe_error,
            "scenarios": self.scenarios, "error_scale": self.error_scale,
            "force_scale": self.force_scale, "force_weight": self.force_weight,
            "residual_weight": self.residual_weight, "change_weight": self.change_weight,
            "failure_cost": self.failure_cost, "env_kwargs": dict(self._env_kwargs),
            "inner": self.inner.config(), "scenario": dict(self.scenario),
        }

    # ------------------------------------------------------------------ helpers
    def _agent_observation(self) -> np.ndarray:
        inner = self._inner_obs
        obs = np.array(inner, dtype=np.float64)
        obs[_TAU_E] /= self.force_bound
        parts = [obs]
        if self.observe_error:
            parts.append((inner[_X] - inner[_X_R]) / self.error_scale)
            parts.append((inner[_XDOT] - inner[_XDOT_R]) / (10.0 * self.error_scale))
        if self.observe_base_command:
            parts.append(self._base / self.force_bound)
        return np.concatenate(parts).astype(np.float32)

    def _observation(self) -> np.ndarray:
        """The current observation (without advancing anything)."""
        return self._agent_observation()

    def _base_command(self, obs: np.ndarray, episode_start: bool) -> np.ndarray:
        if self.controller is None:
            return np.zeros(2)
        action, _ = self.controller.predict(obs, episode_start=np.array([episode_start]))
        return action.astype(np.float64)

    def _record(self, info: dict[str, Any], base: np.ndarray, residual: np.ndarray) -> None:
        if not self.record:
            return
        tr = self._trace
        for key in RECORDED_KEYS + RECORDED_FLAGS:
            tr.setdefault(key, []).append(np.copy(info[key]))
        tr.setdefault("t", []).append(info["t"])
        tr.setdefault("base_command", []).append(base.copy())
        tr.setdefault("residual", []).append(residual.copy())

    def _validate_action(self, action: Any) -> np.ndarray:
        a = np.asarray(action, dtype=np.float64)
        if a.shape != (2,):
            raise ValueError(f"action must have shape (2,), got {a.shape}")
        if not np.all(np.isfinite(a)):
            raise ValueError(f"action must be finite (no NaN or inf), got {a}")
        return np.clip(a, -1.0, 1.0)

    # ------------------------------------------------------------------ gymnasium API
    def reset(self, *, seed: int | None = None, options: dict[str, Any] | None = None):
        """Reset; ``options`` may pin ``"scenario"`` (a dict of base-env kwargs); the rest
        goes to the base environment's reset (``q``, ``dq``, ``start_position``, ...)."""
        super().reset(seed=seed)
        options = dict(options or {})
        pinned = options.pop("scenario", None)
        if pinned is not None:
            scenario = dict(pinned)
        elif self.scenarios is not None:
            scenario = draw_scenario(self.np_random, self.scenarios, self.task)
        else:
            scenario = {}
        if scenario != self.scenario:
            self.scenario = scenario
            self._build_inner(scenario)
        inner_seed = int(self.np_random.integers(2**31 - 1))
        inner_obs, info = self.inner.reset(seed=inner_seed, options=options or None)
        self._reset_episode_state(inner_obs.astype(np.float64))
        self._xdot_prev = np.array(info["xdot"])
        try:
            self._base = self._base_command(inner_obs, episode_start=True)
        except FloatingPointError as err:  # pragma: no cover - a base that fails at t = 0
            raise RuntimeError(f"base controller failed at reset: {err}") from err
        zeros = np.zeros(2)
        self._record(info, zeros, zeros)
        info = dict(info)
        info.update(base_command=self._base.copy(), residual=zeros)
        if pinned is not None or self.scenarios is not None:
            # else the base env's own info["scenario"] (its ``scenario=`` presets) stays
            info["scenario"] = dict(scenario)
        return self._agent_observation(), info

    def step(self, action: Any):
        a = self._validate_action(action)
        if self._failure is not None:
            raise RuntimeError(f"step() called after the episode failed ({self._failure}); "
                               f"call reset()")
        residual = a * self.residual_bound
        bound = self.max_force
        impedance = self.inner.target_impedance
        dt = self.inner.dt_physics
        track_sum = 0.0
        force_sum = 0.0
        n = 0
        terminated = truncated = False
        info: dict[str, Any] = {}
        xdot_prev = self._xdot_prev
        for _ in range(self.n_inner):
            base = self._base
            command = np.clip(base + residual, -bound, bound)
            obs, _, terminated, truncated, info = self.inner.step(command)
            n += 1
            if terminated:
                self._failure = info.get("failure") or "terminated"
                break
            xddot = (info["xdot"] - xdot_prev) / dt
            xdot_prev = info["xdot"]
            r = impedance.residual(info["xddot_d"], info["xdot_d"], info["x_d"], xddot,
                                   info["xdot"], info["x"], info["tau_e"])
            track, force = step_cost(info["x"] - info["x_r"], r, np.array(info["in_contact"]),
                                     self.error_scale, self.force_scale)
            track_sum += float(track)
            force_sum += float(force)
            self._record(info, base, command - base)
            self._inner_obs = obs.astype(np.float64)
            try:
                self._base = self._base_command(obs, episode_start=False)
            except FloatingPointError as err:
                self._failure = f"base controller diverged: {err}"
                terminated = True
                break
            if truncated:
                break
        self._xdot_prev = xdot_prev
        self._agent_steps += 1
        change = a - self._prev_action
        self._prev_action = a
        effort = -(self.residual_weight * float(a @ a)
                   + self.change_weight * float(change @ change))
        if terminated:
            left = max(self.episode_steps - self._agent_steps, 0)
            tracking = -self.failure_cost * (left + 1)
            truncated = False
        else:
            tracking = -(track_sum + self.force_weight * force_sum) / max(n, 1)
        reward = tracking + effort
        out = dict(info)
        out.update(
            base_command=self._base.copy(), residual=residual, command=np.clip(
                self._base + residual, -bound, bound),
            cost_tracking=track_sum / max(n, 1), cost_force=force_sum / max(n, 1),
            reward_tracking=tracking, reward_effort=effort, failure=self._failure,
        )
        return self._agent_observation(), float(reward), bool(terminated), bool(truncated), out

    # ------------------------------------------------------------------ recording
    def physics_rollout(self) -> Rollout:
        """The recorded episode at the physics rate as an :class:`affenv.rollout.Rollout`
        (needs ``record=True``); ``diagnostics`` holds ``base_command`` and ``residual``
        (N, one row per physics step)."""
        if not self.record or not self._trace:
            raise RuntimeError("physics_rollout() needs record=True and a reset")
        tr = self._trace
        signals = {k: np.array(tr[k], dtype=float if k in RECORDED_KEYS else bool)
                   for k in RECORDED_KEYS + RECORDED_FLAGS}
        return Rollout(
            t=np.array(tr["t"]), signals=signals,
            diagnostics={"base_command": np.array(tr["base_command"][1:]),
                         "residual": np.array(tr["residual"][1:])},
            failure=self._failure, dt=self.inner.dt_physics,
        )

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
