algo: curriculum-sac-her
profile: default
steps: 100000
seed: 601
sim:
  max_torque: 320.0
  joint_velocity_limits:
  - 1.48
  - 1.48
  - 1.75
  - 1.31
  - 2.27
  - 2.36
  - 2.36
  joint_torque_limits:
  - 320.0
  - 320.0
  - 176.0
  - 176.0
  - 110.0
  - 40.0
  - 40.0
  gravity_compensation: true
  ee_speed_limit: 0.45
  effort_limiter: true
  safety_monitor: true
  mass_scale_range:
  - 0.5
  - 2.0
  mass_scale_per_link: true
  controller_knows_load: true
  damping_scale_range:
  - 0.3
  - 1.2
  soft_velocity_factor: 0.8
  damping_rate: 20.0
  model_limiter_horizon: 0.0125
  ee_speed_gain: 200.0
  actuator_gain_range:
  - 0.8
  - 1.2
  latency_range:
  - 0.0
  - 0.003
task:
  prev_action_in_obs: true
  obs_history: 2
  action_rate_penalty: 0.5
  joint_velocity_penalty: 0.2
  success_dwell_steps: 1
  torque_scale:
  - 71.5
  - 97.0
  - 28.5
  - 20.5
  - 1.2
  - 0.75
  - 0.05
  obs_noise_std:
  - 0.01
  - 0.05
  action_delay_range:
  - 0
  - 1
  safety_stop_penalty: 100.0
  goal_speed_ref: 0.1
  goal_distance_ref: 0.05
  goal_speed_cap: 0.5
  limiter_penalty: 3.0
terminate_on_success: true
run_on_from_stage: 3
penalty_from_stage: 1
penalty_ramp_steps: 0
train_episode_steps: null
sac:
  learning_rate: 0.001
  batch_size: 256
  buffer_size: 500000
  gamma: 0.95
  tau: 0.005
  net_arch:
  - 256
  - 256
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
  best_by: control
checkpoint_freq: 10000
torch_threads: 1
backend: sbx
