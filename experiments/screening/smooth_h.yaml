# Screening candidate for smooth control, kept reproducible:
#   iiwa-rl train --config experiments/screening/smooth_h.yaml --seed 501 --out runs/smooth_h/curriculum-sac-her/seed501
# Result that decided it (results/runs/README.md, results/smooth_screening.md): not chosen:
# seed 501, stopped at 80k; hold 0.06 -> 0.59 over 20k-80k, chatter 0.05-0.19, no better than
# smooth_f at the same steps (hold 0.85, chatter 0.10 at 80k).
#
# Candidate for smooth control, measured (seed 501, 80k): no better hold or chatter than smooth_f at the
# same steps; stopped. It is smooth_f (torque-rate and joint-speed penalties,
# previous action in the observation, run-on episodes from Stage 3, per-joint action scale)
# with gravity compensation, as the real LBR iiwa's torque mode gives it: the sim adds the
# nominal arm's gravity torque to every command, so a zero action holds the arm (up to the
# ±10 % mass randomization) instead of dropping it. Without it, holding still means
# outputting the exact gravity torque of the pose (35 N·m on joint 2 at home).
# Measured (docs/FIDELITY.md): Stage-1 success of the zero action 0.98 -> 0.50 (without
# compensation the arm falls through the small Stage-1 box), of random actions 0.24 -> 0.16.
algo: curriculum-sac-her
profile: default
steps: 300000
sim:
  gravity_compensation: true
task:
  action_rate_penalty: 0.5
  joint_velocity_penalty: 0.2
  prev_action_in_obs: true
  torque_scale: [300.0, 300.0, 300.0, 300.0, 10.0, 6.5, 0.36]
run_on_from_stage: 3
sac: {learning_starts: 1000}
evaluation: {best_by: control}   # best_model.zip: success + hold - chatter (training.best_key)
