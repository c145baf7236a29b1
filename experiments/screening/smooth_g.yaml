# Screening candidate for smooth control, kept reproducible:
#   iiwa-rl train --config experiments/screening/smooth_g.yaml --seed 501 --out runs/smooth_g/curriculum-sac-her/seed501
# Result that decided it (results/runs/README.md, results/smooth_screening.md): failed:
# seed 501, stopped at 50k; never left Stage 1 (dwell success 0.00 at every evaluation,
# rolling training success 0.00).
#
# Candidate for smooth control, measured (seed 501): never left Stage 1 in 50k steps (dwell success 0.00
# at every evaluation); stopped. It is smooth_f's per-joint action scale and penalties with
# a dwell (10 consecutive steps within 0.05 m end an episode as a success) instead of
# run-on episodes.
algo: curriculum-sac-her
profile: default
steps: 300000
task:
  action_rate_penalty: 0.5
  joint_velocity_penalty: 0.2
  prev_action_in_obs: true
  torque_scale: [300.0, 300.0, 300.0, 300.0, 10.0, 6.5, 0.36]
  success_dwell_steps: 10
sac: {learning_starts: 1000}
evaluation: {best_by: control}   # best_model.zip: success + hold - chatter (training.best_key)
