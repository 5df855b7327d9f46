# Round 3 (issue 35), step 10: step 9 (ppo_round3_mix_rate100.yaml, 100 Hz, 80 ms history)
# at twice the budget: 2,000,000 agent steps, the learning rate decaying linearly from 1e-4
# to 0 over the whole run, a validation every 200,000 steps (10 in all, as in step 9, so the
# validation costs the same CPU). Everything else is step 9's.
# Why: step 9's seed 0 was still improving at 1,000,000 steps; seeds 1 and 2 were lowest at
# 800k-900k, where the decaying rate was down to 1e-5 to 2e-5. Does the 100 Hz agent pay
# for a larger budget?
run:
  total_timesteps: 2000000   # step 9: 1,000,000
  n_envs: 16
  eval_freq: 200000          # 100 validation episodes a time; step 9: every 100,000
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
  learning_rate: lin_1e-4    # as steps 8-9, now decaying over 2,000,000 steps
  n_steps: 256               # per env: 4,096 transitions per update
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
