# Screening candidate for smooth control, kept reproducible:
#   iiwa-rl train --config experiments/screening/smooth_j.yaml --seed 501 --out runs/smooth_j/curriculum-sac-her/seed501
# Result that decided it (results/runs/README.md, results/smooth_screening.md): not chosen:
# seed 501, stopped at 200k; reaches at 0.96-1.27 m/s (3x slower), hold 0.83-0.97 and chatter
# max 0.06-0.21 from 40k to 200k, short of the targets `smooth` seeds reached.
#
# Candidate for smooth control (a realistic joint speed cap), measured (seed 501, 200k; results/runs/README.md): reaches at ~1.2 m/s, hold and chatter short of the targets at 200k; not
# chosen. It is smooth_f's penalties, previous action and run-on, with the joint speed cap at 2 rad/s (the real LBR iiwa 7's axes: 1.7-3.1 rad/s;
# PyBullet clamps every joint) instead of the URDF's 10, the observation's velocity scale
# 0.5 (so a capped speed reads 1), and the per-joint action scale sized for that cap by
# smooth_f's rule: N·m per unit action = min(300, M_ii(home) x 2 rad/s x 60 Hz), so one
# full-scale policy step changes a joint's speed by at most the cap. Every joint's scale
# stays above its largest gravity torque (53.6, 14.6, 14.7, 0.46, 0.31 N·m on joints 2-6;
# docs/FIDELITY.md "Action scale").
algo: curriculum-sac-her
profile: default
steps: 300000
sim: {max_joint_velocity: 2.0}
task:
  action_rate_penalty: 0.5
  joint_velocity_penalty: 0.2
  prev_action_in_obs: true
  velocity_scale: 0.5
  torque_scale: [193.0, 262.0, 65.0, 63.0, 2.1, 1.3, 0.072]
run_on_from_stage: 3
sac: {learning_starts: 1000}
evaluation: {best_by: control}   # best_model.zip: success + hold - chatter (training.best_key)
