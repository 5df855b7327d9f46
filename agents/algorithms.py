"""SB3 algorithms for residual RL: an actor whose mean starts at zero and a zero-residual
warm-up.

- :class:`ZeroInitSACPolicy`, :class:`ZeroInitTD3Policy`, :class:`ZeroInitPPOPolicy`: the
  actor's last (mean) layer has zero weights and bias, so the deterministic action is
  exactly 0 at the start: the agent starts as the base controller.
- :class:`ResidualSAC`, :class:`ResidualTD3`: during ``learning_starts`` the transitions
  are collected with a zero action (the base alone) instead of SB3's uniform random
  actions (``zero_warmup=True``; survives save/load).
- :class:`ResidualPPO`: PPO with the zero-initialised policy (PPO has no warm-up phase).
"""

from __future__ import annotations

from typing import Any

import numpy as np
import torch as th
from stable_baselines3 import PPO, SAC, TD3
from stable_baselines3.common.policies import ActorCriticPolicy
from stable_baselines3.sac.policies import SACPolicy
from stable_baselines3.td3.policies import TD3Policy


def _zero_linear(layer: th.nn.Module) -> None:
    if isinstance(layer, th.nn.Sequential):
        layer = [m for m in layer if isinstance(m, th.nn.Linear)][-1]
    with th.no_grad():
        layer.weight.zero_()
        layer.bias.zero_()


class ZeroInitSACPolicy(SACPolicy):
    """SAC policy whose actor mean ``mu`` starts at zero."""

    def make_actor(self, features_extractor=None):
        actor = super().make_actor(features_extractor)
        _zero_linear(actor.mu)
        return actor


class ZeroInitTD3Policy(TD3Policy):
    """TD3 policy whose actor (and actor target) output starts at zero."""

    def make_actor(self, features_extractor=None):
        actor = super().make_actor(features_extractor)
        _zero_linear(actor.mu)
        return actor


class ZeroInitPPOPolicy(ActorCriticPolicy):
    """PPO policy whose action mean starts at zero."""

    def _build(self, lr_schedule) -> None:
        super()._build(lr_schedule)
        _zero_linear(self.action_net)


class _ZeroWarmupMixin:
    """Replaces SB3's uniform random warm-up actions by a zero residual, and keeps the actor
    still for ``actor_burn_in`` agent steps after the warm-up while the critic learns
    (Silver et al. 2018's critic burn-in: the actor's learning rate is 0 until then);
    ``actor_learning_rate`` (if set) is the actor's learning rate after that, so the actor
    can move more slowly than the critic learns."""

    zero_warmup: bool = True
    actor_burn_in: int = 0
    actor_learning_rate: float | None = None

    def _update_learning_rate(self, optimizers: Any) -> None:
        super()._update_learning_rate(optimizers)
        if self.num_timesteps < self.learning_starts + self.actor_burn_in:
            lr = 0.0
        elif self.actor_learning_rate is not None:
            lr = self.actor_learning_rate
        else:
            return
        for group in self.actor.optimizer.param_groups:
            group["lr"] = lr

    def _sample_action(self, learning_starts: int, action_noise: Any = None,
                       n_envs: int = 1) -> tuple[np.ndarray, np.ndarray]:
        if self.zero_warmup and self.num_timesteps < learning_starts:
            zeros = np.zeros((n_envs, *self.action_space.shape), dtype=self.action_space.dtype)
            buffer_action = self.policy.scale_action(zeros)
            return self.policy.unscale_action(buffer_action), buffer_action
        return super()._sample_action(learning_starts, action_noise, n_envs)


class ResidualSAC(_ZeroWarmupMixin, SAC):
    """SAC with a zero-residual warm-up (policy default: :class:`ZeroInitSACPolicy`)."""

    def __init__(self, policy: Any = ZeroInitSACPolicy, env: Any = None, *,
                 zero_warmup: bool = True, actor_burn_in: int = 0,
                 actor_learning_rate: float | None = None, **kwargs: Any) -> None:
        self.zero_warmup = zero_warmup
        self.actor_burn_in = int(actor_burn_in)
        self.actor_learning_rate = (None if actor_learning_rate is None
                                    else float(actor_learning_rate))
        super().__init__(policy, env, **kwargs)


class ResidualTD3(_ZeroWarmupMixin, TD3):
    """TD3 with a zero-residual warm-up (policy default: :class:`ZeroInitTD3Policy`)."""

    def __init__(self, policy: Any = ZeroInitTD3Policy, env: Any = None, *,
                 zero_warmup: bool = True, actor_burn_in: int = 0,
                 actor_learning_rate: float | None = None, **kwargs: Any) -> None:
        self.zero_warmup = zero_warmup
        self.actor_burn_in = int(actor_burn_in)
        self.actor_learning_rate = (None if actor_learning_rate is None
                                    else float(actor_learning_rate))
        super().__init__(policy, env, **kwargs)


class ResidualPPO(PPO):
    """PPO with :class:`ZeroInitPPOPolicy` by default."""

    def __init__(self, policy: Any = ZeroInitPPOPolicy, env: Any = None, **kwargs: Any) -> None:
        super().__init__(policy, env, **kwargs)


#: algorithm name -> class
ALGORITHMS: dict[str, type] = {"sac": ResidualSAC, "td3": ResidualTD3, "ppo": ResidualPPO}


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
