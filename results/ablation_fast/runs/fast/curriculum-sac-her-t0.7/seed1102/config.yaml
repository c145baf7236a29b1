algo: curriculum-sac-her
profile: default
steps: 20000
seed: 1102
sim: {}
task: {}
terminate_on_success: true
run_on_from_stage: null
penalty_from_stage: 1
penalty_ramp_steps: 0
train_episode_steps: 50
sac:
  learning_rate: 0.001
  batch_size: 256
  buffer_size: 100000
  gamma: 0.95
  tau: 0.005
  net_arch:
  - 64
  - 64
  learning_starts: 1000
  ent_coef: auto
  train_freq: 1
  gradient_steps: 2
  n_critics: 2
  critic_layer_norm: false
  critic_dropout: 0.0
  rollout_actor: numpy
her:
  n_sampled_goal: 4
  goal_selection_strategy: future
curriculum:
  window: 100
  threshold: 0.7
ddpg:
  noise: ou
  noise_sigma: 0.2
  noise_theta: 0.15
evaluation:
  freq: 2000
  episodes: 30
  stage: 3
  seed_offset: 1000000
  best_by: success
checkpoint_freq: 10000
torch_threads: 1
backend: sbx
