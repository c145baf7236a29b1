# The paper as written (Table 2 and §2-3); where the paper is silent, PyBullet's and the
# URDF's behaviour (see docs/FIDELITY.md): upright start, URDF damping 0.5, PyBullet's
# 100 rad/s speed cap, raw joint velocities in the observation.
algo: curriculum-sac-her
profile: paper
steps: 300000            # env (policy) steps
sim: {}
task: {}
terminate_on_success: true
sac:
  learning_rate: 3.0e-4  # Adam, constant
  batch_size: 256
  buffer_size: 500000
  gamma: 0.99
  tau: 0.005
  net_arch: [256, 256]   # ReLU
  learning_starts: 500   # the paper does not say; SB3's HER cannot sample before the first
                         # episode ends (500 steps), so its default of 100 crashes
  ent_coef: auto
  train_freq: 1
  gradient_steps: 1
her:
  n_sampled_goal: 4
  goal_selection_strategy: future
curriculum:
  window: 100            # episodes
  threshold: 0.8
ddpg:
  noise: ou              # the paper: "typically Ornstein-Uhlenbeck"
  noise_sigma: 0.2
  noise_theta: 0.15
evaluation:
  freq: 10000            # env steps
  episodes: 30
  stage: 3
  seed_offset: 1000000
checkpoint_freq: 10000   # env steps
torch_threads: 1
