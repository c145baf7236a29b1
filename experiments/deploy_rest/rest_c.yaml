# At-rest candidate c (rest_b with the controller damping that caps joint speeds). Result (seed 601, SBX,
# stopped at 40k of 100k): still Stage 1, 17-29 of 30 evaluation episodes stopped (joints 1, 3, 7, then the
# EE at 0.495 m/s), training success 0.51-0.72; rejected for rest_d. Probe (the aggressive random
# command, 10 Stage-3 episodes): no joint-speed stop left, 10 of 10 still stop on the EE speed (0.495-0.526 m/s):
# the policy must learn to keep the EE under 0.45 m/s (a stop costs 100).
# It is the deploy profile on the honest simulator plus
#  - the controller's joint damping D = torque_scale / R820 speed (N·m·s/rad): a full action settles at a
#    joint's speed limit, a zero command brakes (D dt / I_min <= 1.05: stable at 240 Hz);
#  - a cost inside the ball, -min(0.5, (v/0.1 m/s)^2 + (d/0.05 m)^2): stillness and precision pay;
#  - a safety stop costs 100 (= never reaching at gamma 0.99);
#  - the limiter's speed bounds at 0.8 of the monitored limits (soft_velocity_factor): rest_a tripped the
#    monitor in 30 of 30 evaluation episodes at 10k-20k (EE 0.50-0.54 m/s, joint 3 1.93 rad/s), coupling overshooting a
#    limiter bound at the limit itself;
#  - damping range x0.3-1.2 (x1.5 rings joint 7 at zero torque with link 7 light).
#   iiwa-rl train --config experiments/deploy_rest/rest_c.yaml --seed 601 --out runs/deploy_rest/rest_c/seed601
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
  soft_velocity_factor: 0.8
  controller_damping: [48.3, 65.5, 16.3, 15.6, 0.529, 0.318, 0.0212]   # torque_scale / R820 speed: a full action settles at the limit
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
