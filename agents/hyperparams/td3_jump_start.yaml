# Round 2, design B (hypothesis): jump-start RL (Uchendu et al. 2023) on the same
# full-authority force residual. In each training episode the prior (the zero action:
# AFFTCFIC + the tuned constant gains) acts for the first h(t) agent steps and the learner
# after them; h(t) moves from the whole episode back to 0 over 40,000 agent steps
# (agents.algorithms). Hypothesis: the learner first practises only the late, steady
# part of an episode from the states the prior leads to, so its early mistakes cost little
# and it never faces the impact unprepared: fewer training failures and lower training
# cost than TD3 from scratch, and a final cost below the constant gains. Read by
#   affenv-train --algo td3 --hyperparams agents/hyperparams/td3_jump_start.yaml --seeds 0-2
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
  jump_start_steps: 500      # the prior acts the whole 10 s episode (500 agent steps) at
  jump_start_anneal: 40000   # first, handing over from the end back to the start by 40,000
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
