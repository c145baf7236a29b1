# Screening candidate for the `fast` profile, kept reproducible:
#   iiwa-rl train --config experiments/screening/fast_g.yaml --seed 701 --out runs/fast/fast_g/seed701
# fast_e with 3 updates per env step instead of 4 (a quarter less update time per step, for
# the 3-minute budget).
# Result that decided it: seed 701: converged at 16,000; seed 702: .07 .07 .03 .03 .30 .40 .50 .37 .53 .90,
#   not converged by 20k (2026-12-18/19, one core, the other busy).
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
  gradient_steps: 3
evaluation: {freq: 2000}
checkpoint_freq: 10000
