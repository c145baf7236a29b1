# At-rest candidate f. Result (seed 601, SBX, 100k steps, 2,459 s with other runs beside it): Stage 3 from
# ~30k; best evaluation (90k) 0.83 first touch, 0 of 30 stopped, hold 0.21, final distance median 0.31 m, settled
# EE 0.25 m/s; the last (100k) 0.63 / 8 stopped / 0.20 / 0.32 m. It touches the goal and leaves: far from the
# at-rest targets. What it is: rest_e with the effort limiter made coupled and model-based (sim.model_limiter_horizon):
# the acceleration a command asks of the nominal arm model, a = M^-1 tau, is clamped so that no joint's speed
# leaves its soft bounds (0.8 of the R820's) within 12.5 ms (3 physics steps), and the joint speeds that follow
# are scaled down until the EE is within its 0.8 x 0.45 m/s; then ros2_control's per-joint limits as before.
# Why: the per-joint limiter cannot see coupling (joints 1, 3, 4, 7 dragged past their limits by the others'
# torque) and a stronger per-joint or Cartesian gain rings. Probe (experiments/probes/limiter_probe.py, the
# aggressive random command, 10 Stage-3 episodes): 0 of 10 stop, joints at <= 0.92 of their limits
# (rest_e: 10 of 10; the bundled deploy profile's chain: 10 of 10).
# rest_e's result (seed 601, SBX, stopped at 10k): 26 of 30 evaluation episodes stopped (joint 1 at 1.67-1.97
# rad/s), training success 0.26.
#   iiwa-rl train --config experiments/deploy_rest/rest_f.yaml --seed 601 --out runs/deploy_rest/rest_f/seed601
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
  model_limiter_horizon: 0.0125   # 3 physics steps: the coupled, model-based speed limiter
  ee_speed_gain: 200.0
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
