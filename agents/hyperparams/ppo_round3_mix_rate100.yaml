# Round 3 (issue 35), step 9: step 8 (ppo_round3_mix_lindecay.yaml) at twice the agent's
# rate (100 Hz) with an 8-step history of force and velocity (80 ms, as step 6's 4 steps at
# 50 Hz), and the discount and GAE's lambda raised so that their horizons stay the same in
# seconds (0.99 and 0.95 per 20 ms are about 0.995 and 0.975 per 10 ms). Why: the violent
# hard-wall episodes the constant gains cannot avoid have stiff walls and input delays of a
# few ms (headroom.md, seed 21007); at 50 Hz the policy sees a contact chatter of that
# period aliased, and sets its gains 20 ms late.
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
  agent_dt: 0.01             # steps 3-8: 0.02 (50 Hz)
  start_position: [0.5, 0.7]
  start_noise: 0.005
  torque_limit: 200.0
  startup_window: 0.5
  cost_clip: 5000.0          # as step 7
  observe_history: 8         # 80 ms; step 6: 4 at 50 Hz
algorithm:
  learning_rate: lin_1e-4     # as step 8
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
