# Screening candidate for the deploy profile, kept reproducible:
#   iiwa-rl train --config experiments/screening/deploy_k.yaml --backend sbx --seed 601 --steps 150000 --out runs/deploy/deploy_k/seed601
# deploy_j (which meets every deploy target on seeds 601-603) plus a cost on moving inside
# the ball: a step ending within delta costs -min(0.5, (v_EE / 0.2 m/s)^2) instead of 0
# (task.goal_speed_ref / goal_speed_cap, env_core.goal_speed_cost; HER relabels with it).
# Why: deploy_j holds (0.95-0.98) but does not come to rest at the goal - from 1 s after the
# first reach its EE keeps moving at 0.33 m/s (30 episodes, seed 424242; the smooth model:
# 0.04 m/s), joints at their caps on 13 % of the joint-steps, wandering 1-4 cm inside the
# ball. The cap 0.5 keeps a fast step inside better than a step outside, so the reach
# signal stays; the Cartesian limit already does the arrival.
# Result that decided it: seed 601 on SBX, 150k steps (2026-12-20, d8ff4cd, 2,829 s): Stage 3 at
#   23,651, success 1.00 from 40k, EE 0.41-0.44 m/s at the first reach, but the EE still moves
#   at 0.31-0.37 m/s from 1 s after the reach (deploy_j: 0.33) and hold fell to 0.57-0.82
#   from 80k (deploy_j: 0.83-0.98): the cost made leaving the ball cheaper relative to staying
#   and moving, not stillness easier to find. Rejected; deploy_j stays the deploy profile.
algo: curriculum-sac-her
profile: default
steps: 300000
sim:
  max_torque: 320.0
  joint_velocity_limits: [1.48, 1.48, 1.75, 1.31, 2.27, 2.36, 2.36]
  joint_torque_limits: [320.0, 320.0, 176.0, 176.0, 110.0, 40.0, 40.0]
  gravity_compensation: true
  ee_speed_limit: 0.45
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
  torque_scale: [71.5, 97.0, 28.5, 20.5, 1.2, 0.75, 0.05]
  obs_noise_std: [0.01, 0.05]
  action_delay_range: [0, 1]
  goal_speed_ref: 0.2
  goal_speed_cap: 0.5
run_on_from_stage: 3
sac: {learning_starts: 1000}
evaluation: {best_by: control}
