# The deploy profile, chosen by measurement: experiments/screening/deploy_j.yaml at the budget and backend
# its seeds 601-603 were run with (`--steps 150000 --backend sbx`; results/deploy/deploy_j).
# The LBR iiwa 14 R820's joint speed and torque limits, as torque (the effort limiter) and
# watched by the safety monitor, and a per-joint action scale; gravity compensation as in the real torque mode; the
# controller's Cartesian speed limit 0.45 m/s; the paper's future-work randomization in every
# stage plus per-link payload x0.5-x1.5 and a 0-1 step action delay; a two-step history of
# (q, qd, a) and the previous action in the observation; torque-rate and joint-speed
# penalties; run-on episodes from Stage 3; the best model by control. docs/FIDELITY.md gives
# every limit and its source; results/deploy/README.md the figures. The bundled model
# (models/curriculum_sac_her_deploy) is seed 601's. Needs the SBX extra for this backend
# (pip install '.[sbx]'; scripts/setup.sh has it); --backend sb3 trains the same SAC, slower.
algo: curriculum-sac-her
profile: default
steps: 150000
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
  damping_scale_range: [0.3, 1.5]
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
run_on_from_stage: 3
sac: {learning_starts: 1000}
evaluation: {best_by: control}
