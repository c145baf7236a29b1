# Screening candidate for the `fast` profile, kept reproducible:
#   iiwa-rl train --config experiments/screening/fast_f.yaml --seed 701 --out runs/fast/fast_f/seed701
# fast_e (SAC+HER on Stage 3, SBX, [64, 64], lr 1e-3, γ 0.95, 4 updates per env step) with
# DroQ's critics (layer norm, dropout 0.01): the regularization DroQ adds for many updates
# per step.
# Result that decided it: seed 701 (2026-12-19, one core, the other busy): success .10 .13 .17 .30 .63 .83 1.0 .97
#   1.0 1.0 at 2k..20k, converged at 12,000; 651 s (slower per step than fast_e).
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
  critic_layer_norm: true
  critic_dropout: 0.01
evaluation: {freq: 2000}
checkpoint_freq: 10000
