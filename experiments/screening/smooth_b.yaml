# Screening candidate for smooth control, kept reproducible:
#   iiwa-rl train --config experiments/screening/smooth_b.yaml --seed 501 --out runs/smooth_b/curriculum-sac-her/seed501
# Result that decided it (results/runs/README.md, results/smooth_screening.md): not run at
# length: superseded by smooth_f (smooth_b + a per-joint action scale), which met every
# target.
#
# Candidate for smooth control: smooth_a plus a joint-speed penalty
# -0.2 |qdot * 0.1|^2 / 7 (an early one-seed probe: halves the EE speed at reach).
algo: curriculum-sac-her
profile: default
steps: 300000
task: {action_rate_penalty: 0.5, joint_velocity_penalty: 0.2, prev_action_in_obs: true}
run_on_from_stage: 3
sac: {learning_starts: 1000}
evaluation: {best_by: control}   # best_model.zip: success + hold - chatter (training.best_key)
