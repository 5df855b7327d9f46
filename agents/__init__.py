"""Residual RL agents (stable-baselines3) on top of the baseline controllers.

- :mod:`agents.algorithms`: zero-initialised actors and the zero-residual warm-up
  (:class:`ResidualSAC`, :class:`ResidualTD3`, :class:`ResidualPPO`), :class:`ZeroPolicy`.
- :mod:`agents.train`: ``affenv-train`` (hyperparameters in ``agents/hyperparams/``).
- :mod:`agents.evaluation`: scoring on held-out scenario seeds, paired comparisons.
- :mod:`agents.compare`: ``affenv-eval-residual``: agents, the base and the constant-gain
  correction on the held-out seeds of each preset.
- :mod:`agents.constant_gain`: the tuned constant-gain correction (the non-learning
  reference).
- :mod:`agents.pretrained`: the shipped agents (``names()``, ``load()``).
- :mod:`agents.callbacks`: model selection by the evaluation cost on validation seeds.

The environment is ``affenv/ArmWallResidual-v0`` (:mod:`agents.residual_env`).
"""

from importlib import import_module
from typing import Any

# The algorithms import stable-baselines3 and torch; they load on first use, so that the
# residual environment (agents.residual_env, made by gym.make) needs neither.
_ALGORITHM_NAMES = (
    "ALGORITHMS",
    "ConstantPolicy",
    "ResidualPPO",
    "ResidualSAC",
    "ResidualTD3",
    "ZeroInitPPOPolicy",
    "ZeroInitSACPolicy",
    "ZeroInitTD3Policy",
    "ZeroPolicy",
)


def __getattr__(name: str) -> Any:
    if name in _ALGORITHM_NAMES:
        return getattr(import_module("agents.algorithms"), name)
    raise AttributeError(f"module 'agents' has no attribute {name!r}")


__all__ = list(_ALGORITHM_NAMES)
