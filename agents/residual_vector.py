"""The vectorised residual env: N residual envs on one batched world, one batched base.

``gym.make_vec("affenv/ArmWallResidual-v0", num_envs=N)`` (and ``ArmHumanResidual-v0``)
builds :class:`ArmResidualVectorEnv`: every sub-environment's inner arm lives in one
:class:`affenv.envs.batched.BatchedGroup` (one pymunk space, compiled kernels), the base
controller is one batched controller with a row per sub-environment, and the action
space's corrections, the cost terms and the observation are computed for all rows at once
(every operation elementwise, so each row gets its single env's numbers). It returns what
gymnasium's ``SyncVectorEnv`` of :class:`agents.residual_env.ArmResidualEnv` returns, bit
for bit (tested through autoresets, failures included): next-step autoreset, the same
observations, rewards, flags and ``info``.

How the episodes stay each sub-environment's own:

- **Resets** run on the sub-environment (:meth:`ArmResidualEnv.reset`: its seed, its task
  seed, its inner env's scenario, its own one-row base controller's first command). The
  batch then takes the episode over: the group loads the inner env's state
  (:meth:`BatchedGroup.restart`) and the one-row controller's state is moved into the
  batch's row (:meth:`baselines.common.Controller.row_state`). A reset row idles for the
  rest of that call, as next-step autoreset says; the world and the batched controller step
  every row, so its arm and its controller row are placed when the call ends.
- **Rows whose episode ends** within an agent step idle for its remaining physics steps;
  what their step reports was taken when they ended.
- **A base that diverges** (``FloatingPointError`` from the batched controller): the rows'
  states from before the call are restored, the row or rows whose law fails alone (in the
  one-row controller, which gives the single env's message) end with that failure, and
  the others are computed again.

Scope: a compiled base with per-row state (AFFTCFIC) or no base (``base=None``), an inner
env the batched group steps (the compliant wall, the human), ``record=False`` and no
rendering; otherwise use ``vectorization_mode="sync"``.
"""

from __future__ import annotations

import math
from collections.abc import Sequence
from typing import Any

import numpy as np
from gymnasium.vector import AutoresetMode, VectorEnv
from gymnasium.vector.utils import batch_space

from affenv.envs.batched import BatchedGroup, NotBatchable, batchable
from affenv.envs.groups import call_each
from affenv.envs.rollout import Rollout
from affenv.parts.cost import add_row_costs
from affenv.parts.observation import OBSERVATION_SIZE
from affenv.parts.record import (
    INFO_SLICES,
    SCALAR_IN_CONTACT,
    SCALAR_SATURATED,
    SCALAR_T,
    StepBatch,
    step_info,
)
from agents.residual_env import (
    COST_COLUMNS,
    ArmResidualEnv,
    PhysicsTrace,
    agent_step_costs,
    agent_step_info,
    push_history,
)
from baselines import CONTROLLERS

#: the true contact force's columns in a values row (the peak force)
_TAU_E = INFO_SLICES["tau_e"]


class _Rows:
    """The residual episodes' state, one row per sub-environment (the single env's
    ``_inner_obs``, ``_t``, ``_base``, ``_prev_action``, ``_prev_effective``,
    ``_agent_steps``, ``_failure``, ``_xdot_prev``, ``_history`` and the base's observed
    state)."""

    def __init__(self, n: int, action_size: int, effort_size: int,
                 state_keys: tuple[str, ...], history_shape: tuple[int, int]) -> None:
        self.inner_obs = np.zeros((n, OBSERVATION_SIZE))
        self.t = np.zeros(n)
        self.base = np.zeros((n, 2))
        self.prev_action = np.zeros((n, action_size))
        self.prev_effective = np.zeros((n, effort_size))
        self.agent_steps = np.zeros(n, dtype=np.int64)
        self.failure: list[str | None] = [None] * n
        self.xdot_prev = np.zeros((n, 2))
        self.base_state = {key: np.zeros((n, 2)) for key in state_keys}
        self.history = np.zeros((n, *history_shape))


class _Run:
    """The sums of one agent step's physics steps, per row (the single env's
    ``_PhysicsRun``): physics steps, cost sums, peak force, flags, each row's last
    correction and the inner env's info at the physics step where the row's run ended."""

    def __init__(self, n: int) -> None:
        self.n = np.zeros(n, dtype=np.int64)
        self.track = np.zeros(n)
        self.force = np.zeros(n)
        self.clipped = np.zeros(n)
        self.peak = np.zeros(n)
        self.terminated = np.zeros(n, dtype=bool)
        self.truncated = np.zeros(n, dtype=bool)
        self.residual = np.zeros((n, 2))
        self.base_failed = np.zeros(n, dtype=bool)  # whose base law diverged
        self.info: list[dict[str, Any] | None] = [None] * n


def _inner_info(batch: StepBatch, i: int, failure: str | None) -> dict[str, Any]:
    """Row ``i``'s inner-env ``info`` of the physics step just taken, as the inner env's
    ``step`` builds it (:meth:`ArmContactEnv.step_outputs`)."""
    t, in_contact, saturated, tracking, effort = batch.scalars[i].tolist()
    info = step_info(batch.values[i], t, bool(in_contact), bool(saturated), failure)
    info["reward_tracking"], info["reward_effort"] = tracking, effort
    return info


class ArmResidualVectorEnv(VectorEnv):
    """``num_envs`` residual envs (:class:`ArmResidualEnv` kwargs) stepped as one batch.

    Args:
        num_envs: number of sub-environments (>= 1).
        task: ``"wall"`` or ``"human"`` for every sub-environment, or a mixture: a sequence
            of tasks that sub-environment ``i`` takes ``task[i % len(task)]`` from
            (``("wall", "human")`` alternates them). The tasks share the residual env's
            settings, the base and the time steps, so that one batch steps them all.
        **kwargs: the residual env's keyword arguments (every sub-environment the same).
    """

    metadata = {"autoreset_mode": AutoresetMode.NEXT_STEP, "render_modes": []}

    def __init__(self, num_envs: int = 1, task: str | Sequence[str] = "wall",
                 **kwargs: Any) -> None:
        if not (isinstance(num_envs, (int, np.integer)) and num_envs >= 1):
            raise ValueError(f"num_envs must be an integer >= 1, got {num_envs!r}")
        if kwargs.get("render_mode"):
            raise ValueError(f"render_mode={kwargs['render_mode']!r}: the vectorised residual "
                             f"env does not render; use vectorization_mode='sync'")
        self.num_envs = n = int(num_envs)
        #: keep each row's physics-rate trace of its current episode (:meth:`physics_rollout`)
        self.record = bool(kwargs.pop("record", False))
        tasks = [task] if isinstance(task, str) else list(task)
        if not tasks:
            raise ValueError("task must name a task or be a non-empty sequence of tasks")
        #: each sub-environment's task
        self.tasks = tuple(tasks[i % len(tasks)] for i in range(n))
        self.envs = [ArmResidualEnv(task=t, **kwargs) for t in self.tasks]
        first = self.envs[0]
        for env in self.envs[1:]:
            if (env.episode_steps, env.n_inner, env.inner.dt_physics) != (
                    first.episode_steps, first.n_inner, first.inner.dt_physics):
                raise NotBatchable(f"tasks {first.task!r} and {env.task!r} have different "
                                   f"episode lengths or time steps; one batch cannot step "
                                   f"them")
        reason = batchable(first.inner)
        if reason is not None:
            raise NotBatchable(f"the vectorised residual env cannot batch these environments: "
                             f"{reason}; use vectorization_mode='sync'")
        self.group = BatchedGroup([env.inner for env in self.envs])
        self.controller = None
        if first.controller is not None:
            self.controller = CONTROLLERS[first.base_name].from_env(first.inner,
                                                                    first.base_config)
            try:
                first.controller.row_state([0])
            except NotImplementedError as err:
                raise NotBatchable(f"base={first.base_name!r}: {err}; the vectorised residual "
                                 f"env needs a base with a compiled law (AFFTCFIC) or none; "
                                 f"use vectorization_mode='sync'") from None
            except IndexError:
                pass  # not allocated yet: it exposes its rows
            self.controller.allocate_rows(n)
        self.single_observation_space = first.observation_space
        self.single_action_space = first.action_space
        self.observation_space = batch_space(self.single_observation_space, n)
        self.action_space = batch_space(self.single_action_space, n)
        self.metadata = dict(self.metadata, render_fps=first.metadata["render_fps"])
        self.render_mode = None
        self.spec = None
        self._rows = _Rows(n, first.actions.size, first.actions.effort_size,
                           first.state_keys, first.history.shape)
        target = first.inner.target_impedance
        self._impedance = target.stacked
        # the recording: each row's reset sample, and one entry per physics step for all rows
        # (values, scalars, base command, correction, which rows ran), from which a row's
        # trace is gathered when it is read; entries before every row's episode are dropped
        self._reset_samples: list[tuple[Any, ...] | None] = [None] * n
        self._log: list[tuple[np.ndarray, ...]] = []
        self._log_offset = 0  # the log index of self._log[0]
        self._log_start = np.zeros(n, dtype=np.int64)
        self._autoreset = np.zeros(n, dtype=bool)
        self._obs = np.zeros((n, *first.observation_space.shape), dtype=np.float32)

    # ------------------------------------------------------------------ episodes
    def _begin(self, i: int, seed: int | None, options: dict[str, Any] | None
               ) -> tuple[np.ndarray, dict[str, Any], Any]:
        """Reset sub-environment ``i`` and take its episode into the batch; returns its
        observation, its reset info and its base's row state (to place in the batched
        controller once the row is idle no more)."""
        env = self.envs[i]
        obs, info = env.reset(seed=seed, options=options)
        values = self.group.restart(i)
        if self.record:
            self._reset_samples[i] = (values, float(info["t"]), bool(info["in_contact"]),
                                      bool(info["saturated"]))
            self._log_start[i] = self._log_offset + len(self._log)
        rows = self._rows
        rows.inner_obs[i] = values[:OBSERVATION_SIZE].astype(np.float32)
        rows.t[i] = float(info["t"])
        rows.base[i] = info["base_command"]
        rows.prev_action[i] = 0.0
        rows.prev_effective[i] = 0.0
        rows.agent_steps[i] = 0
        rows.failure[i] = None
        rows.xdot_prev[i] = info["xdot"]
        rows.history[i] = env.history
        base_row = None
        if env.controller is not None:
            base_row = env.controller.row_state([0])
            state = env.controller.internal_state()
            for key in rows.base_state:
                rows.base_state[key][i] = state[key][0]
        return obs, info, base_row

    def _place_controller_rows(self, placed: dict[int, Any]) -> None:
        for i, row in placed.items():
            if row is not None:
                self.controller.set_row_state([i], row)

    def reset(self, *, seed: int | list[int | None] | None = None,
              options: dict[str, Any] | None = None) -> tuple[np.ndarray, dict[str, Any]]:
        """Reset the sub-environments (``seed`` as in gymnasium: an int seeds env ``i``
        with ``seed + i``); ``options`` go to each sub-environment's reset, except
        ``options["reset_mask"]`` (bool, ``(num_envs,)``): reset only those rows."""
        n = self.num_envs
        if seed is None or isinstance(seed, (int, np.integer)):
            seeds = [None if seed is None else int(seed) + i for i in range(n)]
        else:
            seeds = list(seed)
            if len(seeds) != n:
                raise ValueError(f"seed must be an int, None or a list of num_envs = {n} "
                                 f"seeds, got {len(seeds)}")
        options = dict(options) if options else {}
        mask = options.pop("reset_mask", np.ones(n, dtype=bool))
        task_seeds = options.pop("task_seed", None)
        if task_seeds is not None and not isinstance(task_seeds, (list, tuple, np.ndarray)):
            task_seeds = [task_seeds] * n
        if task_seeds is not None and len(task_seeds) != n:
            raise ValueError(f"options['task_seed'] must be one seed or num_envs = {n} seeds, "
                             f"got {len(task_seeds)}")
        if not (isinstance(mask, np.ndarray) and mask.dtype == np.bool_
                and mask.shape == (n,) and mask.any()):
            raise ValueError(f"options['reset_mask'] must be a bool array of shape ({n},) "
                             f"with at least one True entry")
        info: dict[str, Any] = {}
        placed = {}
        for i in np.flatnonzero(mask).tolist():
            row_options = dict(options)
            if task_seeds is not None:
                row_options["task_seed"] = int(task_seeds[i])
            obs, reset_info, placed[i] = self._begin(i, seeds[i], row_options or None)
            self._obs[i] = obs
            info = self._add_info(info, reset_info, i)
        self._place_controller_rows(placed)
        self._autoreset[mask] = False
        return self._obs.copy(), info

    # ------------------------------------------------------------------ stepping
    def step(self, actions: Any) -> tuple[np.ndarray, np.ndarray, np.ndarray, np.ndarray,
                                          dict[str, Any]]:
        """One agent step of every sub-environment (next-step autoreset)."""
        n = self.num_envs
        actions = self._validated(actions)
        info: dict[str, Any] = {}
        placed = {}
        for i in np.flatnonzero(self._autoreset).tolist():
            self._obs[i], reset_info, placed[i] = self._begin(i, None, None)
            info = self._add_info(info, reset_info, i)
        stepping = ~self._autoreset
        rewards = np.zeros(n)
        terminated = np.zeros(n, dtype=bool)
        truncated = np.zeros(n, dtype=bool)
        if stepping.any():
            run, step = self._run_physics_steps(actions, stepping)
            rewards, terminated, truncated, infos = self._score(actions, stepping, run, step)
            self._obs[stepping] = self._observations()[stepping]
            info = self._merge_infos(info, infos, np.flatnonzero(stepping).tolist())
        self._place_controller_rows(placed)
        self._autoreset = terminated | truncated
        return self._obs.copy(), rewards, terminated, truncated, info

    def _validated(self, actions: Any) -> np.ndarray:
        """The actions as float64 in ``[-1, 1]`` (the single env's checks, for all rows)."""
        size = self.single_action_space.shape[0]
        a = np.asarray(actions)
        if a.dtype.kind not in "biuf":
            raise ValueError(f"actions must be real numbers, got dtype {a.dtype}")
        if a.shape != (self.num_envs, size):
            raise ValueError(f"actions must have shape ({self.num_envs}, {size}), got "
                             f"{a.shape}")
        a = a.astype(np.float64)
        if not np.all(np.isfinite(a)):
            rows = np.flatnonzero(~np.isfinite(a).all(axis=1)).tolist()
            raise ValueError(f"actions must be finite (no NaN or inf); rows {rows} are not")
        return np.clip(a, -1.0, 1.0)

    def _run_physics_steps(self, actions: np.ndarray, stepping: np.ndarray) -> tuple[_Run, Any]:
        """The physics steps of one agent step for the ``stepping`` rows (the single env's
        ``_run_physics_steps``, row by row the same numbers)."""
        first, rows, group = self.envs[0], self._rows, self.group
        step = first.actions.begin(actions)
        dt, bound, w = first.inner.dt_physics, first.max_force, first.settings
        run = _Run(self.num_envs)
        running = stepping.copy()
        if first.observe_history:  # a boolean gather and scatter: only if there is a history
            history = rows.history[stepping]
            push_history(history, rows.inner_obs[stepping])
            rows.history[stepping] = history
        last = first.n_inner - 1
        for k in range(first.n_inner):
            residual = step.correction(rows.inner_obs, running)
            command = np.clip(rows.base + residual, -bound, bound)
            batch = group.advance(command, running)
            # copyto with a mask: one pass, where a boolean gather and scatter are two
            np.copyto(run.residual, residual, where=running[:, None])
            run.n += running
            if batch.terminations.any():
                for i in np.flatnonzero(running & batch.terminations).tolist():
                    run.terminated[i] = True
                    rows.failure[i] = batch.failures[i] or "terminated"
                    run.info[i] = _inner_info(batch, i, batch.failures[i])
                running &= ~batch.terminations
            values = batch.values
            add_row_costs(values, COST_COLUMNS, batch.scalars[:, SCALAR_IN_CONTACT], running,
                          batch.scalars[:, SCALAR_T], w.startup_window, self._impedance, dt,
                          w.error_scale, w.force_scale, w.force_weight, w.cost_clip,
                          rows.xdot_prev, run.track, run.force, run.clipped)
            tau_e = values[:, _TAU_E]
            obs = values[:, :OBSERVATION_SIZE].astype(np.float32)
            np.copyto(rows.inner_obs, obs, where=running[:, None])
            np.copyto(rows.t, batch.scalars[:, SCALAR_T], where=running)
            # math.hypot, as the single env takes it (numpy's is the C library's); a row
            # without contact force adds nothing to its peak
            for i in np.flatnonzero(running & tau_e.any(axis=1)).tolist():
                run.peak[i] = max(run.peak[i], math.hypot(tau_e[i, 0], tau_e[i, 1]))
            if self.record:
                self._record(batch, running, command)
            ends = running & (batch.truncations | (k == last))
            if ends.any():
                for i in np.flatnonzero(ends).tolist():
                    run.info[i] = _inner_info(batch, i, None)
            self._base_commands(obs, running, run, batch)
            run.truncated |= running & batch.truncations
            running &= ~batch.truncations
            if not running.any():
                break
        if self.controller is not None and rows.base_state:
            # The adaptive state each row's observation shows: that of its last command (an
            # idle row's controller row is held, so it is still there now)
            state = self.controller.internal_state()
            observed = stepping & ~run.base_failed
            for key, values in rows.base_state.items():
                values[observed] = state[key][observed]
        return run, step

    def _record(self, batch: StepBatch, running: np.ndarray, command: np.ndarray) -> None:
        """One physics step of the recording (the single env's ``_record`` for each running
        row: its step values and flags, and the base command and correction applied)."""
        base = self._rows.base.copy()
        self._log.append((batch.values, batch.scalars, base, command - base, running.copy()))
        drop = int(self._log_start.min()) - self._log_offset
        if drop > 0:
            del self._log[:drop]
            self._log_offset += drop

    def physics_rollout(self, i: int) -> Rollout:
        """Row ``i``'s recorded episode at the physics rate (``record=True``), as the single
        env's :meth:`ArmResidualEnv.physics_rollout`; read it before the row's autoreset."""
        if not self.record or self._reset_samples[i] is None:
            raise RuntimeError("physics_rollout() needs record=True and a reset")
        values, t, in_contact, saturated = self._reset_samples[i]
        zeros = np.zeros(2)
        trace = PhysicsTrace([values], [t], [in_contact], [saturated], [zeros], [zeros])
        for step_values, scalars, base, residual, ran in \
                self._log[int(self._log_start[i]) - self._log_offset:]:
            if ran[i]:
                trace.values.append(step_values[i])
                trace.t.append(float(scalars[i, SCALAR_T]))
                trace.in_contact.append(bool(scalars[i, SCALAR_IN_CONTACT]))
                trace.saturated.append(bool(scalars[i, SCALAR_SATURATED]))
                trace.base_command.append(base[i])
                trace.residual.append(residual[i])
        return trace.rollout(self._rows.failure[i], self.group.dt)

    def _base_commands(self, obs: np.ndarray, running: np.ndarray, run: _Run,
                       batch: StepBatch) -> None:
        """The base's next command for the ``running`` rows (the others keep theirs; their
        controller rows are restored, or replaced at their reset)."""
        if self.controller is None:
            return
        rows = self._rows
        idle = ~running
        feed = obs
        if idle.any():
            feed = obs.copy()
            feed[idle] = rows.inner_obs[idle].astype(np.float32)  # finite, ignored
        before = self.controller.row_state(np.arange(self.num_envs))
        try:
            command, _ = self.controller.predict(feed, episode_start=None)
        except FloatingPointError:
            self.controller.set_row_state(np.arange(self.num_envs), before)
            self._base_failures(feed, running, run, before, batch)
            self.controller.set_row_state(np.arange(self.num_envs), before)
            command, _ = self.controller.predict(feed, episode_start=~running)
        np.copyto(rows.base, command, where=running[:, None])
        idle_rows = np.flatnonzero(idle)
        if idle_rows.size:  # an idle row's law must not advance
            self.controller.set_row_state(idle_rows, tuple(a[idle_rows] for a in before))

    def _base_failures(self, feed: np.ndarray, running: np.ndarray, run: _Run,
                       before: tuple[np.ndarray, ...], batch: StepBatch) -> None:
        """Find the rows whose base law fails, alone in a one-row controller (the single
        env's controller, so its message): they end as the single env ends them."""
        rows = self._rows
        for i in np.flatnonzero(running).tolist():
            alone = self.envs[i].controller
            alone.set_row_state([0], tuple(a[[i]] for a in before))
            try:
                alone.predict(feed[i], episode_start=None)
            except FloatingPointError as err:
                rows.failure[i] = f"base controller diverged: {err}"
                state = alone.internal_state()
                for key, values in rows.base_state.items():
                    values[i] = state[key][0]
                run.terminated[i] = True
                run.base_failed[i] = True
                run.info[i] = _inner_info(batch, i, None)
                running[i] = False

    # ------------------------------------------------------------------ scoring
    def _score(self, actions: np.ndarray, stepping: np.ndarray, run: _Run, step: Any
               ) -> tuple[np.ndarray, np.ndarray, np.ndarray, list[dict[str, Any] | None]]:
        """Each stepped row's reward, flags and ``info`` (the single env's ``step``)."""
        first, rows = self.envs[0], self._rows
        n_rows = np.maximum(run.n, 1)[:, None]
        rows.agent_steps[stepping] += 1
        effective = step.effort(n_rows)
        cost, reward, effort, deviation = agent_step_costs(
            first.settings, first.actions.pulls_to_centre, first.episode_steps,
            rows.agent_steps, n_rows[:, 0], run.track, run.force, run.clipped, run.terminated,
            effective, rows.prev_effective, actions)
        rows.prev_effective[stepping] = effective[stepping]
        rows.prev_action[stepping] = actions[stepping]
        truncated = run.truncated & ~run.terminated
        reported = step.info(n_rows, run.residual)
        infos: list[dict[str, Any] | None] = [None] * self.num_envs
        for i in np.flatnonzero(stepping).tolist():
            infos[i] = agent_step_info(
                run.info[i], rows.base[i], {key: value[i] for key, value in reported.items()},
                run.residual[i], first.max_force, cost[i], effort[i], reward[i], deviation[i],
                run.track[i], run.force[i], n_rows[i, 0], run.peak[i], rows.failure[i])
        return (np.where(stepping, reward, 0.0), run.terminated & stepping,
                truncated & stepping, infos)

    def _merge_infos(self, info: dict[str, Any], infos: list[dict[str, Any] | None],
                     rows: list[int]) -> dict[str, Any]:
        """``VectorEnv._add_info`` of every row's step info, key by key rather than row by
        row (the step infos are flat and share their keys): the same arrays and masks."""
        n = self.num_envs
        for key in infos[rows[0]]:
            values = [infos[i][key] for i in rows]
            array = info.get(key)
            if array is None:
                first = values[0]
                if type(first) in (int, float, bool) or isinstance(first, np.number):
                    array = np.zeros(n, dtype=type(first))
                elif isinstance(first, np.ndarray):
                    array = np.zeros((n, *first.shape), dtype=first.dtype)
                else:
                    array = np.full(n, None, dtype=object)
            if array.dtype == object:
                for i, value in zip(rows, values, strict=True):
                    array[i] = value
            else:
                array[rows] = values
            mask = info.get(f"_{key}", np.zeros(n, dtype=np.bool_))
            mask[rows] = True
            info[key], info[f"_{key}"] = array, mask
        return info

    def _observations(self) -> np.ndarray:
        rows = self._rows
        return self.envs[0].observe(rows.inner_obs, rows.t, rows.base, rows.base_state,
                                    rows.history, rows.prev_action)

    # ------------------------------------------------------------------ the rest
    def call(self, name: str, *args: Any, **kwargs: Any) -> tuple[Any, ...]:
        """``getattr(env, name)(*args, **kwargs)`` (or the attribute) of every
        sub-environment; they hold each episode's start and configuration."""
        return call_each(self.envs, name, args, kwargs)

    def get_attr(self, name: str) -> tuple[Any, ...]:
        return self.call(name)

    def close_extras(self, **kwargs: Any) -> None:
        for env in self.envs:
            env.close()


class ArmWallResidualVectorEnv(ArmResidualVectorEnv):
    """``gym.make_vec("affenv/ArmWallResidual-v0", num_envs)``."""

    def __init__(self, num_envs: int = 1, **kwargs: Any) -> None:
        if "task" in kwargs:
            raise ValueError("task is fixed to 'wall' for ArmWallResidual")
        super().__init__(num_envs, task="wall", **kwargs)


class ArmHumanResidualVectorEnv(ArmResidualVectorEnv):
    """``gym.make_vec("affenv/ArmHumanResidual-v0", num_envs)``."""

    def __init__(self, num_envs: int = 1, **kwargs: Any) -> None:
        if "task" in kwargs:
            raise ValueError("task is fixed to 'human' for ArmHumanResidual")
        super().__init__(num_envs, task="human", **kwargs)
