# Screening candidate for the `fast` profile, kept reproducible:
#   iiwa-rl train --config experiments/screening/fast_c.yaml --seed 701 --out runs/fast/fast_c/seed701
# fast_b (curriculum, window 20; [64, 64]; lr 1e-3; γ 0.95) on the SBX backend with two
# updates per env step (an update costs ~1.6 ms there at these sizes).
# Result that decided it: not run yet (results/fast/README.md).
algo: curriculum-sac-her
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
curriculum: {window: 20}
evaluation: {freq: 2000}
checkpoint_freq: 10000
