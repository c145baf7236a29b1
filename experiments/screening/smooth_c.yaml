# Screening candidate for smooth control, kept reproducible:
#   iiwa-rl train --config experiments/screening/smooth_c.yaml --seed 501 --out runs/smooth_c/curriculum-sac-her/seed501
# Result that decided it (results/runs/README.md, results/smooth_screening.md): not run at
# length: the 2 rad/s cap was measured as smooth_j instead (reaches 3x slower, hold and
# chatter short of the targets at 200k; not chosen).
#
# Candidate for smooth control: smooth_a with a 2 rad/s joint speed cap (closer to
# the real LBR iiwa's 1.7-3.1 rad/s axis limits; an early one-seed probe: still learns, 1.0 from 60k).
algo: curriculum-sac-her
profile: default
steps: 300000
sim: {max_joint_velocity: 2.0}
task: {action_rate_penalty: 0.5, prev_action_in_obs: true, velocity_scale: 0.5}
run_on_from_stage: 3
sac: {learning_starts: 1000}
evaluation: {best_by: control}   # best_model.zip: success + hold - chatter (training.best_key)
