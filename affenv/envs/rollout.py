"""Run a policy for one episode and record what happened.

Any object with the stable-baselines3 signature
``predict(observation, state=None, episode_start=None, deterministic=True)`` works: the
baselines, a trained SB3 model, or a wrapper. :func:`run_episode` records the
environment's float64 ``info`` quantities at every step, plus the internal signals a
policy exposes in an optional ``last`` dict of arrays of shape ``(n_envs, k)`` (for example
the AFFTCFIC's virtual control ``alpha`` and filtered ``x_1c``); the first row is kept.
:func:`run_batch` is the same loop on a vector env, one episode per row.
"""

from __future__ import annotations

import time
from dataclasses import dataclass, field
from typing import Any, Protocol

import gymnasium as gym
import numpy as np

# Per-step info entries recorded (float64 arrays of shape (2,) unless noted).
RECORDED_KEYS = ("x", "xdot", "x_r", "xdot_r", "xddot_r", "x_d", "xdot_d", "xddot_d",
                 "tau_e", "tau", "torque", "q", "qdot")
RECORDED_FLAGS = ("in_contact", "saturated")


class Policy(Protocol):
    """What the episode runner and the benchmark drive: stable-baselines3's ``predict``;
    ``episode_start`` is True on an episode's first step (SB3's ``evaluate_policy``)."""

    def predict(self, observation: np.ndarray, state: Any = None,
                episode_start: np.ndarray | None = None,
                deterministic: bool = True) -> tuple[np.ndarray, Any]: ...


@dataclass
class Rollout:
    """One episode: arrays of shape (steps + 1, ...) from reset to the last step.

    Attributes:
        t: time of each sample in s.
        signals: the info quantities of :data:`RECORDED_KEYS` and flags, stacked.
        diagnostics: per-step signals the policy exposed (length steps; may be empty).
        reward: reward of each step (length steps).
        failure: the environment's failure reason, or ``None``.
        wall_time: wall-clock seconds spent in ``predict`` and ``step``.
        dt: duration of one environment step in s.
        info_sums: the sums over the steps of the ``info`` entries asked for
            (:func:`run_episode`'s ``sum_info``), added in step order.
        reset_info: the ``info`` of the reset.
    """

    t: np.ndarray
    signals: dict[str, np.ndarray]
    diagnostics: dict[str, np.ndarray] = field(default_factory=dict)
    reward: np.ndarray = field(default_factory=lambda: np.zeros(0))
    failure: str | None = None
    wall_time: float = 0.0
    dt: float = 1e-3
    info_sums: dict[str, float] = field(default_factory=dict)
    reset_info: dict[str, Any] = field(default_factory=dict)

    def __getitem__(self, key: str) -> np.ndarray:
        return self.signals[key]

    @property
    def simulated_time(self) -> float:
        return float(self.t[-1] - self.t[0])


class PolicyDiverged(FloatingPointError):
    """The policy's ``predict`` raised ``FloatingPointError`` (its own state diverged): the
    one floating-point error a scorer turns into a failed episode. The same error from the
    environment's ``step`` is not this: it propagates as what it is, a bug."""


def _diagnostics(policy: Any) -> dict[str, np.ndarray] | None:
    last = getattr(policy, "last", None)
    if not isinstance(last, dict):
        return None
    rows = {}
    for key, value in last.items():  # per step: conversions only where needed
        if not (type(value) is np.ndarray and value.dtype == np.float64):
            value = np.array(value, dtype=float)
        if value.ndim == 2:
            rows[key] = value[0]
    return rows


def run_episode(env: gym.Env, policy: Policy, seed: int | None = None,
                options: dict[str, Any] | None = None, max_steps: int | None = None,
                sum_info: tuple[str, ...] = ()) -> Rollout:
    """Run ``policy`` on ``env`` from ``reset(seed, options)`` until the episode ends: the
    one episode loop of every command.

    The policy's ``predict`` receives each observation with ``episode_start`` set on the
    first step, as in stable-baselines3's ``evaluate_policy``. The ``info`` entries named in
    ``sum_info`` are summed over the steps (``Rollout.info_sums``). A
    ``FloatingPointError`` of ``predict`` is raised as :class:`PolicyDiverged`.
    """
    obs, info = env.reset(seed=seed, options=options)
    reset_info = info
    sums = dict.fromkeys(sum_info, 0.0)
    records: dict[str, list] = {k: [info[k]] for k in RECORDED_KEYS + RECORDED_FLAGS}
    times = [info["t"]]
    diags: dict[str, list] = {}
    rewards: list[float] = []
    state = None
    episode_start = np.array([True])
    wall = 0.0
    steps = 0
    failure = None
    while True:
        t0 = time.perf_counter()
        try:
            action, state = policy.predict(obs, state=state, episode_start=episode_start,
                                           deterministic=True)
        except FloatingPointError as err:
            raise PolicyDiverged(f"at step {steps + 1}: {err}") from err
        obs, reward, terminated, truncated, info = env.step(action)
        wall += time.perf_counter() - t0
        episode_start = np.array([False])
        for k in RECORDED_KEYS + RECORDED_FLAGS:
            records[k].append(info[k])
        times.append(info["t"])
        rewards.append(reward)
        for k in sums:
            sums[k] += info[k]
        d = _diagnostics(policy)
        if d:
            for k, v in d.items():
                diags.setdefault(k, []).append(v)
        steps += 1
        if terminated or truncated or (max_steps is not None and steps >= max_steps):
            failure = info.get("failure")
            break
    signals = {k: np.array(v, dtype=float if k in RECORDED_KEYS else bool)
               for k, v in records.items()}
    return Rollout(
        t=np.array(times),
        signals=signals,
        diagnostics={k: np.array(v) for k, v in diags.items()},
        reward=np.array(rewards),
        failure=failure,
        wall_time=wall,
        dt=float(env.unwrapped.dt),
        info_sums=sums,
        reset_info=reset_info,
    )


@dataclass
class BatchRun:
    """What :func:`run_batch` saw: each row's env steps to the end of its first episode,
    its failure reason (``info["failure"]`` on termination, else ``None``) and the
    wall-clock seconds per row spent in ``predict`` and ``step``."""

    steps: np.ndarray
    failures: list[str | None]
    wall_time: float


def run_batch(venv: gym.vector.VectorEnv, policy: Policy, seeds: Any,
              options: dict[str, Any] | None = None, *, row_by_row: bool = False,
              on_step: Any = None, on_end: Any = None) -> BatchRun:
    """:func:`run_episode` on a vector env: the rows reset with ``seeds`` (and ``options``)
    and stepped together until each row's first episode has ended (the autoreset after it
    is not used).

    ``policy.predict`` sees the batch of observations, or with ``row_by_row`` one row at a
    time as a single episode would (a torch policy's output for a batch may differ in its
    last float32 bit from its output for one observation). ``on_step(info)`` is called
    with the reset's and every step's ``info``, ``on_end(i)`` when row ``i``'s episode has
    ended (before the next step). A ``FloatingPointError`` of ``predict`` is raised as
    :class:`PolicyDiverged`.
    """
    n = len(seeds)
    obs, info = venv.reset(seed=[int(s) for s in seeds], options=options)
    if on_step is not None:
        on_step(info)
    ended = np.full(n, -1)
    failures: list[str | None] = [None] * n
    steps, first = 0, True
    t0 = time.perf_counter()
    while (ended < 0).any():
        try:
            if row_by_row:
                start = np.array([first])
                action = np.stack([policy.predict(row, state=None, episode_start=start,
                                                  deterministic=True)[0] for row in obs])
            else:
                action, _ = policy.predict(obs, state=None, episode_start=np.full(n, first),
                                           deterministic=True)
        except FloatingPointError as err:
            raise PolicyDiverged(f"at step {steps + 1}: {err}") from err
        obs, _, terminated, truncated, info = venv.step(action)
        first = False
        steps += 1
        if on_step is not None:
            on_step(info)
        for i in np.flatnonzero((terminated | truncated) & (ended < 0)).tolist():
            ended[i] = steps
            failures[i] = info["failure"][i] if terminated[i] and "failure" in info else None
            if on_end is not None:
                on_end(i)
    return BatchRun(ended, failures, (time.perf_counter() - t0) / n)
