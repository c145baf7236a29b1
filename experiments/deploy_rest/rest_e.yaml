# At-rest candidate e. Result (seed 601, SBX, stopped at 10k): 26 of 30 evaluation episodes stopped (joint 1
# at 1.67-1.97 rad/s against 1.63), training success 0.26: the per-joint limiter still lets coupling through.
# Rejected for rest_f. What it was: rest_d with the controller damping through the model instead of per joint:
#  - damping_rate 20/s: -M(q) 20 q̇ with the nominal mass matrix, so every mode of the arm decays at 20/s whatever
#    its inertia (stable at 240 Hz: 20 dt = 0.08). Why: per-joint damping (rest_c's ts/v, rest_d's ts/(0.6 v)) is
#    unstable where joint axes 1 and 3 align and the mode between them is light: 20 steps after a hard push ends,
#    joints 1 and 3 still turn at 4.8 and 6.7 rad/s with rest_c's D (1.2 and 2.2 with none); rest_d's 10k
#    evaluation stopped 30 of 30 episodes, joint 6 at 3.4-3.9 rad/s.
#  - the Cartesian speed term's gain 1000 N·s/m, the speed margin 0.8, the in-ball cost, the stop penalty 100.
# Probe (experiments/probes/limiter_probe.py, the aggressive random command): 10 of 10 Stage-3 episodes stop
# (joint 3 at 1.94, joint 4 at 1.45-1.51 rad/s): the policy has to learn gentler commands than that.
#   iiwa-rl train --config experiments/deploy_rest/rest_e.yaml --seed 601 --out runs/deploy_rest/rest_e/seed601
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
  damping_rate: 20.0   # the controller damping through the nominal mass matrix: every mode decays at 20/s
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
