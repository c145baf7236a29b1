# Screening candidate for the deploy profile, kept reproducible:
#   iiwa-rl train --config experiments/screening/deploy_f.yaml --backend sbx --seed 601 --steps 150000 --out runs/deploy/deploy_f/seed601
# deploy_c with arrival shaping, v_ref 1.0 m/s (task.goal_speed_ref): a step that ends within δ
# earns −min(1, (v_EE / v_ref)²) instead of 0. deploy_c met 12 of 14 deploy targets but arrived
# at 0.88 m/s (target 0.5) and held 0.948 (0.95); deploy_e's joint-speed penalty (μ 100) slowed
# the whole motion (8-12 % of joint-steps at a cap, deploy_c 27 %) but not the arrival
# (0.8-1.0 m/s) and cost hold (0.50-0.68). The arrival cost acts only where the arrival is.
# Random half-scale torques move the EE at 0.33 / 0.54 / 0.79 m/s (10th / 50th / 90th
# percentile), so v_ref sets how much of HER's relabelled successes keep a reward above −1:
# deploy_f (v_ref 1.0) keeps most, deploy_g (v_ref 0.5, the target) makes a fast arrival worth
# no more than a miss.
# Result that decided it: seed 601 on SBX, 150k steps (2026-12-20, 448d58e, 2,295 s; best model at 130k):
#   Stage 2 at 16,530, Stage 3 at 25,898, evaluation success 1.00 from 40k on, EE at the first
#   reach 0.68-0.81 m/s (deploy_c 0.73-1.00), chatter 0.02-0.06, hold 0.60-0.90 over 100k-150k
#   (deploy_c 0.92-0.97): a little slower, less steady; held out in results/deploy/deploy_f_seed601_best_check.json.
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
  goal_speed_ref: 1.0
  success_dwell_steps: 1
  torque_scale: [71.5, 97.0, 28.5, 20.5, 1.2, 0.75, 0.05]
  obs_noise_std: [0.01, 0.05]
  action_delay_range: [0, 1]
run_on_from_stage: 3
sac: {learning_starts: 1000}
evaluation: {best_by: control}
