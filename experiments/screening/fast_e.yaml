# Screening candidate for the `fast` profile, kept reproducible:
#   iiwa-rl train --config experiments/screening/fast_e.yaml --seed 701 --out runs/fast/fast_e/seed701
# fast_d with four updates per env step (fast_d, seed 701: success 0.80 at 14k, 0.77 at 16k,
# 0.80 at 18k, 1.00 at 20k: not converged by 20k).
# Result that decided it: seeds 701, 702, 703 (2026-12-18/19, one core, the other busy): converged at 14,000,
#   16,000 and 8,000 (curves in results/fast/README.md). The leading candidate; 3-minute budget not met yet.
algo: sac-her
profile: default
steps: 20000
backend: sbx
sac:
  learning_rate: 1.0e-3
  gamma: 0.95
  net_arch: [64, 64]
  buffer_size: 100000
  learning_starts: 1000
  gradient_steps: 4
evaluation: {freq: 2000}
checkpoint_freq: 10000
