# Screening candidate for the deploy profile, kept reproducible:
#   iiwa-rl train --config experiments/screening/deploy_a.yaml --seed 601 --steps 150000 --out runs/deploy/deploy_a/seed601
# The real arm (docs/FIDELITY.md "Joint limits"): the LBR iiwa 14 R820's per-joint speed caps
# and torque limits, gravity compensation as in its torque mode, and the paper's future-work
# randomization in every stage (per-link mass, here widened to x0.5-x1.5 to cover a payload
# change; damping x0.3-x1.5; actuator gain +-20 %; latency U[0, 3] ms; encoder noise
# 0.01 rad / 0.05 rad/s; an action delay of 0-1 policy step). The policy sees its previous
# action and a two-step history (to tell a delayed action from a direct one). Success by a
# 0.5 s dwell (30 steps), so falling or drifting through the ball does not count.
# Action scale: with gravity compensated, the action only accelerates: per joint
# max(M_ii(home) x v_i x 60 Hz, the residual gravity load at mass x1.5) N·m, so a full-scale
# step changes a joint's speed by about its cap (docs/FIDELITY.md "Action scale").
# Result that decided it: seed 601 on SBX (2026-12-19, d15e1c2), stopped at 60k of 150k steps: the
#   curriculum never left Stage 1 (rolling success by the 30-step dwell 0.00 throughout),
#   evaluation first-touch success 0.00 .10 .10 .03 .10 .20 at 10k..60k, dwell success 0.00,
#   hold <= 0.014 (results/deploy/deploy_a). Next: deploy_b (first-touch success).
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
  success_dwell_steps: 30
  torque_scale: [143.0, 194.0, 57.0, 41.0, 2.4, 1.5, 0.1]
  obs_noise_std: [0.01, 0.05]
  action_delay_range: [0, 1]
run_on_from_stage: 3
sac: {learning_starts: 1000}
evaluation: {best_by: control}
