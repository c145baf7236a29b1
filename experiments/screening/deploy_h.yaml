# Screening candidate for the deploy profile, kept reproducible:
#   iiwa-rl train --config experiments/screening/deploy_h.yaml --backend sbx --seed 601 --steps 150000 --out runs/deploy/deploy_h/seed601
# deploy_g (arrival shaping, v_ref 0.5 m/s) with the cost of a step within δ capped at 4
# instead of 1 (task.goal_speed_cap). deploy_f and deploy_g arrived no slower than deploy_c
# (0.68-0.81 m/s) because with the cap at 1 a fast step inside the ball costs what a step
# outside does: braking inside the ball costs the same as braking before it, so only the
# final stillness pays. With the cap at 4 a step inside at v > v_ref costs (v/0.5)² > 1, more
# than a miss: at 0.75 m/s 2.25, so slowing to v_ref before entering pays, and the break-even
# entry speed is the target's 0.5 m/s.
# Result that decided it: seed 601 on SBX, stopped after its 80k evaluation (2026-12-20, 18952b2;
#   checkpoint at 80k kept): Stage 2 at 20,137, Stage 3 at 30,273 (later than deploy_c's
#   25,434), success 0.77-1.00 on Stage 3, EE 0.72-0.84 m/s at the first reach, hold 0.18-0.50.
#   An in-process look at deploy_c's best model (5 episodes) says why the arrival shaping
#   barely moves the entry speed: the policy brakes from 1.0-2.2 m/s to 0.7-1.0 m/s at the
#   ball's edge and keeps 0.6-1.1 m/s for the 3-4 steps to the goal's centre; a reach of
#   0.25-0.35 m in 15-24 steps (0.25-0.4 s) cannot enter at 0.5 m/s (a minimum-jerk reach
#   enters 5 cm out at 1.3-1.45x its mean speed: a 0.25 m reach entering at 0.5 m/s takes
#   >= 0.72 s, 43 steps), so the target asks for reaches two to three times as long against
#   the 1-per-step cost of time; a cost inside of 2-4 per fast step is about what the extra
#   steps outside would cost, so it does not pay.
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
  goal_speed_cap: 4.0
  success_dwell_steps: 1
  torque_scale: [71.5, 97.0, 28.5, 20.5, 1.2, 0.75, 0.05]
  obs_noise_std: [0.01, 0.05]
  action_delay_range: [0, 1]
run_on_from_stage: 3
sac: {learning_starts: 1000}
evaluation: {best_by: control}
