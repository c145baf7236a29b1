# At-rest candidate t. Result (seed 601, SBX, 100k, 2,153 s beside two other processes): 0.43 first touch, 0 of 30
# stopped, hold 0.45, final distance median 0.244 m (p95 0.85), settled EE 0.132 m/s, limiter share 0.21 — rejected:
# worse than rest_n at every evaluation from 50k (first touch 0.43-0.60 against 0.57-0.83, limiter share 0.21-0.66
# against 0.02-0.39); the inner ball did not bring the arm closer (median 16-36 cm, with the misses).
# What it is: rest_n with an inner ball as the precision term: (d / 0.02 m)^4 under rest_n's cap
# of 0.5 — a step costs 0.5 anywhere from 1.8 cm to the 5 cm edge (as rest_n's from 3.5 cm),
# 0.06 at 1 cm, nearly nothing inside it: a two-tier sparse reward (-1 outside 5 cm, -0.5
# between 2 and 5 cm, about 0 within 1 cm) that HER relabels as the success ball's own
# reward (the same goal_speed_cost). rest_n's arms pass within 1 cm of the goal and drift
# back to 2-5 cm, where its quadratic term is flat under the cap; rest_r's cone (0.05 per cm
# everywhere inside) was too weak a pull to change that.
#   iiwa-rl train --config experiments/deploy_rest/rest_t.yaml --seed 601 --out runs/deploy_rest/rest_t/seed601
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
  goal_distance_ref: 0.02    # rest_n: 0.05
  goal_distance_power: 4.0   # rest_n: 2 (the default)
  goal_speed_cap: 0.5
  limiter_penalty: 3.0   # -1 x the share of joint-physics-steps the effort limiter bounded, per step
run_on_from_stage: 3
sac: {learning_starts: 1000, learning_rate: 1.0e-3, gamma: 0.95, gradient_steps: 2, rollout_actor: numpy}   # as rest_n
evaluation: {best_by: control}
