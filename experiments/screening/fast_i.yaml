# Screening candidate for the `fast` profile, kept reproducible:
#   iiwa-rl train --config experiments/screening/fast_i.yaml --seed 701 --out runs/fast/fast_i/seed701
# fast_h (SAC+HER on Stage 3, SBX, [64, 64], lr 1e-3, γ 0.95, 4 updates per env step, NumPy
# rollout actor) with 50-step training episodes (train_episode_steps; evaluation keeps the
# protocol's 500): a trained policy first reaches in 3–12 steps (fast_e's final
# evaluations), so a failing 500-step episode spends 490 steps on one goal; 20k steps hold
# ≤ 40 such episodes and ≥ 400 of 50 steps (the FetchReach/PandaReach episode length).
# Result that decided it: seeds 701/702/703 (2026-12-19, e0753a9, one core; the other ran a study run and
#   a 50-run ROS test loop): success .00 .97 1.0 ... 1.0 / .00 1.0 ... / .00 1.0 ... at 2k..20k: converged at 4,000
#   on all three, final success 1.0; 207 / 194 / 195 s (trainer, 20k steps). Chosen as `fast` until
#   fast_j (half the updates: converged at 6,000 on 4 of 4 seeds in 123-150 s) replaced it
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
  gradient_steps: 4
  rollout_actor: numpy
evaluation: {freq: 2000}
checkpoint_freq: 10000
