# At-rest candidate u. Result (seed 601, SBX, 100k, 2,199 s beside the test suite and CI): 0.57 first touch, 7 of 30
# stopped, hold 0.55, final distance median 0.105 m (p95 0.47), settled EE 0.052 m/s, limiter share 0.13 — rejected:
# 1-8 of 30 stopped at every evaluation (rest_n: 0-2), 35 of the 45 stops the wrist's (joints 5-7); likely the
# per-link payloads to x2 (wrist mass ratios where PyBullet's joint damping rings), not measured apart.
# What it is: rest_n with the controller told the load (sim.controller_knows_load: its gravity
# compensation and the mass matrix of its damping and limiter take the arm's actual link masses,
# as a KUKA with its load data set) and payloads up to x2.0 per link (rest_n: x0.5-x1.5, the
# controller on the nominal arm). rest_n's fixed-payload failures (2-45 of 100 stopped at x0.5-x2)
# vanish when its controller is told the load (experiments/probes/known_load_probe.py); this
# trains the policy on that controller.
#   iiwa-rl train --config experiments/deploy_rest/rest_u.yaml --seed 601 --out runs/deploy_rest/rest_u/seed601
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
  mass_scale_range: [0.5, 2.0]   # rest_n: [0.5, 1.5]
  mass_scale_per_link: true
  controller_knows_load: true   # rest_n: false (the nominal arm)
  damping_scale_range: [0.3, 1.2]   # x1.5 with link 7 at x0.5-0.6 rings joint 7 at zero torque
  soft_velocity_factor: 0.8
  damping_rate: 20.0   # the controller damping through its model's mass matrix: every mode decays at 20/s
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
  limiter_penalty: 3.0   # -1 x the share of joint-physics-steps the effort limiter bounded, per step
run_on_from_stage: 3
sac: {learning_starts: 1000, learning_rate: 1.0e-3, gamma: 0.95, gradient_steps: 2, rollout_actor: numpy}   # as rest_n
evaluation: {best_by: control}
