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

from agents.algorithms import (
    ALGORITHMS,
    ConstantPolicy,
    ResidualPPO,
    ResidualSAC,
    ResidualTD3,
    ZeroInitPPOPolicy,
    ZeroInitSACPolicy,
    ZeroInitTD3Policy,
    ZeroPolicy,
)

__all__ = [
    "ALGORITHMS",
    "ConstantPolicy",
    "ResidualPPO",
    "ResidualSAC",
    "ResidualTD3",
    "ZeroInitPPOPolicy",
    "ZeroInitSACPolicy",
    "ZeroInitTD3Policy",
    "ZeroPolicy",
]
