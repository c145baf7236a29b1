#!/usr/bin/env bash
# Run (or resume) a list of training runs in the background, PARALLEL at a time, each
# logging to runs/<profile>/<algo>/seed<N>.log. A run with final_model.zip is skipped; one
# with a checkpoint resumes from it; others start. Safe to re-run after a kill.
#
# Usage: bash experiments/scripts/train_queue.sh [-j PARALLEL] PROFILE:ALGO:SEED ...
#   e.g. bash experiments/scripts/train_queue.sh -j 2 default:curriculum-sac-her:401 paper:curriculum-sac-her:401
set -euo pipefail
cd "$(dirname "$0")/../.."
PARALLEL=2
if [ "${1:-}" = "-j" ]; then PARALLEL=$2; shift 2; fi
CLI=${IIWA_RL_CLI:-.venv/bin/iiwa-rl}   # another install: IIWA_RL_CLI=/path/to/bin/iiwa-rl
run_one() {
    local profile=${1%%:*} rest=${1#*:}; local algo=${rest%%:*} seed=${rest#*:}
    local out=runs/$profile/$algo/seed$seed log=runs/$profile/$algo/seed$seed.log
    mkdir -p "$(dirname "$out")"
    if [ -f "$out/final_model.zip" ]; then echo "done already: $out"; return 0; fi
    if [ -f "$out/checkpoint/state.json" ] || [ -f "$out/checkpoint.old/state.json" ]; then
        echo "resuming: $out"; $CLI train --resume --out "$out" >> "$log" 2>&1
    else
        rm -rf "$out"; echo "starting: $out"
        $CLI train --algo "$algo" --profile "$profile" --seed "$seed" --out "$out" >> "$log" 2>&1
    fi
    echo "finished: $out (exit $?)"
}
export -f run_one; export CLI
printf '%s\n' "$@" | xargs -P "$PARALLEL" -I{} bash -c 'run_one "$@"' _ {}
