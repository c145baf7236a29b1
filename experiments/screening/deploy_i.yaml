# Screening candidate for the deploy profile, kept reproducible:
#   iiwa-rl train --config experiments/screening/deploy_i.yaml --backend sbx --seed 601 --steps 150000 --out runs/deploy/deploy_i/seed601
# deploy_h with the cost of a fast step within δ capped at 16 instead of 4: deploy_h's
# 2-4 per fast step inside the ball was about what the extra steps of a slower reach
# outside cost, so the arrival stayed at 0.72-0.84 m/s; at 16 (reached at 2 m/s) the 3-4 fast
# steps inside cost 10-40 against the ~20 steps a 0.5 m/s entry adds.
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
  action_rate_penalty: 0.5
  joint_velocity_penalty: 0.2
  goal_speed_ref: 0.5
  goal_speed_cap: 16.0
  success_dwell_steps: 1
  torque_scale: [71.5, 97.0, 28.5, 20.5, 1.2, 0.75, 0.05]
  obs_noise_std: [0.01, 0.05]
  action_delay_range: [0, 1]
run_on_from_stage: 3
sac: {learning_starts: 1000}
evaluation: {best_by: control}
