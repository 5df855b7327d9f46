# PPO hyperparameters for affenv/ArmWallResidual-v0 (read by affenv-train).
run:
  total_timesteps: 30000
  n_envs: 1
  eval_freq: 5000
  n_eval_episodes: 4
  checkpoint_freq: 10000
algorithm:
  learning_rate: 0.0003
  n_steps: 2000              # 4 episodes per update
  batch_size: 100
  n_epochs: 10
  gamma: 0.98
  gae_lambda: 0.95
  clip_range: 0.2
  ent_coef: 0.0
  policy_kwargs:
    net_arch: [64, 64]
    log_std_init: -1.0       # exploration std 0.37 in normalised units
