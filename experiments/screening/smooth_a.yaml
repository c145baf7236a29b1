# Screening candidate for smooth control, kept reproducible:
#   iiwa-rl train --config experiments/screening/smooth_a.yaml --seed 501 --out runs/smooth_a/curriculum-sac-her/seed501
# Result that decided it (results/runs/README.md, results/smooth_screening.md): not run at
# length: superseded by smooth_b and then smooth_f (the same penalties plus a per-joint action
# scale), which met every target.
#
# Candidate for the smooth-control issue: the default profile plus
# the paper's torque-rate penalty -0.5 |a_t - a_{t-1}|^2 / 7 (previous action in the
# observation, so the penalty is Markov) and run-on episodes from Stage 3 (the agent
# trains on staying in the goal ball, not only on touching it).
algo: curriculum-sac-her
profile: default
steps: 300000
task: {action_rate_penalty: 0.5, prev_action_in_obs: true}
run_on_from_stage: 3
sac: {learning_starts: 1000}
evaluation: {best_by: control}   # best_model.zip: success + hold - chatter (training.best_key)
