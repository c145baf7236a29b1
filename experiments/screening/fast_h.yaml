# Screening candidate for the `fast` profile, kept reproducible:
#   iiwa-rl train --config experiments/screening/fast_h.yaml --seed 701 --out runs/fast/fast_h/seed701
# fast_e (SAC+HER on Stage 3, SBX, [64, 64], lr 1e-3, γ 0.95, 4 updates per env step) with
# its exploration actions drawn in NumPy (sac.rollout_actor: numpy — the same squashed
# Gaussian without two JAX dispatches per env step), on the one-pass HER sampler (937132e)
# and with XLA's compilations kept on disk: the same algorithm at less cost per step.
# Result that decided it: seeds 701/702/703 (2026-12-19, 7b8edd4, one core; the other ran a study run and
#   a 50-run ROS test loop): success .07 .03 .00 .17 .13 .17 .33 .63 .77 .83 / .03 .00 .10 .13 .13 .47 .57 .43 .67 .80 /
#   .03 .13 .17 .00 .33 1.0 1.0 1.0 1.0 1.0 at 2k..20k: converged on 703 only (12,000); 226 / 188 / 205 s (trainer)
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
  rollout_actor: numpy
evaluation: {freq: 2000}
checkpoint_freq: 10000
