#!/usr/bin/env bash
# Every benchmark, figures to results/bench_*.txt. Run on a quiet machine (no training).
set -euo pipefail
cd "$(dirname "$0")/.."
mkdir -p results
PY=.venv/bin/python
MODEL=models/curriculum_sac_her/best_model.zip
run() { local name=$1; shift; echo "== $*" | tee "results/bench_$name.txt"; "$@" 2>&1 | grep -v -e '^argv' -e 'build time' | tee -a "results/bench_$name.txt"; }
run env_step $PY benchmarks/env_step.py
run ros_latency $PY benchmarks/ros_latency.py --model $MODEL
run ros_env_step $PY benchmarks/ros_env_step.py
run train_throughput $PY benchmarks/train_throughput.py --steps 10000 --eval-freq 10000
run bag_write $PY benchmarks/bag_write.py
