# Round 3 (issue 35): PPO with 16 envs of the vectorised residual env, under protocol v2's
# start, actuation and cost (the first 0.5 s uncharged: agents.residual_env.protocol_env_kwargs),
# the impedance correction centred on the constant gains retuned for v2 and zero-initialised
# (ResidualPPO). The parallel recipe of Rudin et al. 2021 (short rollouts per env, large
# minibatches, few epochs) scaled down to 16 envs; read by affenv-train.
run:
  total_timesteps: 1000000
  n_envs: 16
  eval_freq: 100000
  n_eval_episodes: 10        # the pilot's (then the cap); selection proper wants 50+
  checkpoint_freq: 200000
env:
  residual: impedance
  impedance: tuned-v2
  agent_dt: 0.02
  start_position: [0.5, 0.7]
  start_noise: 0.005
  torque_limit: 200.0
  startup_window: 0.5
algorithm:
  learning_rate: 0.0003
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
