"""Score residual agents and the base controller on the same scenario seeds.

Every policy runs inside the residual environment (the base alone is the same env with
``base_only=True``), with ``record=True`` so that the
physics-rate episode is scored by :func:`affenv.benchmark.metrics.episode_metrics`, exactly as
``affenv-eval`` scores the baselines. The headline score is the episode's mean evaluation
cost per agent step (``info["cost"]``), failures included.
"""

from __future__ import annotations

import math
from typing import Any

import gymnasium as gym
import numpy as np

from affenv.benchmark.metrics import episode_metrics, trace_step_costs
from affenv.benchmark.protocol import episode_cost
from affenv.benchmark.scoring import run_policy_episode
from affenv.envs.rollout import Rollout
from affenv.util.statistics import aggregate, paired_difference
from agents.residual_env import ArmResidualEnv

#: held-out test scenarios: reset seeds never used in training (training uses seeds
#: below TRAIN_SEED_LIMIT); each preset of PRESET_NAMES is scored on them.
TEST_SEEDS = tuple(range(10_000, 10_020))
#: validation scenarios for the EvalCallback (model selection), disjoint from TEST_SEEDS
VALIDATION_SEEDS = tuple(range(20_000, 20_100))
TRAIN_SEED_LIMIT = 10_000
#: the scenario distributions every comparison is reported on
PRESET_NAMES = ("train", "nominal", "easy", "medium", "hard")


def rollout_cost(rollout: Rollout, env: ArmResidualEnv) -> dict[str, float]:
    """Mean tracking and force cost over the physics steps of a recorded episode, the
    reward's terms recomputed from the recording (they match the reward to rounding), by
    the protocol's :func:`affenv.benchmark.metrics.trace_step_costs` at the env's scales."""
    track, force = trace_step_costs(rollout, env.target_impedance, env.settings.error_scale,
                                    env.settings.force_scale)
    return {"cost_tracking": float(np.mean(track)), "cost_force": float(np.mean(force))}


def residual_share(rollout: Rollout) -> float:
    """``sum |residual| / (sum |base| + sum |residual|)`` over the physics steps (0 for the
    base alone, 1 without a base)."""
    base = np.linalg.norm(rollout.diagnostics["base_command"], axis=1).sum()
    res = np.linalg.norm(rollout.diagnostics["residual"], axis=1).sum()
    total = base + res
    return float(res / total) if total > 0 else 0.0


def run_scored_episode(env: gym.Env, policy: Any, seed: int | None,
                       options: dict[str, Any] | None = None) -> dict[str, Any]:
    """One deterministic episode of ``policy`` (the benchmark's episode runner,
    :func:`affenv.benchmark.scoring.run_policy_episode`) in a residual env made with
    ``record=True``: the episode metrics, the cost (the mean of
    ``info["cost"]`` per agent step, failures included), the benchmark's cost of the same
    physics-rate trace (``benchmark_cost``: protocol v1's
    :func:`affenv.benchmark.protocol.episode_cost`, without the correction-effort term),
    the return, the residual share and the scenario."""
    unwrapped: ArmResidualEnv = env.unwrapped
    if not unwrapped.record:
        raise ValueError("run_scored_episode needs a residual env made with record=True")
    run = run_policy_episode(env, policy, seed, options, sum_info=("cost",))
    episode, rollout = run.episode, run.physics
    ret = 0.0
    for reward in episode.reward:  # in step order
        ret += float(reward)
    m = episode_metrics(rollout, unwrapped.target_impedance)
    m.update(rollout_cost(rollout, unwrapped))
    m["return"] = ret
    m["cost"] = episode.info_sums["cost"] / unwrapped.episode_steps
    m["benchmark_cost"] = episode_cost(rollout, unwrapped.target_impedance).cost
    m["residual_share"] = residual_share(rollout)
    m["seed"] = seed
    m["scenario"] = episode.reset_info.get("scenario", {})
    return m


def paired_values(candidate: list[dict], reference: list[dict], key: str
                  ) -> tuple[list[float], list[float]]:
    """``key`` of ``candidate`` and of ``reference`` on the seeds both have, in the
    candidate's order (NaN where an entry lacks ``key``: results written before it)."""
    by_seed = {r["seed"]: r.get(key, math.nan) for r in reference}
    pairs = [(c.get(key, math.nan), by_seed[c["seed"]]) for c in candidate
             if c["seed"] in by_seed]
    return [a for a, _ in pairs], [b for _, b in pairs]


def paired_comparison(candidate: list[dict], reference: list[dict], key: str = "cost"
                      ) -> dict[str, float]:
    """Paired difference ``candidate - reference`` of ``key`` over the same seeds
    (:func:`affenv.util.statistics.paired_difference`): mean, 95 % Student-t half-width, the
    win rate (share of seeds where the candidate is lower, ties counting half), the ties
    and n."""
    d = paired_difference(*paired_values(candidate, reference, key))
    return {"mean_diff": d["mean"], "ci95": d["ci95"], "win_rate": d["win_rate"],
            "ties": d["ties"], "n": d["n"]}


#: the metrics a residual comparison summarises over seeds (affenv.util.statistics.aggregate)
SUMMARY_KEYS = ("cost", "benchmark_cost", "cost_tracking", "cost_force", "rms_error_x",
                "rms_error_y", "rms_error_x_after_2s", "rms_error_y_after_2s", "peak_contact_force",
                "rms_impedance_residual", "rms_control", "residual_share")


def evaluate_on_seeds(env_kwargs: dict[str, Any], policy: Any, seeds: Any,
                      scenario: str = "train", env_id: str = "affenv/ArmWallResidual-v0",
                      progress: bool = False, desc: str = "eval") -> dict[str, Any]:
    """Score ``policy`` in the residual env ``env_id(**env_kwargs, scenario=scenario)`` on
    the reset ``seeds``: ``{"per_seed": [...], "summary": {...}}``."""
    from tqdm import tqdm

    kwargs = {k: v for k, v in env_kwargs.items() if k not in ("scenario", "record")}
    env = gym.make(env_id, scenario=scenario, record=True, **kwargs)
    per_seed = [run_scored_episode(env, policy, int(s))
                for s in tqdm(list(seeds), desc=desc, disable=not progress)]
    env.close()
    return {"per_seed": per_seed, "summary": aggregate(per_seed, SUMMARY_KEYS)}


def base_kwargs_of(env_kwargs: dict[str, Any]) -> dict[str, Any]:
    """The kwargs of the same residual env with the base alone (``base_only=True``); for
    an env without a base (learning from scratch) the base is the benchmark's, AFFTCFIC."""
    kwargs = {**env_kwargs, "base_only": True}
    if kwargs.get("base", "AFFTCFIC") is None:
        kwargs["base"] = "AFFTCFIC"
    return kwargs
