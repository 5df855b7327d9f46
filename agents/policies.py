"""Fixed policies with SB3's ``predict``: the base alone and fixed actions. Torch-free, so
that the constant-gain correction scores in the core install (no ``rl`` extra)."""

from __future__ import annotations

from typing import Any

import numpy as np


class ZeroPolicy:
    """Always the zero action (``action_dim`` entries): the base alone for a force
    residual, the default gains for an impedance correction."""

    def __init__(self, action_dim: int = 2) -> None:
        self.action_dim = int(action_dim)

    def predict(self, observation: Any, state: Any = None, episode_start: Any = None,
                deterministic: bool = True) -> tuple[np.ndarray, Any]:
        obs = np.asarray(observation)
        shape = (self.action_dim,) if obs.ndim == 1 else (obs.shape[0], self.action_dim)
        return np.zeros(shape, dtype=np.float32), state


class ConstantPolicy:
    """A fixed action (a negative control and a test helper)."""

    def __init__(self, action: Any) -> None:
        self.action = np.asarray(action, dtype=np.float32)

    def predict(self, observation: Any, state: Any = None, episode_start: Any = None,
                deterministic: bool = True) -> tuple[np.ndarray, Any]:
        obs = np.asarray(observation)
        if obs.ndim == 1:
            return self.action.copy(), state
        return np.tile(self.action, (obs.shape[0], 1)), state
