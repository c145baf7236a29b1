# Screening candidate for the deploy profile, kept reproducible:
#   iiwa-rl train --config experiments/screening/deploy_j.yaml --backend sbx --seed 601 --steps 150000 --out runs/deploy/deploy_j/seed601
# deploy_c under the controller's Cartesian speed limit (sim.ee_speed_limit 0.45 m/s: every
# joint's speed scaled down together when the EE would move faster), on the simulator whose
# per-joint caps hold the angles too (from 2026-12-20; before, deploy_c's best model moved
# joints 1-4 at 1.30-1.59x their caps while their speeds read 1.00x). No reward taught
# deploy_c-deploy_h to arrive below 0.7 m/s (their reaches are two to three times too short
# for it); a real arm's controller enforces such a limit itself (speed monitoring, reduced
# speed), so the policy only has to reach and hold under it. 0.45 leaves 10 % to the 0.5 m/s
# target for the step-to-step scaling error (<= 2 %, test_simulator).
# Result that decided it (so far): seed 601 on SBX, 150k steps (2026-12-20, fefce04, 2,569 s; best model at 140k): Stage 2 at
#   14,425, Stage 3 at 23,636, evaluation success 1.00 from 60k, EE 0.42-0.45 m/s at the first
#   reach, hold 0.91-1.00 from 80k; the best model at 80k held out (30 episodes per condition)
#   met 9 of 14 deploy targets (misses: hold 0.897, chatter 0.058, hold 0.881 at mass x1.5);
#   the best model at 140k, 100 episodes per condition (`iiwa-rl deploy-check
#   results/deploy/deploy_j/seed601/best_model.zip --episodes 100 --seed 616161 --json`), met
#   all 14: first touch 1.00, dwell 1.00, hold 0.977, chatter 0.031, EE 0.431 m/s, peak speed
#   1.00 / torque 0.50 of the R820's, hold 0.959-0.977 under every condition. Seeds 602 and
#   603 (2026-12-20, 06fd00a) met all 14 too (hold 0.963 / 0.953, chatter 0.029 / 0.049):
#   chosen as the `deploy` profile (config/train/deploy.yaml); seed 601 is the bundled model.
algo: curriculum-sac-her
profile: default
steps: 300000
sim:
  max_torque: 320.0
  joint_velocity_limits: [1.48, 1.48, 1.75, 1.31, 2.27, 2.36, 2.36]
  joint_torque_limits: [320.0, 320.0, 176.0, 176.0, 110.0, 40.0, 40.0]
  gravity_compensation: true
  ee_speed_limit: 0.45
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
