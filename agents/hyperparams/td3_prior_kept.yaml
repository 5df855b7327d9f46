# Round 2, design A (hypothesis): full authority with the prior kept. The force residual
# of td3_force_on_gains.yaml (+-100 N on AFFTCFIC + the tuned constant gains, zero action =
# the constant-gain reference), but the actor learns as fast as the critic and is held near
# its prior by a deviation term on the actor loss that anneals (TD3+BC's form, Fujimoto and
# Gu 2021, with the zero action as the behaviour; agents.algorithms). Hypothesis: it keeps
# the prior's validation cost while the critic is wrong (no early rise, as the
# full-authority residual of development run 2 had) and then uses its authority to go
# below the constant gains. Read by
#   affenv-train --algo td3 --hyperparams agents/hyperparams/td3_prior_kept.yaml --seeds 0-2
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
  actor_learning_rate: 0.0003 # as fast as the critic: the deviation term is the brake
  buffer_size: 100000
  learning_starts: 2000      # collected with the zero action (the constant-gain correction)
  actor_burn_in: 2000        # the actor stays still while the critic first learns
  prior_weight: 0.4          # deviation term w mean|Q| |pi(s)|^2 (TD3+BC's alpha = 2.5)
  prior_anneal_steps: 40000  # w anneals to 0 over these agent steps once the actor learns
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
