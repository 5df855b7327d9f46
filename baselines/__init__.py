"""Baseline controllers of the affenv benchmark: the paper's control laws as SB3-style policies.

Every controller maps the 22-float affenv observation to a Cartesian end-effector force (N):

- :class:`PD` - the paper's PD law (Section V, A),
- :class:`AFIC` - adaptive fuzzy impedance control, reconstruction of the paper's ref. [17],
- :class:`AFFTCFIC` - the paper's adaptive fuzzy finite-time command-filtered controller,
- :class:`Oracle` - computed-torque impedance tracking with the true model (upper reference).

Each has ``from_env(env, config=None)``, ``reset()`` and the stable-baselines3 signature
``predict(observation, state=None, episode_start=None, deterministic=True)``. The choices the
paper leaves open are listed in ``docs/reproduction.md``.
"""

from baselines.adaptive import AdaptiveFuzzyConfig, AdaptiveFuzzyModel
from baselines.afftcfic import AFFTCFIC, AFFTCFICConfig
from baselines.afic import AFIC, AFICConfig
from baselines.common import Controller, signed_power
from baselines.compensation import CompensationSignal, compensation_rate
from baselines.fuzzy import FuzzyBasis, default_rule_bases, line_rule_base
from baselines.levant import LevantDifferentiator
from baselines.oracle import Oracle, OracleConfig
from baselines.pd import PD, PDConfig
from baselines.registry import REGISTRY, VARIANTS, ControllerSpec, build_controller

#: controller name -> class (the registry's controllers; its variants are named configs)
CONTROLLERS: dict[str, type[Controller]] = {name: spec.controller
                                            for name, spec in REGISTRY.items()
                                            if spec.base is None}

__all__ = [
    "AFFTCFIC",
    "AFFTCFICConfig",
    "AFIC",
    "AFICConfig",
    "AdaptiveFuzzyConfig",
    "AdaptiveFuzzyModel",
    "CONTROLLERS",
    "CompensationSignal",
    "Controller",
    "ControllerSpec",
    "FuzzyBasis",
    "LevantDifferentiator",
    "Oracle",
    "OracleConfig",
    "PD",
    "PDConfig",
    "REGISTRY",
    "VARIANTS",
    "build_controller",
    "compensation_rate",
    "default_rule_bases",
    "line_rule_base",
    "signed_power",
]
