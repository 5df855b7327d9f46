# Round 3 (issue 35), step 6: step 5 (ppo_round3_mix_clip500.yaml) with a short history in
# the observation: the force reading and the velocity at each of the 4 previous agent steps
# (80 ms). Why: the constant gains are one law for every wall; a residual can only beat them
# by acting differently on a stiff wall than on a soft one, and one sample of force and
# position cannot tell them apart (the wall's position is unknown), two samples can (in
# contact the force changes by the stiffness times the displacement).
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
  cost_clip: 500.0           # step 4: 50 (the default)
  observe_history: 4         # step 5: 0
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
