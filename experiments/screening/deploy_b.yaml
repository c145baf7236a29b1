# Screening candidate for the deploy profile, kept reproducible:
#   iiwa-rl train --config experiments/screening/deploy_b.yaml --backend sbx --seed 601 --steps 150000 --out runs/deploy/deploy_b/seed601
# deploy_a with first-touch success (success_dwell_steps 1) for the curriculum and the
# Stage 1-2 terminations, as in `smooth`: deploy_a's 30-step dwell left the curriculum at
# Stage 1 (rolling success 0.00 by dwell, first-touch evaluation success 0.03-0.10 to 50k
# steps). Zero-action Stage-1 first-touch success with these physics is 0.32 against the
# random policy's 0.42 (results/deploy/README.md), so Stage 1 stays unsolved by doing
# nothing; holding is learned from Stage 3's run-on episodes (reward 0 per step inside δ)
# and judged at evaluation with `--task success_dwell_steps=30`.
# Result that decided it: seed 601 on SBX, 150k steps (2026-12-19, 8dcbdf4; best model at 60k): Stage 2 at 16,469,
#   Stage 3 at 24,301, evaluation success 1.00 from 40k on, hold 0.75 at 50k and 0.84-0.94 after;
#   held-out best model (100 Stage-3 episodes, seed 616161, its own randomized physics): first
#   touch 1.00, dwell (30 steps) 1.00, hold 0.951, within the R820's limits (enforced; torque
#   0.84 of them) — but worst-joint chatter 0.157, EE 0.86 m/s at the first reach, 38 % of the
#   joint-steps at a speed cap: it holds like a bang-bang controller. Next: deploy_c, deploy_d.
# Read with care (2026-12-20): trained and evaluated on the simulator whose per-joint speed clamp
#   left the angles as integrated: joints moved at up to 1.3-1.6x their caps while their speeds
#   read 1.0x (docs/FIDELITY.md "Joint limits"); the speed figures above are those readings.
algo: curriculum-sac-her
profile: default
steps: 300000
sim:
  max_torque: 320.0
  joint_velocity_limits: [1.48, 1.48, 1.75, 1.31, 2.27, 2.36, 2.36]
  joint_torque_limits: [320.0, 320.0, 176.0, 176.0, 110.0, 40.0, 40.0]
  gravity_compensation: true
  mass_scale_range: [0.5, 1.5]
  mass_scale_per_link: true
  damping_scale_range: [0.3, 1.5]
  actuator_gain_range: [0.8, 1.2]
  latency_range: [0.0, 0.003]
task:
  prev_action_in_obs: true
  obs_history: 2
  action_rate_penalty: 0.5
  joint_velocity_penalty: 0.2
  success_dwell_steps: 1
  torque_scale: [143.0, 194.0, 57.0, 41.0, 2.4, 1.5, 0.1]
  obs_noise_std: [0.01, 0.05]
  action_delay_range: [0, 1]
run_on_from_stage: 3
sac: {learning_starts: 1000}
evaluation: {best_by: control}
