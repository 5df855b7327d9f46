# Round 3 (issue 35), step 8: step 7 (ppo_round3_mix_clip5000.yaml) with the learning rate
# falling linearly from 1e-4 to 0 over the run (rl-baselines3-zoo's "lin_"). Why: in every
# PPO run of steps 3 to 7 the validation cost is lowest at 200,000-600,000 agent steps and
# rises after; with the rate decaying, the late updates are smaller, so the policy should
# settle where validation is low instead of drifting away from it.
run:
  total_timesteps: 1000000
  n_envs: 16
  eval_freq: 100000          # 100 validation episodes a time
  n_eval_episodes: 50        # per task
  tasks: [wall, human]
  selection: geometric       # the statistic the benchmark judges by
  checkpoint_freq: 100000    # a checkpoint at every validation: selection keeps one
env:
  residual: impedance
  impedance: tuned-v2
  agent_dt: 0.02
  start_position: [0.5, 0.7]
  start_noise: 0.005
  torque_limit: 200.0
  startup_window: 0.5
  cost_clip: 5000.0          # step 5: 500, step 4: 50 (the default)
algorithm:
  learning_rate: lin_1e-4     # step 7: 1e-4 constant
  n_steps: 256               # per env: 4,096 transitions per update
  batch_size: 1024
  n_epochs: 5
  gamma: 0.99
  gae_lambda: 0.95
  clip_range: 0.2
  ent_coef: 0.0
  max_grad_norm: 1.0
  policy_kwargs:
    net_arch: [128, 128]
    log_std_init: -1.5       # exploration std 0.22 in normalised units around the centre
