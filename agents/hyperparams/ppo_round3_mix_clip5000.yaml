# Round 3 (issue 35), step 7: step 5 (ppo_round3_mix_clip500.yaml) with the training cost of
# a physics step clipped at 5,000 instead of 500. Why: from step 4 (clip 50) to step 5 (clip
# 500) the wall's `hard` ratios to the constant gains moved from 1.06/0.96/1.06 to
# 0.94/0.95/1.02 (seeds 0/1/2) and the tails lightened; the headroom on fresh draws
# (docs/residual_round3/headroom.md) finds some of the constant gains' violent `hard`
# episodes avoidable by other gains on every draw. This step tests whether the trend goes on
# when the reward sees a violent episode's whole size.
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
  learning_rate: 0.0001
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
