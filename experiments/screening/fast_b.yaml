# Screening candidate for the `fast` profile, kept reproducible:
#   iiwa-rl train --config experiments/screening/fast_b.yaml --seed 701 --out runs/fast/fast_b/seed701
# fast_a with the curriculum, its window cut to 20 episodes (100 would need more episodes
# than 20k steps hold while the arm still fails its 500-step episodes).
# Result that decided it: not run yet (results/fast/README.md).
algo: curriculum-sac-her
profile: default
steps: 20000
sac:
  learning_rate: 1.0e-3
  gamma: 0.95
  net_arch: [64, 64]
  buffer_size: 100000
  learning_starts: 1000
curriculum: {window: 20}
evaluation: {freq: 2000}
checkpoint_freq: 10000
