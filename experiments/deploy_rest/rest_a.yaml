# At-rest candidate a. Result: stopped at 20k of 100k (seed 601, SBX, 2026-12-22): still Stage 1, every one of
# 30 evaluation episodes ended in a safety stop after ~30 steps (EE 0.50-0.54 m/s against 0.495, joint 3
# 1.93 rad/s against 1.925); training success 0.36-0.53. Rejected for rest_b / rest_c.
# What it is: the deploy profile on the honest simulator plus
#  - the controller's joint damping (0.25 k_v, N·m·s/rad): a zero command brakes the arm;
#  - a cost inside the ball, -min(0.5, (v/0.1 m/s)^2 + (d/0.05 m)^2): stillness and precision pay;
#  - a safety stop costs 100 (= never reaching at gamma 0.99);
#  - damping range x0.3-1.2 (x1.5 rings joint 7 at zero torque with link 7 light).
#   iiwa-rl train --config experiments/deploy_rest/rest_a.yaml --seed 601 --out runs/deploy_rest/rest_a/seed601
algo: curriculum-sac-her
profile: default
steps: 100000
backend: sbx
sim:
  max_torque: 320.0
  joint_velocity_limits: [1.48, 1.48, 1.75, 1.31, 2.27, 2.36, 2.36]
  joint_torque_limits: [320.0, 320.0, 176.0, 176.0, 110.0, 40.0, 40.0]
  gravity_compensation: true
  ee_speed_limit: 0.45
  effort_limiter: true     # the R820's limits as torque (ros2_control joint_limits), never a state clamp
  safety_monitor: true     # a speed over limit x 1.1 (or an angle past its limit) stops the arm: a failure
  mass_scale_range: [0.5, 1.5]
  mass_scale_per_link: true
  damping_scale_range: [0.3, 1.2]   # x1.5 with link 7 at x0.5-0.6 rings joint 7 at zero torque
  controller_damping: [5.75, 39.5, 2.65, 7.0, 0.425, 0.3, 0.018]   # 0.25 k_v: torque mode's joint impedance, stiffness 0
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
  safety_stop_penalty: 100.0
  goal_speed_ref: 0.1
  goal_distance_ref: 0.05
  goal_speed_cap: 0.5
run_on_from_stage: 3
sac: {learning_starts: 1000}
evaluation: {best_by: control}
