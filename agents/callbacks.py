"""Evaluation on a fixed list of held-out scenario seeds during training."""

from __future__ import annotations

from typing import Any

import gymnasium as gym
from stable_baselines3.common.callbacks import EvalCallback


class SeedCycle(gym.Wrapper):
    """Resets through a fixed list of seeds, ignoring the seed it is given; every
    evaluation restarts the list (:meth:`restart_seeds`), so each one sees the same
    scenarios."""

    def __init__(self, env: gym.Env, seeds: Any) -> None:
        super().__init__(env)
        self.seeds = [int(s) for s in seeds]
        if not self.seeds:
            raise ValueError("SeedCycle needs at least one seed")
        self._next = 0

    def restart_seeds(self) -> None:
        self._next = 0

    def reset(self, *, seed: int | None = None, options: dict[str, Any] | None = None):
        seed = self.seeds[self._next % len(self.seeds)]
        self._next += 1
        return self.env.reset(seed=seed, options=options)


class HeldOutEvalCallback(EvalCallback):
    """:class:`EvalCallback` whose evaluations all start at the first held-out seed (the
    eval env's envs must be wrapped in :class:`SeedCycle`)."""

    def _on_step(self) -> bool:
        if self.eval_freq > 0 and self.n_calls % self.eval_freq == 0:
            self.eval_env.env_method("restart_seeds")
        return super()._on_step()
