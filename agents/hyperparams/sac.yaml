# SAC hyperparameters for affenv/ArmWallResidual-v0 (read by affenv-train and quoted in
# docs/residual.md). Keys are SAC constructor arguments, except the ones under `run:`.
run:
  total_timesteps: 30000     # agent steps at 50 Hz = 60 episodes of 10 s
  n_envs: 1
  eval_freq: 5000            # agent steps between EvalCallback evaluations
  n_eval_episodes: 4         # validation scenario seeds per evaluation
  checkpoint_freq: 10000
algorithm:
  learning_rate: 0.0003
  buffer_size: 100000
  learning_starts: 2000      # collected with a zero residual (the base alone)
  batch_size: 256
  tau: 0.005
  gamma: 0.98                # 50-step (1 s) horizon at 50 Hz
  train_freq: 4
  gradient_steps: 2
  ent_coef: auto_0.05
  policy_kwargs:
    net_arch: [64, 64]
