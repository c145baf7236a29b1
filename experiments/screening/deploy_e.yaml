# Screening candidate for the deploy profile, kept reproducible:
#   iiwa-rl train --config experiments/screening/deploy_e.yaml --backend sbx --seed 601 --steps 150000 --out runs/deploy/deploy_e/seed601
# deploy_c (half deploy_b's action scale) with a joint-speed penalty that the R820's speeds
# feel (μ 0.2 -> 100): deploy_c brought worst-joint chatter to 0.05 (deploy_b 0.14) by 60k
# steps but still arrived at 0.73 m/s with 24 % of the joint-steps at a speed cap. The penalty
# −μ‖q̇ · 0.1‖²/7 was sized for the URDF's 10 rad/s: at the R820's caps (1.31-2.36 rad/s) μ 0.2
# costs 0.007 per step, nothing against the 1 per step outside δ. With μ 100 every joint at its
# cap costs 3.6 per step, so a reach that trades time (1 per step) against speed has its
# optimum near half the caps (f* = 1/sqrt(0.0364 μ) = 0.52), i.e. about 0.45 m/s at the EE;
# inside δ (reward 0) any motion costs, so holding still pays.
# Result that decided it: seed 601 on SBX, stopped at 100k (2026-12-20, 351360c; checkpoint at 100k kept):
#   Stage 3 at 25,630, evaluation success 1.00 from 40k, 8-12 % of the joint-steps at a speed
#   cap (deploy_c 22-29 %) — but EE 0.72-1.0 m/s at the first reach (no slower than deploy_c's)
#   and hold 0.22-0.68 (deploy_c 0.81-0.97 over the same steps): the penalty slows the whole
#   motion, not the arrival, and makes every correction inside δ cost. Not pursued; next
#   deploy_f / deploy_g (arrival shaping).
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
  joint_velocity_penalty: 100.0
  success_dwell_steps: 1
  torque_scale: [71.5, 97.0, 28.5, 20.5, 1.2, 0.75, 0.05]
  obs_noise_std: [0.01, 0.05]
  action_delay_range: [0, 1]
run_on_from_stage: 3
sac: {learning_starts: 1000}
evaluation: {best_by: control}
