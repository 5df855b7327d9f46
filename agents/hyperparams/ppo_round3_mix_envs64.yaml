# Round 3 (issue 35), step 12: step 9 (ppo_round3_mix_rate100.yaml: 100 Hz, 80 ms history,
# 1,000,000 agent steps, train, validated on train) with 64 envs of 64 steps instead of 16 of
# 256: the same 4,096 transitions per update, drawn from four times as many episodes (and
# scenarios) at once, in the spirit of Rudin et al. 2021's many short rollouts. Validation
# every 200,000 steps (5, as step 11). Why: the wall's hard is decided by rare stiff,
# delayed walls; an update of 16 envs holds a stiff hard wall in about one env of 16, an
# update of 64 in about four, so each gradient sees more of them.
run:
  total_timesteps: 1000000
  n_envs: 64                 # steps 3-11: 16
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
