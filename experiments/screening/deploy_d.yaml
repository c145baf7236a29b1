# Screening candidate for the deploy profile, kept reproducible:
#   iiwa-rl train --config experiments/screening/deploy_d.yaml --backend sbx --seed 601 --steps 150000 --out runs/deploy/deploy_d/seed601
# deploy_b with 4x the action-rate penalty (0.5 -> 2.0): deploy_b's policy held the goal
# (hold 0.90-0.94 from 60k) by switching between full actions, action rate ~1.0 and
# worst-joint chatter 0.13-0.23; the penalty -λ‖a_t − a_{t−1}‖²/7 makes that cost ~0.3 per
# step instead of ~0.07, against the 1 per step of being outside the goal.
# Result that decided it: not run yet.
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
  action_rate_penalty: 2.0
  joint_velocity_penalty: 0.2
  success_dwell_steps: 1
  torque_scale: [143.0, 194.0, 57.0, 41.0, 2.4, 1.5, 0.1]
  obs_noise_std: [0.01, 0.05]
  action_delay_range: [0, 1]
run_on_from_stage: 3
sac: {learning_starts: 1000}
evaluation: {best_by: control}
