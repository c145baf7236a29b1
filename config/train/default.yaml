# Measured defaults (docs/FIDELITY.md): home pose 0.07 m above g_c, joint damping 0.1,
# the URDF's 10 rad/s speed cap, joint velocities x 0.1 in the observation, no goal within
# 0.05 m of the start. Learning hyperparameters as in the paper (Table 2), except
# learning_starts (1000 random steps before the first update; as in an early probe run).
algo: curriculum-sac-her
profile: default
steps: 300000            # env (policy) steps
sim: {}
task: {}
terminate_on_success: true
sac:
  learning_rate: 3.0e-4
  batch_size: 256
  buffer_size: 500000
  gamma: 0.99
  tau: 0.005
  net_arch: [256, 256]
  learning_starts: 1000
  ent_coef: auto
  train_freq: 1
  gradient_steps: 1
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
checkpoint_freq: 10000
torch_threads: 1
