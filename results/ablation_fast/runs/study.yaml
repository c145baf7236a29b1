# The curriculum ablation on the fast settings (ten seeds an arm, one budget): SAC+HER without
# a curriculum (Stage 3 from the start) against Curriculum-SAC-HER at the advance thresholds
# 0.6 / 0.7 / 0.8 / 0.9 (the paper's future work), every arm on the `fast` profile (SBX,
# [64, 64], 50-step training episodes, the paper's Stage-3 evaluation every 2,000 steps).
# The same ten seeds in every arm. Run: iiwa-rl study run config/studies/ablation_fast.yaml
# (--backend ray --address HOST:PORT across machines); report: iiwa-rl study report DIR.
name: ablation_fast
steps: 20000
groups:
  - {name: SAC+HER (fast), algo: sac-her, profile: fast, seeds: [1101, 1102, 1103, 1104, 1105, 1106, 1107, 1108, 1109, 1110]}
  - {name: C-SAC-HER 0.6 (fast), algo: curriculum-sac-her, profile: fast, variant: t0.6, overrides: {curriculum: {threshold: 0.6}},
     seeds: [1101, 1102, 1103, 1104, 1105, 1106, 1107, 1108, 1109, 1110]}
  - {name: C-SAC-HER 0.7 (fast), algo: curriculum-sac-her, profile: fast, variant: t0.7, overrides: {curriculum: {threshold: 0.7}},
     seeds: [1101, 1102, 1103, 1104, 1105, 1106, 1107, 1108, 1109, 1110]}
  - {name: C-SAC-HER 0.8 (fast), algo: curriculum-sac-her, profile: fast, variant: t0.8, overrides: {curriculum: {threshold: 0.8}},
     seeds: [1101, 1102, 1103, 1104, 1105, 1106, 1107, 1108, 1109, 1110]}
  - {name: C-SAC-HER 0.9 (fast), algo: curriculum-sac-her, profile: fast, variant: t0.9, overrides: {curriculum: {threshold: 0.9}},
     seeds: [1101, 1102, 1103, 1104, 1105, 1106, 1107, 1108, 1109, 1110]}
comparisons:             # one-tailed Mann-Whitney U on final success, first > second
  - [C-SAC-HER 0.6 (fast), SAC+HER (fast)]
  - [C-SAC-HER 0.7 (fast), SAC+HER (fast)]
  - [C-SAC-HER 0.8 (fast), SAC+HER (fast)]
  - [C-SAC-HER 0.9 (fast), SAC+HER (fast)]
