# The fast profile, chosen by measurement: identical to experiments/screening/fast_j.yaml (seeds 701-704
# were run under that name; results/fast/fast_j). SAC+HER straight on Stage 3 on the SBX
# backend: the rl-zoo3 reach sizes ([64, 64], lr 1e-3, γ 0.95, buffer 1e5, 1,000 random
# steps), 2 updates per env step, exploration drawn in NumPy, 50-step training episodes
# (evaluation keeps the protocol's 500 steps, 30 episodes on Stage 3, every 2,000 steps).
# A success-only reacher: it arrives fast and does not hold (see results/fast/README.md); for
# control use `smooth`. Needs the SBX extra: pip install '.[sbx]' (scripts/setup.sh has it).
algo: sac-her
profile: default
steps: 20000
backend: sbx
train_episode_steps: 50
sac:
  learning_rate: 1.0e-3
  gamma: 0.95
  net_arch: [64, 64]
  buffer_size: 100000
  learning_starts: 1000
  gradient_steps: 2
  rollout_actor: numpy
evaluation: {freq: 2000}
checkpoint_freq: 10000
