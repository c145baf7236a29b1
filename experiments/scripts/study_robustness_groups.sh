#!/usr/bin/env bash
# The study's robustness suite on the finished runs of the named groups only, in the
# background, with the snapshot install the study trains with (the code its models were
# trained with) and one torch thread: fills a core that the last training runs leave free,
# and lets two groups run side by side. Writes DIR/robustness/<profile>/<algo>/seed<N>.json
# exactly as `iiwa-rl study robustness` does (same study file, episodes and seed), so the
# runner's own robustness step later skips every result newer than its model.
# Prints the PID; the log is DIR/robustness-<first group, slugged>.log.
#
# Usage: bash experiments/scripts/study_robustness_groups.sh DIR GROUP [GROUP ...]
#   e.g. bash experiments/scripts/study_robustness_groups.sh runs/paper "SAC+HER" DDPG
#   IIWA_RL_SNAPSHOT and IIWA_RL_STUDY_VENV (both required: a worktree path and a venv path of your choosing)
#   as in experiments/scripts/study_continue.sh.
set -euo pipefail
cd "$(dirname "$0")/../.."
if [ $# -lt 2 ]; then echo "usage: $0 DIR GROUP [GROUP ...]" >&2; exit 2; fi
DIR=$(cd "$1" && pwd); shift
SNAP=${IIWA_RL_SNAPSHOT:?set IIWA_RL_SNAPSHOT to the snapshot worktree (made at IIWA_RL_SNAPSHOT_REV if missing)}
VENV=${IIWA_RL_STUDY_VENV:?set IIWA_RL_STUDY_VENV to the virtual environment of the snapshot}
[ -f "$DIR/study.yaml" ] || { echo "$DIR is not a study directory (no study.yaml)" >&2; exit 2; }
[ -x "$VENV/bin/python" ] && [ -d "$SNAP" ] || { echo "no snapshot install ($SNAP, $VENV): run experiments/scripts/study_continue.sh first" >&2; exit 2; }
SLUG=$(echo "$1" | tr -c 'A-Za-z0-9\n' '-' | tr 'A-Z' 'a-z')
LOG="$DIR/robustness-$SLUG.log"
cd "$SNAP"
OMP_NUM_THREADS=1 MKL_NUM_THREADS=1 OPENBLAS_NUM_THREADS=1 setsid nohup "$VENV/bin/python" -c '
import dataclasses, sys, time
import torch
torch.set_num_threads(1)
from iiwa_rl_policy.study.robustness_runs import run_robustness
from iiwa_rl_policy.study.spec import Study
root, groups = sys.argv[1], tuple(sys.argv[2:])
study = Study.load(f"{root}/study.yaml")
unknown = [g for g in groups if g not in {x.name for x in study.groups}]
if unknown:
    sys.exit(f"no such group in {root}/study.yaml: {unknown}")
log = lambda m: print("[robustness " + time.strftime("%H:%M:%S") + "] " + m, flush=True)
written = run_robustness(dataclasses.replace(study, robustness_groups=groups), root, log)
log(f"{len(written)} new result(s) for {list(groups)}")
' "$DIR" "$@" >> "$LOG" 2>&1 < /dev/null &
echo "robustness PID $! (log $LOG)"
