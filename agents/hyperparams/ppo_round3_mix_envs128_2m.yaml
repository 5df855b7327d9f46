# Round 3 (issue 35), step 14: step 12 (ppo_round3_mix_envs64.yaml: 100 Hz, 80 ms history,
# 64-step rollouts, lin_1e-4) on 128 envs at 2,000,000 agent steps: the same number of
# updates as step 12 (244), each of 8,192 transitions from twice as many episodes, the
# minibatch doubled with it (2,048, still 4 minibatches per epoch). Validation every 200,000
# steps (10 in all). Everything else is step 12's.
# Why: step 12's seeds disagree on hard (0.912 to 1.061). If the disagreement is gradient
# noise from the rare stiff, delayed walls, updates holding about eight of them instead of
# four should narrow it; step 13 spends the same budget on more updates instead.
run:
  total_timesteps: 2000000   # step 12: 1,000,000
  n_envs: 128                # step 12: 64
  eval_freq: 200000          # 100 validation episodes a time, 10 in all
  n_eval_episodes: 50        # per task
  tasks: [wall, human]
  selection: geometric       # the statistic the benchmark judges by
  checkpoint_freq: 200000    # a checkpoint at every validation: selection keeps one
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
  n_steps: 64                # per env: 8,192 transitions per update (step 12: 4,096)
  batch_size: 2048           # step 12: 1,024
  n_epochs: 5
  gamma: 0.995               # steps 3-8: 0.99 at 50 Hz
  gae_lambda: 0.975          # steps 3-8: 0.95 at 50 Hz
  clip_range: 0.2
  ent_coef: 0.0
  max_grad_norm: 1.0
  policy_kwargs:
    net_arch: [128, 128]
    log_std_init: -1.5       # exploration std 0.22 in normalised units around the centre
