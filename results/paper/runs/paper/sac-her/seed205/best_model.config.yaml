algo: sac-her
profile: paper
steps: 300000
seed: 205
sim: {}
task: {}
terminate_on_success: true
run_on_from_stage: null
penalty_from_stage: 1
penalty_ramp_steps: 0
train_episode_steps: null
sac:
  learning_rate: 0.0003
  batch_size: 256
  buffer_size: 500000
  gamma: 0.99
  tau: 0.005
  net_arch:
  - 256
  - 256
  learning_starts: 500
  ent_coef: auto
  train_freq: 1
  gradient_steps: 1
  n_critics: 2
  critic_layer_norm: false
  critic_dropout: 0.0
  rollout_actor: backend
her:
  n_sampled_goal: 4
  goal_selection_strategy: future
curriculum:
  window: 100
  threshold: 0.8
ddpg:
  noise: ou
  noise_sigma: 0.2
  noise_theta: 0.15
evaluation:
  freq: 10000
  episodes: 30
  stage: 3
  seed_offset: 1000000
  best_by: success
checkpoint_freq: 10000
torch_threads: 1
backend: sb3
