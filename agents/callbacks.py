"""Model selection on fixed held-out validation seeds during training."""

from __future__ import annotations

from pathlib import Path
from typing import Any

import gymnasium as gym
import numpy as np
from stable_baselines3.common.callbacks import BaseCallback


def episode_cost(env: gym.Env, policy: Any, seed: int) -> tuple[float, bool]:
    """One deterministic episode: the sum of ``info["cost"]`` (the evaluation cost, not the
    clipped training reward) and whether it failed."""
    obs, _ = env.reset(seed=seed)
    total = 0.0
    while True:
        action, _ = policy.predict(obs, deterministic=True)
        obs, _, terminated, truncated, info = env.step(action)
        total += float(info["cost"])
        if terminated or truncated:
            return total, bool(terminated)


class ValidationCostCallback(BaseCallback):
    """Every ``eval_freq`` calls, score the policy on ``seeds`` of ``env`` by the
    *evaluation cost* (``info["cost"]``, what the docs report) and keep the best model.

    Writes ``<log_path>/evaluations.npz`` in :class:`EvalCallback`'s layout (``timesteps``;
    ``results`` = minus each episode's summed cost, so ``-results / agent steps`` is the
    cost per agent step; ``ep_lengths``) and ``<best_model_save_path>/best_model.zip``.
    """

    def __init__(self, env: gym.Env, seeds: Any, eval_freq: int, log_path: str | Path,
                 best_model_save_path: str | Path, verbose: int = 0) -> None:
        super().__init__(verbose)
        self.env = env
        self.seeds = [int(s) for s in seeds]
        if not self.seeds:
            raise ValueError("ValidationCostCallback needs at least one seed")
        self.eval_freq = int(eval_freq)
        self.log_path = Path(log_path)
        self.best_path = Path(best_model_save_path)
        self.best_cost = np.inf
        self.timesteps: list[int] = []
        self.results: list[list[float]] = []

    def evaluate(self) -> float:
        """Mean cost per episode over the seeds; logs it and saves a new best."""
        costs = [episode_cost(self.env, self.model, s)[0] for s in self.seeds]
        self.timesteps.append(int(self.num_timesteps))
        self.results.append([-c for c in costs])
        self.log_path.mkdir(parents=True, exist_ok=True)
        steps = int(self.env.unwrapped.episode_steps)
        np.savez(self.log_path / "evaluations.npz", timesteps=np.array(self.timesteps),
                 results=np.array(self.results),
                 ep_lengths=np.full((len(self.timesteps), len(self.seeds)), steps))
        mean = float(np.mean(costs))
        self.logger.record("eval/validation_cost", mean / steps)
        if mean < self.best_cost:
            self.best_cost = mean
            self.best_path.mkdir(parents=True, exist_ok=True)
            self.model.save(self.best_path / "best_model.zip")
        return mean

    def _on_training_start(self) -> None:
        self.evaluate()  # the starting point: the zero action (the prior)

    def _on_step(self) -> bool:
        if self.eval_freq > 0 and self.n_calls % self.eval_freq == 0:
            self.evaluate()
        return True
