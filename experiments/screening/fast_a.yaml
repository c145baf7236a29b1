# Screening candidate for the `fast` profile, kept reproducible:
#   iiwa-rl train --config experiments/screening/fast_a.yaml --seed 701 --out runs/fast/fast_a/seed701
# SAC+HER straight on Stage 3 (no curriculum), the rl-zoo3 Fetch/Panda-reach sizes: [64, 64],
# learning rate 1e-3, γ 0.95, evaluations every 2,000 steps (30 episodes, the protocol's).
# Result that decided it: seed 701 (2026-12-18, SB3): success 0.63 at 20k, not converged (the
#   curve was on a machine since lost; not kept).
algo: sac-her
profile: default
steps: 20000
sac:
  learning_rate: 1.0e-3
  gamma: 0.95
  net_arch: [64, 64]
  buffer_size: 100000
  learning_starts: 1000
evaluation: {freq: 2000}
checkpoint_freq: 10000
