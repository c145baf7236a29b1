# The smooth-control profile, chosen by measurement: identical to experiments/screening/smooth_f.yaml (seed 501 was
# run under that name). Torque-rate and joint-speed penalties, the previous action in the
# observation, run-on episodes from Stage 3, and a per-joint action scale
# min(300, M_ii(home) x 10 rad/s x 60 Hz) N·m (docs/FIDELITY.md "Action scale").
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
