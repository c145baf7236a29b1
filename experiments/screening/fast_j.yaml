# Screening candidate for the `fast` profile, kept reproducible:
#   iiwa-rl train --config experiments/screening/fast_j.yaml --seed 701 --out runs/fast/fast_j/seed701
# fast_i with 2 updates per env step instead of 4: the update is ~2/3 of fast_i's time per
# step (90 env steps/s at load 3), and with 50-step training episodes fast_i converged at
# 4,000 steps on 4 of 4 seeds, so half the updates may still converge well inside 20k.
# Result that decided it: seeds 701-704 (2026-12-19, da0bbf3, one core; the other ran a study run and
#   a 50-run ROS test loop, load ~4): converged at 6,000 on all four (success 1.0 from 6k or 8k to
#   20k), final success 1.0; 150 / 123 / 127 / 139 s (trainer, 20k steps) against fast_i's 194-207 s.
#   Chosen: config/train/fast.yaml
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
