"""The one scoring path: run a method's episodes under a protocol and collect the records.

Each episode is a job of :mod:`affenv.execution` (``score_episode``: picklable arguments
only, the method resolved by its spec in the worker), so a run goes serial, on local
processes or on Ray, and with a store folder an interrupted run resumes and a method scored
before costs nothing again.
"""

from __future__ import annotations

import dataclasses
import json
from pathlib import Path
from typing import Any

import gymnasium as gym
import numpy as np

from affenv.benchmark.methods import Method, resolve
from affenv.benchmark.protocol import EpisodeRecord, Protocol, get_protocol, score_rollout
from affenv.execution import Execution, Job, run_jobs
from affenv.rollout import Rollout, run_episode


def make_env(env_id: str, kwargs: dict[str, Any]) -> gym.Env:
    """``gym.make(env_id, **kwargs)`` with affenv's IDs registered."""
    import affenv  # noqa: F401  (registers the IDs)

    return gym.make(env_id, **kwargs)


def _completed(rollout: Rollout) -> Rollout:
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


def score_episode(method: str, task: str, preset: str, seed: int, protocol: str = "v1"
                  ) -> dict[str, Any]:
    """One episode of the method ``method`` (a spec of :func:`resolve`) on ``task`` under
    ``preset`` from ``reset(seed)``: its :class:`EpisodeRecord` as a dict (a job)."""
    spec = get_protocol(protocol)
    resolved = resolve(method)
    env_id, kwargs = episode_environment(resolved, task, preset, spec)
    env = make_env(env_id, kwargs)
    try:
        policy = resolved.make(env)
        reset = getattr(policy, "reset", None)
        if callable(reset):
            reset()
        # an env around the task env replays the task env's episode of this seed
        options = None if env_id == task else {"task_seed": seed}
        try:
            episode = run_episode(env, policy, seed=seed, options=options)
        except FloatingPointError as err:  # the policy's own state diverged
            return _diverged(resolved.name, task, preset, seed, spec, err)
        physics = getattr(env.unwrapped, "physics_rollout", None)
        rollout = physics() if env_id != task else _completed(episode)
        record = score_rollout(rollout, env.unwrapped.target_impedance, method=resolved.name,
                               task=task, preset=preset, seed=seed, protocol=spec,
                               wall_seconds=episode.wall_time)
    finally:
        env.close()
    return record.as_dict()


def _diverged(method: str, task: str, preset: str, seed: int, protocol: Protocol,
              err: Exception) -> dict[str, Any]:
    """The record of an episode whose policy raised ``FloatingPointError``: a failure at
    an unknown step, charged as if it failed at the start."""
    return EpisodeRecord(
        protocol=protocol.version, method=method, task=task, preset=preset, seed=seed,
        cost=protocol.failure_cost, cost_tracking=float("nan"), cost_force=float("nan"),
        failure=True, failure_reason=f"policy diverged: {err}", completed_steps=0,
        rms_error_x_after_2s=float("nan"), rms_error_y_after_2s=float("nan"),
        peak_contact_force=float("nan"), impacts=0, contact_time=0.0).as_dict()


def job_name(method: str, task: str, preset: str, seed: int) -> str:
    """A job's name in the sweep and its file in the store."""
    safe = "".join(c if c.isalnum() or c in "-_." else "_" for c in method)
    return f"{safe}__{task.split('/')[-1]}__{preset}__{seed}"


def protocol_jobs(methods: list[str], protocol: Protocol,
                  episodes: list[tuple[str, str, int]]) -> list[Job]:
    """One job per (method, task, preset, seed)."""
    return [Job(job_name(m, task, preset, seed), score_episode,
                {"method": m, "task": task, "preset": preset, "seed": seed,
                 "protocol": protocol.version})
            for m in methods for task, preset, seed in episodes]


def score(methods: list[str], protocol: Protocol, episodes: list[tuple[str, str, int]],
          execution: Execution | None = None, store: Path | None = None
          ) -> list[EpisodeRecord]:
    """Every method (specs of :func:`resolve`) on every episode: the records, in the order
    of ``methods`` then ``episodes``."""
    jobs = protocol_jobs(methods, protocol, episodes)
    done = run_jobs(jobs, execution or Execution(progress=False), store=store,
                    desc=f"protocol {protocol.version}")
    return [EpisodeRecord.from_dict(done[job.name]) for job in jobs]


def write_scores(path: Path, protocol: Protocol, records: list[EpisodeRecord],
                 complete: bool) -> None:
    """``scores.json``: ``{"protocol", "seeds_complete", "records": [...]}`` (NaN as null)."""
    def clean(value: Any) -> Any:
        if isinstance(value, float) and not np.isfinite(value):
            return None
        return value

    payload = {"protocol": protocol.version, "seeds_complete": bool(complete),
               "records": [{k: clean(v) for k, v in r.as_dict().items()} for r in records]}
    path.write_text(json.dumps(payload, indent=1) + "\n")


def read_scores(path: Path) -> tuple[str, bool, list[EpisodeRecord]]:
    """``(protocol, seeds_complete, records)`` of a ``scores.json`` (null as NaN)."""
    data = json.loads(Path(path).read_text())
    if not isinstance(data, dict) or "records" not in data or "protocol" not in data:
        raise ValueError(f"{path}: not a scores.json (needs 'protocol' and 'records')")
    float_fields = {f.name for f in dataclasses.fields(EpisodeRecord) if f.type == "float"}
    records = [EpisodeRecord.from_dict({k: (float("nan") if v is None and k in float_fields
                                            else v) for k, v in r.items()})
               for r in data["records"]]
    return data["protocol"], bool(data.get("seeds_complete")), records
