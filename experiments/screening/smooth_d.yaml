# Screening candidate for smooth control, kept reproducible:
#   iiwa-rl train --config experiments/screening/smooth_d.yaml --seed 501 --out runs/smooth_d/curriculum-sac-her/seed501
# Result that decided it (results/runs/README.md, results/smooth_screening.md): not run at
# length: its dwell without run-on was measured as smooth_g, which never left Stage 1 in 50k
# steps.
#
# Candidate for smooth control: smooth_b's penalties, but instead of run-on
# episodes a dwell: an episode succeeds (and ends) only after 10 consecutive policy steps
# (1/6 s) within 0.05 m, so the agent must arrive slowly enough to stop in the ball.
# Relabelled goals get the same dwell termination (GoalTerminalHerReplayBuffer).
algo: curriculum-sac-her
profile: default
steps: 300000
task: {action_rate_penalty: 0.5, joint_velocity_penalty: 0.2, prev_action_in_obs: true, success_dwell_steps: 10}
sac: {learning_starts: 1000}
evaluation: {best_by: control}   # best_model.zip: success + hold - chatter (training.best_key)
