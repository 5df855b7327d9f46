# Round 3 (issue 35), step 3: the pilot's PPO (ppo_round3.yaml) trained on a mixture of both
# tasks: the 16 envs alternate the wall's and the human's `train` preset in one vectorised
# residual env (run.tasks), and model selection scores 50 validation seeds (20000-20049) of
# each task, keeping the least geometric mean cost over those 100 episodes (selection:
# geometric, agents.callbacks.ValidationCostCallback). Everything else is the pilot's.
run:
  total_timesteps: 1000000
  n_envs: 16
  eval_freq: 200000          # 100 validation episodes a time: every 200,000 steps
  n_eval_episodes: 50        # per task
  tasks: [wall, human]
  selection: geometric       # the statistic the benchmark judges by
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
