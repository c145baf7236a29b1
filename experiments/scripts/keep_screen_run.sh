#!/usr/bin/env bash
# Keep one screening run's small files for the commit: config, evaluations, run info, best
# model and its config, the log's tail — with this machine's directories cut from the paths
# they hold (the recorded command, SB3's TensorBoard folder in the model). Never checkpoints,
# replay buffers or TensorBoard logs.
#
# Usage: bash experiments/scripts/keep_screen_run.sh RUN_DIR LOG DEST
#   e.g. bash experiments/scripts/keep_screen_run.sh runs/deploy_rest/rest_j/seed601 LOGFILE results/deploy_rest/runs/rest_j/seed601
set -euo pipefail
cd "$(dirname "$0")/../.."
RUN=${1:?RUN_DIR}; LOG=${2:?LOG}; DEST=${3:?DEST}
PY=${IIWA_RL_PYTHON:-.venv/bin/python}
mkdir -p "$DEST"
for f in config.yaml evaluations.json run_info.json best_model.zip best_model.config.yaml; do
    [ -f "$RUN/$f" ] && cp "$RUN/$f" "$DEST/$f"
done
tail -n 40 "$LOG" > "$DEST/log_tail.txt"
# absolute directories up to the repository-relative part (runs/..., experiments/..., iiwa_rl_*/...)
sed -i -E 's#/[^" ]*/((runs|experiments|iiwa_rl_policy|iiwa_rl_sim|config|site-packages)/)#\1#g' "$DEST/run_info.json" "$DEST/log_tail.txt"
[ -f "$DEST/best_model.zip" ] && "$PY" experiments/scripts/strip_model_paths.py "$DEST/best_model.zip"
if grep -rlE '/(work|root|home|tmp)/' "$DEST" --include=*.json --include=*.txt --include=*.yaml; then
    echo "keep_screen_run.sh: a machine path is left in the files above" >&2; exit 1
fi
echo "kept $RUN in $DEST"
