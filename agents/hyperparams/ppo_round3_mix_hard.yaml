# Round 3 (issue 35), step 11: step 9 (ppo_round3_mix_rate100.yaml: 100 Hz, 80 ms history,
# 1,000,000 agent steps) trained on a mixture weighted towards the hard preset: every reset
# picks easy, medium, hard, hard uniformly (hard half of the time, "train" a third), for
# both tasks; model selection still validates on "train" (run.validation_scenario), the
# distribution the bar judges first. Validation every 200,000 steps (5, not 10: half step
# 9's validation CPU). Why: the wall's hard is the preset no round-3 seed wins, and its
# losses are stiff walls with delays of a few ms (the pooled tail study, seeds 22000-22099:
# of the 12 worst episodes averaged over 8 agents x 4 draws, 10 have walls of 23.9-47.6
# kN/m), which "train" draws in about 8 % of wall episodes (hard's log-uniform 1-50 kN/m
# above 20 kN/m: 23 %, times a third).
run:
  total_timesteps: 1000000
  n_envs: 16
  eval_freq: 200000          # 100 validation episodes a time; step 9: every 100,000
  n_eval_episodes: 50        # per task
  tasks: [wall, human]
  selection: geometric       # the statistic the benchmark judges by
  checkpoint_freq: 200000    # a checkpoint at every validation: selection keeps one
  validation_scenario: train # selection on the training distribution of steps 3-10
env:
  scenario: [easy, medium, hard, hard]   # steps 3-10: train (easy, medium, hard)
  residual: impedance
  impedance: tuned-v2
  agent_dt: 0.01             # steps 3-8: 0.02 (50 Hz)
  start_position: [0.5, 0.7]
  start_noise: 0.005
  torque_limit: 200.0
  startup_window: 0.5
  cost_clip: 5000.0          # as step 7
  observe_history: 8         # 80 ms; step 6: 4 at 50 Hz
algorithm:
  learning_rate: lin_1e-4     # as step 8
  n_steps: 256               # per env: 4,096 transitions per update
  batch_size: 1024
  n_epochs: 5
  gamma: 0.995               # steps 3-8: 0.99 at 50 Hz
  gae_lambda: 0.975          # steps 3-8: 0.95 at 50 Hz
  clip_range: 0.2
  ent_coef: 0.0
  max_grad_norm: 1.0
  policy_kwargs:
    net_arch: [128, 128]
    log_std_init: -1.5       # exploration std 0.22 in normalised units around the centre
