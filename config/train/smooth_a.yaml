# Candidate for the smooth-control issue (#5), NOT yet measured: the default profile plus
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
