#!/usr/bin/env bash
# Continue a study in the background, from a snapshot install so the development venv can
# be reinstalled while it trains (the runner skips finished runs and resumes checkpoints).
# On a fresh machine it first restores the committed finished runs (results/<study>/runs).
# Prints the runner's PID; its log is <dir>/study.log.
#
# Usage: bash experiments/scripts/study_continue.sh [STUDY_FILE=config/studies/paper.yaml] [DIR=runs/paper] [JOBS=2]
#   IIWA_RL_SNAPSHOT and IIWA_RL_STUDY_VENV (both required: a worktree path and a venv path of your choosing)
#   choose the snapshot worktree and its venv; an existing pair is reused as it is. A missing
#   worktree is made at IIWA_RL_SNAPSHOT_REV (default HEAD): on a new machine, give the revision
#   the study's runs were trained at (results/paper: 1a10021) so the rest train with the same code.
#   The study file is this checkout's (a snapshot older than 9425103 compares it whole with DIR/study.yaml:
#   copy the file there first when only its comparisons or robustness changed).
set -euo pipefail
cd "$(dirname "$0")/../.."
STUDY=${1:-config/studies/paper.yaml}
DIR=${2:-runs/paper}
JOBS=${3:-2}
SNAP=${IIWA_RL_SNAPSHOT:?set IIWA_RL_SNAPSHOT to the snapshot worktree (made at IIWA_RL_SNAPSHOT_REV if missing)}
REV=${IIWA_RL_SNAPSHOT_REV:-HEAD}
VENV=${IIWA_RL_STUDY_VENV:?set IIWA_RL_STUDY_VENV to the virtual environment of the snapshot}
NAME=$(basename "$DIR")
if [ ! -d "$DIR" ] && [ -d "results/$NAME/runs" ]; then
    mkdir -p "$DIR" && cp -r "results/$NAME/runs/." "$DIR/"
    echo "restored the finished runs of results/$NAME/runs into $DIR"
fi
mkdir -p "$DIR"
if [ ! -x "$VENV/bin/iiwa-rl" ] || [ ! -d "$SNAP" ]; then
    [ -d "$SNAP" ] || git worktree add --detach "$SNAP" "$REV"
    (cd "$SNAP" && IIWA_RL_VENV="$VENV" bash scripts/setup.sh)
fi
ABS_DIR=$(cd "$DIR" && pwd)
# the study file as given here (not the snapshot's copy): the snapshot pins the code, the
# study file may since have gained comparisons or robustness groups
ABS_STUDY=$(cd "$(dirname "$STUDY")" && pwd)/$(basename "$STUDY")
echo "snapshot $SNAP at $(git -C "$SNAP" rev-parse --short HEAD), venv $VENV"
cd "$SNAP"
IIWA_RL_CLI="$VENV/bin/iiwa-rl" setsid nohup "$VENV/bin/iiwa-rl" study run "$ABS_STUDY" --dir "$ABS_DIR" --jobs "$JOBS" \
    >> "$ABS_DIR/study.log" 2>&1 < /dev/null &
echo "study runner PID $! (log $ABS_DIR/study.log; watch: iiwa-rl study status $DIR)"
