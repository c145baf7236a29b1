# Screening candidate for smooth control, kept reproducible:
#   iiwa-rl train --config experiments/screening/smooth_i.yaml --seed 501 --out runs/smooth_i/curriculum-sac-her/seed501
# Result that decided it (results/runs/README.md, results/smooth_screening.md): undecided:
# seed 501, stopped at 30k (checkpoint kept); too early to say.
#
# Candidate for smooth control: smooth_f with a 5x stronger joint-speed penalty (mu 0.2 -> 1.0).
# Measured on smooth_f (seed 501, 80k-110k): hold 0.84-0.94 but chatter 7-16 % on joints
# 1-4 and 6 while the EE stays near the goal: the redundant arm buzzes in its null space,
# which the sparse reward does not see and mu = 0.2 prices at ~0.003 per step for one
# joint at 3 rad/s. At mu = 1.0 four joints at 10 rad/s cost ~0.57 per step, of the order
# of the -1 for being outside the goal.
algo: curriculum-sac-her
profile: default
steps: 300000
task:
  action_rate_penalty: 0.5
  joint_velocity_penalty: 1.0
  prev_action_in_obs: true
  torque_scale: [300.0, 300.0, 300.0, 300.0, 10.0, 6.5, 0.36]
run_on_from_stage: 3
sac: {learning_starts: 1000}
evaluation: {best_by: control}   # best_model.zip: success + hold - chatter (training.best_key)
