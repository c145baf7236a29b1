# Screening candidate for smooth control, kept reproducible:
#   iiwa-rl train --config experiments/screening/smooth_f.yaml --seed 501 --out runs/smooth_f/curriculum-sac-her/seed501
# Result that decided it (results/runs/README.md, results/smooth_screening.md): CHOSEN as
# the `smooth` profile (identical): seed 501, 300k; Stage 3 from 23865, hold 0.92-0.99 from
# 100k, chatter max 0.04-0.16; held-out best (by control) meets every target.
#
# Candidate for smooth control, measured (seed 501, 300k; results/runs/README.md): chosen as the `smooth`
# profile. It is smooth_b (torque-rate and joint-speed penalties,
# previous action in the observation, run-on episodes from Stage 3) with a per-joint
# action scale: N·m per unit action = min(300, M_ii(home) x 10 rad/s x 60 Hz), so one
# full-scale policy step can change a joint's speed by at most the 10 rad/s cap. Joints
# 5-7 (inertia 0.017, 0.011, 0.0006 kg m^2) get 10, 6.5 and 0.36 N·m (their gravity load
# is at most 0.46, 0.31 and 0 N·m); at 300 N·m a feedback gain on joint 7's speed must stay
# below 2.4e-4 per rad/s or the 60 Hz loop flips sign every step (docs/FIDELITY.md).
algo: curriculum-sac-her
profile: default
steps: 300000
task:
  action_rate_penalty: 0.5
  joint_velocity_penalty: 0.2
  prev_action_in_obs: true
  torque_scale: [300.0, 300.0, 300.0, 300.0, 10.0, 6.5, 0.36]
run_on_from_stage: 3
sac: {learning_starts: 1000}
evaluation: {best_by: control}   # best_model.zip: success + hold - chatter (training.best_key)
