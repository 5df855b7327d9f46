# TD3 hyperparameters for affenv/ArmWallResidual-v0 (read by affenv-train).
run:
  total_timesteps: 30000
  n_envs: 1
  eval_freq: 5000
  n_eval_episodes: 4
  checkpoint_freq: 10000
  action_noise_std: 0.1      # Gaussian exploration noise in normalised action units
algorithm:
  learning_rate: 0.0003
  buffer_size: 100000
  learning_starts: 2000
  batch_size: 256
  tau: 0.005
  gamma: 0.98
  train_freq: 4
  gradient_steps: 2
  policy_kwargs:
    net_arch: [64, 64]
