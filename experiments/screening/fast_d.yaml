# Screening candidate for the `fast` profile, kept reproducible:
#   iiwa-rl train --config experiments/screening/fast_d.yaml --seed 701 --out runs/fast/fast_d/seed701
# fast_a (SAC+HER straight on Stage 3; [64, 64]; lr 1e-3; γ 0.95) on the SBX backend with
# two updates per env step.
# Result that decided it: seed 701 (2026-12-18, under load): success 0.03/0.10/0.10/0.07/0.53/0.63/0.80/0.77/0.80/1.00
#   at 2k..20k — not converged by 20k (3 evaluations >= 0.8 needed).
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
  gradient_steps: 2
evaluation: {freq: 2000}
checkpoint_freq: 10000
