# Round 3 (issue 35), the off-policy learner: CrossQ (Bhatt et al. 2024, sb3-contrib) sets
# the gains of the impedance correction on AFFTCFIC, on the mixture of both tasks' `train`
# presets, with the PPO runs' env, validation and selection (ppo_round3_mix_lr1e4.yaml).
# The critic is warmed on the prior's own transitions before the actor moves (DAWN's cold
# start): `learning_starts` agent steps are collected with the zero action (the constant
# gains), then the critic alone learns for `actor_burn_in` more.
#   affenv-train --algo crossq --hyperparams agents/hyperparams/crossq_round3_mix.yaml
run:
  total_timesteps: 1000000
  n_envs: 16
  eval_freq: 100000          # 100 validation episodes a time
  n_eval_episodes: 50        # per task
  tasks: [wall, human]
  selection: geometric
  checkpoint_freq: 100000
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
  actor_learning_rate: 0.0001
  buffer_size: 1000000       # every transition of the run
  learning_starts: 20000     # 40 episodes of the prior
  actor_burn_in: 30000       # the critic alone, on the prior's transitions and its own
  batch_size: 256
  gamma: 0.98                # 50-step (1 s) horizon at 50 Hz
  train_freq: 1              # every vector step (16 transitions) ...
  gradient_steps: 2          # ... 2 updates: 1/8 per transition, what 2 cores afford (a
                             # gradient step of these nets costs 25-30 ms on this VM)
  policy_delay: 3
  policy_kwargs:
    net_arch: {pi: [256, 256], qf: [256, 256]}
    log_std_init: -1.5       # exploration std 0.22 in normalised units around the prior
