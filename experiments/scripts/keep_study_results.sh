#!/usr/bin/env bash
# Copy the small files of every finished run (final_model.zip written) of a study (config, evaluations, run info,
# best model and its config, the log's tail), its ledger and runner log, and its robustness results into the results
# folder to commit; never checkpoints, replay buffers, TensorBoard logs or final models.
# Restore on another machine with: cp -r results/paper/runs/. runs/paper/
# Usage: bash experiments/scripts/keep_study_results.sh [STUDY_DIR=runs/paper] [OUT=results/paper]
#   KEEP_MODELS=0 keeps no model files (a study of many small runs whose models nobody deploys).
set -euo pipefail
cd "$(dirname "$0")/../.."
DIR=${1:-runs/paper}
OUT=${2:-results/paper}
mkdir -p "$OUT/runs"
cp "$DIR/study.yaml" "$OUT/runs/study.yaml"
[ -f "$DIR/ledger.json" ] && cp "$DIR/ledger.json" "$OUT/runs/ledger.json"
[ -f "$DIR/study.log" ] && cp "$DIR/study.log" "$OUT/runs/study.log"   # the runner's own log (this machine's)
for ev in "$DIR"/*/*/seed*/evaluations.json; do
    run=$(dirname "$ev"); rel=${run#"$DIR"/}
    case "$rel" in *.stale-*) continue;; esac
    [ -f "$run/final_model.zip" ] || continue   # finished runs only: a partial one resumes from its checkpoint
    mkdir -p "$OUT/runs/$rel"
    files="config.yaml evaluations.json run_info.json"
    [ "${KEEP_MODELS:-1}" = 1 ] && files="$files best_model.zip best_model.config.yaml"
    for f in $files; do
        [ -f "$run/$f" ] && cp "$run/$f" "$OUT/runs/$rel/$f"
    done
    [ -f "$run.log" ] && tail -n 40 "$run.log" > "$OUT/runs/$rel/log_tail.txt"
    # SB3 writes the absolute TensorBoard folder into the model's data: made relative (weights untouched)
    [ -f "$OUT/runs/$rel/best_model.zip" ] && python3 experiments/scripts/strip_model_paths.py "$OUT/runs/$rel/best_model.zip"
done
if [ -d "$DIR/robustness" ]; then mkdir -p "$OUT/runs/robustness" && cp -r "$DIR/robustness/." "$OUT/runs/robustness/"; fi
# provenance stays, this machine's folders do not: the checkout's, the snapshot's (IIWA_RL_SNAPSHOT) and the
# study venv's (IIWA_RL_STUDY_VENV) absolute prefixes become relative
ROOT=$(pwd)
VENV=${IIWA_RL_STUDY_VENV:-/nonexistent}
find "$OUT/runs" -type f \( -name '*.json' -o -name '*.txt' -o -name '*.log' \) -print0 | xargs -0 -r sed -i -E \
    -e "s#${ROOT}/##g" -e "s#${VENV}/bin/##g" -e "s#${VENV}/lib/python3\.[0-9]+/site-packages/#<venv>/site-packages/#g" \
    -e "s#${IIWA_RL_SNAPSHOT:-/nonexistent}/##g"
echo "kept $(find "$OUT/runs" -name evaluations.json | wc -l) runs in $OUT/runs"
