# Round 2 (issue 23), the ablation of design B: the same full-authority force residual on
# AFFTCFIC + the tuned constant gains, the same algorithm block (actor as fast as the
# critic, 2,000 burn-in steps), at the same 60,000-step budget, *without* the jump start:
# the learner acts from the first agent step after the warm-up. Hypothesis under test:
# B's advantage over the impedance residual (headline 80.2 against 73.1) comes from the
# jump start, not from the authority or the learning rates. Round 1's td3_force_on_gains
# (slow actor, 8,000 burn-in) was stopped at 24,000 steps on two seeds. Read by
#   affenv-train --algo td3 --hyperparams agents/hyperparams/td3_force_no_jump_start.yaml --seeds 0-2
run:
  total_timesteps: 60000     # agent steps: the equal budget of round 2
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
  actor_learning_rate: 0.0003 # as fast as the critic: the prior acts where it is not ready
  buffer_size: 100000
  learning_starts: 2000      # collected with the zero action (the constant-gain correction)
  actor_burn_in: 2000        # the actor stays still while the critic first learns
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
