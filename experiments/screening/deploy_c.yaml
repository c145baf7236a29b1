# Screening candidate for the deploy profile, kept reproducible:
#   iiwa-rl train --config experiments/screening/deploy_c.yaml --backend sbx --seed 601 --steps 150000 --out runs/deploy/deploy_c/seed601
# deploy_b with half the action scale: deploy_b held (hold 0.90-0.94 from 60k) but like a
# bang-bang controller against the R820's speed caps: worst-joint chatter 0.13-0.23, action
# rate ~1.0, ~4,000 speed clamps per 500-step episode (28 % of the joint-steps at a cap), EE
# 0.93-0.97 m/s at the first reach. deploy_a's scale lets one full-scale step change a joint's
# speed by about its cap; at half of it a joint needs two steps to reach its cap, so the policy
# can no longer jump from cap to cap in one step.
# Result that decided it: seed 601 on SBX, 150k steps (2026-12-20, 9ce7e75, 1,949 s; best model at 100k):
#   Stage 2 at 16,002, Stage 3 at 25,434, evaluation success 1.00 from 30k on, worst-joint
#   chatter 0.02-0.06 (deploy_b 0.11-0.23), torque 0.47-0.50 of the limits. Held out
#   (`iiwa-rl deploy-check results/deploy/deploy_c/seed601/best_model.zip --episodes 100 --seed 616161`):
#   meets 12 of 14 targets — first touch 1.00, dwell 1.00, chatter 0.030, hold >= 0.93 under
#   every deploy condition — but nominal hold 0.948 (target 0.95) and EE 0.88 m/s at the first
#   reach (target 0.5), 27 % of the joint-steps at a speed cap. Next: deploy_e (its speed penalty).
# Read with care (2026-12-20): trained and evaluated on the simulator whose per-joint speed clamp
#   left the angles as integrated: joints moved at up to 1.3-1.6x their caps while their speeds
#   read 1.0x (docs/FIDELITY.md "Joint limits"); the speed figures above are those readings.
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
  success_dwell_steps: 1
  torque_scale: [71.5, 97.0, 28.5, 20.5, 1.2, 0.75, 0.05]
  obs_noise_std: [0.01, 0.05]
  action_delay_range: [0, 1]
run_on_from_stage: 3
sac: {learning_starts: 1000}
evaluation: {best_by: control}
