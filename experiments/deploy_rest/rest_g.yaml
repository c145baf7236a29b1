# At-rest candidate g. Result (seed 601, SBX, 100k steps, ~11 min beside a study run): last evaluation 0.80 first
# touch, 1 of 30 stopped, hold 0.29, final distance median 0.155 m, settled EE 0.18 m/s, limiter share 0.77
# (0.93-0.99 until 80k); best (60k) 0.73 / 2 / 0.32 / 0.26 m. Better than rest_f, far from the targets. What it is: rest_f + task.limiter_penalty 1.0, each step
# costs the share of its joint-physics-steps on which the effort limiter bounded the torque (0..1).
# Why: rest_f's best model lets the limiter be its controller: |a| ~ 1 on every step, the EE at the model
# limiter's Cartesian bound (0.36 m/s), the limiter bounding 0.84 of the joint-steps (4 Stage-3 episodes,
# seed 950; experiments/probes/episode_trace.py shows it touching at 20-60 steps and wandering 0.3-0.9 m off).
# A policy that must pay for every limited step has to brake by itself; slow motion inside the soft bounds
# is free, so the cost does not favour standing still.
#   iiwa-rl train --config experiments/deploy_rest/rest_g.yaml --seed 601 --out runs/deploy_rest/rest_g/seed601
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
  limiter_penalty: 1.0   # -1 x the share of joint-physics-steps the effort limiter bounded, per step
run_on_from_stage: 3
sac: {learning_starts: 1000}
evaluation: {best_by: control}
