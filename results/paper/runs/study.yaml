# The paper's study (Table 3, Figures 4-6, zero-shot robustness): iiwa-rl study run config/studies/paper.yaml
# Each run is `iiwa-rl train --algo A --profile P --seed N --steps 300000` under
# <study dir>/<profile>/<algo>/seed<N>; the paper's evaluation protocol (every 10k steps,
# 30 deterministic Stage-3 episodes) comes from the profile.
name: paper
steps: 300000            # env (policy) steps per run
groups:                  # table order
  - {name: Curriculum-SAC-HER, algo: curriculum-sac-her, profile: default, seeds: [401, 402, 403, 404, 405]}
  - {name: SAC+HER,            algo: sac-her,            profile: default, seeds: [201, 202, 203, 204, 205]}
  - {name: DDPG,               algo: ddpg,               profile: default, seeds: [301, 302, 303, 304, 305]}
  - {name: DDPG+HER,           algo: ddpg-her,           profile: default, seeds: [501, 502, 503, 504, 505]}
  - {name: Curriculum-SAC-HER (paper profile), algo: curriculum-sac-her, profile: paper, seeds: [401, 402, 403, 404, 405]}
  - {name: SAC+HER (paper profile),            algo: sac-her,            profile: paper, seeds: [201, 202, 203, 204, 205]}
comparisons:             # one-tailed Mann-Whitney U on final success, first > second
  - [Curriculum-SAC-HER, SAC+HER]
  - [Curriculum-SAC-HER, DDPG]
  - [SAC+HER, DDPG]
  - [DDPG+HER, DDPG]
  - [Curriculum-SAC-HER, Curriculum-SAC-HER (paper profile)]
  - [Curriculum-SAC-HER (paper profile), SAC+HER (paper profile)]
robustness:              # iiwa-rl robustness on each group's best models, after training
  # every group's best models; the first group's are compared with the paper's Fig. 6,
  # the others are reported beside it (groups are never pooled)
  groups: [Curriculum-SAC-HER, SAC+HER, DDPG, DDPG+HER, Curriculum-SAC-HER (paper profile), SAC+HER (paper profile)]
  episodes: 100          # per condition per model
  seed: 777              # not a training or evaluation seed of any run
