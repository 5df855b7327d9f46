"""The one scoring path: run a method's episodes under a protocol and collect the records.

Each episode is a job of :mod:`affenv.util.execution` (``score_episode``: picklable arguments
only, the method resolved by its spec in the worker), or, for a method that acts on
batches, each run of up to :data:`BATCH_SIZE` seeds of a preset (``score_batch``: side by
side in the task's native vector env, the same records). So a run goes serial, on local
processes or on Ray, and with a store folder an interrupted run resumes and a method scored
before costs nothing again. :func:`run_policy_episode` is the one episode runner of every
scoring command (the protocol, ``affenv-eval``'s tables, the residual comparison).
"""

from __future__ import annotations

import dataclasses
from pathlib import Path
from typing import Any

import gymnasium as gym
import numpy as np

from affenv.benchmark.methods import Method, resolve
from affenv.benchmark.protocol import (
    COMPONENTS,
    EpisodeRecord,
    Protocol,
    get_protocol,
    score_rollout,
)
from affenv.envs.batched import NotBatchable
from affenv.envs.rollout import PolicyDiverged, Rollout, run_batch, run_episode
from affenv.util.execution import Execution, Job, run_jobs


def make_env(env_id: str, kwargs: dict[str, Any]) -> gym.Env:
    """``gym.make(env_id, **kwargs)`` with affenv's IDs registered."""
    import affenv  # noqa: F401  (registers the IDs)

    return gym.make(env_id, **kwargs)


def without_failing_step(rollout: Rollout) -> Rollout:
    """The trace without the step that failed (a task env records it, with its last finite
    values; the protocol charges it as not completed, as a residual env's trace leaves it)."""
    if rollout.failure is None:
        return rollout
    cut = slice(0, len(rollout.t) - 1)
    return dataclasses.replace(rollout, t=rollout.t[cut],
                               signals={k: v[cut] for k, v in rollout.signals.items()})


def episode_environment(method: Method, task: str, preset: str, protocol: Protocol
                        ) -> tuple[str, dict[str, Any]]:
    """``(env_id, kwargs)`` of ``method``'s environment for one episode of ``preset``."""
    env_id, kwargs = method.environment(task)
    kwargs = {**kwargs, **protocol.env_kwargs(preset)}
    if env_id != task:  # a residual env: the physics-rate trace is its recording
        kwargs["record"] = True
    return env_id, kwargs


@dataclasses.dataclass(frozen=True)
class MethodEpisode:
    """One episode of a method: ``episode`` as :func:`affenv.envs.rollout.run_episode` records
    it (one sample per env step, the policy's diagnostics, rewards, ``info_sums``),
    ``physics`` the physics-rate trace of the completed steps (the residual env's recording,
    or the task env's episode without a failing step), and the target impedance."""

    episode: Rollout
    physics: Rollout
    impedance: Any


def run_policy_episode(env: gym.Env, policy: Any, seed: int | None,
                       options: dict[str, Any] | None = None,
                       sum_info: tuple[str, ...] = ()) -> MethodEpisode:
    """The one episode runner of every scoring command: ``policy`` in ``env`` from
    ``reset(seed, options)`` (the policy's own ``reset()`` first, if it has one). Raises
    :class:`~affenv.envs.rollout.PolicyDiverged` if the policy's own state diverged."""
    reset = getattr(policy, "reset", None)
    if callable(reset):
        reset()
    episode = run_episode(env, policy, seed=seed, options=options, sum_info=sum_info)
    unwrapped = env.unwrapped
    recorded = getattr(unwrapped, "record", False)
    physics = unwrapped.physics_rollout() if recorded else without_failing_step(episode)
    return MethodEpisode(episode, physics, unwrapped.target_impedance)


def run_method_episode(method: Method, env_id: str, kwargs: dict[str, Any], seed: int,
                       options: dict[str, Any] | None = None,
                       sum_info: tuple[str, ...] = ()) -> MethodEpisode:
    """:func:`run_policy_episode` of ``method``'s policy in a fresh ``env_id(**kwargs)``."""
    env = make_env(env_id, kwargs)
    try:
        return run_policy_episode(env, method.make(env), seed, options, sum_info)
    finally:
        env.close()


def score_episode(method: str, task: str, preset: str, seed: int, protocol: str = "v1",
                  scenario: dict[str, Any] | None = None) -> dict[str, Any]:
    """One episode of the method ``method`` (a spec of :func:`resolve`) on ``task`` under
    ``preset`` from ``reset(seed)``: its :class:`EpisodeRecord` as a dict (a job).
    ``scenario`` (a dict of scenario parameters, as ``info["scenario"]``) pins the episode's
    scenario instead of drawing it from ``preset``; the rest of the episode (noise, start,
    human pushes) is still drawn from ``seed``. The protocol never pins one; studies of
    one scenario under fresh draws do."""
    spec = get_protocol(protocol)
    resolved = resolve(method)
    env_id, kwargs = episode_environment(resolved, task, preset, spec)
    options: dict[str, Any] = {} if scenario is None else {"scenario": scenario}
    if env_id != task:  # an env around the task env replays the task env's episode
        options["task_seed"] = seed
    options = options or None
    try:
        run = run_method_episode(resolved, env_id, kwargs, seed, options)
    except PolicyDiverged as err:  # the policy's own state diverged
        return _diverged(resolved.name, task, preset, seed, spec, err)
    return score_rollout(run.physics, run.impedance, method=resolved.name, task=task,
                         preset=preset, seed=seed, protocol=spec,
                         wall_seconds=run.episode.wall_time).as_dict()


def score_batch(method: str, task: str, preset: str, seeds: list[int],
                protocol: str = "v1") -> list[dict[str, Any]]:
    """The episodes of ``seeds`` run side by side in the task's native vector env (a job):
    the same records as :func:`score_episode` for each seed (tested), for a method that
    acts on batches (``Method.batched``) in the task env. Each row's trace ends at its
    first termination or truncation (the vector env's autoreset after it is not used)."""
    from affenv.envs.rollout import RECORDED_FLAGS, RECORDED_KEYS

    spec = get_protocol(protocol)
    resolved = resolve(method)
    if not resolved.batched:
        raise ValueError(f"method {resolved.name!r} does not act on batches")
    if resolved.env_for is not None:
        return _score_wrapped_batch(resolved, task, preset, seeds, spec)
    venv = gym.make_vec(task, num_envs=len(seeds), vectorization_mode="vector_entry_point",
                        **spec.env_kwargs(preset))
    keys = ("t", *RECORDED_KEYS, *RECORDED_FLAGS)
    trace: dict[str, list] = {k: [] for k in keys}

    def record(info: dict[str, Any]) -> None:
        for k in keys:
            trace[k].append(np.array(info[k]))

    try:
        run = run_batch(venv, resolved.make(venv), seeds, on_step=record)
        impedance = venv.unwrapped.get_attr("target_impedance")[0]
    except PolicyDiverged:
        # the policy's own state diverged on some row of the batch: which one, and the
        # others' records, come from one episode at a time
        return _one_at_a_time(method, task, preset, seeds, protocol)
    finally:
        venv.close()
    stacked = {k: np.stack(v, axis=1) for k, v in trace.items()}  # (n, steps + 1, ...)
    records = []
    for i, seed in enumerate(seeds):
        rows = slice(0, int(run.steps[i]) + 1)
        rollout = Rollout(t=stacked["t"][i, rows],
                          signals={k: stacked[k][i, rows] for k in keys if k != "t"},
                          failure=run.failures[i], dt=spec.dt)
        records.append(score_rollout(without_failing_step(rollout), impedance, method=resolved.name,
                                     task=task, preset=preset, seed=int(seed), protocol=spec,
                                     wall_seconds=run.wall_time).as_dict())
    return records


def _one_at_a_time(method: str, task: str, preset: str, seeds: list[int], protocol: str
                   ) -> list[dict[str, Any]]:
    """The fallback of a batch: :func:`score_episode` for each seed."""
    return [score_episode(method, task, preset, int(s), protocol) for s in seeds]


def _score_wrapped_batch(method: Method, task: str, preset: str, seeds: list[int],
                         protocol: Protocol) -> list[dict[str, Any]]:
    """:func:`score_batch` for a method acting in an env around the task env (a residual
    env): its native vector env side by side (``gym.make_vec``, recording each row's
    physics-rate trace), each row the task env's episode of its seed (``task_seed``). The
    policy is asked row by row, as a single episode asks it: a torch policy's output for a
    batch may differ in its last float32 bit from its output for one observation, and
    the records must be :func:`score_episode`'s (tested). Falls back to one episode at a
    time where the env has no batched path."""
    env_id, kwargs = episode_environment(method, task, preset, protocol)
    n = len(seeds)
    try:
        venv = gym.make_vec(env_id, num_envs=n, vectorization_mode="vector_entry_point",
                            **kwargs)
    except NotBatchable:  # e.g. a base without per-row state: no batched path
        return _one_at_a_time(method.name, task, preset, seeds, protocol.version)
    physics: dict[int, Rollout] = {}

    def keep_trace(i: int) -> None:  # the row's recording, before its autoreset drops it
        physics[i] = venv.unwrapped.physics_rollout(i)

    try:
        policy = method.make(venv)
        reset = getattr(policy, "reset", None)
        if callable(reset):
            reset()
        seeds = [int(s) for s in seeds]
        run = run_batch(venv, policy, seeds, {"task_seed": seeds}, row_by_row=True,
                        on_end=keep_trace)
        impedance = venv.unwrapped.get_attr("target_impedance")[0]
    except PolicyDiverged:  # the policy's own state diverged: one at a time
        return _one_at_a_time(method.name, task, preset, seeds, protocol.version)
    finally:
        venv.close()
    return [score_rollout(physics[i], impedance, method=method.name, task=task,
                          preset=preset, seed=seed, protocol=protocol,
                          wall_seconds=run.wall_time).as_dict() for i, seed in enumerate(seeds)]


def _diverged(method: str, task: str, preset: str, seed: int, protocol: Protocol,
              err: Exception) -> dict[str, Any]:
    """The record of an episode whose policy raised ``FloatingPointError``: a failure at
    an unknown step, charged as if it failed at the start (every step not completed)."""
    nan = float("nan")
    parts: dict[str, float] = {}
    if protocol.has_components:
        parts = {f"cost_{name}": 0.0 for name in COMPONENTS}
        parts.update(cost_failure=protocol.failure_cost, cost_resolution=protocol.cost_floor,
                     cost_startup=0.0, time_above_force_limit=0.0)
    return EpisodeRecord(
        protocol=protocol.version, method=method, task=task, preset=preset, seed=seed,
        cost=protocol.failure_cost + protocol.cost_floor, cost_tracking=nan, cost_force=nan,
        failure=True, failure_reason=f"policy diverged: {err}", completed_steps=0,
        rms_error_x_after_2s=nan, rms_error_y_after_2s=nan, peak_contact_force=nan,
        impacts=0, contact_time=0.0, **parts).as_dict()


def job_name(method: str, task: str, preset: str, seed: int) -> str:
    """A job's name in the sweep and its file in the store."""
    safe = "".join(c if c.isalnum() or c in "-_." else "_" for c in method)
    return f"{safe}__{task.split('/')[-1]}__{preset}__{seed}"


#: seeds per job of a method that acts on batches: a preset's 100 seeds in 4 jobs
BATCH_SIZE = 25


def protocol_jobs(methods: list[str], protocol: Protocol,
                  episodes: list[tuple[str, str, int]], batch_size: int = BATCH_SIZE
                  ) -> list[Job]:
    """The jobs of ``methods`` on ``episodes``: per (method, task, preset) runs of up to
    ``batch_size`` seeds (:func:`score_batch`) for a method that acts on batches, one job
    per episode (:func:`score_episode`) otherwise."""
    jobs = []
    for spec in methods:
        method = resolve(spec)
        if not method.batched or batch_size < 2:
            jobs += [Job(job_name(spec, task, preset, seed), score_episode,
                         {"method": spec, "task": task, "preset": preset, "seed": seed,
                          "protocol": protocol.version})
                     for task, preset, seed in episodes]
            continue
        strata: dict[tuple[str, str], list[int]] = {}
        for task, preset, seed in episodes:
            strata.setdefault((task, preset), []).append(seed)
        for (task, preset), seeds in strata.items():
            for k in range(0, len(seeds), batch_size):
                chunk = seeds[k:k + batch_size]
                jobs.append(Job(job_name(spec, task, preset, chunk[0]) + f"-{chunk[-1]}",
                                score_batch, {"method": spec, "task": task, "preset": preset,
                                              "seeds": chunk, "protocol": protocol.version}))
    return jobs


def score(methods: list[str], protocol: Protocol, episodes: list[tuple[str, str, int]],
          execution: Execution | None = None, store: Path | None = None,
          batch_size: int = BATCH_SIZE) -> list[EpisodeRecord]:
    """Every method (specs of :func:`resolve`) on every episode: the records, in the order
    of ``methods`` then ``episodes`` (the same whatever ``batch_size``)."""
    jobs = protocol_jobs(methods, protocol, episodes, batch_size)
    done = run_jobs(jobs, execution or Execution(progress=False), store=store,
                    desc=f"protocol {protocol.version}")
    found: dict[tuple[str, str, str, int], dict[str, Any]] = {}
    for job in jobs:
        result = done[job.name]
        for values in result if isinstance(result, list) else [result]:
            found[(job.kwargs["method"], values["task"], values["preset"], values["seed"])] = \
                values
    return [EpisodeRecord.from_dict(found[(m, *episode)]) for m in methods
            for episode in episodes]
