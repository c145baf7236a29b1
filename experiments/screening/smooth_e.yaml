# Screening candidate for smooth control, kept reproducible:
#   iiwa-rl train --config experiments/screening/smooth_e.yaml --seed 501 --out runs/smooth_e/curriculum-sac-her/seed501
# Result that decided it (results/runs/README.md, results/smooth_screening.md): not run at
# length: with the penalties on from the start smooth_f reached Stage 3 sooner than default
# (23865 vs 32234-44098 steps), so there was nothing for the ramp to fix.
#
# Candidate for smooth control: smooth_b with the penalties off until the
# curriculum reaches Stage 3, then ramped in linearly over 50k steps (learn to reach
# first, as fast as the default profile, then to reach gently and hold).
algo: curriculum-sac-her
profile: default
steps: 300000
task: {action_rate_penalty: 0.5, joint_velocity_penalty: 0.2, prev_action_in_obs: true}
run_on_from_stage: 3
penalty_from_stage: 3
penalty_ramp_steps: 50000
sac: {learning_starts: 1000}
evaluation: {best_by: control}   # best_model.zip: success + hold - chatter (training.best_key)
