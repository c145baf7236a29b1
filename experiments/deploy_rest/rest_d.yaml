# At-rest candidate d. Result (seed 601, SBX, stopped at 20k): 30 then 18 of 30 evaluation episodes stopped
# (training success 0.60, 0.78, still Stage 1), joint 6
# at 3.4-3.9 rad/s: per-joint damping this strong is unstable where joint axes align (see rest_e). Rejected.
# What it was: rest_c with a stronger controller (the aggressive random command of the probe below stops
# 3 of 10 Stage-3 episodes, against 10 of 10 for rest_c):
#  - controller damping D = torque_scale / (0.6 R820 speed): a full action settles at 0.6 of a joint's limit
#    (D dt / I_min <= 1.77 at 240 Hz: stable at every pose);
#  - the Cartesian speed term's gain 1000 N·s/m (200: the EE overshoots the 0.45 m/s limit to the monitor's
#    0.495 under a hard push; 3000 and a stiffer limiter k_v x3 ring the wrist).
# rest_c's result (seed 601, SBX, 2026-12-22, stopped at 40k of 100k): still Stage 1 at 40k, 17-29 of 30
# evaluation episodes stopped (first joints 1, 3, 7 at their speed limits, then the EE at 0.495 m/s), training
# success 0.51-0.72 in Stage 1 (the curriculum needs 0.8).
# Everything else as rest_c (the deploy profile, the speed margin 0.8, the in-ball cost, the stop penalty 100).
# Probe: python experiments/probes/limiter_probe.py experiments/deploy_rest/rest_d.yaml 1000,1,1 (a <- 0.7 a + 0.6 U[-1, 1], 10 Stage-3 episodes, seeds 100-109).
#   iiwa-rl train --config experiments/deploy_rest/rest_d.yaml --seed 601 --out runs/deploy_rest/rest_d/seed601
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
  controller_damping: [80.5, 109.2, 27.1, 26.1, 0.881, 0.53, 0.0353]   # torque_scale / (0.6 R820 speed)
  ee_speed_gain: 1000.0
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
