# CrossQ hyperparameters for affenv/ArmWallResidual-v0 (read by affenv-train --algo crossq).
# Keys are ResidualCrossQ constructor arguments (sb3-contrib's CrossQ plus the zero warm-up
# and the critic's burn-in), except the ones under `run:`.
run:
  total_timesteps: 30000     # agent steps at 50 Hz = 60 episodes of 10 s
  n_envs: 1
  eval_freq: 5000
  n_eval_episodes: 4
  checkpoint_freq: 10000
algorithm:
  learning_rate: 0.001       # CrossQ's
  buffer_size: 100000
  learning_starts: 2000      # collected with a zero residual (the base alone)
  actor_burn_in: 2000        # then the critic alone learns
  batch_size: 256
  gamma: 0.98                # 50-step (1 s) horizon at 50 Hz
  train_freq: 4
  gradient_steps: 2
  policy_delay: 3
  policy_kwargs:
    net_arch: [64, 64]
    log_std_init: -1.5       # exploration std 0.22 in normalised units around the prior
