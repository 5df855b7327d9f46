# Round 3 (issue 35), step 15: step 14 (ppo_round3_mix_envs128_2m.yaml) doubled again: 256
# envs of 64 steps at 4,000,000 agent steps, still 244 updates, each of 16,384 transitions,
# the minibatch 4,096 (4 per epoch). Validation every 400,000 steps (10 in all, as steps 13
# and 14). Everything else is step 12's.
# Why: step 14's larger updates made the seeds agree on the typical episode (the wall's
# train won 3 of 3) but not on hard; an update of 256 envs holds about sixteen of hard's
# stiff, delayed walls.
run:
  total_timesteps: 4000000   # step 14: 2,000,000
  n_envs: 256                # step 14: 128
  eval_freq: 400000          # 100 validation episodes a time, 10 in all
  n_eval_episodes: 50        # per task
  tasks: [wall, human]
  selection: geometric       # the statistic the benchmark judges by
  checkpoint_freq: 400000    # a checkpoint at every validation: selection keeps one
env:
  residual: impedance
  impedance: tuned-v2
  agent_dt: 0.01             # steps 3-8: 0.02 (50 Hz)
  start_position: [0.5, 0.7]
  start_noise: 0.005
  torque_limit: 200.0
  startup_window: 0.5
  cost_clip: 5000.0          # as step 7
  observe_history: 8         # 80 ms; step 6: 4 at 50 Hz
algorithm:
  learning_rate: lin_1e-4     # as step 8
  n_steps: 64                # per env: 16,384 transitions per update (step 14: 8,192)
  batch_size: 4096           # step 14: 2,048
  n_epochs: 5
  gamma: 0.995               # steps 3-8: 0.99 at 50 Hz
  gae_lambda: 0.975          # steps 3-8: 0.95 at 50 Hz
  clip_range: 0.2
  ent_coef: 0.0
  max_grad_norm: 1.0
  policy_kwargs:
    net_arch: [128, 128]
    log_std_init: -1.5       # exploration std 0.22 in normalised units around the centre
