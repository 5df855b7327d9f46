# Round 2 (issue 23), design B with the authority to override the base (session 12): the
# jump-start recipe of td3_jump_start.yaml with a +-300 N force residual instead of +-100 N.
# Hypothesis: the residuals lose to the constant gains on the wall's `hard` preset, where
# TD3 from scratch (+-100 N, no base) wins, because +-100 N cannot cancel the base's
# command at impact (AFFTCFIC + the constant gains peak at a median of 153 N per axis on
# 10 `hard` episodes, at the 1,000 N actuator bound in 3): with +-300 N the learner can
# command what TD3 from scratch commands wherever the base stays below 200 N. The
# exploration and target-smoothing noises are scaled by 1/3 so that they stay the same in
# newtons (10 N, 3.3 N clipped at 6.7 N); the training reward's residual effort term, in
# units of the bound, charges the same force 9x less. Trained on four envs with half the
# updates per agent step (docs/performance.md). Read by
#   affenv-train --algo td3 --hyperparams agents/hyperparams/td3_jump_start_300n.yaml \
#       --n-envs 4 --update-ratio 0.5 --seeds 0,4,8
run:
  total_timesteps: 60000     # agent steps: the equal budget of round 2
  n_envs: 1
  eval_freq: 4000            # agent steps between validation evaluations
  n_eval_episodes: 10        # validation scenario seeds 20000-20009 per evaluation
  async_validation: true     # score each snapshot in a second process (the same numbers)
  checkpoint_freq: 20000
  action_noise_std: 0.0333   # Gaussian exploration noise in [-1, 1] units (10 N)
env:
  residual: force
  residual_scale: 3.0        # +-300 N: 3 x force_bound, enough to cancel the base
  constant_correction: tuned # agents/pretrained/constant_gains.json
  agent_dt: 0.02
algorithm:
  learning_rate: 0.0003      # the critic's
  actor_learning_rate: 0.0003 # as fast as the critic: the prior acts where it is not ready
  buffer_size: 100000
  learning_starts: 2000      # collected with the zero action (the constant-gain correction)
  actor_burn_in: 2000        # the actor stays still while the critic first learns
  jump_start_steps: 500      # the prior acts the whole 10 s episode (500 agent steps) at
  jump_start_anneal: 40000   # first, handing over from the end back to the start by 40,000
  batch_size: 256
  tau: 0.005
  gamma: 0.95                # 20-step (0.4 s) horizon at 50 Hz
  train_freq: 4
  gradient_steps: 4
  policy_delay: 2
  target_policy_noise: 0.0333 # 3.3 N, as B's 0.1 of 100 N
  target_noise_clip: 0.0667  # 6.7 N
  policy_kwargs:
    net_arch: [128, 128]
