# Round 3 (issue 35), step 13: step 12 (ppo_round3_mix_envs64.yaml: 100 Hz, 80 ms history,
# 64 envs of 64 steps, lin_1e-4) at twice the budget: 2,000,000 agent steps, so twice as many
# updates of 4,096 transitions, the learning rate decaying linearly over the whole run.
# Validation every 200,000 steps (10 in all). Everything else is step 12's.
# Why: step 12 is round 3's best on validation and the first with a hard win (seed 1), and
# its seeds 0 and 1 were still improving at 800k-1M. Step 13 and step 14 split the same
# 2,000,000-step budget two ways: more updates (13) or larger updates (14).
run:
  total_timesteps: 2000000   # step 12: 1,000,000
  n_envs: 64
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
  n_steps: 64                # per env: 4,096 transitions per update, as steps 3-11
  batch_size: 1024
  n_epochs: 5
  gamma: 0.995               # steps 3-8: 0.99 at 50 Hz
  gae_lambda: 0.975          # steps 3-8: 0.95 at 50 Hz
  clip_range: 0.2
  ent_coef: 0.0
  max_grad_norm: 1.0
  policy_kwargs:
    net_arch: [128, 128]
    log_std_init: -1.5       # exploration std 0.22 in normalised units around the centre
