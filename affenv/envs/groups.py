"""The sub-environments a vector env steps in one process, as one group.

A group holds ``envs`` and the values row (:data:`affenv.parts.record.VALUE_KEYS`) each returned
last, and steps them with gymnasium's next-step autoreset: the rows that ended at the last
call are reset instead of stepped. :class:`SubEnvGroup` is that protocol, written once;
how the rows are stepped is a subclass's :meth:`~SubEnvGroup.advance` and how a reset row
is taken over its :meth:`~SubEnvGroup.restart`: :class:`EnvGroup` steps each
sub-environment itself, :class:`affenv.envs.batched.BatchedGroup` every arm in one world.
"""

from __future__ import annotations

from typing import Any

import numpy as np

from affenv.envs.arm_env import ArmContactEnv
from affenv.parts.record import N_VALUES, STEP_SCALARS, StepBatch, failed_step_values, pack_values

# Bytes per row of a (k, N_VALUES) float64 batch: where pack_values writes row i.
_ROW_BYTES = N_VALUES * np.dtype(np.float64).itemsize


def call_each(envs: list[Any], name: str, args: tuple = (), kwargs: dict[str, Any] | None = None
              ) -> tuple[Any, ...]:
    """``getattr(env, name)(*args, **kwargs)`` for every env, or the attribute itself where it
    is not callable: ``SyncVectorEnv.call``'s rule, for every vector env of the package."""
    out = []
    for env in envs:
        attr = getattr(env, name)
        out.append(attr(*args, **(kwargs or {})) if callable(attr) else attr)
    return tuple(out)


class SubEnvGroup:
    """Reset, step with next-step autoreset, render, call, set and close ``envs``; a
    subclass steps the active rows (:meth:`advance`) and takes over a reset row
    (:meth:`restart`)."""

    def __init__(self, envs: list[ArmContactEnv]) -> None:
        self.envs = envs
        self.n = len(envs)
        self.autoreset = np.zeros(self.n, dtype=bool)
        self.values = np.array([env.state_values() for env in envs])

    def restart(self, i: int) -> np.ndarray:
        """Take over sub-environment ``i``'s episode after its reset; returns its values
        row, now also row ``i`` of :attr:`values`."""
        values = np.array(self.envs[i].state_values())
        # a new array: the last batch returned (and the info built on it) views the old one
        self.values = self.values.copy()
        self.values[i] = values
        return values

    def advance(self, actions: np.ndarray, active: np.ndarray) -> StepBatch:
        """One environment step of the ``active`` rows; the others keep their values."""
        raise NotImplementedError

    def reset(self, seeds: list[int | None], options: dict[str, Any] | None,
              mask: np.ndarray | None) -> StepBatch:
        n = self.n
        reset_infos = []
        for i, env in enumerate(self.envs):
            if mask is None or mask[i]:
                _, info = env.reset(seed=seeds[i], options=None if options is None
                                    else dict(options))
                self.restart(i)
                reset_infos.append((i, info))
                self.autoreset[i] = False
        return StepBatch(self.values.copy(), np.zeros(n), np.zeros(n, dtype=bool),
                         np.zeros(n, dtype=bool), np.zeros((n, len(STEP_SCALARS))), [None] * n,
                         np.zeros(n, dtype=bool), reset_infos)

    def step(self, actions: np.ndarray) -> StepBatch:
        """One environment step of every sub-environment (next-step autoreset: the rows
        that ended at the last call are reset instead)."""
        reset_infos = []
        for i in np.flatnonzero(self.autoreset).tolist():
            _, info = self.envs[i].reset()
            self.restart(i)
            reset_infos.append((i, info))
        batch = self.advance(actions, ~self.autoreset)
        batch.reset_infos = reset_infos
        self.autoreset = batch.terminations | batch.truncations
        return batch

    def render(self) -> tuple[Any, ...]:
        return tuple(env.render() for env in self.envs)

    def call(self, name: str, args: tuple, kwargs: dict[str, Any]) -> tuple[Any, ...]:
        return call_each(self.envs, name, args, kwargs)

    def set_attr(self, name: str, values: list[Any]) -> None:
        for env, value in zip(self.envs, values, strict=True):
            setattr(env, name, value)

    def close(self) -> None:
        for env in self.envs:
            env.close()


class EnvGroup(SubEnvGroup):
    """Sub-environments stepped one after the other, each by its own
    :meth:`ArmContactEnv.advance` (every environment the batched path does not cover)."""

    def advance(self, actions: np.ndarray, active: np.ndarray) -> StepBatch:
        n = self.n
        values = self.values.copy()
        rewards = np.zeros(n)
        terminations = np.zeros(n, dtype=bool)
        truncations = np.zeros(n, dtype=bool)
        scalars = np.zeros((n, len(STEP_SCALARS)))
        failures: list[str | None] = [None] * n
        previous = self.values
        for i in np.flatnonzero(active).tolist():
            env = self.envs[i]
            record = env.advance(actions[i])
            rewards[i] = record.reward
            if record.values is None:  # failed: the last finite observation, finite info
                values[i] = env.state_values()
                failed_step_values(values[i], previous[i])
            else:
                pack_values(values, i * _ROW_BYTES, *record.values)
            if env.render_mode == "human":
                env.render()
            failures[i] = record.failure
            terminations[i] = record.terminated
            truncations[i] = record.truncated
            scalars[i] = (record.t, record.in_contact, record.saturated,
                          record.reward_tracking, record.reward_effort)
        self.values = values
        return StepBatch(values, rewards, terminations, truncations, scalars, failures,
                         active.copy(), [])
