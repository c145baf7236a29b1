# Candidate for #5, NOT yet measured: smooth_a plus a joint-speed penalty
# -0.2 |qdot * 0.1|^2 / 7 (SPEC probe: halves the EE speed at reach).
algo: curriculum-sac-her
profile: default
steps: 300000
task: {action_rate_penalty: 0.5, joint_velocity_penalty: 0.2, prev_action_in_obs: true}
run_on_from_stage: 3
sac: {learning_starts: 1000}
evaluation: {best_by: control}   # best_model.zip: success + hold - chatter (training.best_key)
