"""SB3 algorithms for residual RL: an actor whose mean starts at zero and a zero-residual
warm-up.

- :class:`ZeroInitSACPolicy`, :class:`ZeroInitTD3Policy`, :class:`ZeroInitPPOPolicy`: the
  actor's last (mean) layer has zero weights and bias, so the deterministic action is
  exactly 0 at the start: the agent starts as the base controller.
- :class:`ResidualSAC`, :class:`ResidualTD3`: during ``learning_starts`` the transitions
  are collected with a zero action (the base alone) instead of SB3's uniform random
  actions (``zero_warmup=True``; survives save/load).
- :class:`ResidualPPO`: PPO with the zero-initialised policy (PPO has no warm-up phase).
- :class:`ResidualCrossQ`: CrossQ (Bhatt et al. 2024, sb3-contrib): SAC without target
  networks, batch renormalisation in actor and critic, so that more updates per step stay
  stable; with the same zero-initialised mean, zero-residual warm-up and critic burn-in.

Two ways for :class:`ResidualTD3` to keep its prior (the zero action: the base, or the base
plus the constant-gain correction) while the critic is still wrong:

- ``prior_weight``: a deviation term on the actor loss, in the spirit of TD3+BC (Fujimoto
  and Gu 2021) with the prior's action (zero) as the behaviour to stay close to: the actor
  minimises ``-Q(s, pi(s)) + w(t) mean|Q| |pi(s)|^2`` (``mean|Q|`` of the batch, not
  differentiated, so that ``w`` is dimensionless as TD3+BC's ``1 / alpha``), with ``w(t)``
  annealed linearly from ``prior_weight`` when the actor starts to learn (after the
  warm-up and ``actor_burn_in``) to 0 after ``prior_anneal_steps`` more agent steps.
- ``jump_start_steps``: jump-start RL (Uchendu et al. 2023): in each training episode the
  prior acts for the first ``h(t)`` agent steps (the zero action, no exploration noise,
  stored in the replay buffer as the prior's transitions) and the learner after them;
  ``h(t)`` moves back linearly from ``jump_start_steps`` to 0 over ``jump_start_anneal``
  agent steps (a fixed schedule, not JSRL's performance-gated curriculum: every seed then
  spends the same budget on each stage).
"""

from __future__ import annotations

from typing import Any

import numpy as np
import torch as th
from sb3_contrib import CrossQ
from sb3_contrib.crossq.policies import CrossQPolicy
from stable_baselines3 import PPO, SAC, TD3
from stable_baselines3.common.policies import ActorCriticPolicy, ContinuousCritic
from stable_baselines3.sac.policies import SACPolicy
from stable_baselines3.td3.policies import TD3Policy

from affenv.util.validation import check_number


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


class _PriorDeviationCritic(ContinuousCritic):
    """A critic whose ``q1_forward`` (in TD3, used only by the actor loss) subtracts the
    deviation term ``w mean|Q| |a|^2``: the actor loss ``-q1_forward(s, pi(s)).mean()``
    becomes ``-Q.mean() + w mean|Q| mean |pi(s)|^2``. ``w = 0`` leaves it exactly Q."""

    prior_weight: float = 0.0

    def q1_forward(self, obs: th.Tensor, actions: th.Tensor) -> th.Tensor:
        q = super().q1_forward(obs, actions)
        if self.prior_weight == 0.0:
            return q
        scale = q.abs().mean().detach()
        return q - self.prior_weight * scale * (actions ** 2).sum(dim=1, keepdim=True)


class PriorRegularisedTD3Policy(ZeroInitTD3Policy):
    """:class:`ZeroInitTD3Policy` with the deviation term of ``prior_weight`` available on
    its critic (set by :class:`ResidualTD3` at every update)."""

    def make_critic(self, features_extractor=None):
        kwargs = self._update_features_extractor(self.critic_kwargs, features_extractor)
        return _PriorDeviationCritic(**kwargs).to(self.device)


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

    def _set_warmup(self, zero_warmup: bool, actor_burn_in: int,
                    actor_learning_rate: float | None) -> None:
        self.zero_warmup = bool(zero_warmup)
        self.actor_burn_in = int(actor_burn_in)
        self.actor_learning_rate = (None if actor_learning_rate is None
                                    else float(actor_learning_rate))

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

    def _zero_buffer_action(self, n_envs: int) -> np.ndarray:
        """The zero action (the prior) of ``n_envs`` envs, scaled as the replay buffer
        stores actions."""
        zeros = np.zeros((n_envs, *self.action_space.shape), dtype=self.action_space.dtype)
        return self.policy.scale_action(zeros)

    def _sample_action(self, learning_starts: int, action_noise: Any = None,
                       n_envs: int = 1) -> tuple[np.ndarray, np.ndarray]:
        if self.zero_warmup and self.num_timesteps < learning_starts:
            buffer_action = self._zero_buffer_action(n_envs)
            return self.policy.unscale_action(buffer_action), buffer_action
        return super()._sample_action(learning_starts, action_noise, n_envs)


class ResidualSAC(_ZeroWarmupMixin, SAC):
    """SAC with a zero-residual warm-up (policy default: :class:`ZeroInitSACPolicy`)."""

    def __init__(self, policy: Any = ZeroInitSACPolicy, env: Any = None, *,
                 zero_warmup: bool = True, actor_burn_in: int = 0,
                 actor_learning_rate: float | None = None, **kwargs: Any) -> None:
        self._set_warmup(zero_warmup, actor_burn_in, actor_learning_rate)
        super().__init__(policy, env, **kwargs)


class ResidualTD3(_ZeroWarmupMixin, TD3):
    """TD3 with a zero-residual warm-up (policy default: :class:`ZeroInitTD3Policy`, or
    :class:`PriorRegularisedTD3Policy` with ``prior_weight``), and optionally the prior kept
    by a deviation term (``prior_weight``, ``prior_anneal_steps``) or a jump start
    (``jump_start_steps``, ``jump_start_anneal``; see the module)."""

    def __init__(self, policy: Any = None, env: Any = None, *,
                 zero_warmup: bool = True, actor_burn_in: int = 0,
                 actor_learning_rate: float | None = None, prior_weight: float = 0.0,
                 prior_anneal_steps: int = 0, jump_start_steps: int = 0,
                 jump_start_anneal: int = 0, **kwargs: Any) -> None:
        self._set_warmup(zero_warmup, actor_burn_in, actor_learning_rate)
        self.prior_weight = check_number("prior_weight", prior_weight, nonnegative=True)
        self.prior_anneal_steps = int(check_number("prior_anneal_steps", prior_anneal_steps,
                                                   nonnegative=True))
        self.jump_start_steps = int(check_number("jump_start_steps", jump_start_steps,
                                                 nonnegative=True))
        self.jump_start_anneal = int(check_number("jump_start_anneal", jump_start_anneal,
                                                  nonnegative=True))
        if self.prior_weight > 0 and self.prior_anneal_steps == 0:
            raise ValueError("prior_weight needs prior_anneal_steps >= 1 (the agent steps "
                             "over which the deviation term anneals to 0)")
        if policy is None:
            policy = PriorRegularisedTD3Policy if self.prior_weight > 0 else ZeroInitTD3Policy
        super().__init__(policy, env, **kwargs)

    def _schedule(self, start: float, steps: int, begin: int) -> float:
        """``start`` at agent step ``begin``, linearly to 0 ``steps`` agent steps later."""
        if steps <= 0:
            return 0.0
        return start * min(1.0, max(0.0, 1.0 - (self.num_timesteps - begin) / steps))

    def current_prior_weight(self) -> float:
        """The deviation term's weight ``w(t)`` now: ``prior_weight`` until the actor starts
        to learn (after the warm-up and the actor's burn-in), then annealed to 0."""
        return self._schedule(self.prior_weight, self.prior_anneal_steps,
                              self.learning_starts + self.actor_burn_in)

    def current_jump_start(self) -> int:
        """The agent steps ``h(t)`` for which the prior acts at the start of an episode."""
        return int(round(self._schedule(self.jump_start_steps, self.jump_start_anneal, 0)))

    def train(self, gradient_steps: int, batch_size: int = 100) -> None:
        if self.prior_weight > 0:
            weight = self.current_prior_weight()
            self.critic.prior_weight = weight
            self.logger.record("train/prior_weight", weight)
        super().train(gradient_steps, batch_size)

    def _sample_action(self, learning_starts: int, action_noise: Any = None,
                       n_envs: int = 1) -> tuple[np.ndarray, np.ndarray]:
        action, buffer_action = super()._sample_action(learning_starts, action_noise, n_envs)
        h = self.current_jump_start() if self.jump_start_steps else 0
        if h > 0:
            steps = self._episode_steps(n_envs)
            prior = steps < h
            if prior.any():
                buffer_action = buffer_action.copy()
                buffer_action[prior] = self._zero_buffer_action(1)
                action = self.policy.unscale_action(buffer_action)
        return action, buffer_action

    def _episode_steps(self, n_envs: int) -> np.ndarray:
        steps = getattr(self, "_jump_start_counts", None)
        if steps is None or len(steps) != n_envs:
            steps = self._jump_start_counts = np.zeros(n_envs, dtype=int)
        return steps

    def _store_transition(self, replay_buffer: Any, buffer_action: np.ndarray,
                          new_obs: Any, reward: np.ndarray, dones: np.ndarray,
                          infos: list[dict[str, Any]]) -> None:
        super()._store_transition(replay_buffer, buffer_action, new_obs, reward, dones, infos)
        if self.jump_start_steps:
            steps = self._episode_steps(len(dones))
            steps += 1
            steps[np.asarray(dones, dtype=bool)] = 0


class ResidualPPO(PPO):
    """PPO with :class:`ZeroInitPPOPolicy` by default."""

    def __init__(self, policy: Any = ZeroInitPPOPolicy, env: Any = None, **kwargs: Any) -> None:
        super().__init__(policy, env, **kwargs)


class ZeroInitCrossQPolicy(CrossQPolicy):
    """CrossQ policy whose actor mean starts at zero (its batch renormalisation sits before
    the mean layer, so the output is 0 whatever the running statistics), and whose log std
    starts at ``log_std_init`` in every state (the log-std layer's weights zero, its bias
    ``log_std_init``; sb3-contrib uses ``log_std_init`` only with gSDE): the exploration
    starts as a known Gaussian around the prior, as the PPO runs' ``log_std_init``."""

    def make_actor(self, features_extractor=None):
        actor = super().make_actor(features_extractor)
        _zero_linear(actor.mu)
        if not actor.use_sde:
            with th.no_grad():
                actor.log_std.weight.zero_()
                actor.log_std.bias.fill_(actor.log_std_init)
        return actor


class ResidualCrossQ(_ZeroWarmupMixin, CrossQ):
    """CrossQ with a zero-residual warm-up, the critic's burn-in (``actor_burn_in``) and
    the zero-initialised mean (policy default: :class:`ZeroInitCrossQPolicy`)."""

    def __init__(self, policy: Any = ZeroInitCrossQPolicy, env: Any = None, *,
                 zero_warmup: bool = True, actor_burn_in: int = 0,
                 actor_learning_rate: float | None = None, **kwargs: Any) -> None:
        self._set_warmup(zero_warmup, actor_burn_in, actor_learning_rate)
        super().__init__(policy, env, **kwargs)


#: algorithm name -> class
ALGORITHMS: dict[str, type] = {"sac": ResidualSAC, "td3": ResidualTD3, "ppo": ResidualPPO,
                               "crossq": ResidualCrossQ}
