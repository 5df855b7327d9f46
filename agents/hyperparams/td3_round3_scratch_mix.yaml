# Round 3 (issue 35), the learner from scratch: TD3 with no base controller (the action is
# the whole joint torque, run with --no-base) at the residual runs' budget, on step 6's env
# (ppo_round3_mix_history.yaml: both tasks' `train` presets, the cost clipped at 500 per
# physics step, a 4-step history of force and velocity), with the same validation,
# selection, checkpoints and safety log. What it measures: what the AFFTCFIC base (and its
# constant-gain correction) pays at 1,000,000 agent steps.
#   affenv-train --algo td3 --no-base --hyperparams agents/hyperparams/td3_round3_scratch_mix.yaml
run:
  total_timesteps: 1000000
  n_envs: 16
  eval_freq: 100000          # 100 validation episodes a time
  n_eval_episodes: 50        # per task
  tasks: [wall, human]
  selection: geometric       # the statistic the benchmark judges by
  checkpoint_freq: 100000
  action_noise_std: 0.1      # Gaussian exploration noise in normalised action units
env:
  agent_dt: 0.02
  start_position: [0.5, 0.7]
  start_noise: 0.005
  torque_limit: 200.0
  startup_window: 0.5
  cost_clip: 500.0
  observe_history: 4
algorithm:
  learning_rate: 0.0003
  buffer_size: 1000000       # every transition of the run
  learning_starts: 20000     # uniform random torques first (SB3's TD3)
  batch_size: 256
  tau: 0.005
  gamma: 0.98                # 50-step (1 s) horizon at 50 Hz
  train_freq: 1              # every vector step (16 transitions) ...
  gradient_steps: 2          # ... 2 updates: 1/8 per transition, as the CrossQ pilot
  policy_kwargs:
    net_arch: [256, 256]
