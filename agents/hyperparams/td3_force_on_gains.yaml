# Residual TD3 on top of AFFTCFIC *and* the tuned constant-gain correction: the agent adds
# a force (+-100 N per axis, held for 20 ms) to u = AFFTCFIC + clip(K_p e + K_d edot +
# f_ff, +-30 N), so that its zero action is the constant-gain reference, bit for bit, and
# it has the authority of TD3 from scratch. The algorithm block is td3_impedance.yaml's,
# so this configuration differs from the scratch run only in its prior. Read by
#   affenv-train --algo td3 --hyperparams agents/hyperparams/td3_force_on_gains.yaml
run:
  total_timesteps: 40000     # agent steps
  n_envs: 1
  eval_freq: 4000            # agent steps between validation evaluations
  n_eval_episodes: 10        # validation scenario seeds 20000-20009 per evaluation
  async_validation: true     # score each snapshot in a second process (the same numbers)
  checkpoint_freq: 20000
  action_noise_std: 0.1      # Gaussian exploration noise in [-1, 1] units (10 N)
env:
  residual: force
  residual_scale: 1.0        # +-100 N (force_bound), as TD3 from scratch
  constant_correction: tuned # agents/pretrained/constant_gains.json
  agent_dt: 0.02
algorithm:
  learning_rate: 0.0003      # the critic's
  actor_learning_rate: 0.00003
  buffer_size: 100000
  learning_starts: 2000      # collected with the zero action (the constant-gain correction)
  actor_burn_in: 8000        # the actor stays still while the critic learns
  batch_size: 256
  tau: 0.005
  gamma: 0.95                # 20-step (0.4 s) horizon at 50 Hz
  train_freq: 4
  gradient_steps: 4
  policy_delay: 2
  target_policy_noise: 0.1
  target_noise_clip: 0.2
  policy_kwargs:
    net_arch: [128, 128]
